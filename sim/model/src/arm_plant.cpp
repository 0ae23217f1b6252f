#include "exc/sim/arm_plant.hpp"

#include <cmath>

namespace exc::sim {

ArmPlant::ArmPlant(const ArmParameters& arm, const SoilParameters& soil,
                   const PlantOptions& options) noexcept
    : model_(arm), soil_(soil, model_), options_(options) {
  refresh_outputs();
}

void ArmPlant::set_state(const ArmState& state) noexcept {
  state_ = state;
  refresh_outputs();
}

Vec3 ArmPlant::end_stop_torque() const noexcept {
  if (!options_.end_stops_enabled) {
    return Vec3::Zero();
  }
  return model_.end_stop_torque(state_.position_rad, state_.velocity_rad_s);
}

Vec2 ArmPlant::tip_position() const noexcept {
  return model_.tip_position(state_.position_rad);
}

double ArmPlant::total_energy() const noexcept {
  return model_.kinetic_energy(state_.position_rad, state_.velocity_rad_s) +
         model_.potential_energy(state_.position_rad);
}

Vec3 ArmPlant::acceleration(const Vec3& q, const Vec3& qd, const Vec3& torque_Nm) const noexcept {
  return acceleration(ArmModel::trig(q), q, qd, torque_Nm);
}

// One trigonometry evaluation shared by the dynamics and the soil's tip kinematics.
Vec3 ArmPlant::acceleration(const ArmTrig& t, const Vec3& q, const Vec3& qd,
                            const Vec3& torque_Nm) const noexcept {
  Vec3 external = disturbance_Nm_ + soil_.joint_torque(t, qd);
  if (options_.end_stops_enabled) {
    // Inside every joint range the end-stop torque is exactly zero: skip the call.
    const ArmParameters& p = model_.parameters();
    const bool inside = q[0] >= p.boom.min_position_rad && q[0] <= p.boom.max_position_rad &&
                        q[1] >= p.stick.min_position_rad && q[1] <= p.stick.max_position_rad &&
                        q[2] >= p.bucket.min_position_rad && q[2] <= p.bucket.max_position_rad;
    if (!inside) {
      external += model_.end_stop_torque(q, qd);
    }
  }
  return model_.forward_dynamics(t, qd, torque_Nm, external);
}

bool ArmPlant::step(const Vec3& torque_Nm, double dt_s) noexcept {
  if (!std::isfinite(dt_s) || dt_s <= 0.0 || !torque_Nm.allFinite() ||
      !(options_.max_substep_s > 0.0)) {
    return false;
  }
  const double count_real = std::ceil(dt_s / options_.max_substep_s - 1.0e-9);
  if (!(count_real <= static_cast<double>(options_.max_substeps_per_step))) {
    return false;
  }
  const std::int64_t count = count_real < 1.0 ? 1 : static_cast<std::int64_t>(count_real);
  const double h = dt_s / static_cast<double>(count);
  Vec3 q = state_.position_rad;
  Vec3 v = state_.velocity_rad_s;
  // Trigonometry: the first substep reuses trig_ of the current state (exact, libm); later substep
  // starts are shifted from the previous start, with an exact evaluation every
  // kExactTrigEvery substeps so at most kExactTrigEvery − 1 shifts are chained; the three inner
  // stages shift from their substep start by the small stage offset (trig_shifted).
  constexpr std::int64_t kExactTrigEvery = 8;
  ArmTrig t1 = trig_;
  Vec3 q_start = q;
  for (std::int64_t i = 0; i < count; ++i) {
    if (i > 0) {
      t1 =
          i % kExactTrigEvery == 0 ? ArmModel::trig(q) : ArmModel::trig_shifted(t1, q, q - q_start);
      q_start = q;
    }
    const Vec3 k1v = acceleration(t1, q, v, torque_Nm);
    const Vec3 k1q = v;
    const Vec3 k2q = v + 0.5 * h * k1v;
    const Vec3 d2 = 0.5 * h * k1q;
    const Vec3 q2 = q + d2;
    const Vec3 k2v = acceleration(ArmModel::trig_shifted(t1, q2, d2), q2, k2q, torque_Nm);
    const Vec3 k3q = v + 0.5 * h * k2v;
    const Vec3 d3 = 0.5 * h * k2q;
    const Vec3 q3 = q + d3;
    const Vec3 k3v = acceleration(ArmModel::trig_shifted(t1, q3, d3), q3, k3q, torque_Nm);
    const Vec3 k4q = v + h * k3v;
    const Vec3 d4 = h * k3q;
    const Vec3 q4 = q + d4;
    const Vec3 k4v = acceleration(ArmModel::trig_shifted(t1, q4, d4), q4, k4q, torque_Nm);
    q += (h / 6.0) * (k1q + 2.0 * k2q + 2.0 * k3q + k4q);
    v += (h / 6.0) * (k1v + 2.0 * k2v + 2.0 * k3v + k4v);
  }
  state_.position_rad = q;
  state_.velocity_rad_s = v;
  time_s_ += dt_s;
  refresh_outputs();
  return true;
}

void ArmPlant::refresh_outputs() noexcept {
  trig_ = ArmModel::trig(state_.position_rad);
  const Mat23 j = model_.tip_jacobian(trig_);
  soil_force_ = soil_.force(model_.tip_position(trig_), j * state_.velocity_rad_s);
  soil_torque_Nm_ =
      soil_.parameters().enabled ? Vec3(j.transpose() * soil_force_.force_N) : Vec3::Zero();
}

}  // namespace exc::sim
