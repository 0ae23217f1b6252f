// libFuzzer target: the simulator's TOML parameter loaders (arm parameter sets and soil files).
//
// The input is the text of a parameter file, given to both parse_arm_parameters() and
// parse_soil_parameters(). Invariants: each returns parameters or a non-empty error, never both;
// returned parameters pass validate(); nothing throws out of the loader.
#include <cstddef>
#include <cstdint>
#include <string_view>

#include "exc/sim/arm_parameters.hpp"
#include "exc/sim/soil_model.hpp"
#include "fuzz_check.hpp"

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
  const std::string_view text(reinterpret_cast<const char*>(data), size);
  const exc::sim::ArmParametersResult arm = exc::sim::parse_arm_parameters(text, "fuzz");
  EXC_FUZZ_CHECK(arm.has_value() == arm.error.empty());
  if (arm) {
    EXC_FUZZ_CHECK(exc::sim::validate(arm.value()).empty());
  }
  const exc::sim::SoilParametersResult soil = exc::sim::parse_soil_parameters(text, "fuzz");
  EXC_FUZZ_CHECK(soil.has_value() == soil.error.empty());
  if (soil) {
    EXC_FUZZ_CHECK(exc::sim::validate(soil.value()).empty());
  }
  return 0;
}
