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
  // Non-ASCII input is fuzzed too: parse_firmware_config() refuses it before toml++ 3.3.0 can
  // reach its unreachable() (upstream marzer/tomlplusplus#295; reproducers in tests/fuzz/known/).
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
