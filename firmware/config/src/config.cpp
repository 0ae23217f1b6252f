// The firmware configuration file: schema table, TOML reading (toml++ without exceptions: parse()
// returns a parse_result), range checks and cross-field validation. Configuration time only.
#include "exc/fw/config.hpp"

#include <algorithm>
#include <array>
#include <cmath>
#include <cstdio>
#include <limits>
#include <new>
#include <numbers>
#include <optional>
#include <string>
#include <system_error>
#include <utility>
#include <variant>
#include <vector>

// toml++ 3.3 asserts (debug) or assumes (release, clang: __builtin_assume) internal invariants
// that hostile input can break, e.g. "[[[" reaches parse_key() with '[' although the function then
// reports a proper error. Neither an abort nor an optimiser assumption is acceptable on untrusted
// text, so both become no-ops and toml++'s own error paths run. The macros are defined in
// preprocessor.h (#pragma once): include it first, redefine, then the rest of the library.
#include <toml++/impl/preprocessor.h>
#undef TOML_ASSERT
#undef TOML_ASSERT_ASSUME
#define TOML_ASSERT(expr) static_cast<void>(0)
#define TOML_ASSERT_ASSUME(expr) static_cast<void>(0)
#include <toml++/toml.h>

#include "exc/fw/control_laws.hpp"

#if TOML_EXCEPTIONS
#error \
    "exc_fw_config must compile toml++ with TOML_EXCEPTIONS=0 (see firmware/config/CMakeLists.txt)"
#endif

