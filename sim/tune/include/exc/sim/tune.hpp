#pragma once
// excavator-tune: one automatic tuner for every control law, under the same constraints for all
// (docs/results.md, "Fair comparison"). A campaign names the laws to tune, the fixed references,
// the training and the held-out scenarios, the seed and the evaluation budget per law. It splits
// into independent tasks, one per tuned law, so that the same campaign runs on the local cores,
// as GNU parallel jobs or as a Slurm array and gives the same files bit for bit whatever the
// split (task i belongs to job i mod jobs).
//
//   optimiser  a seeded (1+λ) evolution strategy on the law's log-gains x (gains = e^x), in the
//              box x0 ± 3 (×20 either way), starting at x0 (the shipped gains before the first
//              campaign, fixed in tune.cpp); step size σ by a
//              success rule (×1.2 on success, ×0.85 otherwise). The same λ, σ0 and number of
//              candidates for every law.
//   cost       a candidate's worst max|e| [rad] over the training scenarios and the joints. It
//              replaces the parent only when the constraints hold at the candidate and with its
//              loop gains scaled by 1.25 and by 0.8 (gain_scale; see LawSpace).
//   merge      every law (tuned and reference) on the training and held-out scenarios:
//              results.json, results.md, series CSVs for the figures.
//
// Not real-time: everything here allocates; it is a host tool. Deterministic: no clock, no
// thread-order dependence (results are kept by index), the noise and the optimiser seeded.
#include <array>
#include <cstdint>
#include <functional>
#include <memory>
#include <optional>
#include <string>
#include <string_view>
#include <vector>

#include "exc/fw/control_law.hpp"
#include "exc/sim/arm_parameters.hpp"
#include "exc/sim/soil_model.hpp"

