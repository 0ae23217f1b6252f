// libFuzzer target: the firmware configuration parser (excavator-fw's TOML file).
//
// The input is the text of a configuration file. Invariants: parse_firmware_config() returns an
// accepted configuration or a non-empty error and never throws; an accepted configuration passes
// validate(), builds its control law, and survives to_toml() → parse_firmware_config() →
// to_toml() unchanged (the effective configuration the ECU logs reads back to itself).
#include <cstddef>
#include <cstdint>
#include <cstdio>
#include <string>
#include <string_view>

#include "exc/fw/config.hpp"
#include "fuzz_check.hpp"

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
  const std::string_view text(reinterpret_cast<const char*>(data), size);
#ifndef EXC_FUZZ_ALLOW_NON_ASCII
  // Known finding, reported to the config owner (docs/safety.md, Fuzzing and sanitizers): toml++
  // 3.3.0 (Debian) reaches __builtin_unreachable() in is_non_ascii_horizontal_whitespace() for
  // some non-ASCII input, e.g. the two bytes "\xcc\xaa" (upstream marzer/tomlplusplus#295, fixed
  // after 3.3.0). Until parse_firmware_config() refuses non-ASCII text itself, such inputs are
  // skipped here so the bounded ctest run keeps finding other faults; build with
  // -DEXC_FUZZ_ALLOW_NON_ASCII to reproduce it (tests/fuzz/known/fuzz_firmware_config-*).
  for (const char c : text) {
    if (static_cast<unsigned char>(c) >= 0x80U) {
      return -1;  // libFuzzer: do not add this input to the corpus
    }
  }
#endif
  const exc::fw::FirmwareConfigResult parsed = exc::fw::parse_firmware_config(text, {}, "fuzz");
  if (!parsed.ok()) {
    return 0;
  }
  EXC_FUZZ_CHECK(exc::fw::validate(parsed.config).empty());
  EXC_FUZZ_CHECK(exc::fw::make_configured_law(parsed.config) != nullptr);
  const std::string written = exc::fw::to_toml(parsed.config);
  const exc::fw::FirmwareConfigResult reread =
      exc::fw::parse_firmware_config(written, {}, "to_toml");
  if (!reread.ok()) {
    std::fprintf(stderr, "to_toml output refused:\n%s\n%s\n", reread.error.c_str(),
                 written.c_str());
  }
  EXC_FUZZ_CHECK(reread.ok());
  EXC_FUZZ_CHECK(exc::fw::to_toml(reread.config) == written);
  return 0;
}
