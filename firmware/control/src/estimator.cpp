#include "exc/fw/estimator.hpp"

#include <cmath>
#include <cstddef>
#include <limits>

namespace exc::fw {

const char* JointEstimator::validate(const EstimatorConfig& config) noexcept {
  if (!std::isfinite(config.bandwidth_rad_s) || config.bandwidth_rad_s <= 0.0) {
    return "bandwidth_rad_s: must be finite and > 0 rad/s";
  }
  return nullptr;
}

JointEstimate JointEstimator::update(const EncoderSample& sample, double period_s) noexcept {
  const bool period_ok = std::isfinite(period_s) && period_s > 0.0;
  if (period_ok && period_s != cached_period_s_) {
    cached_period_s_ = period_s;
    const double pole = std::exp(-config_.bandwidth_rad_s * period_s);
    alpha_ = 1.0 - pole * pole;
    beta_ = (1.0 - pole) * (1.0 - pole);
  }
  for (std::size_t joint = 0; joint < 3; ++joint) {
    const auto i = static_cast<Eigen::Index>(joint);
    double& position = estimate_.state.position_rad(i);
    double& velocity = estimate_.state.velocity_rad_s(i);
    std::uint32_t& misses = estimate_.consecutive_misses[joint];
    if (!sample.valid[joint] || !period_ok) {
      if (estimate_.initialised[joint] && period_ok) {
        position += period_s * velocity;
      }
      if (misses < std::numeric_limits<std::uint32_t>::max()) {
        ++misses;
      }
      continue;
    }
    const double measured = counts_to_rad(sample.counts[joint]);
    misses = 0;
    if (!estimate_.initialised[joint]) {
      estimate_.initialised[joint] = true;
      position = measured;
      velocity = 0.0;
      continue;
    }
    const double predicted = position + period_s * velocity;
    const double residual = measured - predicted;
    position = predicted + alpha_ * residual;
    velocity += beta_ / period_s * residual;
  }
  return estimate_;
}

}  // namespace exc::fw