namespace exc::fw {
namespace {

constexpr double kInf = std::numeric_limits<double>::infinity();
constexpr double kTwoPi = 2.0 * std::numbers::pi;
/// Longest overrun window the executive keeps [cycles] (exc::fw::kOverrunWindowCyclesMax).
constexpr double kOverrunWindowMax = 8192.0;
constexpr std::size_t kMaxFileBytes = 1U << 20U;
constexpr std::size_t kMaxErrors = 32;

/// What the loader fills while reading: the firmware config plus every law's own section.
struct Draft {
  FirmwareConfig fw;
  RobustAdaptiveConfig adaptive = RobustAdaptiveConfig::tuned();
  RobustAdaptiveConfig adaptive_paper = RobustAdaptiveConfig::paper();
  PdConfig pd = PdConfig::matching(RobustAdaptiveConfig::tuned());
};

using Ref =
    std::variant<double*, std::int64_t*, std::uint32_t*, std::uint8_t*, bool*, std::string*>;
using RefFn = Ref (*)(Draft&, std::size_t);
using TextCheck = const char* (*)(std::string_view);

struct Field {
  ConfigFieldInfo info;
  RefFn ref = nullptr;
  TextCheck check_text = nullptr;  // Text fields: nullptr when acceptable, else the allowed form
};

constexpr Eigen::Index at(std::size_t i) noexcept {
  return static_cast<Eigen::Index>(i);
}

// ---- Text checks

bool is_interface_char(char c) noexcept {
  return (c >= 'a' && c <= 'z') || (c >= 'A' && c <= 'Z') || (c >= '0' && c <= '9') || c == '_' ||
         c == '-' || c == '.';
}

const char* check_bus(std::string_view text) noexcept {
  constexpr const char* kAllowed =
      "\"socketcan:IFNAME\" (IFNAME 1..15 of [A-Za-z0-9_.-]) or \"udp:LOCALPORT:REMOTEPORT\" / "
      "\"udp:127.0.0.1:LOCALPORT:127.0.0.1:REMOTEPORT\"";
  if (text.starts_with("socketcan:")) {
    const std::string_view name = text.substr(10);
    if (name.empty() || name.size() > 15 ||
        !std::all_of(name.begin(), name.end(), is_interface_char)) {
      return kAllowed;
    }
    return nullptr;
  }
  if (text.starts_with("udp:")) {
    const std::string_view rest = text.substr(4);
    const bool chars_ok = std::all_of(rest.begin(), rest.end(), [](char c) {
      return (c >= '0' && c <= '9') || c == ':' || c == '.';
    });
    if (rest.empty() || !chars_ok || std::count(rest.begin(), rest.end(), ':') < 1) {
      return kAllowed;
    }
    return nullptr;  // ports and addresses are checked when the port is opened
  }
  return kAllowed;
}

const char* check_law(std::string_view text) noexcept {
  if (std::find(kControlLawNames.begin(), kControlLawNames.end(), text) != kControlLawNames.end()) {
    return nullptr;
  }
  return "one of \"adaptive\", \"adaptive-paper\", \"pd\"";
}

// ---- Per-element bounds

double torque_bound(std::size_t element, bool upper) noexcept {
  return upper ? exc::hal::kTorqueLimits_Nm[element % 3] : 0.0;
}
double encoder_node_bound(std::size_t element, bool /*upper*/) noexcept {
  return exc::hal::kEncoderNodes[element % 3];
}
double valve_node_bound(std::size_t element, bool /*upper*/) noexcept {
  return exc::hal::kValveNodes[element % 3];
}
double waypoint_bound(std::size_t element, bool upper) noexcept {
  const auto joint = at(element % 3);
  return upper ? kJointMaxRad(joint) : kJointMinRad(joint);
}

// ---- The schema

ConfigFieldInfo real(std::string_view path, std::size_t elements, double low, double high,
                     bool low_open, bool high_open, std::string_view unit) {
  ConfigFieldInfo info;
  info.path = path;
  info.kind = ConfigValueKind::Real;
  info.elements = elements;
  info.low = low;
  info.high = high;
  info.low_open = low_open;
  info.high_open = high_open;
  info.unit = unit;
  return info;
}

ConfigFieldInfo integer(std::string_view path, std::size_t elements, double low, double high,
                        std::string_view unit) {
  ConfigFieldInfo info = real(path, elements, low, high, false, false, unit);
  info.kind = ConfigValueKind::Integer;
  return info;
}

ConfigFieldInfo boolean(std::string_view path) {
  ConfigFieldInfo info;
  info.path = path;
  info.kind = ConfigValueKind::Boolean;
  return info;
}

ConfigFieldInfo text(std::string_view path) {
  ConfigFieldInfo info;
  info.path = path;
  info.kind = ConfigValueKind::Text;
  return info;
}

ConfigFieldInfo with_bound(ConfigFieldInfo info, double (*bound)(std::size_t, bool)) {
  info.bound = bound;
  return info;
}

ConfigFieldInfo grid(ConfigFieldInfo info, std::size_t columns) {
  info.columns = columns;
  return info;
}

// The adaptive law's keys, for [controller.adaptive] and [controller.adaptive-paper].
#define EXC_ADAPTIVE_FIELDS(PREFIX, MEMBER)                                                        \
  list.push_back({real(PREFIX ".gain_K", 3, 0.0, 1e9, false, false, "N*m*s/rad"),                  \
                  [](Draft& d, std::size_t i) -> Ref { return &d.MEMBER.gain_K(at(i)); }});        \
  list.push_back({real(PREFIX ".upsilon_1_s", 3, 0.0, 1e4, true, false, "1/s"),                    \
                  [](Draft& d, std::size_t i) -> Ref { return &d.MEMBER.upsilon_1_s(at(i)); }});   \
  list.push_back({real(PREFIX ".eta", kAdaptiveTermCount, 0.0, 1e6, false, false, ""),             \
                  [](Draft& d, std::size_t i) -> Ref { return &d.MEMBER.eta[i]; }});               \
  list.push_back({real(PREFIX ".eta_leak_1_s", kAdaptiveTermCount, 0.0, 1e3, false, false, "1/s"), \
                  [](Draft& d, std::size_t i) -> Ref { return &d.MEMBER.eta_leak_1_s[i]; }});      \
  list.push_back({real(PREFIX ".epsilon", kAdaptiveTermCount, 0.0, 1e6, true, false, ""),          \
                  [](Draft& d, std::size_t i) -> Ref { return &d.MEMBER.epsilon[i]; }});           \
  list.push_back({real(PREFIX ".rho_initial", kAdaptiveTermCount, 0.0, 1e12, false, false, ""),    \
                  [](Draft& d, std::size_t i) -> Ref { return &d.MEMBER.rho_initial[i]; }});       \
  list.push_back({real(PREFIX ".rho_max", kAdaptiveTermCount, 0.0, 1e12, false, false, ""),        \
                  [](Draft& d, std::size_t i) -> Ref { return &d.MEMBER.rho_max[i]; }});           \
  list.push_back(                                                                                  \
      {real(PREFIX ".inertia_scale_kg_m2", 3, 0.0, 1e8, true, false, "kg*m^2"),                    \
       [](Draft& d, std::size_t i) -> Ref { return &d.MEMBER.inertia_scale_kg_m2(at(i)); }});      \
  list.push_back({real(PREFIX ".max_robust_gain_1_s", 0, 0.0, kInf, false, false, "1/s"),          \
                  [](Draft& d, std::size_t) -> Ref { return &d.MEMBER.max_robust_gain_1_s; }});    \
  list.push_back(                                                                                  \
      {boolean(PREFIX ".freeze_adaptation_when_saturated"),                                        \
       [](Draft& d, std::size_t) -> Ref { return &d.MEMBER.freeze_adaptation_when_saturated; }})

std::vector<Field> build_fields() {
  std::vector<Field> list;
  list.reserve(64);
  // Top level: bus binding and loop timing.
  list.push_back({text("bus"), [](Draft& d, std::size_t) -> Ref { return &d.fw.bus; }, check_bus});
  list.push_back({real("rate_hz", 0, 10.0, 10000.0, false, false, "Hz"),
                  [](Draft& d, std::size_t) -> Ref { return &d.fw.rate_hz; }});
  list.push_back({real("encoder_deadline_fraction", 0, 0.05, 0.95, false, false, "of the period"),
                  [](Draft& d, std::size_t) -> Ref { return &d.fw.encoder_deadline_fraction; }});
  list.push_back({integer("heartbeat_period_ns", 0, 1e6, 1e10, "ns"),
                  [](Draft& d, std::size_t) -> Ref { return &d.fw.heartbeat_period_ns; }});
  // The control law and its gains.
  list.push_back({text("controller.law"),
                  [](Draft& d, std::size_t) -> Ref { return &d.fw.controller; }, check_law});
  EXC_ADAPTIVE_FIELDS("controller.adaptive", adaptive);
  EXC_ADAPTIVE_FIELDS("controller.adaptive-paper", adaptive_paper);
  list.push_back({real("controller.pd.gain_K", 3, 0.0, 1e9, false, false, "N*m*s/rad"),
                  [](Draft& d, std::size_t i) -> Ref { return &d.pd.gain_K(at(i)); }});
  list.push_back({real("controller.pd.upsilon_1_s", 3, 0.0, 1e4, true, false, "1/s"),
                  [](Draft& d, std::size_t i) -> Ref { return &d.pd.upsilon_1_s(at(i)); }});
  // Limits and node ids.
  list.push_back(
      {with_bound(real("limits.torque_Nm", 3, 0.0, 5.0e5, true, false, "N*m"), torque_bound),
       [](Draft& d, std::size_t i) -> Ref { return &d.fw.torque_limit_Nm(at(i)); }});
  list.push_back({integer("nodes.controller", 0, exc::hal::kControllerNode,
                          exc::hal::kControllerNode, "(node id)"),
                  [](Draft& d, std::size_t) -> Ref { return &d.fw.nodes.controller; }});
  list.push_back(
      {with_bound(integer("nodes.encoders", 3, 0x11, 0x13, "(node id)"), encoder_node_bound),
       [](Draft& d, std::size_t i) -> Ref { return &d.fw.nodes.encoders[i]; }});
  list.push_back({with_bound(integer("nodes.valves", 3, 0x21, 0x23, "(node id)"), valve_node_bound),
                  [](Draft& d, std::size_t i) -> Ref { return &d.fw.nodes.valves[i]; }});
  // Estimator.
  list.push_back({real("estimator.bandwidth_rad_s", 0, 0.0, 1e5, true, false, "rad/s"),
                  [](Draft& d, std::size_t) -> Ref { return &d.fw.estimator.bandwidth_rad_s; }});
  // Trajectory.
  list.push_back({real("trajectory.cycle_time_s", 0, 0.0, 3600.0, true, false, "s"),
                  [](Draft& d, std::size_t) -> Ref { return &d.fw.trajectory.cycle_time_s; }});
  list.push_back({real("trajectory.digging_time_s", 0, 0.0, 3600.0, true, false, "s"),
                  [](Draft& d, std::size_t) -> Ref { return &d.fw.trajectory.digging_time_s; }});
  list.push_back({integer("trajectory.cycle_count", 0, 1.0, 1000.0, "cycles"),
                  [](Draft& d, std::size_t) -> Ref { return &d.fw.trajectory.cycle_count; }});
  list.push_back(
      {real("trajectory.lead_in_speed_fraction", 0, 0.0, 1.0, true, false, "of the speed limit"),
       [](Draft& d, std::size_t) -> Ref { return &d.fw.trajectory.lead_in_speed_fraction; }});
  list.push_back(
      {real("trajectory.lead_in_min_time_s", 0, 0.0, 600.0, true, false, "s"),
       [](Draft& d, std::size_t) -> Ref { return &d.fw.trajectory.lead_in_min_time_s; }});
  list.push_back({grid(with_bound(real("trajectory.waypoints_rad", kCyclePhaseCount, -kTwoPi,
                                       kTwoPi, false, false, "rad"),
                                  waypoint_bound),
                       3),
                  [](Draft& d, std::size_t i) -> Ref {
                    return &d.fw.trajectory.waypoints_rad[i / 3](at(i % 3));
                  }});
  list.push_back(
      {real("trajectory.digging_split", 3, 0.0, 1.0, true, true, ""),
       [](Draft& d, std::size_t i) -> Ref { return &d.fw.trajectory.digging_split[i]; }});
  list.push_back({real("trajectory.other_split", 4, 0.0, 1.0, true, true, ""),
                  [](Draft& d, std::size_t i) -> Ref { return &d.fw.trajectory.other_split[i]; }});
  // Supervisor (ranges as exc::fw::validate(SupervisorConfig), docs/safety.md).
  list.push_back(
      {integer("supervisor.encoder_missing_cycles_max", 0, 1, 1000, "cycles"),
       [](Draft& d, std::size_t) -> Ref { return &d.fw.supervisor.encoder_missing_cycles_max; }});
  list.push_back(
      {integer("supervisor.encoder_stale_count_max", 0, 0, 1000, "samples"),
       [](Draft& d, std::size_t) -> Ref { return &d.fw.supervisor.encoder_stale_count_max; }});
  list.push_back(
      {integer("supervisor.heartbeat_period_ns", 0, 1e6, 1e10, "ns"),
       [](Draft& d, std::size_t) -> Ref { return &d.fw.supervisor.heartbeat_period_ns; }});
  list.push_back(
      {integer("supervisor.heartbeat_lost_periods", 0, 1, 100, "periods"),
       [](Draft& d, std::size_t) -> Ref { return &d.fw.supervisor.heartbeat_lost_periods; }});
  list.push_back(
      {real("supervisor.joint_min_rad", 3, -kTwoPi, kTwoPi, false, false, "rad"),
       [](Draft& d, std::size_t i) -> Ref { return &d.fw.supervisor.joint_min_rad[i]; }});
  list.push_back(
      {real("supervisor.joint_max_rad", 3, -kTwoPi, kTwoPi, false, false, "rad"),
       [](Draft& d, std::size_t i) -> Ref { return &d.fw.supervisor.joint_max_rad[i]; }});
  list.push_back(
      {real("supervisor.joint_limit_margin_rad", 0, 0.0, 0.5, false, false, "rad"),
       [](Draft& d, std::size_t) -> Ref { return &d.fw.supervisor.joint_limit_margin_rad; }});
  list.push_back(
      {real("supervisor.tracking_error_max_rad", 3, 0.0, 3.2, true, false, "rad"),
       [](Draft& d, std::size_t i) -> Ref { return &d.fw.supervisor.tracking_error_max_rad[i]; }});
  list.push_back(
      {integer("supervisor.saturation_cycles_max", 0, 1, 100000, "cycles"),
       [](Draft& d, std::size_t) -> Ref { return &d.fw.supervisor.saturation_cycles_max; }});
  list.push_back(
      {integer("supervisor.overruns_in_window_max", 0, 0, 100000, "overruns"),
       [](Draft& d, std::size_t) -> Ref { return &d.fw.supervisor.overruns_in_window_max; }});
  list.push_back(
      {integer("supervisor.overrun_window_cycles", 0, 1, kOverrunWindowMax, "cycles"),
       [](Draft& d, std::size_t) -> Ref { return &d.fw.supervisor.overrun_window_cycles; }});
  list.push_back({integer("supervisor.data_valid_cycles", 0, 1, 100000, "cycles"),
                  [](Draft& d, std::size_t) -> Ref { return &d.fw.supervisor.data_valid_cycles; }});
  return list;
}
#undef EXC_ADAPTIVE_FIELDS

struct Schema {
  std::vector<Field> fields = build_fields();
  std::vector<ConfigFieldInfo> infos;
  Schema() {
    infos.reserve(fields.size());
    for (const Field& field : fields) {
      infos.push_back(field.info);
    }
  }
};

const Schema& schema() {
  static const Schema instance;
  return instance;
}

constexpr std::array<std::string_view, 9> kSections{"controller",
                                                    "controller.adaptive",
                                                    "controller.adaptive-paper",
                                                    "controller.pd",
                                                    "limits",
                                                    "nodes",
                                                    "estimator",
                                                    "trajectory",
                                                    "supervisor"};

const Field* find_field(std::string_view path) {
  for (const Field& field : schema().fields) {
    if (field.info.path == path) {
      return &field;
    }
  }
  return nullptr;
}

bool is_section(std::string_view path) {
  return std::find(kSections.begin(), kSections.end(), path) != kSections.end();
}

std::string_view section_of(std::string_view path) {
  const auto dot = path.rfind('.');
  return dot == std::string_view::npos ? std::string_view{} : path.substr(0, dot);
}

std::size_t edit_distance(std::string_view a, std::string_view b) {
  std::vector<std::size_t> row(b.size() + 1);
  for (std::size_t j = 0; j <= b.size(); ++j) {
    row[j] = j;
  }
  for (std::size_t i = 1; i <= a.size(); ++i) {
    std::size_t diagonal = row[0];
    row[0] = i;
    for (std::size_t j = 1; j <= b.size(); ++j) {
      const std::size_t above = row[j];
      row[j] = std::min({row[j] + 1, row[j - 1] + 1, diagonal + (a[i - 1] == b[j - 1] ? 0U : 1U)});
      diagonal = above;
    }
  }
  return row[b.size()];
}

/// A known key of the same section close to `path` (typo hint), or "".
std::string suggestion(std::string_view path) {
  if (path.size() > 200) {
    return {};
  }
  const std::string_view section = section_of(path);
  std::string best;
  std::size_t best_distance = 3;
  const auto consider = [&](std::string_view candidate) {
    if (section_of(candidate) != section) {
      return;
    }
    const std::size_t distance = edit_distance(path, candidate);
    if (distance < best_distance) {
      best_distance = distance;
      best = std::string(candidate);
    }
  };
  for (const Field& field : schema().fields) {
    consider(field.info.path);
  }
  for (std::string_view candidate : kSections) {
    consider(candidate);
  }
  return best;
}

/// `text` for a message: at most `limit` bytes, control characters as '?' (a configuration file
/// must not be able to put terminal escapes into the journal).
std::string printable(std::string_view text, std::size_t limit = 120) {
  std::string out(text.substr(0, limit));
  for (char& c : out) {
    if (static_cast<unsigned char>(c) < 0x20 || c == 0x7F) {
      c = '?';
    }
  }
  if (text.size() > limit) {
    out += "...";
  }
  return out;
}

std::string number_text(double value) {
  std::array<char, 40> buffer{};
  std::snprintf(buffer.data(), buffer.size(), "%.10g", value);
  return buffer.data();
}

std::string range_text(const ConfigFieldInfo& info, std::size_t element) {
  const double low = info.low_of(element);
  const double high = info.high_of(element);
  std::string text;
  if (low == high) {
    text = number_text(low);
    if (info.unit == "(node id)") {
      std::array<char, 16> hex{};
      std::snprintf(hex.data(), hex.size(), " (0x%02X)", static_cast<unsigned>(low));
      text += hex.data();
      text += "; node ids are fixed by the protocol (exc/hal/protocol.hpp, docs/protocol.md)";
    }
    return text;
  }
  text = std::string(info.low_open ? "(" : "[") + number_text(low) + ", " + number_text(high) +
         (info.high_open ? ")" : "]");
  if (!info.unit.empty() && info.unit != "(node id)") {
    text.append(" ").append(info.unit);
  }
  return text;
}

bool in_range(const ConfigFieldInfo& info, std::size_t element, double value) noexcept {
  const double low = info.low_of(element);
  const double high = info.high_of(element);
  const bool low_ok = info.low_open ? value > low : value >= low;
  const bool high_ok = info.high_open ? value < high : value <= high;
  return low_ok && high_ok;  // NaN fails both
}

std::string_view type_name(const toml::node& node) {
  switch (node.type()) {
    case toml::node_type::table:
      return "a table";
    case toml::node_type::array:
      return "an array";
    case toml::node_type::string:
      return "a string";
    case toml::node_type::integer:
      return "an integer";
    case toml::node_type::floating_point:
      return "a float";
    case toml::node_type::boolean:
      return "a boolean";
    case toml::node_type::date:
    case toml::node_type::time:
    case toml::node_type::date_time:
      return "a date/time";
    case toml::node_type::none:
      break;
  }
  return "nothing";
}

std::string_view expected_name(ConfigValueKind kind) {
  switch (kind) {
    case ConfigValueKind::Real:
      return "a number";
    case ConfigValueKind::Integer:
      return "an integer";
    case ConfigValueKind::Boolean:
      return "a boolean (true/false)";
    case ConfigValueKind::Text:
      return "a string";
  }
  return "a value";
}

/// Problems found, reported in file order (toml++ iterates tables by key, not by line).
class Errors {
 public:
  explicit Errors(std::string_view source) : source_(source) {}

