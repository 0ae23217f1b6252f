#pragma once
// Creating a control law by its name ("adaptive", "adaptive-paper", "pd"), for the command line
// and the configuration. Construction only: allocates, not real-time.
#include <array>
#include <memory>
#include <string_view>

#include "exc/fw/control_law.hpp"
#include "exc/fw/robust_adaptive.hpp"

namespace exc::fw {

/// Names make_control_law() accepts.
inline constexpr std::array<std::string_view, 3> kControlLawNames{"adaptive", "adaptive-paper",
                                                                  "pd"};

/// The named law with its named configuration: "adaptive" = RobustAdaptiveConfig::tuned(),
/// "adaptive-paper" = RobustAdaptiveConfig::paper(), "pd" = PdConfig::matching(tuned()).
/// nullptr for any other name.
std::unique_ptr<ControlLaw> make_control_law(std::string_view name);

/// The law `name` built from an adaptive configuration: "adaptive" and "adaptive-paper" use it
/// as given (its own name field is kept), "pd" uses PdConfig::matching(config). nullptr for any
/// other name or when config.validate() fails.
std::unique_ptr<ControlLaw> make_control_law(std::string_view name,
                                             const RobustAdaptiveConfig& config);

}  // namespace exc::fw
