#pragma once
// Planar forward kinematics of the arm (boom foot pin at the origin, x forward, y up).
#include <cmath>

#include "exc/fw/types.hpp"

namespace exc::fw {

/// Link lengths of the brief [m]: boom pin-to-pin a2, stick a3, bucket pin to tip a4.
struct ArmGeometry {
  double boom_m = 5.16;
  double stick_m = 2.59;
  double bucket_m = 1.45;
};

/// Ground line of the brief [m], below the boom foot pin.
inline constexpr double kGroundLineY_m = -1.8;

/// A point in the arm's plane [m].
struct PlanarPoint {
  double x_m = 0.0;
  double y_m = 0.0;
};

/// Bucket pin position for relative joint angles θ = [θ2 θ3 θ4] [rad].
inline PlanarPoint bucket_pin_position(const Vec3& position_rad,
                                       const ArmGeometry& geometry = {}) noexcept {
  const double boom = position_rad(0);
  const double stick = boom + position_rad(1);
  return {geometry.boom_m * std::cos(boom) + geometry.stick_m * std::cos(stick),
          geometry.boom_m * std::sin(boom) + geometry.stick_m * std::sin(stick)};
}

/// Bucket tip position for relative joint angles θ = [θ2 θ3 θ4] [rad]:
/// tip = a2·(c2, s2) + a3·(c23, s23) + a4·(c234, s234).
inline PlanarPoint bucket_tip_position(const Vec3& position_rad,
                                       const ArmGeometry& geometry = {}) noexcept {
  const PlanarPoint pin = bucket_pin_position(position_rad, geometry);
  const double bucket = position_rad(0) + position_rad(1) + position_rad(2);
  return {pin.x_m + geometry.bucket_m * std::cos(bucket),
          pin.y_m + geometry.bucket_m * std::sin(bucket)};
}

}  // namespace exc::fw
