// excavator-image: keys, signing and checking of the firmware images the agent accepts
// (update_image.hpp; docs/deploy.md, "Program download over the bus").
#include <sys/stat.h>

#include <CLI/CLI.hpp>
#include <cstdio>
#include <fstream>
#include <iterator>
#include <string>
#include <vector>

#include "exc/fw/update_image.hpp"

namespace {

namespace up = exc::fw::update;

constexpr int kExitOk = 0;
constexpr int kExitRefused = 1;      ///< verify: the image is not valid
constexpr int kExitCommandLine = 2;  ///< bad command line or unreadable file

int fail(int status, const std::string& message) {
  (void)std::fprintf(stderr, "excavator-image: %s\n", message.c_str());
  return status;
}

bool read_file(const std::string& path, std::vector<std::uint8_t>& out) {
  std::ifstream in(path, std::ios::binary);
  if (!in) {
    return false;
  }
  out.assign(std::istreambuf_iterator<char>(in), std::istreambuf_iterator<char>());
  return !in.bad();
}

bool write_text(const std::string& path, const std::string& text, mode_t mode) {
  const mode_t old = ::umask(0077);
  std::ofstream out(path, std::ios::trunc);
  ::umask(old);
  out << text;
  out.close();
  return out.good() && ::chmod(path.c_str(), mode) == 0;
}

int run(int argc, char** argv) {
  CLI::App app{"excavator-image: ed25519 keys, signed firmware images for excavator-agent",
               "excavator-image"};
  app.footer(
      "Exit status: 0 done (verify: valid), 1 verify: the image is refused (the reason is "
      "printed), 2 bad command line or a file that cannot be read or written.");
  app.set_version_flag("--version", EXC_PROJECT_VERSION);
  app.require_subcommand(1);

  std::string secret_file;
  std::string public_file;
  CLI::App* keygen = app.add_subcommand("keygen", "make a key pair");
  keygen->add_option("--secret", secret_file, "the secret key file to write (mode 0600)")
      ->required();
  keygen->add_option("--public", public_file, "the public key file to write (for the ECU)")
      ->required();

  std::string input;
  std::string output;
  std::string version;
  std::string target;
  std::uint32_t software_id = 0;
  CLI::App* sign = app.add_subcommand("sign", "sign an excavator-fw executable into an image");
  sign->add_option("--key", secret_file, "the secret key file")->required();
  sign->add_option("--version", version, "version text (at most 31 characters)")->required();
  sign->add_option("--software-id", software_id, "what 1F56h reports while it runs (UNSIGNED32)");
  sign->add_option("--target", target, "the target (default: from the executable's ELF header)");
  sign->add_option("EXECUTABLE", input, "the firmware executable")->required();
  sign->add_option("IMAGE", output, "the image to write")->required();

  std::string image_file;
  CLI::App* verify = app.add_subcommand("verify", "check an image's signature and target");
  verify->add_option("--key", public_file, "the public key file")->required();
  verify->add_option("--target", target, "the target the image must be for (default: any)");
  verify->add_option("IMAGE", image_file, "the image")->required();

  CLI::App* info = app.add_subcommand("info", "print an image's header (nothing verified)");
  info->add_option("IMAGE", image_file, "the image")->required();

  try {
    app.parse(argc, argv);
  } catch (const CLI::ParseError& error) {
    if (error.get_exit_code() == 0) {
      return app.exit(error);
    }
    return fail(kExitCommandLine, std::string(error.what()) + " (see --help)");
  }
  if (!up::crypto_ready()) {
    return fail(kExitCommandLine, "libsodium could not be initialised");
  }

  if (keygen->parsed()) {
    up::PublicKey public_key{};
    up::SecretKey secret_key{};
    up::generate_keys(public_key, secret_key);
    if (!write_text(secret_file, up::hex(secret_key) + "\n", 0600)) {
      return fail(kExitCommandLine, "cannot write " + secret_file);
    }
    if (!write_text(public_file, up::hex(public_key) + "\n", 0644)) {
      return fail(kExitCommandLine, "cannot write " + public_file);
    }
    (void)std::printf("public key %s\n", up::hex(public_key).c_str());
    return kExitOk;
  }
  if (sign->parsed()) {
    up::SecretKey key{};
    if (std::string error = up::load_secret_key(secret_file, key); !error.empty()) {
      return fail(kExitCommandLine, "--key " + error);
    }
    std::vector<std::uint8_t> payload;
    if (!read_file(input, payload)) {
      return fail(kExitCommandLine, "cannot read " + input);
    }
    const std::string machine = up::elf_target(payload);
    if (machine.empty()) {
      return fail(kExitCommandLine, input + ": not an ELF executable of a supported target");
    }
    if (!target.empty() && target != machine) {
      return fail(kExitCommandLine, input + " is for " + machine + ", not --target " + target);
    }
    if (version.empty() || version.size() >= up::kTextBytes) {
      return fail(kExitCommandLine, "--version: 1 to 31 characters");
    }
    up::ImageHeader header;
    header.target = machine;
    header.version = version;
    header.software_id = software_id;
    const std::vector<std::uint8_t> image = up::sign_image(header, payload, key);
    std::ofstream out(output, std::ios::binary | std::ios::trunc);
    out.write(reinterpret_cast<const char*>(image.data()),
              static_cast<std::streamsize>(image.size()));
    out.close();
    if (!out.good()) {
      return fail(kExitCommandLine, "cannot write " + output);
    }
    (void)std::printf("%s: %s version %s, software id %u, %zu bytes, signed with key %s\n",
                      output.c_str(), machine.c_str(), version.c_str(), software_id, image.size(),
                      up::hex(up::public_key_of(key)).c_str());
    return kExitOk;
  }
  std::vector<std::uint8_t> image;
  if (!read_file(image_file, image)) {
    return fail(kExitCommandLine, "cannot read " + image_file);
  }
  if (verify->parsed()) {
    up::PublicKey key{};
    if (std::string error = up::load_public_key(public_file, key); !error.empty()) {
      return fail(kExitCommandLine, "--key " + error);
    }
    up::ImageHeader header;
    const up::ImageError error = up::verify_image(image, key, target, &header);
    if (error != up::ImageError::None) {
      (void)std::printf("%s: refused: %s\n", image_file.c_str(),
                        std::string(up::image_error_text(error)).c_str());
      return kExitRefused;
    }
    (void)std::printf("%s: valid: %s version %s, software id %u\n", image_file.c_str(),
                      header.target.c_str(), header.version.c_str(), header.software_id);
    return kExitOk;
  }
  up::ImageHeader header;
  const up::ImageError error = up::decode_header(image, header);
  if (error != up::ImageError::None) {
    return fail(kExitRefused, image_file + ": " + std::string(up::image_error_text(error)));
  }
  (void)std::printf("target %s\nversion %s\nsoftware id %u\npayload %llu bytes\nimage %zu bytes\n",
                    header.target.c_str(), header.version.c_str(), header.software_id,
                    static_cast<unsigned long long>(header.payload_size), image.size());
  return kExitOk;
}

}  // namespace

int main(int argc, char** argv) {
  try {
    return run(argc, argv);
  } catch (const std::exception& error) {
    return fail(kExitCommandLine, std::string("internal error: ") + error.what());
  }
}
