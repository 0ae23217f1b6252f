// The signed image (update_image.hpp): what is accepted and why everything else is refused.
#include <gtest/gtest.h>

#include <string>
#include <vector>

#include "exc/fw/update_image.hpp"

namespace exc::fw::update {
namespace {

/// A payload whose first 20 bytes are an ELF header of `target`, then `body`.
std::vector<std::uint8_t> fake_elf(const std::string& target, const std::string& body) {
  std::vector<std::uint8_t> out{0x7F, 'E', 'L', 'F', 2, 1, 1, 0, 0, 0, 0, 0, 0, 0, 0, 0, 3, 0};
  if (target == "x86_64-linux-gnu") {
    out.insert(out.end(), {62, 0});
  } else if (target == "aarch64-linux-gnu") {
    out.insert(out.end(), {183, 0});
  } else {
    out[4] = 1;  // 32-bit ARM
    out.insert(out.end(), {40, 0});
  }
  out.insert(out.end(), body.begin(), body.end());
  return out;
}

struct Keys {
  Keys() {
    EXPECT_TRUE(crypto_ready());
    generate_keys(public_key, secret_key);
  }
  PublicKey public_key{};
  SecretKey secret_key{};
};

ImageHeader header_for(const std::string& target) {
  ImageHeader h;
  h.target = target;
  h.version = "1.2.3-test";
  h.software_id = 0x01020304;
  return h;
}

TEST(UpdateImage, ASignedImageVerifiesAndCarriesItsHeader) {
  const Keys keys;
  const std::string target(native_target());
  const auto payload = fake_elf(target, std::string(5000, 'x'));
  const auto image = sign_image(header_for(target), payload, keys.secret_key);
  ASSERT_EQ(image.size(), kHeaderBytes + payload.size() + kSignatureBytes);
  ImageHeader header;
  EXPECT_EQ(verify_image(image, keys.public_key, target, &header), ImageError::None);
  EXPECT_EQ(header.version, "1.2.3-test");
  EXPECT_EQ(header.software_id, 0x01020304U);
  EXPECT_EQ(header.payload_size, payload.size());
  EXPECT_EQ(public_key_of(keys.secret_key), keys.public_key);
}

TEST(UpdateImage, EveryChangedByteAndAnotherKeyAreRefused) {
  const Keys keys;
  const Keys other;
  const std::string target(native_target());
  const auto image = sign_image(header_for(target), fake_elf(target, "body"), keys.secret_key);
  EXPECT_EQ(verify_image(image, other.public_key, target), ImageError::BadSignature);
  // Flip one bit of every byte in turn: header fields, payload and signature.
  for (std::size_t at = 0; at < image.size(); ++at) {
    auto changed = image;
    changed[at] ^= 0x01U;
    const ImageError error = verify_image(changed, keys.public_key, target);
    EXPECT_NE(error, ImageError::None) << "byte " << at;
  }
}

TEST(UpdateImage, WrongTargetsTruncationAndForeignFilesAreNamed) {
  const Keys keys;
  const std::string native(native_target());
  const std::string foreign =
      native == "arm-linux-gnueabihf" ? "aarch64-linux-gnu" : "arm-linux-gnueabihf";
  const auto foreign_image =
      sign_image(header_for(foreign), fake_elf(foreign, "body"), keys.secret_key);
  EXPECT_EQ(verify_image(foreign_image, keys.public_key, native), ImageError::WrongTarget);
  EXPECT_EQ(verify_image(foreign_image, keys.public_key, ""), ImageError::None);
  // A header that claims the native target over a foreign executable.
  const auto lying = sign_image(header_for(native), fake_elf(foreign, "body"), keys.secret_key);
  EXPECT_EQ(verify_image(lying, keys.public_key, native), ImageError::NotExecutable);
  // No ELF at all (a shell script).
  std::string script = "#!/bin/sh\nexit 0\n";
  const auto not_elf = sign_image(
      header_for(native), {reinterpret_cast<const std::uint8_t*>(script.data()), script.size()},
      keys.secret_key);
  EXPECT_EQ(verify_image(not_elf, keys.public_key, native), ImageError::NotExecutable);

  const auto image = sign_image(header_for(native), fake_elf(native, "body"), keys.secret_key);
  EXPECT_EQ(verify_image({image.data(), image.size() - 1}, keys.public_key, native),
            ImageError::Truncated);
  auto longer = image;
  longer.push_back(0);
  EXPECT_EQ(verify_image(longer, keys.public_key, native), ImageError::Truncated);
  EXPECT_EQ(verify_image({image.data(), 100}, keys.public_key, native), ImageError::BadHeader);
  const std::vector<std::uint8_t> elf = fake_elf(native, std::string(300, 'e'));
  EXPECT_EQ(verify_image(elf, keys.public_key, native), ImageError::BadMagic);
}

TEST(UpdateImage, StreamingInAnySplitGivesThePayloadOnceAndTheSameVerdict) {
  const Keys keys;
  const std::string target(native_target());
  const auto payload = fake_elf(target, std::string(3000, 'p'));
  const auto image = sign_image(header_for(target), payload, keys.secret_key);
  for (std::size_t piece : {1U, 5U, 7U, 19U, 127U, 889U, 4096U}) {
    ImageVerifier verifier(keys.public_key, target);
    std::vector<std::uint8_t> out;
    std::vector<std::uint8_t> stored;
    for (std::size_t at = 0; at < image.size(); at += piece) {
      const std::size_t n = std::min(piece, image.size() - at);
      ASSERT_EQ(verifier.feed({image.data() + at, n}, out), ImageError::None) << piece;
      stored.insert(stored.end(), out.begin(), out.end());
    }
    EXPECT_EQ(verifier.finish(), ImageError::None) << piece;
    EXPECT_TRUE(stored == payload) << "piece " << piece;
  }
}

TEST(UpdateImage, HeaderFieldsAreChecked) {
  ImageHeader h = header_for("x86_64-linux-gnu");
  h.payload_size = 10;
  auto bytes = encode_header(h);
  ImageHeader out;
  EXPECT_EQ(decode_header(bytes, out), ImageError::None);
  bytes[100] = 1;  // reserved
  EXPECT_EQ(decode_header(bytes, out), ImageError::BadHeader);
  h.payload_size = kMaxPayloadBytes + 1;
  EXPECT_EQ(decode_header(encode_header(h), out), ImageError::BadHeader);
  h.payload_size = 0;
  EXPECT_EQ(decode_header(encode_header(h), out), ImageError::BadHeader);
}

}  // namespace
}  // namespace exc::fw::update
