#pragma once
// The closed loop without the bus (docs/hydraulics.md, "Closed loop"): the firmware's estimator, a
// control law and — on the hydraulic plant — the actuation layer, driving either plant at 1 kHz
// on the paper's digging trajectory, in simulated time, deterministic. One cycle:
//
//   sample     encoder counts of the true angles (2^18/rev), and on the hydraulic plant the
//              chamber and supply pressures with sensor noise and 10 kPa quantisation
//   estimate   JointEstimator
//   law        ControlLaw::update(estimate, reference, T, limits of the last actuation step)
//   actuate    torque plant: the torque itself (through an optional first-order lag);
//              hydraulic plant: ActuationLayer → spool setpoints
//   step       the plant advances 1 ms with its input held
//
// Phase 2 puts the bus between the firmware and the plant (excavator-sim --plant hydraulic); this
// loop measures what the firmware's control and actuation can do on the plant alone. Not
// real-time as a whole (construction allocates, the series grows).
#include <array>
#include <cstdint>
#include <functional>
#include <memory>
#include <optional>
#include <string>
#include <vector>

#include "exc/fw/actuation.hpp"
#include "exc/fw/estimator.hpp"
#include "exc/fw/pressure_monitor.hpp"
#include "exc/fw/robust_adaptive.hpp"
#include "exc/fw/trajectory.hpp"
#include "exc/sim/arm_plant.hpp"
#include "exc/sim/hydraulic_plant.hpp"

namespace exc::sim {

enum class LoopPlant : std::uint8_t { Torque, Hydraulic };

struct HydraulicLoopOptions {
  LoopPlant plant = LoopPlant::Hydraulic;
  int case_number = 2;  ///< the paper's case 1..3; case 3 uses the "changed" hydraulics
  /// "adaptive", "adaptive-paper", "pd" (the firmware's laws by name, exc::fw::make_control_law)
  /// or "pd-paper" (PdConfig::matching(paper())).
  std::string controller = "adaptive";
  /// Overrides the named law's configuration ("adaptive", "pd": PdConfig::matching of it).
  std::optional<exc::fw::RobustAdaptiveConfig> law_config;
  /// Overrides the law itself, built for the arm's parameters (set: `controller` is only the
  /// label). The tuner's candidates and the computed-torque reference come in this way.
  std::function<std::unique_ptr<exc::fw::ControlLaw>(const ArmParameters&)> law_factory;
  std::uint32_t cycles = 2;  ///< digging cycles after the lead-in, ≥ 2
  /// Stretch of the digging cycle in time (1: the paper's 12 s cycle with 5 s in the soil;
  /// 1.5: 18 s with 7.5 s, within the pump's flow).
  double cycle_time_scale = 1.0;
  bool soil = true;
  /// Torque plant only: first-order lag of the applied torque [s] (0: none).
  double torque_lag_s = 0.0;
  /// Hydraulic plant: the actuation layer's configuration, and whether its flow feed-forward
  /// uses the reference velocity instead of the estimated one.
  exc::fw::ActuationConfig actuation = exc::fw::ActuationConfig::nominal();
  bool reference_velocity_feedforward = false;
  /// With reference_velocity_feedforward: feed forward ẏ = θ̇d − Υ_ff·(θ − θd) instead of θ̇d
  /// (the flow then also corrects the position error at the rate Υ_ff [1/s]; 0: θ̇d alone).
  Vec3 feedforward_upsilon_1_s = Vec3::Zero();
  /// Hydraulic plant: parameters (unset: "rated", case 3 "changed").
  std::optional<HydraulicParameters> hydraulics;
  /// Pressure sensors: Gaussian noise (standard deviation) and quantisation step [Pa].
  double pressure_noise_Pa = 50.0e3;
  double pressure_quantum_Pa = 10.0e3;
  std::uint64_t seed = 1;
  /// Estimator bandwidth [rad/s] (unset: EstimatorConfig's default).
  std::optional<double> estimator_bandwidth_rad_s;
  /// Plant RK4 substep [s] (torque plant: the lockstep's 0.5 ms; hydraulic: its 0.1 ms default).
  std::optional<double> max_substep_s;
  /// Keep every n-th cycle in the series (0: none).
  std::uint32_t record_every = 0;
  /// Stop when a joint error exceeds this [rad] (the run counts as diverged).
  double abort_error_rad = 1.0;
};

/// "" when valid, otherwise a message naming the option.
[[nodiscard]] std::string validate(const HydraulicLoopOptions& options);

/// The tunings of docs/hydraulics.md ("Tuning"), phase 1's study on this loop:
///   Shipped      the laws as shipped (tuned on the torque plant) over ActuationConfig::nominal()
///   ForceSource  the law retuned for the hydraulic plant, K = (1e6, 2e5, 2e4) N·m·s/rad,
///                Υ = (8, 16, 20) 1/s, g_max = 20 1/s, over ActuationConfig::nominal(): the force
///                loop tracks the law's force; the law's stiffness limits the position error
///   OilColumn    the same law over ActuationConfig::oil_column() with the flow feed-forward
///                ẏ = θ̇d − 3·(θ − θd): the oil column holds the load
enum class HydraulicTuning : std::uint8_t { Shipped, ForceSource, OilColumn };
/// Applies a tuning to options (law configuration, actuation, feed-forward).
void apply(HydraulicTuning tuning, HydraulicLoopOptions& options);

struct LoopSeriesRow {
  double t_s = 0.0;
  std::array<double, 3> reference_rad{};
  std::array<double, 3> position_rad{};
  std::array<double, 3> torque_demand_Nm{};
  std::array<double, 3> torque_applied_Nm{};
  std::array<double, 3> spool{};
  std::array<double, 3> pressure_a_Pa{};
  std::array<double, 3> pressure_b_Pa{};
  double supply_pressure_Pa = 0.0;
};

struct LoopMetrics {
  /// Over the cycles after the first (t ≥ lead-in + one cycle), true angles, e = θ − θd.
  std::array<double, 3> max_abs_error_rad{};
  std::array<double, 3> rms_error_rad{};
  /// Bucket-tip position error |tip(θ) − tip(θd)| [m] over the same window.
  double tip_max_error_m = 0.0;
  double tip_rms_error_m = 0.0;
  /// The force loop's own tracking: F_demand − F (true pressures), RMS [N] and relative to the
  /// RMS of F_demand, per joint (hydraulic plant only).
  std::array<double, 3> force_rms_error_N{};
  std::array<double, 3> force_rms_demand_N{};
  /// Fractions of the window's cycles with the spool at ±1, the force clipped, the pump at its
  /// limit; largest chamber pressure [Pa].
  std::array<double, 3> spool_saturated_fraction{};
  std::array<double, 3> force_limited_fraction{};
  double pump_limited_fraction = 0.0;
  double max_pressure_Pa = 0.0;
  /// The flow the reference motion asks of the pump: Σ over the joints of the meter-in area
  /// times the reference piston speed (cap side when extending, rod side when retracting),
  /// peak over the window [m³/s] and the fraction of the window above the pump's largest flow.
  double reference_flow_peak_m3_s = 0.0;
  double reference_flow_over_pump_fraction = 0.0;
  /// Largest change of a true chamber pressure between two samples [Pa] (the plausibility
  /// monitor's rate bound must stay above it).
  double max_pressure_step_Pa = 0.0;
  /// Peak |applied torque| over the whole run [N·m].
  std::array<double, 3> peak_torque_Nm{};
  /// The law's torque demand over the window, for the tuner's constraints: peak |τ_demand|
  /// [N·m], the RMS of its change from one cycle to the next (chatter) [N·m; the change into the
  /// window's first cycle is not counted, which the lockstep's RunMetrics counts: one sample in
  /// ~12 000], and the cycles in which the law clipped it at its limit.
  std::array<double, 3> window_peak_demand_Nm{};
  std::array<double, 3> chatter_rms_Nm{};
  std::array<std::uint64_t, 3> window_clipped_cycles{};
  std::uint64_t samples = 0;
};

struct HydraulicLoopResult {
  bool completed = false;  ///< false: aborted (error above abort_error_rad or a plant failure)
  double end_time_s = 0.0;
  double lead_in_s = 0.0;
  double cycle_time_s = 0.0;
  LoopMetrics metrics;
  /// The pressure monitors (exc::fw::PressureMonitor, shipped configuration) over the whole run,
  /// on the measured pressures (hydraulic plant only): latched faults.
  exc::fw::PressureStatus pressure_faults{};
  std::vector<LoopSeriesRow> series;
};

class HydraulicLoop {
 public:
  explicit HydraulicLoop(const HydraulicLoopOptions& options);  ///< options must pass validate()
  HydraulicLoop(const HydraulicLoop&) = delete;
  HydraulicLoop& operator=(const HydraulicLoop&) = delete;
  ~HydraulicLoop();

