#include "exc/fw/robust_adaptive.hpp"

#include <algorithm>
#include <cmath>

namespace exc::fw {
namespace {

bool all_positive(const Vec3& v) noexcept {
  return v.allFinite() && v.minCoeff() > 0.0;
}

bool all_non_negative(const AdaptiveArray& values) noexcept {
  return std::all_of(values.begin(), values.end(),
                     [](double value) { return std::isfinite(value) && value >= 0.0; });
}

}  // namespace

RobustAdaptiveConfig RobustAdaptiveConfig::paper() noexcept {
  RobustAdaptiveConfig config;
  config.name = "adaptive-paper";
  config.gain_K = Vec3(2.0e6, 1.5e6, 1.0e5);
  config.upsilon_1_s = Vec3::Ones();
  config.eta.fill(1.0);
  config.eta_leak_1_s.fill(0.01);
  config.epsilon.fill(0.1);
  config.rho_initial.fill(0.0);
  // Not in the paper: a bound only so that the state is provably bounded; never reached.
  config.rho_max.fill(1.0e9);
  config.inertia_scale_kg_m2 = Vec3::Ones();
  config.max_robust_gain_1_s = std::numeric_limits<double>::infinity();
  return config;
}

RobustAdaptiveConfig RobustAdaptiveConfig::tuned() noexcept {
  // Reasons and the stability margin for each value: docs/controller.md, "The tuned variant".
  RobustAdaptiveConfig config;
  config.name = "adaptive";
  // Re-tuned on the lockstep plant (docs/controller.md, "Lockstep tuning"); needs the estimator
  // at its default 2π·150 rad/s.
  config.inertia_scale_kg_m2 = Vec3(3.5e4, 2.5e3, 5.0e2);
  config.gain_K = 10.0 * config.inertia_scale_kg_m2;  // K_i/m_i = 10 1/s
  config.upsilon_1_s = Vec3(30.0, 100.0, 200.0);
  // Terms: ‖ÿ‖ [rad/s²], ‖ẏ‖ [rad/s], ‖θ̇‖‖ẏ‖ [rad²/s²], ‖θ̇‖ [rad/s], 1, 1.
  config.eta = {2.0, 5.0, 5.0, 5.0, 100.0, 100.0};
  config.eta_leak_1_s.fill(0.01);
  config.epsilon = {0.02, 0.01, 0.005, 0.01, 0.05, 0.05};
  config.rho_initial.fill(0.0);
  config.rho_max = {20.0, 20.0, 20.0, 20.0, 50.0, 50.0};
  config.max_robust_gain_1_s = 200.0;
  return config;
}

const char* RobustAdaptiveConfig::validate() const noexcept {
  if (name == nullptr || name[0] == '\0') {
    return "name: must be a non-empty string";
  }
  if (!gain_K.allFinite() || gain_K.minCoeff() < 0.0) {
    return "gain_K: each entry must be finite and >= 0 N*m*s/rad";
  }
  if (!all_positive(upsilon_1_s)) {
    return "upsilon_1_s: each entry must be finite and > 0 1/s";
  }
  if (!all_non_negative(eta)) {
    return "eta: each entry must be finite and >= 0";
  }
  if (!all_non_negative(eta_leak_1_s)) {
    return "eta_leak_1_s: each entry must be finite and >= 0 1/s";
  }
  if (!std::all_of(epsilon.begin(), epsilon.end(),
                   [](double value) { return std::isfinite(value) && value > 0.0; })) {
    return "epsilon: each entry must be finite and > 0";
  }
  if (!all_non_negative(rho_initial)) {
    return "rho_initial: each entry must be finite and >= 0";
  }
  for (std::size_t k = 0; k < kAdaptiveTermCount; ++k) {
    if (!std::isfinite(rho_max[k]) || rho_max[k] < rho_initial[k]) {
      return "rho_max: each entry must be finite and >= rho_initial";
    }
  }
  if (!all_positive(inertia_scale_kg_m2)) {
    return "inertia_scale_kg_m2: each entry must be finite and > 0 kg*m^2";
  }
  if (std::isnan(max_robust_gain_1_s) || max_robust_gain_1_s < 0.0) {
    return "max_robust_gain_1_s: must be >= 0 1/s (inf = no cap)";
  }
  if (!all_positive(torque_limit_Nm)) {
    return "torque_limit_Nm: each entry must be finite and > 0 N*m";
  }
  return nullptr;
}

RobustAdaptiveLaw::RobustAdaptiveLaw(const RobustAdaptiveConfig& config) noexcept
    : config_(config) {
  reset();
}

void RobustAdaptiveLaw::reset() noexcept {
  rho_hat_ = config_.rho_initial;
  saturation_ = SaturationResult{};
  sliding_ = Vec3::Zero();
  robust_gain_1_s_ = 0.0;
  adaptation_frozen_ = false;
}

Vec3 RobustAdaptiveLaw::update(const JointState& state, const JointReference& reference,
                               double period_s) noexcept {
  const Vec3 error = state.position_rad - reference.position_rad;
  const Vec3 error_rate = state.velocity_rad_s - reference.velocity_rad_s;
  const Vec3& upsilon = config_.upsilon_1_s;
  const Vec3 sliding = error_rate + upsilon.cwiseProduct(error);
  const Vec3 y_rate = reference.velocity_rad_s - upsilon.cwiseProduct(error);
  const Vec3 y_accel = reference.acceleration_rad_s2 - upsilon.cwiseProduct(error_rate);

  if (!sliding.allFinite() || !y_rate.allFinite() || !y_accel.allFinite() ||
      !state.velocity_rad_s.allFinite()) {
    sliding_ = Vec3::Zero();
    robust_gain_1_s_ = 0.0;
    adaptation_frozen_ = true;
    saturation_ = SaturationResult{Vec3::Zero(), {true, true, true}};
    return saturation_.torque_Nm;
  }

  const double sliding_norm = sliding.norm();
  const double speed_norm = state.velocity_rad_s.norm();
  const double y_rate_norm = y_rate.norm();
  const AdaptiveArray regressor{y_accel.norm(), y_rate_norm, speed_norm * y_rate_norm,
                                speed_norm,     1.0,         1.0};

  // weight[k] = φk² / (‖x‖φk + εk): g = Σ ρ̂k·weight[k], ρ̂̇k drive = ηk‖x‖²·weight[k].
  AdaptiveArray weight{};
  double robust_gain = 0.0;
  for (std::size_t k = 0; k < kAdaptiveTermCount; ++k) {
    const double phi = regressor[k];
    weight[k] = phi * phi / (sliding_norm * phi + config_.epsilon[k]);
    robust_gain += rho_hat_[k] * weight[k];
  }
  robust_gain = std::min(robust_gain, config_.max_robust_gain_1_s);

  const Vec3 demand = -config_.gain_K.cwiseProduct(sliding) -
                      robust_gain * config_.inertia_scale_kg_m2.cwiseProduct(sliding);
  saturation_ = saturate(demand, config_.torque_limit_Nm);
  sliding_ = sliding;
  robust_gain_1_s_ = robust_gain;

  const bool period_ok = std::isfinite(period_s) && period_s > 0.0;
  adaptation_frozen_ =
      !period_ok || (config_.freeze_adaptation_when_saturated && saturation_.any());
  if (!adaptation_frozen_) {
    if (period_s != cached_period_s_) {
      cached_period_s_ = period_s;
      for (std::size_t k = 0; k < kAdaptiveTermCount; ++k) {
        leak_factor_[k] = std::exp(-config_.eta_leak_1_s[k] * period_s);
      }
    }
    const double sliding_norm_sq = sliding_norm * sliding_norm;
    for (std::size_t k = 0; k < kAdaptiveTermCount; ++k) {
      const double next =
          leak_factor_[k] * rho_hat_[k] + period_s * config_.eta[k] * sliding_norm_sq * weight[k];
      rho_hat_[k] = std::clamp(next, 0.0, config_.rho_max[k]);
    }
  }
  return saturation_.torque_Nm;
}

}  // namespace exc::fw
