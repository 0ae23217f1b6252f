// The closed loop without the bus (exc/sim/hydraulic_loop.hpp, docs/hydraulics.md).
#include "exc/sim/hydraulic_loop.hpp"

#include <algorithm>
#include <cmath>

#include "exc/fw/control_laws.hpp"
#include "exc/fw/pd.hpp"
#include "exc/machine/kinematics.hpp"

namespace exc::sim {
namespace {

constexpr double kPeriod_s = 1.0e-3;

std::array<double, 3> to_array(const Vec3& v) noexcept {
  return {v(0), v(1), v(2)};
}

std::unique_ptr<exc::fw::ControlLaw> make_law(const HydraulicLoopOptions& options,
                                              const ArmParameters& arm) {
  if (options.law_factory) {
    return options.law_factory(arm);
  }
  if (options.controller == "pd-paper") {
    exc::fw::PdConfig config = exc::fw::PdConfig::matching(exc::fw::RobustAdaptiveConfig::paper());
    config.name = "pd-paper";
    return std::make_unique<exc::fw::PdLaw>(config);
  }
  if (options.law_config && options.controller != "adaptive-paper") {
    return exc::fw::make_control_law(options.controller, *options.law_config);
  }
  return exc::fw::make_control_law(options.controller);
}

// splitmix64: a small deterministic generator, the same numbers on every platform.
double uniform(std::uint64_t& state) noexcept {
  state += 0x9E3779B97F4A7C15ULL;
  std::uint64_t z = state;
  z = (z ^ (z >> 30U)) * 0xBF58476D1CE4E5B9ULL;
  z = (z ^ (z >> 27U)) * 0x94D049BB133111EBULL;
  z ^= z >> 31U;
  return (static_cast<double>(z >> 11U) + 0.5) * (1.0 / 9007199254740992.0);  // (0, 1)
}

double gaussian(std::uint64_t& state) noexcept {
  const double u1 = uniform(state);
  const double u2 = uniform(state);
  return std::sqrt(-2.0 * std::log(u1)) * std::cos(2.0 * exc::machine::kPi * u2);
}

}  // namespace

std::string validate(const HydraulicLoopOptions& options) {
  if (!case_definition(options.case_number)) {
    return "case must be 1, 2 or 3";
  }
  if (!options.law_factory && options.controller != "adaptive" &&
      options.controller != "adaptive-paper" && options.controller != "pd" &&
      options.controller != "pid" && options.controller != "slotine-li" &&
      options.controller != "pd-paper") {
    return "controller must be adaptive, adaptive-paper, pd, pid, slotine-li or pd-paper";
  }
  if (options.law_config) {
    if (const char* message = options.law_config->validate(); message != nullptr) {
      return std::string("law configuration: ") + message;
    }
  }
  if (options.cycles < 2 || options.cycles > 1000) {
    return "cycles must be in [2, 1000]";
  }
  if (!(options.cycle_time_scale >= 0.5 && options.cycle_time_scale <= 5.0)) {
    return "cycle time scale must be in [0.5, 5]";
  }
  if (!(options.torque_lag_s >= 0.0 && options.torque_lag_s <= 1.0)) {
    return "torque lag must be in [0, 1] s";
  }
  if (const char* message = options.actuation.validate(); message != nullptr) {
    return std::string("actuation: ") + message;
  }
  if (options.hydraulics) {
    if (std::string message = validate(*options.hydraulics); !message.empty()) {
      return "hydraulics: " + message;
    }
  }
  if (!(options.pressure_noise_Pa >= 0.0 && options.pressure_noise_Pa < 5.0e6) ||
      !(options.pressure_quantum_Pa >= 0.0 && options.pressure_quantum_Pa < 5.0e6)) {
    return "pressure noise and quantum must be in [0, 5e6) Pa";
  }
  if (options.estimator_bandwidth_rad_s &&
      !(*options.estimator_bandwidth_rad_s > 0.0 && *options.estimator_bandwidth_rad_s < 1.0e4)) {
    return "estimator bandwidth must be in (0, 1e4) rad/s";
  }
  if (options.max_substep_s &&
      !(*options.max_substep_s >= 1.0e-6 && *options.max_substep_s <= 1.0e-3)) {
    return "max_substep_s must be in [1e-6, 1e-3] s";
  }
  if (!(options.abort_error_rad > 0.0)) {
    return "abort_error_rad must be > 0";
  }
  return {};
}

void apply(HydraulicTuning tuning, HydraulicLoopOptions& options) {
  options.actuation = exc::fw::ActuationConfig::nominal();
  options.reference_velocity_feedforward = false;
  options.feedforward_upsilon_1_s = Vec3::Zero();
  options.law_config.reset();
  if (tuning == HydraulicTuning::Shipped) {
    return;
  }
  exc::fw::RobustAdaptiveConfig law = exc::fw::RobustAdaptiveConfig::tuned();
  law.gain_K = Vec3(1.0e6, 2.0e5, 2.0e4);
  law.upsilon_1_s = Vec3(8.0, 16.0, 20.0);
  law.max_robust_gain_1_s = 20.0;
  options.law_config = law;
  if (tuning == HydraulicTuning::OilColumn) {
    options.actuation = exc::fw::ActuationConfig::oil_column();
    options.reference_velocity_feedforward = true;
    options.feedforward_upsilon_1_s = Vec3::Constant(3.0);
  }
}

HydraulicLoop::HydraulicLoop(const HydraulicLoopOptions& options)
    : options_(options),
      arm_(parameter_set(case_definition(options.case_number)->parameter_set).value()),
      law_(make_law(options, arm_)),
      estimator_([&] {
        exc::fw::EstimatorConfig config;
        if (options.estimator_bandwidth_rad_s) {
          config.bandwidth_rad_s = *options.estimator_bandwidth_rad_s;
        }
        return config;
      }()),
      actuation_(options.actuation),
      rng_state_(options.seed) {
  SoilParameters soil;
  soil.enabled = options.soil;
  exc::fw::DiggingCycleConfig cycle;
  cycle.cycle_count = options.cycles;
  cycle.cycle_time_s *= options.cycle_time_scale;
  cycle.digging_time_s *= options.cycle_time_scale;
  const Vec3 start = cycle.waypoints_rad.back();
  if (options.plant == LoopPlant::Torque) {
    PlantOptions plant_options;
    plant_options.max_substep_s = options.max_substep_s.value_or(5.0e-4);
    torque_ = std::make_unique<ArmPlant>(arm_, soil, plant_options);
    torque_->set_state(ArmState{start, Vec3::Zero()});
    // Start holding gravity, as the hydraulic plant does.
    lagged_torque_ = torque_->model().gravity(start);
  } else {
    HydraulicPlantOptions plant_options;
    plant_options.max_substep_s = options.max_substep_s.value_or(1.0e-4);
    const HydraulicParameters hydraulics = options.hydraulics.value_or(
        hydraulic_parameter_set(options.case_number == 3 ? "changed" : "rated").value());
    hydraulic_ = std::make_unique<HydraulicPlant>(arm_, soil, hydraulics, plant_options);
    hydraulic_->set_state(hydraulic_->equilibrium(start));
  }
  lag_factor_ =
      options.torque_lag_s > 0.0 ? 1.0 - std::exp(-kPeriod_s / options.torque_lag_s) : 1.0;
  // The trajectory starts from the measured (quantised) pose.
  Vec3 measured;
  for (Eigen::Index i = 0; i < 3; ++i) {
    measured(i) = exc::fw::JointEstimator::counts_to_rad(
        static_cast<std::int32_t>(std::lround(start(i) / exc::fw::kRadiansPerCount)));
  }
  trajectory_ = std::make_unique<exc::fw::DiggingTrajectory>(cycle, measured);
  result_.lead_in_s = trajectory_->lead_in_time_s();
  result_.cycle_time_s = cycle.cycle_time_s;
  metric_start_s_ = result_.lead_in_s + cycle.cycle_time_s;
  end_s_ = trajectory_->total_time_s();
}

HydraulicLoop::~HydraulicLoop() = default;

Vec3 HydraulicLoop::true_position() const noexcept {
  return torque_ ? torque_->state().position_rad : hydraulic_->state().arm.position_rad;
}

double HydraulicLoop::measure(double pressure_Pa) noexcept {
  double value = pressure_Pa + options_.pressure_noise_Pa * gaussian(rng_state_);
  if (options_.pressure_quantum_Pa > 0.0) {
    value = options_.pressure_quantum_Pa * std::round(value / options_.pressure_quantum_Pa);
  }
  return value;
}

bool HydraulicLoop::step() noexcept {
  if (aborted_ || finished()) {
    return false;
  }
  const double t = time_s_;
  const Vec3 position = true_position();
  exc::fw::EncoderSample sample;
  for (std::size_t j = 0; j < 3; ++j) {
    sample.counts[j] = static_cast<std::int32_t>(
        std::lround(position(static_cast<Eigen::Index>(j)) / exc::fw::kRadiansPerCount));
    sample.valid[j] = true;
  }
  const exc::fw::JointEstimate estimate = estimator_.update(sample, kPeriod_s);
  const exc::fw::JointReference reference = trajectory_->sample(t);
  const exc::fw::ControlOutput law = law_->update(estimate.state, reference, kPeriod_s, limits_);

  const bool in_window = t >= metric_start_s_ - 1e-9;
  LoopMetrics& m = result_.metrics;
  Vec3 applied = Vec3::Zero();
  LoopSeriesRow row;
  bool stepped = false;
  if (torque_) {
    lagged_torque_ += lag_factor_ * (law.torque_Nm - lagged_torque_);
    applied = lagged_torque_;
    stepped = torque_->step(applied, kPeriod_s);
  } else {
    const HydraulicState& s = hydraulic_->state();
    exc::fw::ActuationInput input;
    input.torque_demand_Nm = law.torque_Nm;
    input.joint = estimate.state;
    if (options_.reference_velocity_feedforward) {
      input.feedforward_velocity_rad_s = exc::fw::sliding_feedforward_velocity(
          reference, estimate.state, options_.feedforward_upsilon_1_s);
    }
    for (Eigen::Index i = 0; i < 3; ++i) {
      input.pressure_a_Pa(i) = measure(s.pressure_a_Pa(i));
      input.pressure_b_Pa(i) = measure(s.pressure_b_Pa(i));
    }
    input.supply_pressure_Pa = measure(s.supply_pressure_Pa);
    const exc::fw::ActuationOutput act = actuation_.update(input, kPeriod_s);
    limits_ = act.limits;
    // The supervisor's pressure monitors on the same measurements.
    exc::fw::PressureMonitorInput watch;
    watch.pressure_a_Pa = input.pressure_a_Pa;
    watch.pressure_b_Pa = input.pressure_b_Pa;
    watch.supply_pressure_Pa = input.supply_pressure_Pa;
    watch.piston_velocity_m_s = act.piston_velocity_m_s;
    watch.force_N = act.force_N;
    watch.force_demand_N = act.force_demand_N;
    for (std::size_t j = 0; j < 3; ++j) {
      const auto i = static_cast<Eigen::Index>(j);
      watch.loop_limited[j] = act.limits.limited[j];
      watch.force_span_N(i) =
          std::max(std::abs(act.limits.torque_max_Nm(i) - act.limits.torque_min_Nm(i)) /
                       std::max(std::abs(act.moment_arm_m(i)), 1e-6),
                   1.0);
    }
    result_.pressure_faults = monitor_.update(watch, kPeriod_s);
    if (cycles_ > 0) {
      m.max_pressure_step_Pa =
          std::max({m.max_pressure_step_Pa, (s.pressure_a_Pa - previous_pa_).cwiseAbs().maxCoeff(),
                    (s.pressure_b_Pa - previous_pb_).cwiseAbs().maxCoeff()});
    }
    previous_pa_ = s.pressure_a_Pa;
    previous_pb_ = s.pressure_b_Pa;
    const CylinderOutputs out = hydraulic_->outputs();
    applied = out.torque_Nm;
    if (in_window) {
      for (std::size_t j = 0; j < 3; ++j) {
        const auto i = static_cast<Eigen::Index>(j);
        const double force_error = act.force_demand_N(i) - out.pressure_force_N[j];
        sum_sq_force_error_[j] += force_error * force_error;
        sum_sq_force_demand_[j] += act.force_demand_N(i) * act.force_demand_N(i);
        spool_saturated_[j] += act.spool_saturated[j] ? 1U : 0U;
        force_limited_[j] += act.force_limited[j] ? 1U : 0U;
        m.max_pressure_Pa = std::max({m.max_pressure_Pa, s.pressure_a_Pa(i), s.pressure_b_Pa(i)});
      }
      pump_limited_ +=
          out.pump_flow_m3_s >= 0.999 * hydraulic_->parameters().supply.pump_max_flow_m3_s ? 1U
                                                                                           : 0U;
    }
    if (options_.record_every != 0 && cycles_ % options_.record_every == 0) {
      row.spool = to_array(act.spool_command);
      row.pressure_a_Pa = to_array(s.pressure_a_Pa);
      row.pressure_b_Pa = to_array(s.pressure_b_Pa);
      row.supply_pressure_Pa = s.supply_pressure_Pa;
    }
    stepped = hydraulic_->step(act.spool_command, kPeriod_s);
  }

  const Vec3 error = position - reference.position_rad;
  for (std::size_t j = 0; j < 3; ++j) {
    const auto i = static_cast<Eigen::Index>(j);
    m.peak_torque_Nm[j] = std::max(m.peak_torque_Nm[j], std::abs(applied(i)));
    if (in_window) {
      m.max_abs_error_rad[j] = std::max(m.max_abs_error_rad[j], std::abs(error(i)));
      sum_sq_error_[j] += error(i) * error(i);
      m.window_peak_demand_Nm[j] = std::max(m.window_peak_demand_Nm[j], std::abs(law.torque_Nm(i)));
      m.window_clipped_cycles[j] += law.saturated[j] ? 1U : 0U;
      if (m.samples > 0) {
        const double change = law.torque_Nm(i) - previous_demand_Nm_(i);
        sum_sq_demand_step_[j] += change * change;
      }
    }
  }
  if (in_window) {
    demand_steps_ += m.samples > 0 ? 1U : 0U;
    previous_demand_Nm_ = law.torque_Nm;
    // The flow the reference motion needs (meter-in side), against the pump's limit.
    const exc::machine::Linkage& linkage = actuation_.linkage();
    double flow = 0.0;
    for (std::size_t j = 0; j < 3; ++j) {
      const auto joint = static_cast<exc::machine::Joint>(j);
      const auto i = static_cast<Eigen::Index>(j);
      const double speed = linkage.kinematics(joint, reference.position_rad(i)).moment_arm_m *
                           reference.velocity_rad_s(i);
      const exc::machine::CylinderGeometry& g = linkage.cylinder(joint);
      flow += speed > 0.0 ? g.cap_area_m2() * speed : -g.annulus_area_m2() * speed;
    }
    m.reference_flow_peak_m3_s = std::max(m.reference_flow_peak_m3_s, flow);
    if (flow > HydraulicParameters{}.supply.pump_max_flow_m3_s) {
      ++flow_over_pump_;
    }
    const auto tip_of = [](const auto& q_rad) {
      return exc::machine::arm_points({q_rad(0), q_rad(1), q_rad(2)}).tip;
    };
    const exc::machine::PlanarPoint tip = tip_of(position);
    const exc::machine::PlanarPoint wanted = tip_of(reference.position_rad);
    const double tip_error = std::hypot(tip.x_m - wanted.x_m, tip.y_m - wanted.y_m);
    m.tip_max_error_m = std::max(m.tip_max_error_m, tip_error);
    sum_sq_tip_ += tip_error * tip_error;
    ++m.samples;
  }
  if (options_.record_every != 0 && cycles_ % options_.record_every == 0) {
    row.t_s = t;
    row.reference_rad = to_array(reference.position_rad);
    row.position_rad = to_array(position);
    row.torque_demand_Nm = to_array(law.torque_Nm);
    row.torque_applied_Nm = to_array(applied);
    result_.series.push_back(row);  // the simulator's record, not the firmware's path
  }
  time_s_ += kPeriod_s;
  ++cycles_;
  if (!stepped || !error.allFinite() || error.cwiseAbs().maxCoeff() > options_.abort_error_rad) {
    aborted_ = true;
    return false;
  }
  return true;
}

HydraulicLoopResult HydraulicLoop::run() {
  while (step()) {
  }
  LoopMetrics& m = result_.metrics;
  if (m.samples > 0) {
    const auto n = static_cast<double>(m.samples);
    for (std::size_t j = 0; j < 3; ++j) {
      m.rms_error_rad[j] = std::sqrt(sum_sq_error_[j] / n);
      m.force_rms_error_N[j] = std::sqrt(sum_sq_force_error_[j] / n);
      m.force_rms_demand_N[j] = std::sqrt(sum_sq_force_demand_[j] / n);
      m.spool_saturated_fraction[j] = static_cast<double>(spool_saturated_[j]) / n;
      m.force_limited_fraction[j] = static_cast<double>(force_limited_[j]) / n;
      m.chatter_rms_Nm[j] =
          demand_steps_ > 0 ? std::sqrt(sum_sq_demand_step_[j] / static_cast<double>(demand_steps_))
                            : 0.0;
    }
    m.tip_rms_error_m = std::sqrt(sum_sq_tip_ / n);
    m.pump_limited_fraction = static_cast<double>(pump_limited_) / n;
    m.reference_flow_over_pump_fraction = static_cast<double>(flow_over_pump_) / n;
  }
  result_.completed = !aborted_ && finished();
  result_.end_time_s = time_s_;
  return result_;
}

}  // namespace exc::sim
