// Unit tests of excavator-fw's start-up options (exc/fw/app_options.hpp): every bad value stops
// start-up with a message naming the option and the allowed range.
#include "exc/fw/app_options.hpp"

#include <gtest/gtest.h>

#include <string>
#include <vector>

namespace {

using exc::fw::AppOptions;

std::string parse(const std::vector<std::string>& arguments, AppOptions& options) {
  std::string error = exc::fw::parse_arguments(arguments, options);
  return error.empty() ? exc::fw::validate(options) : error;
}

TEST(AppOptions, DefaultsAndAFullCommandLine) {
  AppOptions options;
  EXPECT_NE(parse({}, options).find("--bus"), std::string::npos);  // --bus is required
  EXPECT_EQ(parse({"--bus",
                   "udp:47001:47002",
                   "--rate-hz",
                   "500",
                   "--controller=pd",
                   "--duration-s",
                   "2.5",
                   "--cycles",
                   "3",
                   "--telemetry",
                   "t.json",
                   "--csv",
                   "c.csv",
                   "--no-rt",
                   "--priority",
                   "50",
                   "--cpu",
                   "0",
                   "--end-after-trajectory",
                   "--encoder-missing-max",
                   "20",
                   "--overrun-storm-max",
                   "0"},
                  options),
            "");
  EXPECT_EQ(options.bus, "udp:47001:47002");
  EXPECT_DOUBLE_EQ(options.rate_hz, 500.0);
  EXPECT_EQ(options.controller, "pd");
  EXPECT_DOUBLE_EQ(options.duration_s, 2.5);
  EXPECT_EQ(options.cycles, 3U);
  EXPECT_EQ(options.telemetry_path, "t.json");
  EXPECT_EQ(options.csv_path, "c.csv");
  EXPECT_FALSE(options.realtime);
  EXPECT_EQ(options.priority, 50);
  EXPECT_EQ(options.cpu, 0);
  EXPECT_TRUE(options.end_after_trajectory);
  EXPECT_EQ(options.encoder_missing_cycles_max, 20U);
  EXPECT_EQ(options.overruns_in_window_max, 0U);
}

TEST(AppOptions, EveryBadValueNamesTheOptionAndTheRange) {
  struct Case {
    std::vector<std::string> arguments;
    std::string expected;  // substring of the message
  };
  const std::vector<Case> cases{
      {{"--rate-hz", "5"}, "--rate-hz: '5' is not allowed (allowed: 10..10000)"},
      {{"--rate-hz", "fast"}, "--rate-hz: 'fast' is not allowed (allowed: a decimal number)"},
      {{"--rate-hz", "1e9"}, "--rate-hz"},
      {{"--rate-hz", "nan"}, "--rate-hz"},
      {{"--controller", "lqr"},
       "--controller: 'lqr' is not allowed (allowed: adaptive-paper, "
       "adaptive, pd)"},
      {{"--duration-s", "-1"}, "--duration-s"},
      {{"--cycles", "0"}, "--cycles: '0' is not allowed (allowed: 1..1000)"},
      {{"--cycles", "1001"}, "--cycles"},
      {{"--cycles", "2.5"}, "--cycles: '2.5' is not allowed (allowed: an integer)"},
      {{"--priority", "0"}, "--priority: '0' is not allowed (allowed: 1..99)"},
      {{"--priority", "100"}, "--priority"},
      {{"--cpu", "4096"}, "--cpu: '4096' is not allowed (allowed: 0.."},
      {{"--hold-cycles", "0"}, "--hold-cycles"},
      {{"--encoder-deadline", "1.0"}, "--encoder-deadline"},
      {{"--encoder-missing-max", "0"}, "--encoder-missing-max"},
      {{"--overrun-storm-max", "-1"}, "--overrun-storm-max"},
      {{"--encoder-stale-max", "1001"}, "--encoder-stale-max"},
      {{"--rate-hz"}, "--rate-hz: missing value"},
      {{"--no-rt=yes"}, "--no-rt: takes no value"},
      {{"--frobnicate"}, "unknown option '--frobnicate'"},
  };
  for (const Case& c : cases) {
    AppOptions options;
    std::vector<std::string> arguments{"--bus", "udp:1:2"};
    arguments.insert(arguments.end(), c.arguments.begin(), c.arguments.end());
    const std::string message = parse(arguments, options);
    EXPECT_NE(message.find(c.expected), std::string::npos)
        << "arguments " << c.arguments.front() << ": got '" << message << "'";
  }
}

TEST(AppOptions, CommandLineOverridesWhatAConfigurationFilled) {
  AppOptions options;
  options.bus = "socketcan:can0";  // e.g. from a configuration file
  options.rate_hz = 250.0;
  const char* argv[] = {"excavator-fw", "--rate-hz", "1000"};
  EXPECT_EQ(exc::fw::parse_command_line(3, argv, options), "");
  EXPECT_EQ(exc::fw::validate(options), "");
  EXPECT_EQ(options.bus, "socketcan:can0");
  EXPECT_DOUBLE_EQ(options.rate_hz, 1000.0);
}

}  // namespace