  /// One 1 ms cycle; false once the run aborted.
  bool step() noexcept;
  [[nodiscard]] bool finished() const noexcept { return time_s_ >= end_s_ - 1e-9; }
  HydraulicLoopResult run();

  [[nodiscard]] const HydraulicPlant* hydraulic_plant() const noexcept { return hydraulic_.get(); }
  [[nodiscard]] const ArmPlant* torque_plant() const noexcept { return torque_.get(); }
  [[nodiscard]] double time_s() const noexcept { return time_s_; }

 private:
  [[nodiscard]] Vec3 true_position() const noexcept;
  double measure(double pressure_Pa) noexcept;

  HydraulicLoopOptions options_;
  ArmParameters arm_;
  std::unique_ptr<ArmPlant> torque_;
  std::unique_ptr<HydraulicPlant> hydraulic_;
  std::unique_ptr<exc::fw::ControlLaw> law_;
  exc::fw::JointEstimator estimator_;
  exc::fw::ActuationLayer actuation_;
  exc::fw::PressureMonitor monitor_;
  Vec3 previous_pa_ = Vec3::Zero();
  Vec3 previous_pb_ = Vec3::Zero();
  std::unique_ptr<exc::fw::DiggingTrajectory> trajectory_;
  exc::fw::ActuatorLimits limits_{};
  Vec3 lagged_torque_ = Vec3::Zero();
  double lag_factor_ = 1.0;
  double time_s_ = 0.0;
  double metric_start_s_ = 0.0;
  double end_s_ = 0.0;
  std::uint64_t cycles_ = 0;
  std::uint64_t rng_state_ = 0;
  std::array<double, 3> sum_sq_error_{};
  double sum_sq_tip_ = 0.0;
  std::array<double, 3> sum_sq_force_error_{};
  std::array<double, 3> sum_sq_force_demand_{};
  std::array<double, 3> sum_sq_demand_step_{};
  Vec3 previous_demand_Nm_ = Vec3::Zero();
  std::uint64_t demand_steps_ = 0;
  std::array<std::uint64_t, 3> spool_saturated_{};
  std::array<std::uint64_t, 3> force_limited_{};
  std::uint64_t pump_limited_ = 0;
  std::uint64_t flow_over_pump_ = 0;
  bool aborted_ = false;
  HydraulicLoopResult result_;
};

}  // namespace exc::sim
