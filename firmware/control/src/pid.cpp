#include "exc/fw/pid.hpp"

#include <algorithm>
#include <cmath>

namespace exc::fw {

PidConfig PidConfig::tuned() noexcept {
  // excavator-tune --config sim/tune/campaigns/full.toml (seed 1, 160 candidates), its
  // task-pid.json to 6 significant digits (docs/results.md, "Fair comparison", "Shipped gains").
  PidConfig config;
  config.gain_K = Vec3(608464.0, 45520.3, 60386.1);
  config.upsilon_1_s = Vec3(122.238, 1780.58, 464.747);
  config.integral_1_s2 = Vec3(475.343, 1127.35, 405.727);
  return config;
}

const char* PidConfig::validate() const noexcept {
  if (name == nullptr || name[0] == '\0') {
    return "name: must be a non-empty string";
  }
  if (!gain_K.allFinite() || gain_K.minCoeff() < 0.0) {
    return "gain_K: each entry must be finite and >= 0 N*m*s/rad";
  }
  if (!upsilon_1_s.allFinite() || upsilon_1_s.minCoeff() <= 0.0) {
    return "upsilon_1_s: each entry must be finite and > 0 1/s";
  }
  if (!integral_1_s2.allFinite() || integral_1_s2.minCoeff() < 0.0) {
    return "integral_1_s2: each entry must be finite and >= 0 1/s^2";
  }
  if (anti_windup != AntiWindup::Conditional && anti_windup != AntiWindup::BackCalculation) {
    return "anti_windup: must be conditional or back-calculation";
  }
  if (!std::isfinite(tracking_time_s) || tracking_time_s <= 0.0 || tracking_time_s > 100.0) {
    return "tracking_time_s: must be in (0, 100] s";
  }
  if (!torque_limit_Nm.allFinite() || torque_limit_Nm.minCoeff() <= 0.0) {
    return "torque_limit_Nm: each entry must be finite and > 0 N*m";
  }
  return nullptr;
}

ControlOutput PidLaw::update(const JointState& state, const JointReference& reference,
                             double period_s, const ActuatorLimits& actuator) noexcept {
  const Vec3 error = state.position_rad - reference.position_rad;
  const Vec3 error_rate = state.velocity_rad_s - reference.velocity_rad_s;
  if (!error.allFinite() || !error_rate.allFinite()) {
    saturation_ = SaturationResult{Vec3::Zero(), {true, true, true}};
    return ControlOutput::from(saturation_);
  }
  const Vec3 ki = config_.gain_K.cwiseProduct(config_.integral_1_s2);
  const Vec3 demand = -config_.gain_K.cwiseProduct(error_rate) -
                      config_.gain_K.cwiseProduct(config_.upsilon_1_s).cwiseProduct(error) -
                      ki.cwiseProduct(integral_rad_s_);
  saturation_ =
      saturate(demand, config_.torque_limit_Nm, actuator.torque_min_Nm, actuator.torque_max_Nm);

  if (std::isfinite(period_s) && period_s > 0.0) {
    for (Eigen::Index i = 0; i < 3; ++i) {
      const auto joint = static_cast<std::size_t>(i);
      if (ki(i) <= 0.0) {
        integral_rad_s_(i) = 0.0;
        continue;
      }
      const bool limited = saturation_.saturated[joint] || actuator.limited[joint];
      double next = integral_rad_s_(i);
      if (config_.anti_windup == AntiWindup::Conditional) {
        // Clipped high (demand above what is delivered): integrating e < 0 lowers z and raises
        // the demand further; clipped low: e > 0 does. Skip exactly those steps.
        const double excess = demand(i) - saturation_.torque_Nm(i);
        const bool high = excess > 0.0 || (excess == 0.0 && limited && demand(i) > 0.0);
        const bool deeper = high ? error(i) < 0.0 : error(i) > 0.0;
        if (!(limited && deeper)) {
          next += period_s * error(i);
        }
      } else {
        const double excess = saturation_.torque_Nm(i) - demand(i);
        next += period_s * (error(i) - excess / (ki(i) * config_.tracking_time_s));
      }
      const double bound = config_.torque_limit_Nm(i) / ki(i);
      integral_rad_s_(i) = std::clamp(next, -bound, bound);
    }
  }
  return ControlOutput::from(saturation_);
}

}  // namespace exc::fw
