// The firmware configuration file: the shipped examples reproduce the named configurations exactly,
// an empty file gives the defaults, every value's range is enforced with a message naming the
// field, unknown keys and wrong types are refused, flags override the file.
#include <gtest/gtest.h>

#include <cmath>
#include <cstdio>
#include <cstring>
#include <string>

#include "exc/fw/config.hpp"
#include "exc/fw/pd.hpp"
#include "exc/fw/robust_adaptive.hpp"

namespace exc::fw {
namespace {

const std::string kExamples = EXC_CONFIG_EXAMPLES_DIR;

void expect_same(const RobustAdaptiveConfig& actual, const RobustAdaptiveConfig& expected) {
  EXPECT_STREQ(actual.name, expected.name);
  EXPECT_EQ(actual.gain_K, expected.gain_K);
  EXPECT_EQ(actual.upsilon_1_s, expected.upsilon_1_s);
  EXPECT_EQ(actual.eta, expected.eta);
  EXPECT_EQ(actual.eta_leak_1_s, expected.eta_leak_1_s);
  EXPECT_EQ(actual.epsilon, expected.epsilon);
  EXPECT_EQ(actual.rho_initial, expected.rho_initial);
  EXPECT_EQ(actual.rho_max, expected.rho_max);
  EXPECT_EQ(actual.inertia_scale_kg_m2, expected.inertia_scale_kg_m2);
  EXPECT_EQ(actual.max_robust_gain_1_s, expected.max_robust_gain_1_s);
  EXPECT_EQ(actual.torque_limit_Nm, expected.torque_limit_Nm);
  EXPECT_EQ(actual.freeze_adaptation_when_saturated, expected.freeze_adaptation_when_saturated);
}

void expect_same(const SupervisorConfig& a, const SupervisorConfig& b) {
  EXPECT_EQ(a.encoder_missing_cycles_max, b.encoder_missing_cycles_max);
  EXPECT_EQ(a.encoder_stale_count_max, b.encoder_stale_count_max);
  EXPECT_EQ(a.heartbeat_period_ns, b.heartbeat_period_ns);
  EXPECT_EQ(a.heartbeat_lost_periods, b.heartbeat_lost_periods);
  EXPECT_EQ(a.joint_min_rad, b.joint_min_rad);
  EXPECT_EQ(a.joint_max_rad, b.joint_max_rad);
  EXPECT_EQ(a.joint_limit_margin_rad, b.joint_limit_margin_rad);
  EXPECT_EQ(a.tracking_error_max_rad, b.tracking_error_max_rad);
  EXPECT_EQ(a.saturation_cycles_max, b.saturation_cycles_max);
  EXPECT_EQ(a.overruns_in_window_max, b.overruns_in_window_max);
  EXPECT_EQ(a.overrun_window_cycles, b.overrun_window_cycles);
  EXPECT_EQ(a.data_valid_cycles, b.data_valid_cycles);
}

void expect_same(const DiggingCycleConfig& a, const DiggingCycleConfig& b) {
  EXPECT_EQ(a.cycle_time_s, b.cycle_time_s);
  EXPECT_EQ(a.digging_time_s, b.digging_time_s);
  EXPECT_EQ(a.cycle_count, b.cycle_count);
  EXPECT_EQ(a.lead_in_speed_fraction, b.lead_in_speed_fraction);
  EXPECT_EQ(a.lead_in_min_time_s, b.lead_in_min_time_s);
  for (std::size_t k = 0; k < kCyclePhaseCount; ++k) {
    EXPECT_EQ(a.waypoints_rad[k], b.waypoints_rad[k]) << "waypoint " << k;
  }
  EXPECT_EQ(a.digging_split, b.digging_split);
  EXPECT_EQ(a.other_split, b.other_split);
}

void expect_same(const FirmwareConfig& a, const FirmwareConfig& b) {
  EXPECT_EQ(a.bus, b.bus);
  EXPECT_EQ(a.rate_hz, b.rate_hz);
  EXPECT_EQ(a.encoder_deadline_fraction, b.encoder_deadline_fraction);
  EXPECT_EQ(a.heartbeat_period_ns, b.heartbeat_period_ns);
  EXPECT_EQ(a.controller, b.controller);
  expect_same(a.adaptive, b.adaptive);
  EXPECT_EQ(a.pd.gain_K, b.pd.gain_K);
  EXPECT_EQ(a.pd.upsilon_1_s, b.pd.upsilon_1_s);
  EXPECT_EQ(a.pd.torque_limit_Nm, b.pd.torque_limit_Nm);
  EXPECT_EQ(a.torque_limit_Nm, b.torque_limit_Nm);
  EXPECT_EQ(a.estimator.bandwidth_rad_s, b.estimator.bandwidth_rad_s);
  expect_same(a.trajectory, b.trajectory);
  expect_same(a.supervisor, b.supervisor);
  EXPECT_EQ(a.nodes.controller, b.nodes.controller);
  EXPECT_EQ(a.nodes.encoders, b.nodes.encoders);
  EXPECT_EQ(a.nodes.valves, b.nodes.valves);
}

bool contains(const std::string& text, const std::string& part) {
  return text.find(part) != std::string::npos;
}

// ---- Shipped files and defaults

TEST(FirmwareConfig, EmptyTextGivesTheDefaults) {
  const FirmwareConfigResult result = parse_firmware_config("");
  ASSERT_TRUE(result.ok()) << result.error;
  expect_same(result.config, FirmwareConfig{});
  EXPECT_EQ(result.config.controller, "adaptive-paper");
  expect_same(result.config.adaptive, RobustAdaptiveConfig::paper());
  expect_same(result.config.supervisor, SupervisorConfig{});
  expect_same(result.config.trajectory, DiggingCycleConfig{});
  EXPECT_EQ(result.config.estimator.bandwidth_rad_s, EstimatorConfig{}.bandwidth_rad_s);
  EXPECT_EQ(result.config.period_ns(), 1'000'000);
  EXPECT_EQ(result.config.encoder_deadline_offset_ns(), 500'000);
}

TEST(FirmwareConfig, NonAsciiTextIsRefusedWithItsPosition) {
  // The fuzzer's reproducer for toml++ 3.3.0's unreachable() (tests/fuzz/known/): refused before
  // toml++ sees it.
  const FirmwareConfigResult result =
      parse_firmware_config("rate_hz = 1000\n# \xcc\xaa\n", {}, "f.toml");
  ASSERT_FALSE(result.ok());
  EXPECT_NE(result.error.find("f.toml:2:3: non-ASCII byte 0xCC"), std::string::npos)
      << result.error;
}

TEST(FirmwareConfig, DefaultsAreValid) {
  EXPECT_EQ(validate(FirmwareConfig{}), "");
}

TEST(FirmwareConfig, PaperTomlIsExactlyThePaperConfiguration) {
  const FirmwareConfigResult result = load_firmware_config(kExamples + "/paper.toml");
  ASSERT_TRUE(result.ok()) << result.error;
  EXPECT_EQ(result.config.controller, "adaptive-paper");
  expect_same(result.config.adaptive, RobustAdaptiveConfig::paper());
  // paper.toml lists every key with its default.
  expect_same(result.config, FirmwareConfig{});
  auto law = make_configured_law(result.config);
  ASSERT_NE(law, nullptr);
  EXPECT_STREQ(law->name(), "adaptive-paper");
}

TEST(FirmwareConfig, TunedTomlIsExactlyTheTunedConfiguration) {
  const FirmwareConfigResult result = load_firmware_config(kExamples + "/tuned.toml");
  ASSERT_TRUE(result.ok()) << result.error;
  EXPECT_EQ(result.config.controller, "adaptive");
  expect_same(result.config.adaptive, RobustAdaptiveConfig::tuned());
  auto law = make_configured_law(result.config);
  ASSERT_NE(law, nullptr);
  EXPECT_STREQ(law->name(), "adaptive");
}

TEST(FirmwareConfig, EachLawTakesItsOwnSectionOverItsNamedDefaults) {
  // Only K of the tuned law changes; the adaptive-paper section is checked but unused.
  const std::string text =
      "[controller]\nlaw = \"adaptive\"\n"
      "[controller.adaptive]\ngain_K = [1.0, 2.0, 3.0]\n"
      "[controller.adaptive-paper]\ngain_K = [9.0, 9.0, 9.0]\n";
  const FirmwareConfigResult result = parse_firmware_config(text);
  ASSERT_TRUE(result.ok()) << result.error;
  RobustAdaptiveConfig expected = RobustAdaptiveConfig::tuned();
  expected.gain_K = Vec3(1.0, 2.0, 3.0);
  expect_same(result.config.adaptive, expected);

  const FirmwareConfigResult pd = parse_firmware_config(
      "[controller]\nlaw = \"pd\"\n[controller.pd]\nupsilon_1_s = [5, 6, 7]\n");
  ASSERT_TRUE(pd.ok()) << pd.error;
  const PdConfig matching = PdConfig::matching(RobustAdaptiveConfig::tuned());
  EXPECT_EQ(pd.config.pd.gain_K, matching.gain_K);
  EXPECT_EQ(pd.config.pd.upsilon_1_s, Vec3(5.0, 6.0, 7.0));
  auto law = make_configured_law(pd.config);
  ASSERT_NE(law, nullptr);
  EXPECT_STREQ(law->name(), "pd");
}

TEST(FirmwareConfig, TorqueLimitsReachTheLaw) {
  const FirmwareConfigResult result =
      parse_firmware_config("[limits]\ntorque_Nm = [1.0e5, 2.0e4, 3.0e3]\n");
  ASSERT_TRUE(result.ok()) << result.error;
  EXPECT_EQ(result.config.adaptive.torque_limit_Nm, Vec3(1.0e5, 2.0e4, 3.0e3));
  EXPECT_EQ(result.config.pd.torque_limit_Nm, Vec3(1.0e5, 2.0e4, 3.0e3));
}

TEST(FirmwareConfig, RoundTripThroughToToml) {
  for (const char* file : {"paper.toml", "tuned.toml"}) {
    const FirmwareConfigResult first = load_firmware_config(kExamples + "/" + file);
    ASSERT_TRUE(first.ok()) << first.error;
    const std::string text = to_toml(first.config);
    const FirmwareConfigResult second = parse_firmware_config(text);
    ASSERT_TRUE(second.ok()) << second.error << "\n" << text;
    expect_same(second.config, first.config);
    EXPECT_EQ(to_toml(second.config), text);
  }
  FirmwareConfig pd;
  pd.controller = "pd";
  pd.bus = "udp:47001:47002";
  const FirmwareConfigResult back = parse_firmware_config(to_toml(pd));
  ASSERT_TRUE(back.ok()) << back.error;
  EXPECT_EQ(back.config.controller, "pd");
  EXPECT_EQ(back.config.bus, "udp:47001:47002");
}

// ---- Literal messages: the dotted path and the allowed range

TEST(FirmwareConfig, MessageNamesTheFieldItsRangeAndWhere) {
  const FirmwareConfigResult result =
      parse_firmware_config("[controller.adaptive]\ngain_K = [1.0, 2.0, -3.0]\n", {}, "ecu.toml");
  ASSERT_FALSE(result.ok());
  EXPECT_EQ(result.error,
            "ecu.toml:2:21: controller.adaptive.gain_K[2] = -3: out of range; allowed "
            "[0, 1000000000] N*m*s/rad");
}

TEST(FirmwareConfig, LiteralMessagesOfSelectedFields) {
  const struct {
    const char* text;
    const char* message;
  } cases[] = {
      {"rate_hz = 0", "rate_hz = 0: out of range; allowed [10, 10000] Hz"},
      {"encoder_deadline_fraction = 0.96",
       "encoder_deadline_fraction = 0.96: out of range; allowed [0.05, 0.95] of the period"},
      {"[supervisor]\nheartbeat_lost_periods = 101",
       "supervisor.heartbeat_lost_periods = 101: out of range; allowed [1, 100] periods"},
      {"[supervisor]\noverrun_window_cycles = 8193",
       "supervisor.overrun_window_cycles = 8193: out of range; allowed [1, 8192] cycles"},
      {"[limits]\ntorque_Nm = [5.0e5, 2.5e5, 8.1e4]",
       "limits.torque_Nm[2] = 81000: out of range; allowed (0, 80000] N*m"},
      {"[trajectory]\nwaypoints_rad = [[0.234, -0.786, -0.898], [0.163, -0.810, -1.103], "
       "[0.270, -1.411, -1.059], [0.229, -1.245, -1.833], [0.500, -3.0, -2.300], "
       "[0.500, -0.750, -1.500], [0.300, -0.900, -1.000]]",
       "trajectory.waypoints_rad[4][1] = -3: out of range; allowed [-2.7, -0.6] rad"},
      {"[nodes]\nencoders = [0x11, 0x14, 0x13]",
       "nodes.encoders[1] = 20: out of range; allowed 18 (0x12); node ids are fixed by the "
       "protocol"},
      {"[controller]\nlaw = \"adaptiv\"",
       "controller.law = \"adaptiv\": not allowed; allowed one of \"adaptive\", "
       "\"adaptive-paper\", \"pd\""},
      {"bus = \"can0\"", "bus = \"can0\": not allowed; allowed \"socketcan:IFNAME\""},
      {"[estimator]\nbandwidth_rad_s = \"fast\"",
       "estimator.bandwidth_rad_s: expected a number, got a string"},
      {"[trajectory]\ncycle_count = 1.5",
       "trajectory.cycle_count: expected an integer, got a float"},
      {"[controller.adaptive-paper]\nmax_robust_gain_1_s = nan",
       "controller.adaptive-paper.max_robust_gain_1_s = nan: out of range; allowed [0, inf] 1/s"},
  };
  for (const auto& c : cases) {
    const FirmwareConfigResult result = parse_firmware_config(c.text);
    EXPECT_FALSE(result.ok()) << c.text;
    EXPECT_TRUE(contains(result.error, c.message)) << c.text << "\n  got: " << result.error;
  }
}

// ---- Table-driven: every value of every field

/// A value inside field's range for `element` (the midpoint, or low + 1 for an infinite bound).
double inside(const ConfigFieldInfo& field, std::size_t element) {
  const double low = field.low_of(element);
  const double high = field.high_of(element);
  if (std::isinf(high)) {
    return low + 1.0;
  }
  if (field.kind == ConfigValueKind::Integer) {
    return std::floor((low + high) / 2.0);
  }
  return (low + high) / 2.0;
}

std::string number(double value, ConfigValueKind kind) {
  if (std::isnan(value)) {
    return "nan";
  }
  if (std::isinf(value)) {
    return value > 0 ? "inf" : "-inf";
  }
  char buffer[64];
  if (kind == ConfigValueKind::Integer) {
    std::snprintf(buffer, sizeof buffer, "%lld", static_cast<long long>(value));
  } else {
    std::snprintf(buffer, sizeof buffer, "%.17g", value);
    if (std::strpbrk(buffer, ".en") == nullptr) {
      std::strcat(buffer, ".0");  // keep it a TOML float
    }
  }
  return buffer;
}

/// "[section]\nkey = <value>" where value `element` is `value_text` and every other value of the
/// field lies inside its range.
std::string assignment(const ConfigFieldInfo& field, std::size_t element,
                       const std::string& value_text) {
  const std::string path(field.path);
  const auto dot = path.rfind('.');
  std::string text;
  if (dot != std::string::npos) {
    text = "[" + path.substr(0, dot) + "]\n";
  }
  text += path.substr(dot == std::string::npos ? 0 : dot + 1) + " = ";
  const auto value = [&](std::size_t index) {
    return index == element ? value_text : number(inside(field, index), field.kind);
  };
  if (field.elements == 0) {
    return text + value(0) + "\n";
  }
  text += "[";
  for (std::size_t row = 0; row < field.elements; ++row) {
    text += row == 0 ? "" : ", ";
    if (field.columns == 0) {
      text += value(row);
      continue;
    }
    text += "[";
    for (std::size_t column = 0; column < field.columns; ++column) {
      text += (column == 0 ? "" : ", ") + value(row * field.columns + column);
    }
    text += "]";
  }
  return text + "]\n";
}

bool is_numeric(const ConfigFieldInfo& field) {
  return field.kind == ConfigValueKind::Real || field.kind == ConfigValueKind::Integer;
}

TEST(FirmwareConfigFields, TheSchemaCoversTheFile) {
  // An independent list of a few keys per section; the schema must hold each exactly once.
  const char* expected[] = {"bus",
                            "rate_hz",
                            "controller.law",
                            "controller.adaptive.gain_K",
                            "controller.adaptive.freeze_adaptation_when_saturated",
                            "controller.adaptive-paper.rho_max",
                            "controller.pd.upsilon_1_s",
                            "limits.torque_Nm",
                            "nodes.valves",
                            "estimator.bandwidth_rad_s",
                            "trajectory.waypoints_rad",
                            "trajectory.other_split",
                            "supervisor.data_valid_cycles",
                            "supervisor.tracking_error_max_rad"};
  for (const char* path : expected) {
    int count = 0;
    for (const ConfigFieldInfo& field : firmware_config_fields()) {
      count += field.path == path ? 1 : 0;
    }
    EXPECT_EQ(count, 1) << path;
  }
  // 4 top level + law + 2 x 10 adaptive + 2 pd + 1 limits + 3 nodes + 1 estimator + 8 trajectory
  // + 12 supervisor.
  EXPECT_EQ(firmware_config_fields().size(), 52U);
}

TEST(FirmwareConfigFields, EveryValueOutOfRangeIsRefusedWithItsName) {
  std::size_t checked = 0;
  for (const ConfigFieldInfo& field : firmware_config_fields()) {
    if (!is_numeric(field)) {
      continue;
    }
    for (std::size_t element = 0; element < field.value_count(); ++element) {
      const std::string name = config_value_name(field, element);
      const double low = field.low_of(element);
      const double high = field.high_of(element);
      const double step =
          field.kind == ConfigValueKind::Integer ? 1.0 : 1e-6 * std::max(1.0, std::abs(low));
      std::vector<double> bad{field.low_open ? low : low - step};
      if (std::isfinite(high)) {
        const double high_step =
            field.kind == ConfigValueKind::Integer ? 1.0 : 1e-6 * std::max(1.0, std::abs(high));
        bad.push_back(field.high_open ? high : high + high_step);
      }
      if (field.kind == ConfigValueKind::Real) {
        bad.push_back(std::nan(""));
        bad.push_back(-std::numeric_limits<double>::infinity());
      }
      for (const double value : bad) {
        const std::string text = assignment(field, element, number(value, field.kind));
        const FirmwareConfigResult result = parse_firmware_config(text);
        EXPECT_FALSE(result.ok()) << text;
        EXPECT_TRUE(contains(result.error, name + " = ")) << text << "\n  got: " << result.error;
        EXPECT_TRUE(contains(result.error, ": out of range; allowed "))
            << text << "\n  got: " << result.error;
        // Only this value is wrong: exactly one line.
        EXPECT_FALSE(contains(result.error, "\n")) << text << "\n  got: " << result.error;
        ++checked;
      }
    }
  }
  EXPECT_GT(checked, 250U);
}

TEST(FirmwareConfigFields, EveryBoundaryValueInsideTheRangeIsAccepted) {
  for (const ConfigFieldInfo& field : firmware_config_fields()) {
    if (!is_numeric(field)) {
      continue;
    }
    for (std::size_t element = 0; element < field.value_count(); ++element) {
      const std::string name = config_value_name(field, element);
      const double low = field.low_of(element);
      const double high = field.high_of(element);
      const double step =
          field.kind == ConfigValueKind::Integer ? 1.0 : 1e-6 * std::max(1.0, std::abs(low));
      std::vector<double> good{field.low_open ? low + step : low, inside(field, element)};
      if (std::isfinite(high)) {
        good.push_back(field.high_open ? high - step : high);
      }
      for (const double value : good) {
        const std::string text = assignment(field, element, number(value, field.kind));
        const FirmwareConfigResult result = parse_firmware_config(text);
        // Cross-field rules (splits summing to 1, waypoint speeds, min < max) may still refuse
        // the combination, but never as this value being out of range or of the wrong type.
        EXPECT_FALSE(contains(result.error, name + " = ")) << text << "\n  got: " << result.error;
        EXPECT_FALSE(contains(result.error, name + ": expected"))
            << text << "\n  got: " << result.error;
      }
    }
  }
}

TEST(FirmwareConfigFields, EveryFieldRefusesTheWrongType) {
  for (const ConfigFieldInfo& field : firmware_config_fields()) {
    const std::string wrong = field.kind == ConfigValueKind::Text ? "1" : "\"text\"";
    const std::string name = config_value_name(field, 0);
    const FirmwareConfigResult result = parse_firmware_config(assignment(field, 0, wrong));
    EXPECT_FALSE(result.ok()) << field.path;
    EXPECT_TRUE(contains(result.error, name + ": expected ")) << field.path << ": " << result.error;
    if (field.elements > 0) {
      // A scalar where an array belongs, and an array of the wrong length.
      const std::string path(field.path);
      const auto dot = path.rfind('.');
      const std::string head = dot == std::string::npos ? "" : "[" + path.substr(0, dot) + "]\n";
      const std::string key = path.substr(dot == std::string::npos ? 0 : dot + 1);
      const FirmwareConfigResult scalar = parse_firmware_config(head + key + " = 1.0\n");
      EXPECT_TRUE(contains(scalar.error, path + ": expected an array of"))
          << path << ": " << scalar.error;
      const FirmwareConfigResult shorter = parse_firmware_config(head + key + " = [1.0]\n");
      EXPECT_TRUE(contains(shorter.error, path + ": expected an array of"))
          << path << ": " << shorter.error;
    }
  }
}

TEST(FirmwareConfigFields, BooleanAndTextFieldsTakeTheirValues) {
  const FirmwareConfigResult result = parse_firmware_config(
      "bus = \"udp:127.0.0.1:47001:127.0.0.1:47002\"\n"
      "[controller.adaptive-paper]\nfreeze_adaptation_when_saturated = false\n");
  ASSERT_TRUE(result.ok()) << result.error;
  EXPECT_EQ(result.config.bus, "udp:127.0.0.1:47001:127.0.0.1:47002");
  EXPECT_FALSE(result.config.adaptive.freeze_adaptation_when_saturated);
}

// ---- Unknown keys, syntax, files

TEST(FirmwareConfig, UnknownKeysAreErrors) {
  const struct {
    const char* text;
    const char* message;
  } cases[] = {
      {"rate_hzz = 1000", "config:1:1: rate_hzz: unknown key (did you mean rate_hz?)"},
      {"[supervisor]\ndata_valid_cycle = 3",
       "supervisor.data_valid_cycle: unknown key (did you mean supervisor.data_valid_cycles?)"},
      {"[controler]\nlaw = \"pd\"", "controler: unknown key (did you mean controller?)"},
      {"[controller.adaptive]\ngain_k = [1, 2, 3]",
       "controller.adaptive.gain_k: unknown key (did you mean controller.adaptive.gain_K?)"},
      {"[telemetry]\nport = 1", "telemetry: unknown key"},
      {"\"rate_hz.x\" = 1", "rate_hz.x: unknown key"},
      {"controller = \"pd\"",
       "controller: must be a table ([controller]), got a string; the law "
       "is chosen with controller.law"},
      {"[estimator.bandwidth_rad_s]\nx = 1", "estimator.bandwidth_rad_s: expected a number"},
  };
  for (const auto& c : cases) {
    const FirmwareConfigResult result = parse_firmware_config(c.text);
    EXPECT_FALSE(result.ok()) << c.text;
    EXPECT_TRUE(contains(result.error, c.message)) << c.text << "\n  got: " << result.error;
  }
}

TEST(FirmwareConfig, AllProblemsAreReportedOnePerLine) {
  const FirmwareConfigResult result =
      parse_firmware_config("rate_hz = 5\nfoo = 1\n[estimator]\nbandwidth_rad_s = -1\n");
  ASSERT_FALSE(result.ok());
  EXPECT_TRUE(contains(result.error, "config:1:11: rate_hz = 5: out of range")) << result.error;
  EXPECT_TRUE(contains(result.error, "config:2:1: foo: unknown key")) << result.error;
  EXPECT_TRUE(contains(result.error, "config:4:19: estimator.bandwidth_rad_s = -1"))
      << result.error;
  EXPECT_EQ(std::count(result.error.begin(), result.error.end(), '\n'), 2);
}

TEST(FirmwareConfig, SyntaxErrorsNameTheLine) {
  const FirmwareConfigResult result =
      parse_firmware_config("rate_hz = 1000\nbus = \n", {}, "f.toml");
  ASSERT_FALSE(result.ok());
  EXPECT_TRUE(contains(result.error, "f.toml:2:")) << result.error;
  EXPECT_TRUE(contains(result.error, "TOML syntax error")) << result.error;
  const FirmwareConfigResult duplicate = parse_firmware_config("rate_hz = 1000\nrate_hz = 500\n");
  EXPECT_FALSE(duplicate.ok());
  EXPECT_TRUE(contains(duplicate.error, "config:2:")) << duplicate.error;
}

TEST(FirmwareConfig, MissingFileIsAnErrorNamingThePath) {
  const FirmwareConfigResult result = load_firmware_config("/nonexistent/excavator/fw.toml");
  ASSERT_FALSE(result.ok());
  EXPECT_TRUE(contains(result.error, "/nonexistent/excavator/fw.toml: cannot open"))
      << result.error;
  const FirmwareConfigResult directory = load_firmware_config(kExamples);
  EXPECT_FALSE(directory.ok());
}

TEST(FirmwareConfig, CrossFieldRulesNameTheSection) {
  const struct {
    const char* text;
    const char* message;
  } cases[] = {
      {"[trajectory]\ncycle_time_s = 4.0\ndigging_time_s = 5.0", "trajectory.cycle_time_s"},
      {"[supervisor]\njoint_min_rad = [0.5, -2.70, -2.60]\njoint_max_rad = [0.4, -0.60, 0.50]",
       "supervisor.joint_min_rad/joint_max_rad"},
      {"[controller.adaptive-paper]\nrho_initial = [5.0, 0, 0, 0, 0, 0]\nrho_max = [1.0, 1, 1, 1, "
       "1, 1]",
       "controller.adaptive-paper.rho_max"},
      {"[trajectory]\ndigging_split = [0.5, 0.4, 0.3]", "trajectory.digging_split"},
  };
  for (const auto& c : cases) {
    const FirmwareConfigResult result = parse_firmware_config(c.text);
    EXPECT_FALSE(result.ok()) << c.text;
    EXPECT_TRUE(contains(result.error, c.message)) << c.text << "\n  got: " << result.error;
  }
}

// ---- Command-line overrides

TEST(FirmwareConfig, FlagsOverrideTheFile) {
  ConfigOverrides overrides;
  overrides.bus = "udp:47001:47002";
  overrides.rate_hz = 250.0;
  overrides.controller = "adaptive";
  const FirmwareConfigResult result = load_firmware_config(kExamples + "/paper.toml", overrides);
  ASSERT_TRUE(result.ok()) << result.error;
  EXPECT_EQ(result.config.bus, "udp:47001:47002");
  EXPECT_EQ(result.config.rate_hz, 250.0);
  EXPECT_EQ(result.config.period_ns(), 4'000'000);
  EXPECT_EQ(result.config.encoder_deadline_offset_ns(), 2'000'000);
  // --controller adaptive takes [controller.adaptive] (absent in paper.toml): the tuned law.
  EXPECT_EQ(result.config.controller, "adaptive");
  expect_same(result.config.adaptive, RobustAdaptiveConfig::tuned());
}

TEST(FirmwareConfig, BadFlagsAreRefusedNamingTheFlag) {
  ConfigOverrides rate;
  rate.rate_hz = 20000.0;
  EXPECT_TRUE(contains(parse_firmware_config("", rate).error,
                       "rate_hz (--rate-hz) = 20000: out of range; allowed [10, 10000] Hz"));
  ConfigOverrides law;
  law.controller = "lqr";
  EXPECT_TRUE(contains(parse_firmware_config("", law).error, "controller.law (--controller)"));
  ConfigOverrides bus;
  bus.bus = "tcp:1:2";
  EXPECT_TRUE(contains(parse_firmware_config("", bus).error, "bus (--bus)"));
}

TEST(FirmwareConfig, ValidateRefusesABadConfigurationBuiltInCode) {
  FirmwareConfig config;
  config.adaptive.gain_K(1) = -1.0;
  EXPECT_TRUE(contains(validate(config), "controller.adaptive-paper.gain_K[1] = -1"));
  EXPECT_EQ(make_configured_law(config), nullptr);
  FirmwareConfig nodes;
  nodes.nodes.valves[0] = 0x30;
  EXPECT_TRUE(contains(validate(nodes), "nodes.valves[0] = 48"));
}

TEST(FirmwareConfig, ArbitraryBytesNeverCrash) {
  // A few hostile inputs (the fuzzer covers the rest): NULs, deep nesting, huge numbers.
  const std::string inputs[] = {
      std::string("\0\0\0", 3),       std::string(1000, '['),
      "rate_hz = 1e999999",           "a = " + std::string(5000, '"'),
      "[[supervisor]]\nx = 1",        "[controller]\n[controller]\n",
      "rate_hz = 0x7FFFFFFFFFFFFFFF", "[trajectory]\nwaypoints_rad = [1, 2, 3, 4, 5, 6, 7]"};
  for (const std::string& input : inputs) {
    const FirmwareConfigResult result = parse_firmware_config(input);
    EXPECT_FALSE(result.ok());
    EXPECT_FALSE(result.error.empty());
  }
}

}  // namespace
}  // namespace exc::fw

namespace exc::fw {
namespace {

TEST(FirmwareConfig, ExecutiveConfigCarriesTheFile) {
  const FirmwareConfigResult result = parse_firmware_config(
      "rate_hz = 500\nencoder_deadline_fraction = 0.25\nheartbeat_period_ns = 50_000_000\n"
      "[trajectory]\ncycle_count = 3\n[supervisor]\ndata_valid_cycles = 20\n"
      "[estimator]\nbandwidth_rad_s = 200.0\n");
  ASSERT_TRUE(result.ok()) << result.error;
  const ExecutiveConfig executive = executive_config(result.config);
  EXPECT_EQ(executive.period_ns, 2'000'000);
  EXPECT_EQ(executive.encoder_deadline_offset_ns, 500'000);
  EXPECT_EQ(executive.heartbeat_period_ns, 50'000'000);
  EXPECT_EQ(executive.trajectory.cycle_count, 3U);
  EXPECT_EQ(executive.supervisor.data_valid_cycles, 20U);
  EXPECT_EQ(executive.estimator.bandwidth_rad_s, 200.0);
  EXPECT_EQ(validate(executive), "");
}

TEST(FirmwareConfig, NumericFlagsOverrideTheFile) {
  ConfigOverrides overrides;
  overrides.encoder_deadline_fraction = 0.3;
  overrides.cycle_count = 7;
  const FirmwareConfigResult result = parse_firmware_config(
      "encoder_deadline_fraction = 0.6\n[trajectory]\ncycle_count = 2\n", overrides);
  ASSERT_TRUE(result.ok()) << result.error;
  EXPECT_EQ(result.config.encoder_deadline_fraction, 0.3);
  EXPECT_EQ(result.config.trajectory.cycle_count, 7U);
  overrides.cycle_count = 0;
  EXPECT_TRUE(contains(parse_firmware_config("", overrides).error,
                       "trajectory.cycle_count (--cycles) = 0: out of range; allowed [1, 1000]"));
}

TEST(ConfigArguments, SplitsConfigOptionsFromTheRest) {
  const char* argv[] = {"excavator-fw", "--bus",   "udp:1:2",        "--config",
                        "a.toml",       "--no-rt", "--check-config", "--rate-hz=500"};
  const ConfigArguments split = split_config_arguments(8, argv);
  EXPECT_EQ(split.error, "");
  EXPECT_EQ(split.config_path, "a.toml");
  EXPECT_TRUE(split.check_only);
  EXPECT_EQ(split.rest, (std::vector<std::string>{"--bus", "udp:1:2", "--no-rt", "--rate-hz=500"}));

  const char* inline_form[] = {"excavator-fw", "--config=b.toml"};
  EXPECT_EQ(split_config_arguments(2, inline_form).config_path, "b.toml");
  const char* missing[] = {"excavator-fw", "--config"};
  EXPECT_TRUE(contains(split_config_arguments(2, missing).error, "--config: missing value"));
  const char* none[] = {"excavator-fw"};
  EXPECT_EQ(split_config_arguments(1, none).config_path, "");
}

}  // namespace
}  // namespace exc::fw

namespace exc::fw {
namespace {

TEST(FirmwareConfig, MessagesCarryNoControlCharacters) {
  const FirmwareConfigResult result =
      parse_firmware_config("bus = \"socketcan:\\u001b[31mred\"\n\"x\\u001by\" = 1\n");
  ASSERT_FALSE(result.ok());
  EXPECT_EQ(result.error.find('\x1b'), std::string::npos) << result.error;
  EXPECT_TRUE(contains(result.error, "bus = \"socketcan:?[31mred\": not allowed")) << result.error;
  EXPECT_TRUE(contains(result.error, "x?y: unknown key")) << result.error;
}

}  // namespace
}  // namespace exc::fw
