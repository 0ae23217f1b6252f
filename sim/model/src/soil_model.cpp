#include "exc/sim/soil_model.hpp"

#include <algorithm>
#include <cmath>

namespace exc::sim {

SoilModel::SoilModel(const SoilParameters& parameters, const ArmModel& model) noexcept
    : parameters_(parameters), model_(model) {}

double SoilModel::resisting_force(double depth_m) const noexcept {
  const SoilParameters& p = parameters_;
  if (!p.enabled || !(depth_m > 0.0)) {
    return 0.0;
  }
  const double d = depth_m;
  const double reece =
      p.bucket_width_m * (p.density_kg_m3 * p.gravity_m_s2 * d * d * p.n_gamma +
                          p.cohesion_Pa * d * p.n_cohesion + p.surcharge_Pa * d * p.n_surcharge);
  // C¹ smoothstep over the first depth_ramp_m so the force (and its depth slope) starts at zero.
  double ramp = 1.0;
  if (p.depth_ramp_m > 0.0) {
    const double t = std::clamp(d / p.depth_ramp_m, 0.0, 1.0);
    ramp = t * t * (3.0 - 2.0 * t);
  }
  return p.scale * ramp * reece;
}

SoilForce SoilModel::force(const Vec2& tip_position_m,
                           const Vec2& tip_velocity_m_s) const noexcept {
  SoilForce out;
  out.depth_m = std::max(0.0, parameters_.ground_y_m - tip_position_m.y());
  out.magnitude_N = resisting_force(out.depth_m);
  if (out.magnitude_N <= 0.0) {
    return out;
  }
  const double eps = parameters_.velocity_regularisation_m_s;
  // v / sqrt(|v|² + ε²): Lipschitz in v, tends to the unit direction for |v| ≫ ε.
  const Vec2 direction = tip_velocity_m_s / std::sqrt(tip_velocity_m_s.squaredNorm() + eps * eps);
  out.force_N = -out.magnitude_N * direction;
  out.force_N.y() += parameters_.normal_ratio * out.magnitude_N;
  return out;
}

SoilForce SoilModel::force(const Vec3& q, const Vec3& qd) const noexcept {
  const ArmTrig t = ArmModel::trig(q);
  return force(model_.tip_position(t), model_.tip_jacobian(t) * qd);
}

Vec3 SoilModel::joint_torque(const Vec3& q, const Vec3& qd) const noexcept {
  return joint_torque(ArmModel::trig(q), qd);
}

Vec3 SoilModel::joint_torque(const ArmTrig& trig, const Vec3& qd) const noexcept {
  if (!parameters_.enabled) {
    return Vec3::Zero();
  }
  const Vec2 tip = model_.tip_position(trig);
  if (!(parameters_.ground_y_m - tip.y() > 0.0)) {
    return Vec3::Zero();  // above the ground line: no force (resisting_force(0) = 0)
  }
  const Mat23 j = model_.tip_jacobian(trig);
  const SoilForce f = force(tip, j * qd);
  return j.transpose() * f.force_N;
}

}  // namespace exc::sim