  void add(const toml::source_region* where, std::string_view what) {
    ++count_;
    if (count_ > kMaxErrors) {
      return;
    }
    Entry entry;
    entry.text = source_;
    if (where != nullptr && where->begin.line > 0) {
      entry.line = where->begin.line;
      entry.column = where->begin.column;
      entry.text += ':' + std::to_string(entry.line) + ':' + std::to_string(entry.column);
    }
    entry.text.append(": ").append(what);
    entries_.push_back(std::move(entry));
  }
  void add(const toml::node& node, std::string_view what) { add(&node.source(), what); }

  [[nodiscard]] bool empty() const noexcept { return count_ == 0; }
  std::string take() {
    // Positionless problems (overrides, cross-field rules) come last.
    std::stable_sort(entries_.begin(), entries_.end(), [](const Entry& a, const Entry& b) {
      const auto key = [](const Entry& e) {
        return std::pair{e.line == 0 ? std::numeric_limits<std::uint32_t>::max() : e.line,
                         e.column};
      };
      return key(a) < key(b);
    });
    std::string text;
    for (const Entry& entry : entries_) {
      text += (text.empty() ? "" : "\n") + entry.text;
    }
    if (count_ > kMaxErrors) {
      text +=
          "\n" + source_ + ": ... and " + std::to_string(count_ - kMaxErrors) + " more problems";
    }
    return text;
  }

