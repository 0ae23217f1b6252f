#pragma once
// Runtime configuration of the ECU program (excavator-fw): a TOML file with the bus binding, the
// loop rate, the control law and its gains, torque limits, node ids, estimator, trajectory and
// supervisor thresholds. Parsed with toml++ (no exceptions) and validated completely before the
// control loop starts: every bad value, wrong type and unknown key is reported with its full dotted
// path (e.g. `controller.adaptive.gain_K[2]`) and the allowed range. docs/deploy.md documents the
// file; firmware/config/examples/paper.toml lists every key with its default.
//
// Configuration time only: everything here allocates and none of it is real-time. No exception
// escapes any function declared here.
#include <array>
#include <cstddef>
#include <cstdint>
#include <memory>
#include <optional>
#include <span>
#include <string>
#include <string_view>
#include <vector>

#include "exc/fw/control_law.hpp"
#include "exc/fw/estimator.hpp"
#include "exc/fw/executive.hpp"
#include "exc/fw/pd.hpp"
#include "exc/fw/robust_adaptive.hpp"
#include "exc/fw/supervisor.hpp"
#include "exc/fw/trajectory.hpp"
#include "exc/fw/types.hpp"
#include "exc/hal/joints.hpp"
#include "exc/hal/protocol.hpp"

namespace exc::fw {

/// CANopen node ids of the network. The protocol fixes them at compile time
/// (exc/hal/protocol.hpp); the file may state them, and the loader refuses any other value so that
/// a file written for a differently addressed machine is not run silently.
struct NodeIds {
  std::uint8_t controller = exc::hal::kControllerNode;
  std::array<std::uint8_t, exc::hal::kJointCount> encoders = exc::hal::kEncoderNodes;
  std::array<std::uint8_t, exc::hal::kJointCount> valves = exc::hal::kValveNodes;
};

/// Everything the ECU program needs before its loop starts. The defaults are the paper's
/// configuration: law "adaptive-paper" with RobustAdaptiveConfig::paper(), 1 kHz, SocketCAN can0.
struct FirmwareConfig {
  /// CAN binding string for exc::hal::open_can_port(): "socketcan:IFNAME" or
  /// "udp:LOCALPORT:REMOTEPORT" (127.0.0.1 tunnel, for the PC plant).
  std::string bus = "socketcan:can0";
  /// Control loop rate [Hz]. Allowed [10, 10000]; the shipped value is 1000 (period 1 ms).
  double rate_hz = 1000.0;
  /// Encoder receive deadline as a fraction of the period. Allowed [0.05, 0.95].
  double encoder_deadline_fraction = 0.5;
  /// Producer period of the controller's own heartbeat (0x701) [ns]. Allowed [1e6, 1e10].
  std::int64_t heartbeat_period_ns = 100'000'000;
  /// Control law: one of kControlLawNames ("adaptive", "adaptive-paper", "pd").
  std::string controller = "adaptive-paper";
  /// Gains of the robust adaptive law when controller is "adaptive" or "adaptive-paper" (its
  /// name field matches `controller`). torque_limit_Nm equals `torque_limit_Nm` below.
  RobustAdaptiveConfig adaptive = RobustAdaptiveConfig::paper();
  /// Gains of the PD law when controller is "pd" (default PdConfig::matching(tuned()), as
  /// make_control_law("pd") builds it).
  PdConfig pd = PdConfig::matching(RobustAdaptiveConfig::tuned());
  /// Actuator torque limits [N·m] applied by every law; each at most the protocol's limit
  /// (exc::hal::kTorqueLimits_Nm), beyond which the valve codec refuses a demand.
  Vec3 torque_limit_Nm = kActuatorTorqueLimitNm;
  EstimatorConfig estimator{};
  DiggingCycleConfig trajectory{};
  SupervisorConfig supervisor{};
  NodeIds nodes{};

