// excavator-tune's tuner (sim/tune): a smoke campaign through the lockstep, and its determinism:
// the same campaign and seed give the same task files bit for bit whether one job on two threads
// or two jobs on one thread each ran it. Tiny budgets: the full campaigns are commands in
// docs/results.md, "Fair comparison".
#include <unistd.h>

#include <filesystem>
#include <fstream>
#include <sstream>
#include <string>

#include <gtest/gtest.h>

#include "exc/sim/hydraulic_loop.hpp"
#include "exc/sim/tune.hpp"

namespace {

namespace fs = std::filesystem;
using exc::sim::tune::Campaign;

std::string read_file(const fs::path& path) {
  std::ifstream file(path, std::ios::binary);
  std::ostringstream text;
  text << file.rdbuf();
  return text.str();
}

fs::path fresh_directory(const std::string& name) {
  fs::path dir =
      fs::temp_directory_path() / ("exc-tune-" + name + "-" + std::to_string(::getpid()));
  fs::remove_all(dir);
  fs::create_directories(dir);
  return dir;
}

Campaign tiny_campaign() {
  Campaign c;
  c.seed = 7;
  c.laws = {"pd"};
  c.training = {"train-payload-0.5"};
  c.held_out = {"payload-1"};
  c.evaluations = 3;  // the start and one generation of two
  c.offspring = 2;
  return c;
}

TEST(TuneTest, RefusesUnknownNames) {
  Campaign c = tiny_campaign();
  EXPECT_EQ(exc::sim::tune::validate(c), "");
  c.laws = {"computed-torque"};  // a fixed law has nothing to tune
  EXPECT_NE(exc::sim::tune::validate(c).find("laws"), std::string::npos);
  c = tiny_campaign();
  c.held_out = {"payload-3"};
  EXPECT_NE(exc::sim::tune::validate(c).find("held_out"), std::string::npos);
  c = tiny_campaign();
  c.training.clear();
  EXPECT_NE(exc::sim::tune::validate(c).find("training"), std::string::npos);
}

TEST(TuneTest, TrueBaseParametersGrowWithThePayload) {
  const auto* empty = exc::sim::tune::find_scenario("payload-0");
  const auto* full = exc::sim::tune::find_scenario("payload-2");
  ASSERT_NE(empty, nullptr);
  ASSERT_NE(full, nullptr);
  const std::vector<double> p0 = exc::sim::tune::true_base_parameters(empty->parameters);
  const std::vector<double> p2 = exc::sim::tune::true_base_parameters(full->parameters);
  ASSERT_EQ(p0.size(), 12U);
  // 1000 kg at 0.9 m from the bucket pin on the bucket line: J_bucket + 810 kg m^2,
  // m_bucket_c + 900 kg m, across-moment unchanged.
  EXPECT_NEAR(p2[2] - p0[2], 1000.0 * 0.9 * 0.9, 1e-6);
  EXPECT_NEAR(p2[7] - p0[7], 1000.0 * 0.9, 1e-6);
  EXPECT_NEAR(p2[8], p0[8], 1e-9);
}

// The smoke campaign: tune pd on one training scenario, merge, report on one held-out scenario
// with the exact-model reference. The start (the shipped gains) must meet the constraints with
// its margins, the tuner must never return worse than its start, and the merge's files must be
// there with the laws' tables.
TEST(TuneTest, SmokeCampaignTunesAndMerges) {
  Campaign c = tiny_campaign();
  c.reference = {"computed-torque"};
  const fs::path dir = fresh_directory("smoke");
  ASSERT_EQ(exc::sim::tune::run_jobs(c, 0, 1, dir.string(), 2), "");
  const std::optional<exc::sim::tune::TaskResult> task =
      exc::sim::tune::task_from_json(read_file(dir / "task-pd.json"));
  ASSERT_TRUE(task.has_value());
  EXPECT_TRUE(task->feasible);
  EXPECT_EQ(task->evaluations, 3U);
  ASSERT_EQ(task->best_per_step.size(), 1U);
  EXPECT_LE(task->best_per_step[0], 0.5);  // a feasible cost [rad], not the penalty
  // Never worse than the start: evaluate both on the training scenario.
  const auto* law = exc::sim::tune::find_law("pd");
  const auto* training = exc::sim::tune::find_scenario("train-payload-0.5");
  const auto start =
      exc::sim::tune::run_scenario(*law, law->start, 1.0, *training, c.cycles, c.constraints);
  const auto tuned =
      exc::sim::tune::run_scenario(*law, task->x, 1.0, *training, c.cycles, c.constraints);
  const auto worst = [](const exc::sim::tune::RunSummary& r) {
    return std::max({r.max_abs_error_rad[0], r.max_abs_error_rad[1], r.max_abs_error_rad[2]});
  };
  EXPECT_EQ(start.violation, 0.0);
  EXPECT_EQ(tuned.violation, 0.0);
  EXPECT_LE(worst(tuned), worst(start));
  EXPECT_DOUBLE_EQ(worst(tuned), task->cost_rad);  // the file's cost is that run's

  ASSERT_EQ(exc::sim::tune::merge(c, dir.string(), 2), "");
  const std::string md = read_file(dir / "results.md");
  EXPECT_NE(md.find("#### payload-1"), std::string::npos);
  EXPECT_NE(md.find("| pd (PD, tuned)"), std::string::npos);
  EXPECT_NE(md.find("| computed-torque (reference, needs the true model)"), std::string::npos);
  EXPECT_NE(read_file(dir / "results.json").find("\"true_base_parameters\""), std::string::npos);
  // A missing task file is an error naming it, not a silent partial merge.
  fs::remove(dir / "task-pd.json");
  EXPECT_NE(exc::sim::tune::merge(c, dir.string(), 2).find("task-pd.json"), std::string::npos);
  fs::remove_all(dir);
}

// 1 job on 2 threads against 2 jobs on 1 thread each: the same task files, byte for byte; the
// merges of both the same results.json.
TEST(TuneTest, OneOrTwoJobsGiveTheSameBytes) {
  Campaign c = tiny_campaign();
  c.laws = {"pd", "pid"};
  c.evaluations = 2;
  c.offspring = 1;
  const fs::path one = fresh_directory("one");
  const fs::path two = fresh_directory("two");
  ASSERT_EQ(exc::sim::tune::run_jobs(c, 0, 1, one.string(), 2), "");
  ASSERT_EQ(exc::sim::tune::run_jobs(c, 0, 2, two.string(), 1), "");
  EXPECT_TRUE(fs::exists(two / "task-pd.json"));
  EXPECT_FALSE(fs::exists(two / "task-pid.json"));  // job 1's share
  ASSERT_EQ(exc::sim::tune::run_jobs(c, 1, 2, two.string(), 1), "");
  for (const char* name : {"task-pd.json", "task-pid.json"}) {
    const std::string a = read_file(one / name);
    EXPECT_FALSE(a.empty()) << name;
    EXPECT_EQ(a, read_file(two / name)) << name;
  }
  ASSERT_EQ(exc::sim::tune::merge(c, one.string(), 2), "");
  ASSERT_EQ(exc::sim::tune::merge(c, two.string(), 1), "");
  EXPECT_EQ(read_file(one / "results.json"), read_file(two / "results.json"));
  EXPECT_EQ(read_file(one / "results.md"), read_file(two / "results.md"));
  fs::remove_all(one);
  fs::remove_all(two);
}

}  // namespace