 private:
  struct Entry {
    std::uint32_t line = 0;
    std::uint32_t column = 0;
    std::string text;
  };
  std::string source_;
  std::vector<Entry> entries_;
  std::size_t count_ = 0;
};

// ---- Reading values

/// Store one checked number/flag/text into the field's storage.
void store_number(const Ref& ref, double real_value, std::int64_t integer_value) {
  std::visit(
      [&](auto* target) {
        using T = std::remove_pointer_t<decltype(target)>;
        if constexpr (std::is_same_v<T, double>) {
          *target = real_value;
        } else if constexpr (std::is_same_v<T, std::int64_t> || std::is_same_v<T, std::uint32_t> ||
                             std::is_same_v<T, std::uint8_t>) {
          *target = static_cast<T>(integer_value);  // in range: checked against the schema
        }
      },
      ref);
}

/// Check `node` as value `element` of `field` and store it. Returns the problem or "".
std::string read_value(const Field& field, std::size_t element, const toml::node& node,
                       Draft& draft) {
  const ConfigFieldInfo& info = field.info;
  const std::string name = config_value_name(info, element);
  const auto wrong_type = [&] {
    return name + ": expected " + std::string(expected_name(info.kind)) + ", got " +
           std::string(type_name(node));
  };
  switch (info.kind) {
    case ConfigValueKind::Real: {
      double value = 0.0;
      if (const auto* floating = node.as_floating_point()) {
        value = floating->get();
      } else if (const auto* whole = node.as_integer()) {
        value = static_cast<double>(whole->get());
      } else {
        return wrong_type();
      }
      if (!in_range(info, element, value)) {
        return name + " = " + number_text(value) + ": out of range; allowed " +
               range_text(info, element);
      }
      store_number(field.ref(draft, element), value, 0);
      return {};
    }
    case ConfigValueKind::Integer: {
      const auto* whole = node.as_integer();
      if (whole == nullptr) {
        return wrong_type();
      }
      const std::int64_t value = whole->get();
      if (!in_range(info, element, static_cast<double>(value))) {
        return name + " = " + std::to_string(value) + ": out of range; allowed " +
               range_text(info, element);
      }
      store_number(field.ref(draft, element), 0.0, value);
      return {};
    }
    case ConfigValueKind::Boolean: {
      const auto* flag = node.as_boolean();
      if (flag == nullptr) {
        return wrong_type();
      }
      *std::get<bool*>(field.ref(draft, element)) = flag->get();
      return {};
    }
    case ConfigValueKind::Text: {
      const auto* string = node.as_string();
      if (string == nullptr) {
        return wrong_type();
      }
      const std::string& value = string->get();
      if (field.check_text != nullptr) {
        if (const char* allowed = field.check_text(value); allowed != nullptr) {
          return name + " = \"" + printable(value, 64) + "\": not allowed; allowed " + allowed;
        }
      }
      *std::get<std::string*>(field.ref(draft, element)) = value;
      return {};
    }
  }
  return name + ": unsupported";
}

void read_field(const Field& field, const toml::node& node, Draft& draft, Errors& errors) {
  const ConfigFieldInfo& info = field.info;
  const auto check = [&](std::size_t element, const toml::node& value) {
    if (std::string problem = read_value(field, element, value, draft); !problem.empty()) {
      errors.add(value, problem);
    }
  };
  if (info.elements == 0) {
    check(0, node);
    return;
  }
  const std::string path(info.path);
  const auto* array = node.as_array();
  const std::string shape = info.columns == 0 ? std::to_string(info.elements) + " values"
                                              : std::to_string(info.elements) + " arrays of " +
                                                    std::to_string(info.columns) + " values";
  if (array == nullptr) {
    errors.add(node,
               path + ": expected an array of " + shape + ", got " + std::string(type_name(node)));
    return;
  }
  if (array->size() != info.elements) {
    errors.add(node, path + ": expected an array of " + shape + ", got " +
                         std::to_string(array->size()) + " entries");
    return;
  }
  for (std::size_t row = 0; row < info.elements; ++row) {
    const toml::node& entry = *array->get(row);
    if (info.columns == 0) {
      check(row, entry);
      continue;
    }
    const auto* inner = entry.as_array();
    if (inner == nullptr || inner->size() != info.columns) {
      errors.add(entry, path + "[" + std::to_string(row) + "]: expected an array of " +
                            std::to_string(info.columns) + " values");
      continue;
    }
    for (std::size_t column = 0; column < info.columns; ++column) {
      check(row * info.columns + column, *inner->get(column));
    }
  }
}

void read_table(const toml::table& table, const std::string& section, Draft& draft, Errors& errors,
                int depth) {
  for (const auto& [key, node] : table) {
    const std::string_view key_text = key.str();
    const std::string path =
        section.empty() ? std::string(key_text) : section + "." + std::string(key_text);
    const toml::source_region* where = &key.source();
    const bool plain_key =
        !key_text.empty() && key_text.find_first_of(".[]\"' ") == std::string_view::npos;
    if (plain_key) {
      if (const Field* field = find_field(path); field != nullptr) {
        read_field(*field, node, draft, errors);
        continue;
      }
      if (is_section(path)) {
        if (const auto* sub = node.as_table(); sub != nullptr && depth < 4) {
          read_table(*sub, path, draft, errors, depth + 1);
        } else {
          errors.add(where,
                     path + ": must be a table ([" + path + "]), got " +
                         std::string(type_name(node)) +
                         (path == "controller" ? "; the law is chosen with controller.law" : ""));
        }
        continue;
      }
    }
    std::string message = printable(path) + ": unknown key";
    if (const std::string hint = plain_key ? suggestion(path) : std::string{}; !hint.empty()) {
      message += " (did you mean " + hint + "?)";
    }
    errors.add(where, message);
  }
}

/// Text of `value` for to_toml().
std::string toml_value(const Ref& ref) {
  return std::visit(
      [](auto* target) -> std::string {
        using T = std::remove_pointer_t<decltype(target)>;
        if constexpr (std::is_same_v<T, double>) {
          std::array<char, 40> buffer{};
          if (std::isinf(*target)) {
            return *target > 0 ? "inf" : "-inf";
          }
          std::snprintf(buffer.data(), buffer.size(), "%.17g", *target);
          return buffer.data();
        } else if constexpr (std::is_same_v<T, bool>) {
          return *target ? "true" : "false";
        } else if constexpr (std::is_same_v<T, std::string>) {
          std::string quoted = "\"";
          for (const char c : *target) {
            if (c == '"' || c == '\\') {
              quoted += '\\';
              quoted += c;
            } else if (static_cast<unsigned char>(c) < 0x20 || c == 0x7F) {
              std::array<char, 8> escape{};
              std::snprintf(escape.data(), escape.size(), "\\u%04X",
                            static_cast<unsigned>(static_cast<unsigned char>(c)));
              quoted += escape.data();
            } else {
              quoted += c;
            }
          }
          return quoted + "\"";
        } else {
          return std::to_string(static_cast<std::int64_t>(*target));
        }
      },
      ref);
}

std::string prefixed(std::string_view prefix, std::string_view message) {
  return std::string(prefix) + std::string(message);
}

// toml++ 3.3.0 reaches __builtin_unreachable() on some non-ASCII input (upstream issue
// marzer/tomlplusplus#295, found by the fuzzers): refuse any byte >= 0x80 before parsing, naming
// where it is. Configuration files are ASCII.
std::optional<std::string> find_non_ascii(std::string_view text, std::string_view source) {
  std::size_t line = 1;
  std::size_t column = 1;
  for (const char character : text) {
    const auto byte = static_cast<unsigned char>(character);
    if (byte >= 0x80U) {
      char hex[8];
      std::snprintf(hex, sizeof(hex), "0x%02X", static_cast<unsigned>(byte));
      return std::string(source) + ":" + std::to_string(line) + ":" + std::to_string(column) +
             ": non-ASCII byte " + hex + ": the file must be plain ASCII";
    }
    if (character == '\n') {
      ++line;
      column = 1;
    } else {
      ++column;
    }
  }
  return std::nullopt;
}

FirmwareConfigResult parse_impl(std::string_view toml_text, const ConfigOverrides& overrides,
                                std::string_view source_name) {
  FirmwareConfigResult result;
  Errors errors(source_name);
  Draft draft;

  if (auto non_ascii = find_non_ascii(toml_text, source_name)) {
    result.error = *non_ascii;
    return result;
  }
  toml::parse_result parsed = toml::parse(toml_text, source_name);
  if (!parsed) {
    const toml::parse_error& failure = parsed.error();
    errors.add(&failure.source(), "TOML syntax error: " + std::string(failure.description()));
    result.error = errors.take();
    return result;
  }
  read_table(parsed.table(), std::string{}, draft, errors, 0);

  // Command-line overrides, checked like the file's values.
  const auto override_text = [&](const std::optional<std::string>& value, std::string_view path,
                                 std::string_view flag) {
    if (!value) {
      return;
    }
    const Field& field = *find_field(path);
    if (const char* allowed = field.check_text(*value); allowed != nullptr) {
      errors.add(nullptr, std::string(path) + " (" + std::string(flag) + ") = \"" +
                              printable(*value, 64) + "\": not allowed; allowed " + allowed);
      return;
    }
    *std::get<std::string*>(field.ref(draft, 0)) = *value;
  };
  override_text(overrides.bus, "bus", "--bus");
  override_text(overrides.controller, "controller.law", "--controller");
  const auto override_number = [&](const auto& value, std::string_view path,
                                   std::string_view flag) {
    if (!value) {
      return;
    }
    const Field& field = *find_field(path);
    const auto number = static_cast<double>(*value);
    if (!in_range(field.info, 0, number)) {
      errors.add(nullptr, std::string(path) + " (" + std::string(flag) +
                              ") = " + number_text(number) + ": out of range; allowed " +
                              range_text(field.info, 0));
      return;
    }
    store_number(field.ref(draft, 0), number, static_cast<std::int64_t>(*value));
  };
  override_number(overrides.rate_hz, "rate_hz", "--rate-hz");
  override_number(overrides.encoder_deadline_fraction, "encoder_deadline_fraction",
                  "--encoder-deadline");
  override_number(overrides.cycle_count, "trajectory.cycle_count", "--cycles");

  if (!errors.empty()) {
    result.error = errors.take();
    return result;
  }

  FirmwareConfig& config = draft.fw;
  config.adaptive = config.controller == "adaptive-paper" ? draft.adaptive_paper : draft.adaptive;
  config.adaptive.torque_limit_Nm = config.torque_limit_Nm;
  config.pd = draft.pd;
  config.pd.torque_limit_Nm = config.torque_limit_Nm;
  if (std::string problem = validate(config); !problem.empty()) {
    errors.add(nullptr, problem);
    result.error = errors.take();
    return result;
  }
  result.config = std::move(config);
  return result;
}

}  // namespace

std::int64_t FirmwareConfig::period_ns() const noexcept {
  if (!std::isfinite(rate_hz) || rate_hz <= 0.0) {
    return 0;
  }
  return static_cast<std::int64_t>(std::llround(1e9 / rate_hz));
}

std::int64_t FirmwareConfig::encoder_deadline_offset_ns() const noexcept {
  return static_cast<std::int64_t>(
      std::llround(static_cast<double>(period_ns()) * encoder_deadline_fraction));
}

std::span<const ConfigFieldInfo> firmware_config_fields() noexcept {
  return schema().infos;
}

std::string config_value_name(const ConfigFieldInfo& field, std::size_t element) {
  std::string name(field.path);
  if (field.elements == 0) {
    return name;
  }
  if (field.columns == 0) {
    return name + "[" + std::to_string(element) + "]";
  }
  return name + "[" + std::to_string(element / field.columns) + "][" +
         std::to_string(element % field.columns) + "]";
}

std::string validate(const FirmwareConfig& config) {
  try {
    if (const char* allowed = check_bus(config.bus); allowed != nullptr) {
      return "bus = \"" + printable(config.bus, 64) + "\": not allowed; allowed " + allowed;
    }
    if (const char* allowed = check_law(config.controller); allowed != nullptr) {
      return "controller.law = \"" + printable(config.controller, 64) +
             "\": not allowed; allowed " + allowed;
    }
    // Every numeric value against its schema range (a FirmwareConfig built in code, too).
    Draft draft;
    draft.fw = config;
    draft.adaptive = config.adaptive;
    draft.adaptive_paper = config.adaptive;
    draft.pd = config.pd;
    const std::string_view active = config.controller == "pd"         ? "controller.pd"
                                    : config.controller == "adaptive" ? "controller.adaptive"
                                                                      : "controller.adaptive-paper";
    for (const Field& field : schema().fields) {
      const std::string_view section = section_of(field.info.path);
      if (section.starts_with("controller.") && section != active) {
        continue;
      }
      if (field.info.kind != ConfigValueKind::Real && field.info.kind != ConfigValueKind::Integer) {
        continue;
      }
      for (std::size_t element = 0; element < field.info.value_count(); ++element) {
        const double value = std::visit(
            [](auto* target) -> double {
              using T = std::remove_pointer_t<decltype(target)>;
              if constexpr (std::is_same_v<T, bool> || std::is_same_v<T, std::string>) {
                return 0.0;
              } else {
                return static_cast<double>(*target);
              }
            },
            field.ref(draft, element));
        if (!in_range(field.info, element, value)) {
          return config_value_name(field.info, element) + " = " + number_text(value) +
                 ": out of range; allowed " + range_text(field.info, element);
        }
      }
    }
    // Each component's own cross-field rules.
    if (config.controller == "pd") {
      if (const char* problem = config.pd.validate(); problem != nullptr) {
        return prefixed("controller.pd.", problem);
      }
    } else if (const char* problem = config.adaptive.validate(); problem != nullptr) {
      return prefixed(std::string(active) + ".", problem);
    }
    if (const char* problem = JointEstimator::validate(config.estimator); problem != nullptr) {
      return prefixed("estimator.", problem);
    }
    if (const char* problem = config.trajectory.validate(); problem != nullptr) {
      return prefixed("trajectory.", problem);
    }
    if (const std::string_view problem = validate(config.supervisor); !problem.empty()) {
      return std::string(problem);
    }
    if (const std::string_view problem = validate(executive_config(config)); !problem.empty()) {
      return "rate_hz/encoder_deadline_fraction/heartbeat_period_ns: " + std::string(problem);
    }
    return {};
  } catch (...) {
    return "configuration: out of memory while validating";
  }
}

FirmwareConfigResult parse_firmware_config(std::string_view toml_text,
                                           const ConfigOverrides& overrides,
                                           std::string_view source_name) {
  try {
    return parse_impl(toml_text, overrides, source_name);
  } catch (...) {
    FirmwareConfigResult result;
    result.error = std::string(source_name) + ": out of memory while reading the configuration";
    return result;
  }
}

FirmwareConfigResult load_firmware_config(const std::string& path,
                                          const ConfigOverrides& overrides) {
  try {
    FirmwareConfigResult result;
    std::FILE* file = std::fopen(path.c_str(), "rb");
    if (file == nullptr) {
      result.error =
          path + ": cannot open the configuration file: " + std::generic_category().message(errno);
      return result;
    }
    std::string text;
    std::array<char, 4096> buffer{};
    bool too_large = false;
    bool read_error = false;
    while (true) {
      const std::size_t got = std::fread(buffer.data(), 1, buffer.size(), file);
      text.append(buffer.data(), got);
      if (text.size() > kMaxFileBytes) {
        too_large = true;
        break;
      }
      if (got < buffer.size()) {
        read_error = std::ferror(file) != 0;
        break;
      }
    }
    std::fclose(file);
    if (too_large) {
      result.error = path + ": configuration file larger than 1 MiB";
      return result;
    }
    if (read_error) {
      result.error = path + ": cannot read the configuration file";
      return result;
    }
    return parse_impl(text, overrides, path);
  } catch (...) {
    FirmwareConfigResult result;
    result.error = path + ": out of memory while reading the configuration";
    return result;
  }
}

std::string to_toml(const FirmwareConfig& config) {
  Draft draft;
  draft.fw = config;
  draft.adaptive = config.adaptive;
  draft.adaptive_paper = config.adaptive;
  draft.pd = config.pd;
  const std::string_view active = config.controller == "pd"         ? "controller.pd"
                                  : config.controller == "adaptive" ? "controller.adaptive"
                                                                    : "controller.adaptive-paper";
  std::string out = "# excavator-fw configuration (effective values)\n";
  std::string_view current_section;
  for (const Field& field : schema().fields) {
    const std::string_view path = field.info.path;
    std::string_view section = section_of(path);
    if (section.starts_with("controller.") && section != active) {
      continue;
    }
    if (section != current_section) {
      out += "\n[" + std::string(section) + "]\n";
      current_section = section;
    }
    out += std::string(path.substr(section.empty() ? 0 : section.size() + 1)) + " = ";
    const ConfigFieldInfo& info = field.info;
    if (info.elements == 0) {
      out += toml_value(field.ref(draft, 0));
    } else {
      out += '[';
      for (std::size_t row = 0; row < info.elements; ++row) {
        out += row == 0 ? "" : ", ";
        if (info.columns == 0) {
          out += toml_value(field.ref(draft, row));
          continue;
        }
        out += '[';
        for (std::size_t column = 0; column < info.columns; ++column) {
          out += column == 0 ? "" : ", ";
          out += toml_value(field.ref(draft, row * info.columns + column));
        }
        out += ']';
      }
      out += ']';
    }
    out += '\n';
  }
  return out;
}

ExecutiveConfig executive_config(const FirmwareConfig& config) {
  ExecutiveConfig executive;
  executive.period_ns = config.period_ns();
  executive.encoder_deadline_offset_ns = config.encoder_deadline_offset_ns();
  executive.heartbeat_period_ns = config.heartbeat_period_ns;
  executive.trajectory = config.trajectory;
  executive.estimator = config.estimator;
  executive.supervisor = config.supervisor;
  return executive;
}

ConfigArguments split_config_arguments(int argc, const char* const* argv) {
  ConfigArguments result;
  try {
    for (int i = 1; i < argc; ++i) {
      const std::string_view arg = argv[i] != nullptr ? argv[i] : "";
      if (arg == "--check-config") {
        result.check_only = true;
      } else if (arg == "--config") {
        if (i + 1 >= argc || argv[i + 1] == nullptr || argv[i + 1][0] == '\0') {
          result.error = "--config: missing value (a TOML file, see docs/deploy.md)";
          return result;
        }
        result.config_path = argv[++i];
      } else if (arg.starts_with("--config=")) {
        result.config_path = std::string(arg.substr(9));
        if (result.config_path.empty()) {
          result.error = "--config: missing value (a TOML file, see docs/deploy.md)";
          return result;
        }
      } else {
        result.rest.emplace_back(arg);
      }
    }
  } catch (...) {
    result.error = "out of memory while reading the command line";
  }
  return result;
}

std::unique_ptr<ControlLaw> make_configured_law(const FirmwareConfig& config) {
  if (!validate(config).empty()) {
    return nullptr;
  }
  if (config.controller == "pd") {
    PdConfig pd = config.pd;
    pd.name = "pd";
    pd.torque_limit_Nm = config.torque_limit_Nm;
    return std::unique_ptr<ControlLaw>(new (std::nothrow) PdLaw(pd));
  }
  RobustAdaptiveConfig adaptive = config.adaptive;
  adaptive.name = config.controller == "adaptive" ? "adaptive" : "adaptive-paper";
  adaptive.torque_limit_Nm = config.torque_limit_Nm;
  return std::unique_ptr<ControlLaw>(new (std::nothrow) RobustAdaptiveLaw(adaptive));
}

}  // namespace exc::fw
