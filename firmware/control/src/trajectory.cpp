#include "exc/fw/trajectory.hpp"

#include <algorithm>
#include <cmath>

namespace exc::fw {
namespace {

// Peak speed of a minimum-jerk segment is 1.875·|Δθ|/T.
constexpr double kMinimumJerkPeakSpeedFactor = 1.875;

std::array<double, kCyclePhaseCount> phase_durations(const DiggingCycleConfig& config) noexcept {
  const double other_time_s = config.cycle_time_s - config.digging_time_s;
  return {other_time_s * config.other_split[0],
          config.digging_time_s * config.digging_split[0],
          config.digging_time_s * config.digging_split[1],
          config.digging_time_s * config.digging_split[2],
          other_time_s * config.other_split[1],
          other_time_s * config.other_split[2],
          other_time_s * config.other_split[3]};
}

std::size_t cycle_index(DiggingPhase phase) noexcept {
  return static_cast<std::size_t>(phase) - 1U;
}

}  // namespace

std::string_view phase_name(DiggingPhase phase) noexcept {
  switch (phase) {
    case DiggingPhase::LeadIn:
      return "lead-in";
    case DiggingPhase::Approach:
      return "approach";
    case DiggingPhase::Penetrate:
      return "penetrate";
    case DiggingPhase::Drag:
      return "drag";
    case DiggingPhase::Curl:
      return "curl";
    case DiggingPhase::Lift:
      return "lift";
    case DiggingPhase::Dump:
      return "dump";
    case DiggingPhase::Return:
      return "return";
    case DiggingPhase::Hold:
      return "hold";
  }
  return "unknown";
}

const char* DiggingCycleConfig::validate() const noexcept {
  if (!std::isfinite(cycle_time_s) || !std::isfinite(digging_time_s) || digging_time_s <= 0.0 ||
      cycle_time_s <= digging_time_s) {
    return "cycle_time_s, digging_time_s: need 0 < digging_time_s < cycle_time_s";
  }
  if (cycle_count == 0) {
    return "cycle_count: must be >= 1";
  }
  if (!std::isfinite(lead_in_speed_fraction) || lead_in_speed_fraction <= 0.0 ||
      lead_in_speed_fraction > 1.0) {
    return "lead_in_speed_fraction: must be in (0, 1]";
  }
  if (!std::isfinite(lead_in_min_time_s) || lead_in_min_time_s <= 0.0) {
    return "lead_in_min_time_s: must be > 0 s";
  }
  const auto sums_to_one = [](const auto& split) {
    double sum = 0.0;
    for (double part : split) {
      if (!std::isfinite(part) || part <= 0.0) {
        return false;
      }
      sum += part;
    }
    return std::abs(sum - 1.0) < 1e-9;
  };
  if (!sums_to_one(digging_split) || !sums_to_one(other_split)) {
    return "digging_split, other_split: entries > 0, each group summing to 1";
  }
  for (const Vec3& waypoint : waypoints_rad) {
    if (!waypoint.allFinite() || (waypoint.array() < kJointMinRad.array()).any() ||
        (waypoint.array() > kJointMaxRad.array()).any()) {
      return "waypoints_rad: every waypoint must lie inside the joint ranges";
    }
  }
  const auto durations = phase_durations(*this);
  for (std::size_t k = 0; k < kCyclePhaseCount; ++k) {
    const Vec3& from = waypoints_rad[(k + kCyclePhaseCount - 1U) % kCyclePhaseCount];
    const Vec3 peak_speed =
        kMinimumJerkPeakSpeedFactor * (waypoints_rad[k] - from).cwiseAbs() / durations[k];
    if ((peak_speed.array() > kJointSpeedLimitRad_s.array()).any()) {
      return "waypoints_rad/cycle_time_s: a segment exceeds the joint speed limits";
    }
  }
  return nullptr;
}

JointReference minimum_jerk(const Vec3& from, const Vec3& to, double duration_s,
                            double t_s) noexcept {
  JointReference reference;
  const double tau = std::clamp(t_s / duration_s, 0.0, 1.0);
  const double tau2 = tau * tau;
  const double tau3 = tau2 * tau;
  const double s = tau3 * (10.0 - 15.0 * tau + 6.0 * tau2);
  const double ds = 30.0 * tau2 * (1.0 - 2.0 * tau + tau2) / duration_s;
  const double dds = 60.0 * tau * (1.0 - 3.0 * tau + 2.0 * tau2) / (duration_s * duration_s);
  const Vec3 delta = to - from;
  reference.position_rad = from + s * delta;
  reference.velocity_rad_s = ds * delta;
  reference.acceleration_rad_s2 = dds * delta;
  return reference;
}

DiggingTrajectory::DiggingTrajectory(const DiggingCycleConfig& config,
                                     const Vec3& start_position_rad) noexcept
    : config_(config), durations_s_(phase_durations(config)) {
  restart(start_position_rad);
}

void DiggingTrajectory::restart(const Vec3& start_position_rad) noexcept {
  lead_in_start_rad_ = start_position_rad;
  const Vec3& cycle_start = config_.waypoints_rad[kCyclePhaseCount - 1U];
  const Vec3 allowed_speed = config_.lead_in_speed_fraction * kJointSpeedLimitRad_s;
  const double needed_s =
      (kMinimumJerkPeakSpeedFactor *
       (cycle_start - start_position_rad).cwiseAbs().cwiseQuotient(allowed_speed))
          .maxCoeff();
  lead_in_time_s_ = std::isfinite(needed_s) ? std::max(config_.lead_in_min_time_s, needed_s)
                                            : config_.lead_in_min_time_s;
}

double DiggingTrajectory::total_time_s() const noexcept {
  return lead_in_time_s_ + config_.cycle_time_s * static_cast<double>(config_.cycle_count);
}

double DiggingTrajectory::phase_start_in_cycle_s(DiggingPhase phase) const noexcept {
  if (phase == DiggingPhase::LeadIn || phase == DiggingPhase::Hold) {
    return 0.0;
  }
  double start_s = 0.0;
  for (std::size_t k = 0; k < cycle_index(phase); ++k) {
    start_s += durations_s_[k];
  }
  return start_s;
}

double DiggingTrajectory::phase_duration_s(DiggingPhase phase) const noexcept {
  if (phase == DiggingPhase::LeadIn) {
    return lead_in_time_s_;
  }
  if (phase == DiggingPhase::Hold) {
    return 0.0;
  }
  return durations_s_[cycle_index(phase)];
}

TrajectorySample DiggingTrajectory::sample_with_phase(double t_s) const noexcept {
  const Vec3& cycle_start = config_.waypoints_rad[kCyclePhaseCount - 1U];
  TrajectorySample result;
  if (!(t_s > 0.0)) {  // also catches NaN
    result.reference.position_rad = lead_in_start_rad_;
    result.phase = DiggingPhase::LeadIn;
    return result;
  }
  if (t_s < lead_in_time_s_) {
    result.reference = minimum_jerk(lead_in_start_rad_, cycle_start, lead_in_time_s_, t_s);
    result.phase = DiggingPhase::LeadIn;
    return result;
  }
  const double in_cycles_s = t_s - lead_in_time_s_;
  const double cycle = std::floor(in_cycles_s / config_.cycle_time_s);
  if (!(cycle < static_cast<double>(config_.cycle_count))) {
    result.reference.position_rad = cycle_start;
    result.phase = DiggingPhase::Hold;
    return result;
  }
  double in_cycle_s = in_cycles_s - cycle * config_.cycle_time_s;
  for (std::size_t k = 0; k < kCyclePhaseCount; ++k) {
    if (in_cycle_s < durations_s_[k] || k + 1U == kCyclePhaseCount) {
      const Vec3& from = config_.waypoints_rad[(k + kCyclePhaseCount - 1U) % kCyclePhaseCount];
      result.reference = minimum_jerk(from, config_.waypoints_rad[k], durations_s_[k], in_cycle_s);
      result.phase = static_cast<DiggingPhase>(k + 1U);
      return result;
    }
    in_cycle_s -= durations_s_[k];
  }
  return result;  // not reached: the loop returns at k = 6
}

}  // namespace exc::fw