  /// Control period [ns] from rate_hz (rounded to the nearest ns).
  [[nodiscard]] std::int64_t period_ns() const noexcept;
  /// Encoder deadline relative to the cycle start [ns].
  [[nodiscard]] std::int64_t encoder_deadline_offset_ns() const noexcept;
};

/// What the command line overrides. Flags win over the file; they are applied before the law's
/// section is chosen and before validation, and are range-checked like the file's values.
struct ConfigOverrides {
  std::optional<std::string> bus;                   ///< --bus
  std::optional<double> rate_hz;                    ///< --rate-hz
  std::optional<std::string> controller;            ///< --controller
  std::optional<double> encoder_deadline_fraction;  ///< --encoder-deadline
  std::optional<std::uint32_t> cycle_count;         ///< --cycles (trajectory.cycle_count)
};

/// The outcome of loading: `config` is meaningful only when `error` is empty. `error` holds one
/// line per problem found ("<source>:<line>:<column>: <dotted.path>: <what>; allowed <range>").
struct FirmwareConfigResult {
  FirmwareConfig config{};
  std::string error;
  [[nodiscard]] bool ok() const noexcept { return error.empty(); }
};

/// Parse and validate TOML text. `source_name` prefixes the messages (a file name). Absent keys
/// keep their defaults (an empty text gives FirmwareConfig{} with the overrides applied); unknown
/// keys, wrong types, wrong array lengths and out-of-range values are errors. The gains of the law
/// selected by `controller.law` (or the override) come from its own section,
/// `[controller.adaptive]`,
/// `[controller.adaptive-paper]` or `[controller.pd]`, on top of that law's named defaults
/// (tuned(), paper(), PdConfig::matching(tuned())); the other sections are checked too but unused.
/// Never throws; input of any content and length is safe (fuzzed).
[[nodiscard]] FirmwareConfigResult parse_firmware_config(std::string_view toml_text,
                                                         const ConfigOverrides& overrides = {},
                                                         std::string_view source_name = "config");

/// Read the file at `path` (at most 1 MiB) and parse it as above. A missing or unreadable file is
/// an error naming the path.
[[nodiscard]] FirmwareConfigResult load_firmware_config(const std::string& path,
                                                        const ConfigOverrides& overrides = {});

/// Cross-field validation of an assembled configuration (each component's own validate() and the
/// loop timing); empty when it is acceptable. parse_firmware_config() already calls it.
[[nodiscard]] std::string validate(const FirmwareConfig& config);

/// The configuration as TOML text that parse_firmware_config() reads back to the same values
/// (every key, the selected law's section only). For logging the effective configuration.
[[nodiscard]] std::string to_toml(const FirmwareConfig& config);

/// The executive's part: period and encoder deadline from rate_hz, heartbeat, trajectory,
/// estimator, supervisor. Passes exc::fw::validate(ExecutiveConfig) when `config` is valid.
[[nodiscard]] ExecutiveConfig executive_config(const FirmwareConfig& config);

/// The command line split for a program that takes `--config FILE` (or `--config=FILE`) and
/// `--check-config` in front of its own options: `config_path` empty when not given, `rest` the
/// other arguments in order (argv[0] excluded). `error` names a --config without a value.
struct ConfigArguments {
  std::string config_path;
  bool check_only = false;  ///< --check-config: load, validate, print the effective file, exit
  std::vector<std::string> rest;
  std::string error;
};
[[nodiscard]] ConfigArguments split_config_arguments(int argc, const char* const* argv);

/// The configured control law (RobustAdaptiveLaw or PdLaw). nullptr when config is invalid.
[[nodiscard]] std::unique_ptr<ControlLaw> make_configured_law(const FirmwareConfig& config);

// ---- Introspection of the schema (documentation, tests, fuzzing dictionaries)

enum class ConfigValueKind : std::uint8_t { Real, Integer, Boolean, Text };

/// One key of the file. Arrays have `elements` > 0 (`columns` > 0: an array of `elements` arrays of
/// `columns` values, e.g. trajectory.waypoints_rad). Numeric values must lie in
/// [low, high] (bounds excluded where *_open), per element when `bound` is set.
struct ConfigFieldInfo {
  std::string_view path;  ///< full dotted path without index, e.g. "controller.adaptive.gain_K"
  ConfigValueKind kind = ConfigValueKind::Real;
  std::size_t elements = 0;  ///< 0: scalar
  std::size_t columns = 0;   ///< 0: one-dimensional
  double low = 0.0;
  double high = 0.0;
  bool low_open = false;
  bool high_open = false;
  std::string_view unit;
  /// Per-element bounds (element index r·columns + c); nullptr: low/high for every element.
  double (*bound)(std::size_t element, bool upper) = nullptr;

  [[nodiscard]] std::size_t value_count() const noexcept {
    return elements == 0 ? 1 : (columns == 0 ? elements : elements * columns);
  }
  [[nodiscard]] double low_of(std::size_t element) const noexcept {
    return bound != nullptr ? bound(element, false) : low;
  }
  [[nodiscard]] double high_of(std::size_t element) const noexcept {
    return bound != nullptr ? bound(element, true) : high;
  }
};

/// Every key the loader accepts, in file order.
[[nodiscard]] std::span<const ConfigFieldInfo> firmware_config_fields() noexcept;

/// The display name of value `element` of `field`: "a.b", "a.b[2]" or "a.b[3][1]".
[[nodiscard]] std::string config_value_name(const ConfigFieldInfo& field, std::size_t element);

}  // namespace exc::fw
