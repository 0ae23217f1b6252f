#include "exc/fw/update_image.hpp"

#include <sodium.h>

#include <algorithm>
#include <cstring>
#include <fstream>
#include <sstream>

namespace exc::fw::update {
namespace {

constexpr std::size_t kElfHeaderCheckBytes = 20;  // e_ident (16), e_type (2), e_machine (2)
constexpr std::size_t kTargetOffset = 24;
constexpr std::size_t kVersionOffset = 56;
constexpr std::size_t kSoftwareIdOffset = 88;
constexpr std::size_t kReservedOffset = 92;

void put_le(std::uint8_t* out, std::uint64_t value, std::size_t bytes) noexcept {
  for (std::size_t i = 0; i < bytes; ++i) {
    out[i] = static_cast<std::uint8_t>(value >> (8U * i));
  }
}

std::uint64_t get_le(const std::uint8_t* in, std::size_t bytes) noexcept {
  std::uint64_t value = 0;
  for (std::size_t i = 0; i < bytes; ++i) {
    value |= static_cast<std::uint64_t>(in[i]) << (8U * i);
  }
  return value;
}

bool put_text(std::uint8_t* out, const std::string& text) noexcept {
  if (text.size() >= kTextBytes) {
    return false;
  }
  std::memcpy(out, text.data(), text.size());
  return true;
}

/// A NUL-terminated text field; false when it has no NUL or bytes after it.
bool get_text(const std::uint8_t* in, std::string& out) {
  const auto* end = std::find(in, in + kTextBytes, std::uint8_t{0});
  if (end == in + kTextBytes || std::any_of(end, in + kTextBytes, [](auto b) { return b != 0; })) {
    return false;
  }
  out.assign(reinterpret_cast<const char*>(in), static_cast<std::size_t>(end - in));
  return std::all_of(out.begin(), out.end(), [](char c) { return c >= 0x20 && c < 0x7F; });
}

int from_hex_digit(char c) noexcept {
  if (c >= '0' && c <= '9') {
    return c - '0';
  }
  if (c >= 'a' && c <= 'f') {
    return c - 'a' + 10;
  }
  if (c >= 'A' && c <= 'F') {
    return c - 'A' + 10;
  }
  return -1;
}

template <std::size_t N>
std::string load_key(const std::string& path, std::array<std::uint8_t, N>& out) {
  std::ifstream file(path);
  if (!file) {
    return path + ": cannot open";
  }
  std::string text;
  std::getline(file, text);
  std::string rest;
  while (std::getline(file, rest)) {
    if (!rest.empty()) {
      return path + ": more than one line";
    }
  }
  if (text.size() != 2 * N) {
    return path + ": expected " + std::to_string(2 * N) + " hex digits, found " +
           std::to_string(text.size()) + " characters";
  }
  for (std::size_t i = 0; i < N; ++i) {
    const int high = from_hex_digit(text[2 * i]);
    const int low = from_hex_digit(text[2 * i + 1]);
    if (high < 0 || low < 0) {
      return path + ": not a hex digit at column " + std::to_string(2 * i + 1);
    }
    out[i] = static_cast<std::uint8_t>((high << 4) | low);
  }
  return "";
}

}  // namespace

struct ImageVerifier::State {
  crypto_sign_state sign{};
};

std::string_view image_error_text(ImageError error) noexcept {
  switch (error) {
    case ImageError::None:
      return "valid";
    case ImageError::BadMagic:
      return "not a firmware image (magic EXCIMG01 missing)";
    case ImageError::BadHeader:
      return "the image header is malformed";
    case ImageError::WrongTarget:
      return "the image is for another target";
    case ImageError::NotExecutable:
      return "the payload is not an executable for the target";
    case ImageError::Truncated:
      return "the image is shorter or longer than its header says";
    case ImageError::BadSignature:
      return "the signature does not verify with the key";
  }
  return "unknown error";
}

std::string_view native_target() noexcept {
#if defined(__aarch64__)
  return "aarch64-linux-gnu";
#elif defined(__x86_64__)
  return "x86_64-linux-gnu";
#elif defined(__arm__)
  return "arm-linux-gnueabihf";
#else
  return "unknown";
#endif
}

std::string elf_target(std::span<const std::uint8_t> elf) {
  constexpr std::uint16_t kEtExec = 2;
  constexpr std::uint16_t kEtDyn = 3;
  constexpr std::uint16_t kEmArm = 40;
  constexpr std::uint16_t kEmX86_64 = 62;
  constexpr std::uint16_t kEmAarch64 = 183;
  if (elf.size() < kElfHeaderCheckBytes || elf[0] != 0x7F || elf[1] != 'E' || elf[2] != 'L' ||
      elf[3] != 'F' || elf[5] != 1 /* little-endian */) {
    return "";
  }
  const auto type = static_cast<std::uint16_t>(get_le(&elf[16], 2));
  const auto machine = static_cast<std::uint16_t>(get_le(&elf[18], 2));
  if (type != kEtExec && type != kEtDyn) {
    return "";
  }
  const bool is64 = elf[4] == 2;
  if (is64 && machine == kEmX86_64) {
    return "x86_64-linux-gnu";
  }
  if (is64 && machine == kEmAarch64) {
    return "aarch64-linux-gnu";
  }
  if (!is64 && elf[4] == 1 && machine == kEmArm) {
    return "arm-linux-gnueabihf";
  }
  return "";
}

std::array<std::uint8_t, kHeaderBytes> encode_header(const ImageHeader& header) {
  std::array<std::uint8_t, kHeaderBytes> out{};
  std::memcpy(out.data(), kMagic.data(), kMagic.size());
  put_le(&out[8], kHeaderBytes, 4);
  put_le(&out[16], header.payload_size, 8);
  (void)put_text(&out[kTargetOffset], header.target);
  (void)put_text(&out[kVersionOffset], header.version);
  put_le(&out[kSoftwareIdOffset], header.software_id, 4);
  return out;
}

ImageError decode_header(std::span<const std::uint8_t> bytes, ImageHeader& out) {
  if (bytes.size() < kMagic.size() ||
      std::memcmp(bytes.data(), kMagic.data(), kMagic.size()) != 0) {
    return ImageError::BadMagic;
  }
  if (bytes.size() < kHeaderBytes || get_le(&bytes[8], 4) != kHeaderBytes ||
      get_le(&bytes[12], 4) != 0) {
    return ImageError::BadHeader;
  }
  ImageHeader header;
  header.payload_size = get_le(&bytes[16], 8);
  header.software_id = static_cast<std::uint32_t>(get_le(&bytes[kSoftwareIdOffset], 4));
  if (header.payload_size == 0 || header.payload_size > kMaxPayloadBytes ||
      !get_text(&bytes[kTargetOffset], header.target) ||
      !get_text(&bytes[kVersionOffset], header.version) ||
      std::any_of(&bytes[kReservedOffset], bytes.data() + kHeaderBytes,
                  [](auto b) { return b != 0; })) {
    return ImageError::BadHeader;
  }
  out = header;
  return ImageError::None;
}

bool crypto_ready() noexcept {
  return sodium_init() >= 0;
}

void generate_keys(PublicKey& public_key, SecretKey& secret_key) {
  (void)crypto_sign_keypair(public_key.data(), secret_key.data());
}

PublicKey public_key_of(const SecretKey& secret_key) {
  PublicKey key{};
  (void)crypto_sign_ed25519_sk_to_pk(key.data(), secret_key.data());
  return key;
}

std::vector<std::uint8_t> sign_image(const ImageHeader& header,
                                     std::span<const std::uint8_t> payload,
                                     const SecretKey& secret_key) {
  ImageHeader actual = header;
  actual.payload_size = payload.size();
  const std::array<std::uint8_t, kHeaderBytes> head = encode_header(actual);
  std::vector<std::uint8_t> image(head.begin(), head.end());
  image.insert(image.end(), payload.begin(), payload.end());
  crypto_sign_state state;
  (void)crypto_sign_init(&state);
  (void)crypto_sign_update(&state, image.data(), image.size());
  std::array<std::uint8_t, kSignatureBytes> signature{};
  (void)crypto_sign_final_create(&state, signature.data(), nullptr, secret_key.data());
  image.insert(image.end(), signature.begin(), signature.end());
  return image;
}

ImageVerifier::ImageVerifier(const PublicKey& key, std::string expected_target)
    : key_(key), expected_target_(std::move(expected_target)), state_(new State) {
  (void)crypto_sign_init(&state_->sign);
}

ImageVerifier::~ImageVerifier() {
  delete state_;
}

ImageError ImageVerifier::feed(std::span<const std::uint8_t> bytes,
                               std::vector<std::uint8_t>& payload_out) {
  payload_out.clear();
  if (error_ != ImageError::None) {
    return error_;
  }
  while (!bytes.empty()) {
    if (!header_) {
      const std::size_t take = std::min(bytes.size(), kHeaderBytes - header_bytes_.size());
      header_bytes_.insert(header_bytes_.end(), bytes.begin(),
                           bytes.begin() + static_cast<long>(take));
      bytes = bytes.subspan(take);
      fed_ += take;
      if (header_bytes_.size() >= kMagic.size() &&
          std::memcmp(header_bytes_.data(), kMagic.data(), kMagic.size()) != 0) {
        return error_ = ImageError::BadMagic;
      }
      if (header_bytes_.size() < kHeaderBytes) {
        continue;
      }
      ImageHeader header;
      if (const ImageError bad = decode_header(header_bytes_, header); bad != ImageError::None) {
        return error_ = bad;
      }
      if (!expected_target_.empty() && header.target != expected_target_) {
        return error_ = ImageError::WrongTarget;
      }
      header_ = header;
      (void)crypto_sign_update(&state_->sign, header_bytes_.data(), header_bytes_.size());
      continue;
    }
    const std::uint64_t payload_left = header_->payload_size - payload_seen_;
    if (payload_left > 0) {
      const auto take =
          static_cast<std::size_t>(std::min<std::uint64_t>(bytes.size(), payload_left));
      const std::span<const std::uint8_t> piece = bytes.first(take);
      (void)crypto_sign_update(&state_->sign, piece.data(), piece.size());
      payload_seen_ += take;
      fed_ += take;
      bytes = bytes.subspan(take);
      if (!elf_checked_) {
        // Held back until the payload's ELF header can be checked.
        elf_start_.insert(elf_start_.end(), piece.begin(), piece.end());
        if (elf_start_.size() < kElfHeaderCheckBytes && payload_seen_ < header_->payload_size) {
          continue;
        }
        const std::string machine = elf_target(elf_start_);
        if (machine.empty() || machine != header_->target) {
          return error_ = ImageError::NotExecutable;
        }
        elf_checked_ = true;
        payload_out.insert(payload_out.end(), elf_start_.begin(), elf_start_.end());
        elf_start_.clear();
        continue;
      }
      payload_out.insert(payload_out.end(), piece.begin(), piece.end());
      continue;
    }
    const std::size_t take = std::min(bytes.size(), kSignatureBytes - signature_.size());
    signature_.insert(signature_.end(), bytes.begin(), bytes.begin() + static_cast<long>(take));
    fed_ += take;
    bytes = bytes.subspan(take);
    if (!bytes.empty()) {
      return error_ = ImageError::Truncated;  // bytes after the signature
    }
  }
  return ImageError::None;
}

ImageError ImageVerifier::finish() {
  if (error_ != ImageError::None) {
    return error_;
  }
  if (!header_) {
    return error_ =
               header_bytes_.size() < kMagic.size() ? ImageError::BadMagic : ImageError::BadHeader;
  }
  if (payload_seen_ != header_->payload_size || signature_.size() != kSignatureBytes) {
    return error_ = ImageError::Truncated;
  }
  if (!elf_checked_) {
    return error_ = ImageError::NotExecutable;
  }
  if (crypto_sign_final_verify(&state_->sign, signature_.data(), key_.data()) != 0) {
    return error_ = ImageError::BadSignature;
  }
  return ImageError::None;
}

ImageError verify_image(std::span<const std::uint8_t> image, const PublicKey& key,
                        const std::string& expected_target, ImageHeader* header_out) {
  ImageVerifier verifier(key, expected_target);
  std::vector<std::uint8_t> payload;
  ImageError error = verifier.feed(image, payload);
  if (error == ImageError::None) {
    error = verifier.finish();
  }
  if (header_out != nullptr && verifier.header()) {
    *header_out = *verifier.header();
  }
  return error;
}

std::string load_public_key(const std::string& path, PublicKey& out) {
  return load_key(path, out);
}

std::string load_secret_key(const std::string& path, SecretKey& out) {
  return load_key(path, out);
}

std::string hex(std::span<const std::uint8_t> bytes) {
  static constexpr char kDigits[] = "0123456789abcdef";
  std::string text;
  text.reserve(bytes.size() * 2);
  for (std::uint8_t b : bytes) {
    text.push_back(kDigits[b >> 4U]);
    text.push_back(kDigits[b & 0x0FU]);
  }
  return text;
}

}  // namespace exc::fw::update
