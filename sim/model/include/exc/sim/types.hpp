#pragma once
// Fixed-size linear-algebra types of the plant model.
#include <Eigen/Core>

namespace exc::sim {

using Vec3 = Eigen::Matrix<double, 3, 1>;
using Mat3 = Eigen::Matrix<double, 3, 3>;
using Vec2 = Eigen::Matrix<double, 2, 1>;
using Mat23 = Eigen::Matrix<double, 2, 3>;

/// Plant state in relative joint angles θ = [θ2 θ3 θ4] (boom, stick, bucket).
struct ArmState {
  Vec3 position_rad = Vec3::Zero();
  Vec3 velocity_rad_s = Vec3::Zero();
};

}  // namespace exc::sim
