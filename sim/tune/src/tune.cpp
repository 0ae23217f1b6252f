// excavator-tune's tuner: laws, scenarios, one run, the evolution strategy, jobs and the merge
// (exc/sim/tune.hpp). Host tool: allocates, no real-time path.
#include "exc/sim/tune.hpp"

#include <algorithm>
#include <atomic>
#include <cmath>
#include <cstdio>
#include <fstream>
#include <limits>
#include <map>
#include <nlohmann/json.hpp>
#include <numeric>
#include <sstream>
#include <thread>

#include "exc/fw/arm_regressor.hpp"
#include "exc/fw/control_laws.hpp"
#include "exc/fw/pd.hpp"
#include "exc/fw/pid.hpp"
#include "exc/fw/robust_adaptive.hpp"
#include "exc/fw/slotine_li.hpp"
#include "exc/sim/arm_model.hpp"
#include "exc/sim/hydraulic_loop.hpp"
#include "exc/sim/lockstep.hpp"

namespace exc::sim::tune {
namespace {

using exc::fw::Vec3;
using Json = nlohmann::ordered_json;

Vec3 vec3(const std::vector<double>& x, std::size_t first) {
  return Vec3(std::exp(x[first]), std::exp(x[first + 1]), std::exp(x[first + 2]));
}

std::vector<double> log_of(std::initializer_list<double> gains) {
  std::vector<double> x;
  for (const double g : gains) {
    x.push_back(std::log(g));
  }
  return x;
}

std::vector<LawSpace> build_law_spaces() {
  std::vector<LawSpace> laws;
  {
    // Starts: the shipped gains before the first campaign, fixed here so that the campaign
    // reproduces whatever the shipped defaults became since.
    LawSpace law;
    law.name = "pd";
    law.label = "PD, tuned";
    law.dimensions = {"K0", "K1", "K2", "Upsilon0", "Upsilon1", "Upsilon2"};
    law.start = log_of({3.5e5, 2.5e4, 5.0e3, 30.0, 100.0, 200.0});
    law.build = [](const std::vector<double>& x, double scale) {
      exc::fw::PdConfig config;
      config.name = "pd";
      config.gain_K = scale * vec3(x, 0);
      config.upsilon_1_s = vec3(x, 3);
      return std::unique_ptr<exc::fw::ControlLaw>(std::make_unique<exc::fw::PdLaw>(config));
    };
    laws.push_back(std::move(law));
  }
  {
    LawSpace law;
    law.name = "pid";
    law.label = "PID with anti-windup, tuned";
    law.dimensions = {"K0",       "K1",        "K2",        "Upsilon0", "Upsilon1",
                      "Upsilon2", "UpsilonI0", "UpsilonI1", "UpsilonI2"};
    law.start = log_of({3.5e5, 2.5e4, 5.0e3, 30.0, 100.0, 200.0, 100.0, 500.0, 1000.0});
    law.build = [](const std::vector<double>& x, double scale) {
      exc::fw::PidConfig config = exc::fw::PidConfig::tuned();
      config.gain_K = scale * vec3(x, 0);
      config.upsilon_1_s = vec3(x, 3);
      config.integral_1_s2 = vec3(x, 6);
      return std::unique_ptr<exc::fw::ControlLaw>(std::make_unique<exc::fw::PidLaw>(config));
    };
    laws.push_back(std::move(law));
  }
  {
    LawSpace law;
    law.name = "adaptive";
    law.label = "the paper's law, re-tuned";
    law.dimensions = {"K0",       "K1", "K2", "Upsilon0", "Upsilon1",
                      "Upsilon2", "m0", "m1", "m2",       "g_max"};
    law.start = log_of({3.5e5, 2.5e4, 5.0e3, 30.0, 100.0, 200.0, 3.5e4, 2.5e3, 5.0e2, 200.0});
    law.build = [](const std::vector<double>& x, double scale) {
      exc::fw::RobustAdaptiveConfig config = exc::fw::RobustAdaptiveConfig::tuned();
      config.gain_K = scale * vec3(x, 0);
      config.upsilon_1_s = vec3(x, 3);
      config.inertia_scale_kg_m2 = scale * vec3(x, 6);
      config.max_robust_gain_1_s = std::exp(x[9]);
      return std::unique_ptr<exc::fw::ControlLaw>(
          std::make_unique<exc::fw::RobustAdaptiveLaw>(config));
    };
    laws.push_back(std::move(law));
  }
  {
    LawSpace law;
    law.name = "slotine-li";
    law.label = "model-based adaptive (Slotine-Li)";
    law.dimensions = {"Lambda0",        "Lambda1",    "Lambda2", "K0", "K1", "K2",   "gamma_rigid",
                      "gamma_friction", "gamma_soil", "m0",      "m1", "m2", "g_max"};
    // gamma_*: the three rates of SlotineLiConfig::set_rates().
    // m, g_max: the robust term's knobs, as for the paper's law (its shipped robust term).
    law.start = log_of(
        {30.0, 60.0, 60.0, 1.0e6, 1.0e5, 2.0e4, 1.0e-3, 1.0e-3, 1.0e-3, 3.5e4, 2.5e3, 5.0e2, 50.0});
    law.build = [](const std::vector<double>& x, double scale) {
      exc::fw::SlotineLiConfig config = exc::fw::SlotineLiConfig::tuned();
      config.lambda_1_s = vec3(x, 0);
      config.gain_K = scale * vec3(x, 3);
      config.set_rates(std::exp(x[6]), std::exp(x[7]), std::exp(x[8]));
      config.robust.inertia_scale_kg_m2 = scale * vec3(x, 9);
      config.robust.max_robust_gain_1_s = std::exp(x[12]);
      return std::unique_ptr<exc::fw::ControlLaw>(std::make_unique<exc::fw::SlotineLiLaw>(config));
    };
    laws.push_back(std::move(law));
  }
  {
    LawSpace law;
    law.name = "adaptive-paper";
    law.label = "as printed: adaptation inert";
    law.build = [](const std::vector<double>&, double) {
      return exc::fw::make_control_law("adaptive-paper");
    };
    laws.push_back(std::move(law));
  }
  {
    LawSpace law;
    law.name = "computed-torque";
    law.label = "reference, needs the true model";
    laws.push_back(std::move(law));  // build empty: the lockstep's exact-model law
  }
  return laws;
}

ArmParameters rated_with_payload(double payload_factor) {
  ArmParameters p = parameter_set("rated-payload").value();
  p.payload.mass_kg *= payload_factor;
  return p;
}

void shift_com_angles(ArmParameters& p, double boom, double stick, double bucket) {
  p.boom.com_angle_rad += boom;
  p.stick.com_angle_rad += stick;
  p.bucket.com_angle_rad += bucket;
}

std::vector<Scenario> build_scenarios() {
  std::vector<Scenario> list;
  const auto add = [&](std::string name, std::string description, const ArmParameters& parameters,
                       double soil_scale = 1.0, double noise_rad = 0.0) {
    list.push_back({std::move(name), std::move(description), parameters, soil_scale, noise_rad});
  };
  // Training: milder versions of what the held-out set varies (payload, COM angles, soil,
  // encoder noise), so that the tuned gains have seen each kind of change once.
  add("train-payload-0.5", "rated arm, 0.5x rated payload (250 kg)", rated_with_payload(0.5));
  add("train-payload-0.5-noise",
      "rated arm, 0.5x rated payload, encoder noise sigma 5e-5 rad (2 counts of 2^18)",
      rated_with_payload(0.5), 1.0, 5.0e-5);
  {
    ArmParameters p = rated_with_payload(1.5);
    shift_com_angles(p, 0.03, 0.03, 0.03);
    add("train-payload-1.5-alpha", "rated arm, 1.5x rated payload, COM angles +0.03 rad", p);
  }
  add("train-soil-1.2", "rated arm, 0.75x rated payload, soil force x1.2", rated_with_payload(0.75),
      1.2);
  // Held out.
  add("payload-0", "rated arm, empty bucket (the paper's case 1)", rated_with_payload(0.0));
  add("payload-1", "rated arm, rated payload 500 kg (case 2)", rated_with_payload(1.0));
  add("payload-2", "rated arm, 2x rated payload (1000 kg)", rated_with_payload(2.0));
  {
    ArmParameters p = rated_with_payload(1.0);
    shift_com_angles(p, 0.1, -0.1, 0.1);
    add("alpha-offsets", "rated payload, COM angles +0.1, -0.1, +0.1 rad", p);
  }
  add("soil-1.5", "rated payload, soil force x1.5", rated_with_payload(1.0), 1.5);
  {
    // Beyond the paper's case 3 (+25 % masses, +10 % COM distances, +0.05 rad, high friction).
    ArmParameters p = rated_with_payload(2.0);
    for (LinkParameters* link : {&p.boom, &p.stick, &p.bucket}) {
      link->mass_kg *= 1.5;
      link->inertia_kg_m2 *= 1.5;
      link->com_distance_m *= 1.15;
      link->com_angle_rad += 0.08;
    }
    p.boom.friction_Nm_s_rad = 1.5e4;
    p.stick.friction_Nm_s_rad = 7.5e3;
    p.bucket.friction_Nm_s_rad = 1.5e3;
    add("beyond-case-3",
        "masses, inertias +50 %, COM distances +15 %, COM angles +0.08 rad, friction 1.5x case "
        "3's, 2x rated payload",
        p);
  }
  add("encoder-noise", "rated payload, encoder noise sigma 1e-4 rad (4 counts of 2^18)",
      rated_with_payload(1.0), 1.0, 1.0e-4);
  add("hydraulic",
      "rated payload on the hydraulic plant (valves, cylinders, oil; no bus), the actuation "
      "layer's nominal force loop, pressure noise 50 kPa",
      rated_with_payload(1.0));
  list.back().hydraulic = true;
  return list;
}

/// splitmix64: the optimiser's generator (the same sequence on every platform).
std::uint64_t next_random(std::uint64_t& state) {
  state += 0x9E3779B97F4A7C15ULL;
  std::uint64_t z = state;
  z = (z ^ (z >> 30U)) * 0xBF58476D1CE4E5B9ULL;
  z = (z ^ (z >> 27U)) * 0x94D049BB133111EBULL;
  return z ^ (z >> 31U);
}

double uniform(std::uint64_t& state) {
  return (static_cast<double>(next_random(state) >> 11U) + 0.5) * 0x1.0p-53;
}

double normal(std::uint64_t& state) {
  const double u1 = uniform(state);
  const double u2 = uniform(state);
  return std::sqrt(-2.0 * std::log(u1)) * std::cos(6.283185307179586 * u2);
}

std::uint64_t seed_for(std::uint64_t seed, std::string_view law) {
  std::uint64_t h = seed ^ 0x6A09E667F3BCC908ULL;
  for (const char c : law) {
    h = (h ^ static_cast<unsigned char>(c)) * 0x100000001B3ULL;
  }
  return h;
}

/// Runs f(i) for i in [0, n) on up to `threads` threads.
template <typename F>
void parallel_for(std::size_t n, unsigned threads, F&& f) {
  const unsigned count = std::max(1U, std::min<unsigned>(threads, static_cast<unsigned>(n)));
  if (count <= 1) {
    for (std::size_t i = 0; i < n; ++i) {
      f(i);
    }
    return;
  }
  std::atomic<std::size_t> next{0};
  std::vector<std::thread> pool;
  for (unsigned t = 0; t < count; ++t) {
    pool.emplace_back([&] {
      for (std::size_t i = next++; i < n; i = next++) {
        f(i);
      }
    });
  }
  for (std::thread& thread : pool) {
    thread.join();
  }
}

constexpr double kInfeasible = 1.0e3;  // cost offset of a candidate that misses a constraint

double worst_error(const std::vector<RunSummary>& runs) {
  double worst = 0.0;
  for (const RunSummary& r : runs) {
    worst =
        std::max({worst, r.max_abs_error_rad[0], r.max_abs_error_rad[1], r.max_abs_error_rad[2]});
  }
  return worst;
}

double total_violation(const std::vector<RunSummary>& runs) {
  double v = 0.0;
  for (const RunSummary& r : runs) {
    v += r.violation;
  }
  return v;
}

/// Runs law at each x of `points` × each scale × each training scenario; result[p][s][k].
std::vector<std::vector<std::vector<RunSummary>>> evaluate(
    const Campaign& campaign, const LawSpace& law, const std::vector<std::vector<double>>& points,
    const std::vector<double>& scales, unsigned threads, std::uint64_t& runs) {
  const std::size_t per_point = scales.size() * campaign.training.size();
  std::vector<RunSummary> flat(points.size() * per_point);
  parallel_for(flat.size(), threads, [&](std::size_t i) {
    const std::size_t p = i / per_point;
    const std::size_t s = (i % per_point) / campaign.training.size();
    const std::size_t k = i % campaign.training.size();
    flat[i] = run_scenario(law, points[p], scales[s], *find_scenario(campaign.training[k]),
                           campaign.cycles, campaign.constraints);
  });
  runs += flat.size();
  std::vector<std::vector<std::vector<RunSummary>>> out(points.size());
  for (std::size_t p = 0; p < points.size(); ++p) {
    out[p].resize(scales.size());
    for (std::size_t s = 0; s < scales.size(); ++s) {
      const auto first =
          flat.begin() + static_cast<std::ptrdiff_t>(p * per_point + s * campaign.training.size());
      out[p][s].assign(first, first + static_cast<std::ptrdiff_t>(campaign.training.size()));
    }
  }
  return out;
}

bool write_text(const std::string& path, const std::string& text) {
  std::ofstream file(path, std::ios::binary | std::ios::trunc);
  file << text;
  return static_cast<bool>(file);
}

std::optional<std::string> read_text(const std::string& path) {
  std::ifstream file(path, std::ios::binary);
  if (!file) {
    return std::nullopt;
  }
  std::ostringstream text;
  text << file.rdbuf();
  return text.str();
}

Json summary_json(const RunSummary& r) {
  Json j;
  j["completed"] = r.completed;
  j["final_state"] = r.final_state;
  j["faults"] = r.faults;
  j["run_cycles"] = r.run_cycles;
  j["max_abs_error_rad"] = r.max_abs_error_rad;
  j["rms_error_rad"] = r.rms_error_rad;
  j["tip_max_error_m"] = r.tip_max_error_m;
  j["tip_rms_error_m"] = r.tip_rms_error_m;
  j["peak_torque_fraction"] = r.peak_torque_fraction;
  j["chatter_fraction"] = r.chatter_fraction;
  j["clipped_cycles"] = r.clipped_cycles;
  j["violation"] = r.violation;
  return j;
}

std::string format(const char* fmt, double a) {
  char buffer[64];
  (void)std::snprintf(buffer, sizeof buffer, fmt, a);
  return buffer;
}

}  // namespace

const std::vector<LawSpace>& law_spaces() {
  static const std::vector<LawSpace> laws = build_law_spaces();
  return laws;
}

const LawSpace* find_law(std::string_view name) {
  for (const LawSpace& law : law_spaces()) {
    if (law.name == name) {
      return &law;
    }
  }
  return nullptr;
}

const std::vector<Scenario>& scenarios() {
  static const std::vector<Scenario> list = build_scenarios();
  return list;
}

const Scenario* find_scenario(std::string_view name) {
  for (const Scenario& s : scenarios()) {
    if (s.name == name) {
      return &s;
    }
  }
  return nullptr;
}

std::vector<double> true_base_parameters(const ArmParameters& parameters) {
  const LinkInertia bucket = bucket_with_payload(parameters.bucket, parameters.payload);
  exc::fw::ArmInertia arm;
  arm.boom = {parameters.boom.mass_kg, parameters.boom.inertia_kg_m2,
              parameters.boom.com_distance_m, parameters.boom.com_angle_rad};
  arm.stick = {parameters.stick.mass_kg, parameters.stick.inertia_kg_m2,
               parameters.stick.com_distance_m, parameters.stick.com_angle_rad};
  arm.bucket = {bucket.mass_kg, bucket.inertia_kg_m2, bucket.com_distance_m, bucket.com_angle_rad};
  arm.friction_N_m_s_rad =
      Vec3(parameters.boom.friction_Nm_s_rad, parameters.stick.friction_Nm_s_rad,
           parameters.bucket.friction_Nm_s_rad);
  exc::fw::ArmKinematics kinematics;
  kinematics.link_length_m = {parameters.boom.length_m, parameters.stick.length_m,
                              parameters.bucket.length_m};
  kinematics.gravity_m_s2 = parameters.gravity_m_s2;
  const exc::fw::ArmBaseParameters p = exc::fw::base_parameters(arm, kinematics);
  return {p.data(), p.data() + p.size()};
}

namespace {

/// The constraint violations of one run's metrics (the same rule on both plants).
double violation_of(RunSummary& summary, const std::array<double, 3>& max_abs_error_rad,
                    const std::array<double, 3>& peak_Nm, const std::array<double, 3>& chatter_Nm,
                    const std::array<std::uint64_t, 3>& clipped, std::uint64_t samples,
                    const Constraints& constraints) {
  const Vec3 limit = exc::fw::kActuatorTorqueLimitNm;
  double violation = summary.completed ? 0.0 : 100.0;
  for (std::size_t j = 0; j < 3; ++j) {
    const auto joint = static_cast<Eigen::Index>(j);
    summary.max_abs_error_rad[j] = max_abs_error_rad[j];
    summary.peak_torque_fraction[j] = peak_Nm[j] / limit(joint);
    summary.chatter_fraction[j] = chatter_Nm[j] / limit(joint);
    summary.clipped_cycles[j] = clipped[j];
    violation += std::max(0.0, summary.peak_torque_fraction[j] - constraints.peak_torque_fraction);
    violation += std::max(0.0, summary.chatter_fraction[j] - constraints.chatter_fraction);
    if (clipped[j] > 0) {
      violation += 0.01 + static_cast<double>(clipped[j]) /
                              static_cast<double>(std::max<std::uint64_t>(1, samples));
    }
    if (!std::isfinite(max_abs_error_rad[j]) ||
        max_abs_error_rad[j] > constraints.diverged_error_rad) {
      violation += 10.0;
    }
  }
  return violation;
}

/// The hydraulic scenario: the bus-less loop, the law built as on the torque plant.
RunSummary run_hydraulic(const LawSpace& law, const std::vector<double>& x, double gain_scale,
                         std::uint32_t cycles, const Constraints& constraints) {
  HydraulicLoopOptions options;
  options.case_number = 2;
  options.controller = law.name;
  options.cycles = std::max<std::uint32_t>(cycles, 2);
  options.law_factory = [&law, &x, gain_scale](const ArmParameters& arm) {
    if (law.build) {
      return law.build(x, gain_scale);
    }
    // computed-torque: the exact rigid-body and soil model of the arm, as in the lockstep.
    SoilParameters soil;  // as HydraulicLoop's plant: the default soil, on
    soil.enabled = true;
    const ArmModel model(arm);
    const SoilModel soil_model(soil, model);
    return std::unique_ptr<exc::fw::ControlLaw>(
        std::make_unique<ComputedTorqueLaw>(model, soil_model, ComputedTorqueConfig{}));
  };
  RunSummary summary;
  if (!validate(options).empty()) {
    summary.violation = 1.0e3;
    return summary;
  }
  HydraulicLoopResult result;
  {
    HydraulicLoop loop(options);
    result = loop.run();
  }
  const LoopMetrics& m = result.metrics;
  summary.completed = result.completed && m.samples > 0;
  summary.final_state = summary.completed ? "run" : "diverged";
  if (!summary.completed) {
    summary.faults.emplace_back("error_above_1_rad_or_plant_failure");
  }
  summary.run_cycles = static_cast<std::uint64_t>(std::llround(result.end_time_s / 1.0e-3));
  summary.violation =
      violation_of(summary, m.max_abs_error_rad, m.window_peak_demand_Nm, m.chatter_rms_Nm,
                   m.window_clipped_cycles, m.samples, constraints);
  summary.rms_error_rad = m.rms_error_rad;
  summary.tip_max_error_m = m.tip_max_error_m;
  summary.tip_rms_error_m = m.tip_rms_error_m;
  return summary;
}

}  // namespace

RunSummary run_scenario(const LawSpace& law, const std::vector<double>& x, double gain_scale,
                        const Scenario& scenario, std::uint32_t cycles,
                        const Constraints& constraints, const std::string& series_csv) {
  if (scenario.hydraulic) {
    return run_hydraulic(law, x, gain_scale, cycles, constraints);
  }
  LockstepOptions options;
  options.case_number = 2;  // the label; the parameters below replace the case's
  options.controller = law.name;
  options.cycles = cycles;
  options.parameters = scenario.parameters;
  options.soil_scale = scenario.soil_scale;
  options.encoder_noise_rad = scenario.encoder_noise_rad;
  options.noise_seed = 17;
  options.record_every = series_csv.empty() ? 0 : 10;
  options.record_adapted = !series_csv.empty();
  if (law.build) {
    options.law_factory = [&law, &x, gain_scale](const ArmParameters&, const SoilParameters&) {
      return law.build(x, gain_scale);
    };
  }
  RunSummary summary;
  if (!validate(options).empty()) {
    summary.violation = 1.0e3;
    return summary;
  }
  LockstepResult result;
  {
    LockstepSimulation simulation(options);
    result = simulation.run();
  }
  const RunMetrics& m = result.metrics;
  summary.completed = result.reached_run && result.final_state == exc::fw::SupervisorState::Run &&
                      result.latched_faults == 0 && m.samples > 0;
  summary.final_state = std::string(exc::fw::to_string(result.final_state));
  for (std::size_t f = 0; f < exc::fw::kFaultCount; ++f) {
    const auto fault = static_cast<exc::fw::Fault>(f);
    if (exc::fw::has_fault(result.latched_faults, fault)) {
      summary.faults.emplace_back(exc::fw::to_string(fault));
    }
  }
  summary.run_cycles = result.run_cycles;
  const double violation =
      violation_of(summary, m.max_abs_error_rad, m.window_peak_torque_Nm, m.chatter_rms_Nm,
                   m.window_clipped_cycles, m.samples, constraints);
  summary.rms_error_rad = m.rms_error_rad;
  summary.tip_max_error_m = m.tip_max_error_m;
  summary.tip_rms_error_m = m.tip_rms_error_m;
  summary.violation = violation;
  if (!series_csv.empty()) {
    std::ostringstream csv;
    csv << "t_s,e0_rad,e1_rad,e2_rad,tau0_Nm,tau1_Nm,tau2_Nm,soil_fx_N,soil_fy_N";
    const std::size_t adapted = result.series.empty() ? 0 : result.series.front().adapted.size();
    for (std::size_t k = 0; k < adapted; ++k) {
      csv << ",adapted" << k;
    }
    csv << '\n';
    char buffer[64];
    const auto put = [&](double v) {
      (void)std::snprintf(buffer, sizeof buffer, ",%.9g", v);
      csv << buffer;
    };
    for (const SeriesRow& row : result.series) {
      (void)std::snprintf(buffer, sizeof buffer, "%.4f", row.t_s);
      csv << buffer;
      for (const double v : row.error_rad) {
        put(v);
      }
      for (const double v : row.torque_Nm) {
        put(v);
      }
      for (const double v : row.soil_force_N) {
        put(v);
      }
      for (const double v : row.adapted) {
        put(v);
      }
      csv << '\n';
    }
    (void)write_text(series_csv, csv.str());
  }
  return summary;
}

std::string validate(const Campaign& campaign) {
  for (const std::string& name : campaign.laws) {
    const LawSpace* law = find_law(name);
    if (law == nullptr || law->dimensions.empty()) {
      return "laws: \"" + name + "\" is not a tunable law (pd, pid, adaptive, slotine-li)";
    }
  }
  for (const std::string& name : campaign.reference) {
    if (find_law(name) == nullptr) {
      return "reference: \"" + name + "\" is not a law the tuner knows";
    }
  }
  for (const auto* list : {&campaign.training, &campaign.held_out}) {
    for (const std::string& name : *list) {
      if (find_scenario(name) == nullptr) {
        return std::string(list == &campaign.training ? "training" : "held_out") + ": \"" + name +
               "\" is not a scenario";
      }
    }
  }
  if (campaign.training.empty()) {
    return "training: at least one scenario";
  }
  if (campaign.evaluations < 1 || campaign.offspring < 1) {
    return "evaluations, offspring: at least 1";
  }
  return {};
}

TaskResult run_task(const Campaign& campaign, const std::string& law_name, unsigned threads) {
  const LawSpace& law = *find_law(law_name);
  const Constraints& c = campaign.constraints;
  TaskResult result;
  result.law = law.name;
  std::uint64_t rng = seed_for(campaign.seed, law.name);
  const std::vector<double> margins{c.margin_high, c.margin_low};

  // The start, verified with its margins (counts as one candidate).
  std::vector<double> parent = law.start;
  double parent_cost = 0.0;
  {
    const auto runs =
        evaluate(campaign, law, {parent}, {1.0, c.margin_high, c.margin_low}, threads, result.runs);
    double violation = 0.0;
    for (const auto& at_scale : runs[0]) {
      violation += total_violation(at_scale);
    }
    result.feasible = violation == 0.0;
    parent_cost = result.feasible ? worst_error(runs[0][0]) : kInfeasible + violation;
    result.evaluations = 1;
  }
  double sigma = campaign.initial_step;
  const std::size_t n = parent.size();
  while (result.evaluations < campaign.evaluations) {
    const std::uint32_t lambda =
        std::min(campaign.offspring, campaign.evaluations - result.evaluations);
    std::vector<std::vector<double>> children(lambda, std::vector<double>(n));
    for (auto& child : children) {
      for (std::size_t d = 0; d < n; ++d) {
        child[d] =
            std::clamp(parent[d] + sigma * normal(rng), law.start[d] - 3.0, law.start[d] + 3.0);
      }
    }
    result.evaluations += lambda;
    const auto nominal = evaluate(campaign, law, children, {1.0}, threads, result.runs);
    std::vector<double> cost(lambda);
    for (std::size_t i = 0; i < lambda; ++i) {
      const double violation = total_violation(nominal[i][0]);
      cost[i] = violation == 0.0 ? worst_error(nominal[i][0]) : kInfeasible + violation;
    }
    std::vector<std::size_t> order(lambda);
    std::iota(order.begin(), order.end(), 0);
    std::stable_sort(order.begin(), order.end(),
                     [&](std::size_t a, std::size_t b) { return cost[a] < cost[b]; });
    bool accepted = false;
    for (const std::size_t i : order) {
      if (!(cost[i] < parent_cost)) {
        break;
      }
      if (cost[i] >= kInfeasible) {  // still infeasible, but less so: move towards feasibility
        parent = children[i];
        parent_cost = cost[i];
        accepted = true;
        break;
      }
      const auto margin_runs =
          evaluate(campaign, law, {children[i]}, margins, threads, result.runs);
      if (total_violation(margin_runs[0][0]) == 0.0 && total_violation(margin_runs[0][1]) == 0.0) {
        parent = children[i];
        parent_cost = cost[i];
        result.feasible = true;
        accepted = true;
        break;
      }
    }
    sigma = accepted ? std::min(sigma * 1.2, 1.5) : std::max(sigma * 0.85, 0.02);
    result.best_per_step.push_back(parent_cost);
  }
  result.x = parent;
  result.cost_rad = result.feasible ? parent_cost : std::numeric_limits<double>::infinity();
  return result;
}

std::string to_json(const TaskResult& result) {
  Json j;
  j["law"] = result.law;
  j["x"] = result.x;
  std::vector<double> gains;
  for (const double v : result.x) {
    gains.push_back(std::exp(v));
  }
  if (const LawSpace* law = find_law(result.law); law != nullptr) {
    Json named = Json::object();
    for (std::size_t i = 0; i < gains.size() && i < law->dimensions.size(); ++i) {
      named[law->dimensions[i]] = gains[i];
    }
    j["gains"] = named;
  }
  j["feasible"] = result.feasible;
  j["cost_rad"] = result.feasible ? Json(result.cost_rad) : Json(nullptr);
  j["evaluations"] = result.evaluations;
  j["runs"] = result.runs;
  j["best_per_step"] = result.best_per_step;
  return j.dump(2) + "\n";
}

std::optional<TaskResult> task_from_json(const std::string& text) {
  const Json j = Json::parse(text, nullptr, false);
  if (j.is_discarded() || !j.contains("law") || !j.contains("x")) {
    return std::nullopt;
  }
  TaskResult r;
  r.law = j["law"].get<std::string>();
  r.x = j["x"].get<std::vector<double>>();
  r.feasible = j.value("feasible", false);
  r.cost_rad = j["cost_rad"].is_number() ? j["cost_rad"].get<double>()
                                         : std::numeric_limits<double>::infinity();
  r.evaluations = j.value("evaluations", 0U);
  r.runs = j.value("runs", std::uint64_t{0});
  r.best_per_step = j.value("best_per_step", std::vector<double>{});
  return r;
}

std::string run_jobs(const Campaign& campaign, unsigned job, unsigned jobs,
                     const std::string& out_dir, unsigned threads) {
  for (std::size_t i = 0; i < campaign.laws.size(); ++i) {
    if (i % jobs != job) {
      continue;
    }
    const TaskResult result = run_task(campaign, campaign.laws[i], threads);
    const std::string path = out_dir + "/task-" + result.law + ".json";
    if (!write_text(path, to_json(result))) {
      return "out: cannot write " + path;
    }
    (void)std::fprintf(stderr, "excavator-tune: %s: cost %.6g rad, %s, %u candidates, %llu runs\n",
                       result.law.c_str(), result.cost_rad,
                       result.feasible ? "feasible" : "NOT feasible", result.evaluations,
                       static_cast<unsigned long long>(result.runs));
  }
  return {};
}

std::string merge(const Campaign& campaign, const std::string& dir, unsigned threads) {
  struct Entry {
    const LawSpace* law;
    std::vector<double> x;
    std::optional<TaskResult> task;
  };
  std::vector<Entry> entries;
  for (const std::string& name : campaign.laws) {
    std::string path = dir;
    path += "/task-";
    path += name;
    path += ".json";
    const std::optional<std::string> text = read_text(path);
    if (!text) {
      std::string message = "merge: missing ";
      message += path;
      message += " (run every job first)";
      return message;
    }
    std::optional<TaskResult> task = task_from_json(*text);
    if (!task || task->law != name || task->x.size() != find_law(name)->dimensions.size()) {
      std::string message = "merge: ";
      message += path;
      message += " is not a task file of law ";
      message += name;
      return message;
    }
    entries.push_back({find_law(name), task->x, task});
  }
  for (const std::string& name : campaign.reference) {
    entries.push_back({find_law(name), {}, std::nullopt});
  }
  std::vector<std::string> all_scenarios = campaign.training;
  all_scenarios.insert(all_scenarios.end(), campaign.held_out.begin(), campaign.held_out.end());
  const std::size_t per_law = all_scenarios.size();
  std::vector<RunSummary> runs(entries.size() * per_law);
  parallel_for(runs.size(), threads, [&](std::size_t i) {
    const Entry& e = entries[i / per_law];
    const std::string& s = all_scenarios[i % per_law];
    std::string csv;
    if (s == "payload-2" || s == "beyond-case-3" || s == "soil-1.5") {
      csv = dir + "/series-" + s + "-" + e.law->name + ".csv";
    }
    runs[i] = run_scenario(*e.law, e.x, 1.0, *find_scenario(s), campaign.cycles,
                           campaign.constraints, csv);
  });

  Json out;
  out["seed"] = campaign.seed;
  out["evaluations_per_law"] = campaign.evaluations;
  out["offspring"] = campaign.offspring;
  out["cycles"] = campaign.cycles;
  out["training"] = campaign.training;
  out["held_out"] = campaign.held_out;
  Json laws = Json::array();
  for (std::size_t l = 0; l < entries.size(); ++l) {
    Json j;
    j["name"] = entries[l].law->name;
    j["label"] = entries[l].law->label;
    if (entries[l].task) {
      j["tuned"] = Json::parse(to_json(*entries[l].task));
    }
    Json per = Json::object();
    for (std::size_t s = 0; s < per_law; ++s) {
      per[all_scenarios[s]] = summary_json(runs[l * per_law + s]);
    }
    j["scenarios"] = per;
    laws.push_back(j);
  }
  out["laws"] = laws;
  Json truth = Json::object();
  for (const std::string& s : all_scenarios) {
    truth[s] = true_base_parameters(find_scenario(s)->parameters);
  }
  out["true_base_parameters"] = truth;
  if (!write_text(dir + "/results.json", out.dump(2) + "\n")) {
    return "merge: cannot write " + dir + "/results.json";
  }

  // results.md: one table per held-out scenario, then the worst cases and the ratios.
  std::ostringstream md;
  md << "Constraints: no clipping after the first cycle, window peak |tau| <= "
     << format("%.2f", campaign.constraints.peak_torque_fraction)
     << " of the limit, chatter RMS <= " << format("%.2f", campaign.constraints.chatter_fraction)
     << " of the limit, each also with the loop gains x"
     << format("%.2f", campaign.constraints.margin_high) << " and x"
     << format("%.2f", campaign.constraints.margin_low) << " (training scenarios). "
     << campaign.evaluations << " candidates per tuned law, seed " << campaign.seed << ".\n\n";
  const auto table_row = [&](std::size_t l, const RunSummary& r) {
    md << "| " << entries[l].law->name << " (" << entries[l].law->label << ") ";
    if (!r.completed) {
      std::string faults;
      for (const std::string& f : r.faults) {
        faults += (faults.empty() ? "" : ", ") + f;
      }
      md << "| did not complete: " << r.final_state << " (" << faults << ") after "
         << format("%.3f", 1e-3 * static_cast<double>(r.run_cycles))
         << " s in RUN | | | | | | | **no** |\n";
      return;
    }
    for (std::size_t j = 0; j < 3; ++j) {
      md << "| " << format("%.2f", 1e3 * r.max_abs_error_rad[j]) << " / "
         << format("%.2f", 1e3 * r.rms_error_rad[j]) << " ";
    }
    md << "| " << format("%.1f", 1e2 * r.tip_max_error_m) << " | "
       << format("%.2f", std::max({r.peak_torque_fraction[0], r.peak_torque_fraction[1],
                                   r.peak_torque_fraction[2]}))
       << " | "
       << format("%.3f",
                 std::max({r.chatter_fraction[0], r.chatter_fraction[1], r.chatter_fraction[2]}))
       << " | " << (r.clipped_cycles[0] + r.clipped_cycles[1] + r.clipped_cycles[2]) << " | "
       << (r.violation == 0.0 ? "yes" : "**no**") << " |\n";
  };
  for (std::size_t s = campaign.training.size(); s < per_law; ++s) {
    const Scenario& sc = *find_scenario(all_scenarios[s]);
    md << "#### " << sc.name << ": " << sc.description << "\n\n"
       << "| law | boom max/RMS [mrad] | stick max/RMS [mrad] | bucket max/RMS [mrad] | tip max "
          "[cm] | peak/limit | chatter/limit | clipped cycles | constraints met |\n"
       << "|---|---|---|---|---|---|---|---|---|\n";
    for (std::size_t l = 0; l < entries.size(); ++l) {
      table_row(l, runs[l * per_law + s]);
    }
    md << "\n";
  }
  // Worst case per joint over the torque-plant held-out scenarios that every law completed (a
  // run that stopped has no window metrics to compare); the others are named. A hydraulic
  // scenario is reported on its own: the gains are tuned on the torque plant.
  std::vector<std::size_t> common;
  std::string excluded;
  for (std::size_t s = campaign.training.size(); s < per_law; ++s) {
    if (const Scenario* scenario = find_scenario(all_scenarios[s]);
        scenario != nullptr && scenario->hydraulic) {
      excluded += (excluded.empty() ? "" : "; ") + all_scenarios[s] +
                  " (the hydraulic plant: reported above, not compared here)";
      continue;
    }
    bool all = true;
    std::string stopped;
    for (std::size_t l = 0; l < entries.size(); ++l) {
      if (!runs[l * per_law + s].completed) {
        all = false;
        stopped += (stopped.empty() ? "" : ", ") + entries[l].law->name;
      }
    }
    if (all) {
      common.push_back(s);
    } else {
      excluded += (excluded.empty() ? "" : "; ") + all_scenarios[s] + " (" + stopped + " stopped)";
    }
  }
  std::vector<std::array<double, 4>> worst(entries.size());  // joints, tip
  for (std::size_t l = 0; l < entries.size(); ++l) {
    worst[l].fill(0.0);
    for (const std::size_t s : common) {
      const RunSummary& r = runs[l * per_law + s];
      for (std::size_t j = 0; j < 3; ++j) {
        worst[l][j] = std::max(worst[l][j], r.max_abs_error_rad[j]);
      }
      worst[l][3] = std::max(worst[l][3], r.tip_max_error_m);
    }
  }
  md << "#### Worst case over the held-out scenarios every law completed\n\n"
     << "Left out: " << (excluded.empty() ? std::string("none") : excluded) << ".\n\n"
     << "| law | boom max [mrad] | stick max [mrad] | bucket max [mrad] | tip max [cm] |\n"
     << "|---|---|---|---|---|\n";
  for (std::size_t l = 0; l < entries.size(); ++l) {
    md << "| " << entries[l].law->name << " | " << format("%.2f", 1e3 * worst[l][0]) << " | "
       << format("%.2f", 1e3 * worst[l][1]) << " | " << format("%.2f", 1e3 * worst[l][2]) << " | "
       << format("%.1f", 1e2 * worst[l][3]) << " |\n";
  }
  md << "\n";
  const auto index_of = [&](std::string_view name) -> std::optional<std::size_t> {
    for (std::size_t l = 0; l < entries.size(); ++l) {
      if (entries[l].law->name == name) {
        return l;
      }
    }
    return std::nullopt;
  };
  for (const char* baseline : {"pd", "pid"}) {
    const std::optional<std::size_t> b = index_of(baseline);
    if (!b) {
      continue;
    }
    md << "#### Worst-case max|e| as a ratio to the tuned " << baseline
       << " (< 1: better than it)\n\n"
       << "| law | boom | stick | bucket | tip |\n|---|---|---|---|---|\n";
    for (std::size_t l = 0; l < entries.size(); ++l) {
      md << "| " << entries[l].law->name;
      for (std::size_t j = 0; j < 4; ++j) {
        md << " | " << format("%.2f", worst[l][j] / worst[*b][j]);
      }
      md << " |\n";
    }
    md << "\n";
  }
  if (const auto sl = index_of("slotine-li"); sl) {
    const auto pid = index_of("pid");
    const auto ct = index_of("computed-torque");
    md << "#### slotine-li against the issue's targets (the worst case above, per joint)\n\n"
       << "| joint | slotine-li [mrad] | 1/3 of tuned PID [mrad] | met | 3x computed torque "
          "[mrad] | met |\n|---|---|---|---|---|---|\n";
    const char* joints[] = {"boom", "stick", "bucket"};
    for (std::size_t j = 0; j < 3; ++j) {
      md << "| " << joints[j] << " | " << format("%.2f", 1e3 * worst[*sl][j]);
      if (pid) {
        const double target = worst[*pid][j] / 3.0;
        md << " | " << format("%.2f", 1e3 * target) << " | "
           << (worst[*sl][j] <= target ? "yes" : "**no**");
      } else {
        md << " | - | -";
      }
      if (ct) {
        const double target = 3.0 * worst[*ct][j];
        md << " | " << format("%.2f", 1e3 * target) << " | "
           << (worst[*sl][j] <= target ? "yes" : "**no**");
      } else {
        md << " | - | -";
      }
      md << " |\n";
    }
    md << "\n";
  }
  md << "#### Tuned gains\n\n";
  for (const Entry& e : entries) {
    if (!e.task) {
      continue;
    }
    md << "- " << e.law->name << (e.task->feasible ? "" : " (**no feasible candidate found**)")
       << ": ";
    for (std::size_t i = 0; i < e.x.size(); ++i) {
      md << (i == 0 ? "" : ", ") << e.law->dimensions[i] << " = "
         << format("%.4g", std::exp(e.x[i]));
    }
    md << "; training cost " << format("%.2f", 1e3 * e.task->cost_rad) << " mrad, " << e.task->runs
       << " runs\n";
  }
  if (!write_text(dir + "/results.md", md.str())) {
    return "merge: cannot write " + dir + "/results.md";
  }
  return {};
}

}  // namespace exc::sim::tune