namespace exc::sim::tune {

// ---- Laws and their gain spaces ----------------------------------------------------------------

/// A law the tuner knows. Tuned laws have a gain space (log-gains x); fixed laws have none.
/// gain_scale multiplies the law's loop gains for the margin test: K (so for PD and PID the whole
/// feedback: Kd, Kp = KΥ and Ki = KΥ_I) and, for the laws with the paper's robust term, its
/// per-joint scale m_i (so the robust torque too). Λ, Υ, Υ_I, Γ and the model stay.
struct LawSpace {
  std::string name;                     ///< "pd", "pid", "adaptive", "slotine-li", ...
  std::string label;                    ///< what the tables call it
  std::vector<std::string> dimensions;  ///< the gains' names, in x order
  std::vector<double> start;            ///< x0 = ln(gains before the first campaign)
  /// The law for x with the loop gains scaled; null for "computed-torque" (the lockstep builds
  /// it with the exact model).
  std::function<std::unique_ptr<exc::fw::ControlLaw>(const std::vector<double>& x,
                                                     double gain_scale)>
      build;
};

/// pd, pid, adaptive (the paper's law, re-tuned), slotine-li; adaptive-paper (as printed) and
/// computed-torque (reference, needs the true model), fixed.
[[nodiscard]] const std::vector<LawSpace>& law_spaces();
[[nodiscard]] const LawSpace* find_law(std::string_view name);

// ---- Scenarios ---------------------------------------------------------------------------------

struct Scenario {
  std::string name;
  std::string description;
  ArmParameters parameters;  ///< the plant's arm (payload included)
  double soil_scale = 1.0;
  double encoder_noise_rad = 0.0;  ///< σ of the encoder noise [rad]
  /// Run on the hydraulic plant (exc::sim::HydraulicLoop: valves, cylinders, oil through the
  /// firmware's actuation layer, no bus, the paper's case 2 arm and rated hydraulics) instead of
  /// the torque plant in the lockstep; `parameters`, `soil_scale` and the noise are then unused.
  bool hydraulic = false;
};

/// The built-in scenarios (docs/results.md lists them).
[[nodiscard]] const std::vector<Scenario>& scenarios();
[[nodiscard]] const Scenario* find_scenario(std::string_view name);

/// The true base parameters of an arm (exc::fw::arm_regressor.hpp order), for the convergence
/// of slotine-li's estimates.
[[nodiscard]] std::vector<double> true_base_parameters(const ArmParameters& parameters);

// ---- One run -----------------------------------------------------------------------------------

/// The constraints, the same for every law.
struct Constraints {
  double peak_torque_fraction = 0.95;  ///< window peak |τ| ≤ this × limit
  double chatter_fraction = 0.1;       ///< RMS of τ[n] − τ[n−1] ≤ this × limit
  double margin_high = 1.25;           ///< loop gains ×1.25 and ×0.8 must still meet them
  double margin_low = 0.8;
  double diverged_error_rad = 0.5;  ///< beyond this max|e| a run counts as unstable
};

struct RunSummary {
  bool completed = false;           ///< reached RUN and ran to the end without a latched fault
  std::string final_state;          ///< the supervisor's state at the end ("run" when completed)
  std::vector<std::string> faults;  ///< the latched faults, by name
  std::uint64_t run_cycles = 0;     ///< cycles in RUN
  std::array<double, 3> max_abs_error_rad{};
  std::array<double, 3> rms_error_rad{};
  double tip_max_error_m = 0.0;
  double tip_rms_error_m = 0.0;
  std::array<double, 3> peak_torque_fraction{};  ///< window peak |τ| / limit
  std::array<double, 3> chatter_fraction{};      ///< chatter RMS / limit
  std::array<std::uint64_t, 3> clipped_cycles{};
  double violation = 0.0;  ///< sum of the constraint violations (0: all met)
};

/// Runs `law` at log-gains x (ignored for fixed laws) with its loop gains × gain_scale on
/// `scenario` for `cycles` digging cycles in the lockstep; deterministic. When `series_csv` is
/// not empty, writes every 10th cycle there (t, e, τ, the plant's soil force, the adapted
/// values).
[[nodiscard]] RunSummary run_scenario(const LawSpace& law, const std::vector<double>& x,
                                      double gain_scale, const Scenario& scenario,
                                      std::uint32_t cycles, const Constraints& constraints,
                                      const std::string& series_csv = {});

// ---- Campaigns ---------------------------------------------------------------------------------

struct Campaign {
  std::uint64_t seed = 1;
  std::vector<std::string> laws;       ///< laws to tune (one task each)
  std::vector<std::string> reference;  ///< fixed laws, reported only
  std::vector<std::string> training;
  std::vector<std::string> held_out;
  std::uint32_t evaluations = 40;  ///< candidates per law, the start included
  std::uint32_t offspring = 4;     ///< λ
  double initial_step = 0.5;       ///< σ0 in ln(gain)
  std::uint32_t cycles = 2;        ///< digging cycles per run (errors after the first)
  Constraints constraints;
};

/// "" when the campaign names only known laws and scenarios, else a message naming the key.
[[nodiscard]] std::string validate(const Campaign& campaign);

/// What a task found.
struct TaskResult {
  std::string law;
  std::vector<double> x;  ///< best verified log-gains (x0 when nothing was feasible)
  double cost_rad = 0.0;  ///< its worst training max|e|
  bool feasible = false;  ///< x meets the constraints with its margins
  std::uint32_t evaluations = 0;
  std::uint64_t runs = 0;             ///< closed-loop runs made
  std::vector<double> best_per_step;  ///< the parent's cost after each generation
};

/// Tunes one law. `threads`: at most that many runs at once.
[[nodiscard]] TaskResult run_task(const Campaign& campaign, const std::string& law,
                                  unsigned threads);

/// The task file's text (JSON) and back.
[[nodiscard]] std::string to_json(const TaskResult& result);
[[nodiscard]] std::optional<TaskResult> task_from_json(const std::string& text);

/// Runs the tasks of job `job` of `jobs` and writes out_dir/task-<law>.json each. "" or an error.
[[nodiscard]] std::string run_jobs(const Campaign& campaign, unsigned job, unsigned jobs,
                                   const std::string& out_dir, unsigned threads);

/// Reads the task files of `dir` (every tuned law of the campaign must be there), evaluates
/// every law on the training and held-out scenarios and writes results.json, results.md and the
/// series CSVs into `dir`. "" or an error.
[[nodiscard]] std::string merge(const Campaign& campaign, const std::string& dir, unsigned threads);

}  // namespace exc::sim::tune
