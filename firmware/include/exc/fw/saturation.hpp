#pragma once
// Per-joint actuator torque saturation, shared by every control law.
#include <array>
#include <cmath>
#include <cstddef>

#include "exc/fw/types.hpp"

namespace exc::fw {

/// Actuator torque limits of the brief [N·m], boom, stick, bucket.
inline const Vec3 kActuatorTorqueLimitNm{5.0e5, 2.5e5, 8.0e4};

/// Result of saturate(): the torque actually commanded and which joints were clipped.
struct SaturationResult {
  Vec3 torque_Nm = Vec3::Zero();
  std::array<bool, 3> saturated{false, false, false};

  /// True when at least one joint was clipped (or its demand was not finite).
  [[nodiscard]] bool any() const noexcept { return saturated[0] || saturated[1] || saturated[2]; }
};

/// Clip each joint's demand to [−limit_i, +limit_i]. A non-finite demand becomes 0 N·m and counts
/// as saturated, so NaN never reaches an actuator. Real-time: noexcept, no allocation.
/// @param demand_Nm unsaturated torque demand [N·m]. @param limit_Nm positive limits [N·m].
inline SaturationResult saturate(const Vec3& demand_Nm, const Vec3& limit_Nm) noexcept {
  SaturationResult result;
  for (Eigen::Index i = 0; i < 3; ++i) {
    const double demand = demand_Nm(i);
    const double limit = limit_Nm(i);
    const auto joint = static_cast<std::size_t>(i);
    if (!std::isfinite(demand)) {
      result.torque_Nm(i) = 0.0;
      result.saturated[joint] = true;
    } else if (demand > limit) {
      result.torque_Nm(i) = limit;
      result.saturated[joint] = true;
    } else if (demand < -limit) {
      result.torque_Nm(i) = -limit;
      result.saturated[joint] = true;
    } else {
      result.torque_Nm(i) = demand;
    }
  }
  return result;
}

}  // namespace exc::fw