// The held-out "hydraulic" scenario runs the candidate on the hydraulic plant (HydraulicLoop):
// the same errors as that loop run directly with the same law, and the demand metrics the
// constraints use (peak, chatter, clipped cycles) filled from it, not left at zero.
TEST(TuneTest, HydraulicScenarioRunsTheLawOnTheHydraulicPlant) {
  const auto* law = exc::sim::tune::find_law("pd");
  const auto* scenario = exc::sim::tune::find_scenario("hydraulic");
  ASSERT_NE(law, nullptr);
  ASSERT_NE(scenario, nullptr);
  ASSERT_TRUE(scenario->hydraulic);
  const exc::sim::tune::Constraints constraints;
  const auto summary =
      exc::sim::tune::run_scenario(*law, law->start, 1.0, *scenario, 2, constraints);
  exc::sim::HydraulicLoopOptions options;
  options.case_number = 2;
  options.controller = "pd";
  options.law_factory = [law](const exc::sim::ArmParameters&) {
    return law->build(law->start, 1.0);
  };
  exc::sim::HydraulicLoop loop(options);
  const exc::sim::HydraulicLoopResult direct = loop.run();
  ASSERT_TRUE(direct.completed);
  EXPECT_TRUE(summary.completed);
  for (std::size_t j = 0; j < 3; ++j) {
    EXPECT_EQ(summary.max_abs_error_rad[j], direct.metrics.max_abs_error_rad[j]) << j;
    EXPECT_GT(summary.chatter_fraction[j], 0.0) << j;
    EXPECT_GT(summary.peak_torque_fraction[j], 0.0) << j;
    EXPECT_LE(summary.peak_torque_fraction[j], 1.0 + 1e-12) << j;
  }
  EXPECT_EQ(summary.tip_rms_error_m, direct.metrics.tip_rms_error_m);
  // The start gains, made for a torque source, do not carry over (docs/hydraulics.md, section
  // 10): the bucket's demand clips, so the run breaks the constraints.
  EXPECT_GT(summary.clipped_cycles[2], 0U);
  EXPECT_GT(summary.violation, 0.0);
}
