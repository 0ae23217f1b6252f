#pragma once
// The signed firmware image that goes over the bus to the ECU's agent (CiA 302-3 1F50h), and its
// ed25519 signature (libsodium). docs/deploy.md, "Program download over the bus".
//
//   offset  size  field (integers little-endian)
//        0     8  magic "EXCIMG01"
//        8     4  header size: 128
//       12     4  flags: 0
//       16     8  payload size [bytes]
//       24    32  target, NUL-padded: "aarch64-linux-gnu", "x86_64-linux-gnu",
//       "arm-linux-gnueabihf" 56    32  version text, NUL-padded (shown by the tools and the
//       agent's log) 88     4  software identification (what 1F56h reports while the image runs) 92
//       36  zero
//      128     n  payload: the excavator-fw executable (an ELF of the target's machine)
//    128+n    64  signature: Ed25519ph (libsodium crypto_sign_init/update/final_create) over
//                 the header and the payload, with the vendor's secret key
//
// Ed25519ph (the pre-hashed variant, SHA-512 of the message) lets both ends stream: the agent
// verifies while the transfer arrives, without holding the image. The signature protects what
// the image contains (who built it, that no byte changed, for which target); it does not make the
// bus trustworthy (docs/safety.md, "The bus's trust boundary").
//
// Host and agent code; allocates (std::string, std::vector), never on the real-time path.
#include <array>
#include <cstddef>
#include <cstdint>
#include <optional>
#include <span>
#include <string>
#include <string_view>
#include <vector>

namespace exc::fw::update {

inline constexpr std::array<char, 8> kMagic{'E', 'X', 'C', 'I', 'M', 'G', '0', '1'};
inline constexpr std::size_t kHeaderBytes = 128;
inline constexpr std::size_t kSignatureBytes = 64;
inline constexpr std::size_t kPublicKeyBytes = 32;
inline constexpr std::size_t kSecretKeyBytes = 64;
inline constexpr std::size_t kTextBytes = 32;
/// Largest payload an agent accepts [bytes]: an excavator-fw build is ~2–4 MB; 64 MiB bounds a
/// slot's disk use against a hostile size field.
inline constexpr std::uint64_t kMaxPayloadBytes = 64ULL << 20U;

using PublicKey = std::array<std::uint8_t, kPublicKeyBytes>;
using SecretKey = std::array<std::uint8_t, kSecretKeyBytes>;

struct ImageHeader {
  std::uint64_t payload_size = 0;  ///< [bytes]
  std::string target;
  std::string version;
  std::uint32_t software_id = 0;
};

/// Why an image was refused; None: accepted.
enum class ImageError : std::uint8_t {
  None,
  BadMagic,
  BadHeader,
  WrongTarget,
  NotExecutable,  ///< the payload is not an ELF executable of the target's machine
  Truncated,      ///< fewer or more bytes than the header announces
  BadSignature,
};
[[nodiscard]] std::string_view image_error_text(ImageError error) noexcept;

/// The target this program was built for ("aarch64-linux-gnu" on the ECU).
[[nodiscard]] std::string_view native_target() noexcept;
/// The target an ELF executable is for, from its header's class and machine; empty when the
/// bytes are no ELF of a machine this project builds for.
[[nodiscard]] std::string elf_target(std::span<const std::uint8_t> elf_start);

[[nodiscard]] std::array<std::uint8_t, kHeaderBytes> encode_header(const ImageHeader& header);
/// Parse the first kHeaderBytes of an image: BadMagic, BadHeader (size field, flags, a text
/// without NUL, non-zero reserved bytes, a payload over kMaxPayloadBytes) or None.
[[nodiscard]] ImageError decode_header(std::span<const std::uint8_t> bytes, ImageHeader& out);

/// Initialise libsodium once (thread-safe); false if it cannot be (no entropy source).
[[nodiscard]] bool crypto_ready() noexcept;
/// A new key pair (libsodium crypto_sign_keypair).
void generate_keys(PublicKey& public_key, SecretKey& secret_key);
/// The public half of a secret key (libsodium stores it in the secret key's second half).
[[nodiscard]] PublicKey public_key_of(const SecretKey& secret_key);

/// A complete signed image of `payload`.
[[nodiscard]] std::vector<std::uint8_t> sign_image(const ImageHeader& header,
                                                   std::span<const std::uint8_t> payload,
                                                   const SecretKey& secret_key);

/// Checks an image as it streams in: feed() every byte in order, then finish(). The header is
/// checked as soon as its 128 bytes are in (magic, fields, the expected target), the payload's
/// ELF header as soon as it is in; payload bytes are handed out for storing only once those
/// checks passed. Nothing is trusted until finish() says None.
class ImageVerifier {
 public:
  /// `expected_target`: the target this agent runs ("" accepts any: a host tool's `verify`).
  ImageVerifier(const PublicKey& key, std::string expected_target);
  ImageVerifier(const ImageVerifier&) = delete;
  ImageVerifier& operator=(const ImageVerifier&) = delete;
  ImageVerifier(ImageVerifier&&) = delete;
  ImageVerifier& operator=(ImageVerifier&&) = delete;
  ~ImageVerifier();

  /// The next bytes of the image. `payload_out` receives the payload bytes among them (to be
  /// stored; they are not yet verified). Returns the first error, after which feeding stops.
  ImageError feed(std::span<const std::uint8_t> bytes, std::vector<std::uint8_t>& payload_out);
  /// The image ended: every byte in, the signature valid.
  [[nodiscard]] ImageError finish();

  [[nodiscard]] const std::optional<ImageHeader>& header() const noexcept { return header_; }
  [[nodiscard]] std::uint64_t bytes_fed() const noexcept { return fed_; }

 private:
  struct State;
  PublicKey key_;
  std::string expected_target_;
  State* state_;  // libsodium's crypto_sign_state, kept out of this header
  std::vector<std::uint8_t> header_bytes_;
  std::vector<std::uint8_t> elf_start_;  // the payload's first bytes, until its check ran
  std::vector<std::uint8_t> signature_;
  std::optional<ImageHeader> header_;
  std::uint64_t fed_ = 0;
  std::uint64_t payload_seen_ = 0;
  bool elf_checked_ = false;
  ImageError error_ = ImageError::None;
};

/// Verify a whole image in memory (the tools' `verify`): the error and, when the header parsed,
/// the header.
[[nodiscard]] ImageError verify_image(std::span<const std::uint8_t> image, const PublicKey& key,
                                      const std::string& expected_target,
                                      ImageHeader* header_out = nullptr);

/// Keys as files: 64 (public) or 128 (secret) hex digits and a newline. load_* return an error
/// message naming the file, or "" on success.
[[nodiscard]] std::string load_public_key(const std::string& path, PublicKey& out);
[[nodiscard]] std::string load_secret_key(const std::string& path, SecretKey& out);
[[nodiscard]] std::string hex(std::span<const std::uint8_t> bytes);

}  // namespace exc::fw::update
