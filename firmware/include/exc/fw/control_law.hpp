#pragma once
// The contract every joint-space control law implements.
#include "exc/fw/types.hpp"

namespace exc::fw {

/// A control law maps (state, reference) to joint torque demands, once per control period.
///
/// Real-time contract: update() and reset() are noexcept, allocate nothing, do no I/O and read no
/// clock; the period is passed in. Construction and configuration happen before the loop starts.
class ControlLaw {
 public:
  ControlLaw() = default;
  ControlLaw(const ControlLaw&) = default;
  ControlLaw& operator=(const ControlLaw&) = default;
  virtual ~ControlLaw() = default;

  /// One control step. @param period_s loop period [s]. @return joint torque demand [N·m],
  /// already saturated to the law's actuator limits.
  virtual Vec3 update(const JointState& state, const JointReference& reference,
                      double period_s) noexcept = 0;

  /// Return to the initial internal state (adaptive estimates, filters).
  virtual void reset() noexcept = 0;

  /// Short name used on the command line and in results ("pd", "adaptive", ...).
  [[nodiscard]] virtual const char* name() const noexcept = 0;
};

}  // namespace exc::fw
