#pragma once
// Joint position and velocity from absolute encoder counts: one 2nd-order tracking observer per
// joint (a critically damped alpha-beta / PLL-style loop). docs/controller.md, "State estimation".
#include <array>
#include <cstdint>
#include <numbers>

#include "exc/fw/types.hpp"

namespace exc::fw {

/// Encoder resolution of the brief: 2^18 counts per revolution, count 0 = 0 rad.
inline constexpr std::int32_t kEncoderCountsPerRevolution = 262144;
inline constexpr double kRadiansPerCount =
    2.0 * std::numbers::pi / static_cast<double>(kEncoderCountsPerRevolution);

/// One encoder reading per joint; valid[i] == false marks a missing or rejected sample.
struct EncoderSample {
  std::array<std::int32_t, 3> counts{0, 0, 0};
  std::array<bool, 3> valid{false, false, false};
};

struct EstimatorConfig {
  /// ω: both observer poles at s = −ω (discrete z = exp(−ωT)) [rad/s]. The default 2π·150 Hz is
  /// the bandwidth RobustAdaptiveConfig::tuned() was tuned with on the lockstep plant: at 2π·60
  /// the velocity lag made that law limit-cycle at the torque limits. Price: quantisation noise
  /// on the velocity ~9e-3 rad/s (β/T·q) instead of ~2e-3. docs/controller.md, "Lockstep tuning".
  double bandwidth_rad_s = 2.0 * std::numbers::pi * 150.0;
};

/// Estimate returned by JointEstimator::update().
struct JointEstimate {
  JointState state;
  /// Consecutive missing samples per joint (0 after a valid one).
  std::array<std::uint32_t, 3> consecutive_misses{0, 0, 0};
  /// False until the joint has had its first valid sample (its state is then 0).
  std::array<bool, 3> initialised{false, false, false};
};

/// Per-joint tracking observer on quantised positions. Per step of period T, for joint i:
///   predict  p⁻ = p + T·v,  v⁻ = v
///   correct  r = z − p⁻,  p = p⁻ + α r,  v = v⁻ + (β/T) r     (only when the sample is valid)
/// with α = 1 − λ², β = (1 − λ)², λ = exp(−ωT): a double pole at λ. A missing sample keeps the
/// prediction (constant-velocity extrapolation) and counts the miss. The first valid sample sets
/// p = z, v = 0. Absolute encoders within the joint ranges never wrap, so counts are not unwrapped.
///
/// Real-time contract (update, reset): noexcept, no allocation, O(1).
class JointEstimator {
 public:
  explicit JointEstimator(const EstimatorConfig& config = {}) noexcept : config_(config) {}

  /// One step. @param period_s time since the previous call [s]; a non-finite or non-positive
  /// period leaves the estimate unchanged except for the miss counters.
  JointEstimate update(const EncoderSample& sample, double period_s) noexcept;
  void reset() noexcept { estimate_ = JointEstimate{}; }

  [[nodiscard]] const JointEstimate& estimate() const noexcept { return estimate_; }
  [[nodiscard]] const EstimatorConfig& config() const noexcept { return config_; }

  /// Convert counts to radians.
  static constexpr double counts_to_rad(std::int32_t counts) noexcept {
    return static_cast<double>(counts) * kRadiansPerCount;
  }

  /// nullptr when valid, otherwise a message naming the field. Not real-time.
  [[nodiscard]] static const char* validate(const EstimatorConfig& config) noexcept;

 private:
  EstimatorConfig config_;
  JointEstimate estimate_;
  double cached_period_s_ = 0.0;
  double alpha_ = 0.0;
  double beta_ = 0.0;
};

}  // namespace exc::fw
