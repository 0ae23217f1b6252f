// excavator-plant: the software plant node. Emulates the three encoders and the three valve drivers
// on a CAN port (exc::hal::PlantBus) and integrates the arm (exc::sim::ArmPlant) in real time: it
// waits for frames with a deadline, integrates to the wall clock in fixed 1 ms steps, answers each
// SYNC with the encoder positions at that instant (the last step extrapolated to now) and applies
// the valve demands through an actuator model. docs/hil.md.
#include <poll.h>
#include <sched.h>
#include <sys/mman.h>
#include <unistd.h>

#include <algorithm>
#include <array>
#include <atomic>
#include <cerrno>
#include <charconv>
#include <cmath>
#include <csignal>
#include <cstdint>
#include <cstdio>
#include <cstdlib>
#include <cstring>
#include <ctime>
#include <limits>
#include <optional>
#include <string>
#include <string_view>
#include <vector>

#include <Eigen/LU>

#include "exc/hal/can_port_factory.hpp"
#include "exc/hal/clock.hpp"
#include "exc/hal/plant_bus.hpp"
#include "exc/hal/protocol.hpp"
#include "exc/sim/arm_parameters.hpp"
#include "exc/sim/arm_plant.hpp"
#include "exc/sim/soil_model.hpp"
#include "fault_port.hpp"

namespace {

using exc::hal::Joint;
using exc::hal::kJointCount;
using exc::sim::Vec3;

constexpr std::int64_t kStepNs = 1'000'000;  // integration step: 1 ms
constexpr double kStepS = 1.0e-3;
/// Start pose: the digging trajectory's start (its Return waypoint, DiggingCycleConfig in
/// firmware/include/exc/fw/trajectory.hpp). The firmware's lead-in starts from any pose in range.
const Vec3 kDefaultStartRad{0.300, -0.900, -1.000};

struct Options {
  std::string bus;
  int case_number = 2;
  double duration_s = 0.0;
  std::string log_path;
  std::string telemetry_path;
  bool soil = true;
  exc::sim::FaultInjection faults{};
  int freeze_joint = -1;
  double freeze_at_s = 0.0;
  double exit_at_s = -1.0;
  double valve_lag_ms = 0.0;
  double command_timeout_ms = 10.0;
  double controller_heartbeat_timeout_ms = 300.0;
  Vec3 start_rad = kDefaultStartRad;
  /// Longest wait without a frame [ns]: the PlantBus timers (command timeout, heartbeats) run at
  /// least this often. Integration is in 1 ms steps to the wall clock whatever this is.
  std::int64_t idle_wake_ns = 1'000'000;
  int priority = 70;  ///< SCHED_FIFO priority; 0 = stay SCHED_OTHER (--no-rt)
};

constexpr const char* kUsage =
    "usage: excavator-plant --bus socketcan:IF|udp:LOCAL:REMOTE [options]\n"
    "  --case 1|2|3                     paper case (parameter set, payload); default 2\n"
    "  --duration-s S                   run time, 0 = until SIGINT/SIGTERM (0..86400)\n"
    "  --log FILE.csv                   t, theta, theta_dot, tau applied, every 1 ms step\n"
    "  --telemetry FILE.json            counters, hold events and final state at exit\n"
    "  --no-soil                        no soil force\n"
    "  --start-rad B,S,K                start pose [rad] (default 0.3,-0.9,-1.0)\n"
    "  --valve-lag-ms T                 first-order lag of the applied torque (0..1000, 0 = none)\n"
    "  --command-timeout-ms T           valve command timeout -> hold (1..10000, default 10)\n"
    "  --controller-heartbeat-timeout-ms T  valves hold when 0x701 is lost (0 = off, default 300)\n"
    "  --drop-rate P  --corrupt-rate P  fraction of sent frames lost / with one bit flipped "
    "(0..1)\n"
    "  --delay-us D                     every sent frame delayed (0..100000)\n"
    "  --garbage-hz F                   random invalid frames per second from the first SYNC on\n"
    "                                   (0..100000)\n"
    "  --seed N                         random seed of the fault injection (default 1)\n"
    "  --freeze-encoder JOINT@T         boom|stick|bucket keeps reporting its angle at T s\n"
    "  --stop-heartbeat-at T            no heartbeats from T s on\n"
    "  --exit-at T                      abrupt exit at T s (like a crash: no telemetry)\n"
    "  --idle-wake-ms T                 longest wait without a frame (1..100, default 1)\n"
    "  --priority P                     SCHED_FIFO priority 1..99 (default 70, below the "
    "firmware)\n"
    "  --no-rt                          stay SCHED_OTHER, no mlockall\n";

std::atomic<int> g_stop{0};
extern "C" void on_signal(int number) {
  g_stop.store(number, std::memory_order_relaxed);
}

[[noreturn]] void fail(const std::string& message) {
  std::fprintf(stderr, "excavator-plant: %s\n", message.c_str());
  std::exit(2);
}

double parse_double(std::string_view option, std::string_view text, double min, double max) {
  double value = 0.0;
  const auto* end = text.data() + text.size();
  const auto result = std::from_chars(text.data(), end, value);
  if (result.ec != std::errc() || result.ptr != end || !std::isfinite(value) || value < min ||
      value > max) {
    char range[64];
    std::snprintf(range, sizeof range, "[%g, %g]", min, max);
    fail(std::string(option) + ": '" + std::string(text) + "' is not a number in " + range);
  }
  return value;
}

Options parse(int argc, char** argv) {
  Options options;
  for (int i = 1; i < argc; ++i) {
    std::string_view arg = argv[i];
    std::string_view value;
    bool has_inline = false;
    if (const auto eq = arg.find('='); arg.starts_with("--") && eq != std::string_view::npos) {
      value = arg.substr(eq + 1);
      arg = arg.substr(0, eq);
      has_inline = true;
    }
    auto next = [&]() -> std::string_view {
      if (has_inline) {
        return value;
      }
      if (i + 1 >= argc) {
        fail(std::string(arg) + ": missing value");
      }
      return argv[++i];
    };
    if (arg == "--help" || arg == "-h") {
      std::fputs(kUsage, stdout);
      std::exit(0);
    } else if (arg == "--bus") {
      options.bus = next();
    } else if (arg == "--case") {
      const double c = parse_double(arg, next(), 1, 3);
      if (c != std::floor(c)) {
        fail("--case: must be 1, 2 or 3");
      }
      options.case_number = static_cast<int>(c);
    } else if (arg == "--duration-s") {
      options.duration_s = parse_double(arg, next(), 0.0, 86400.0);
    } else if (arg == "--log") {
      options.log_path = next();
    } else if (arg == "--telemetry") {
      options.telemetry_path = next();
    } else if (arg == "--no-soil") {
      options.soil = false;
    } else if (arg == "--start-rad") {
      const std::string text(next());
      std::array<double, 3> q{};
      std::size_t start = 0;
      for (std::size_t j = 0; j < 3; ++j) {
        const std::size_t comma = text.find(',', start);
        if ((j < 2) != (comma != std::string::npos)) {
          fail("--start-rad: expected three comma-separated angles B,S,K [rad]");
        }
        const std::string part =
            text.substr(start, comma == std::string::npos ? std::string::npos : comma - start);
        q[j] = parse_double(arg, part, -3.2, 3.2);
        start = comma + 1;
      }
      options.start_rad = Vec3{q[0], q[1], q[2]};
    } else if (arg == "--valve-lag-ms") {
      options.valve_lag_ms = parse_double(arg, next(), 0.0, 1000.0);
    } else if (arg == "--command-timeout-ms") {
      options.command_timeout_ms = parse_double(arg, next(), 1.0, 10000.0);
    } else if (arg == "--controller-heartbeat-timeout-ms") {
      options.controller_heartbeat_timeout_ms = parse_double(arg, next(), 0.0, 60000.0);
    } else if (arg == "--drop-rate") {
      options.faults.drop_rate = parse_double(arg, next(), 0.0, 1.0);
    } else if (arg == "--corrupt-rate") {
      options.faults.corrupt_rate = parse_double(arg, next(), 0.0, 1.0);
    } else if (arg == "--delay-us") {
      options.faults.delay_ns =
          static_cast<std::int64_t>(parse_double(arg, next(), 0.0, 100000.0) * 1000.0);
    } else if (arg == "--garbage-hz") {
      options.faults.garbage_hz = parse_double(arg, next(), 0.0, 100000.0);
    } else if (arg == "--seed") {
      options.faults.seed = static_cast<std::uint64_t>(parse_double(arg, next(), 0.0, 1.0e15));
    } else if (arg == "--freeze-encoder") {
      const std::string text(next());
      const std::size_t at = text.find('@');
      if (at == std::string::npos) {
        fail("--freeze-encoder: expected JOINT@T, JOINT = boom|stick|bucket, T [s]");
      }
      const std::string joint = text.substr(0, at);
      for (std::size_t j = 0; j < kJointCount; ++j) {
        if (joint == exc::hal::kJointNames[j]) {
          options.freeze_joint = static_cast<int>(j);
        }
      }
      if (options.freeze_joint < 0) {
        fail("--freeze-encoder: joint '" + joint + "' is not boom, stick or bucket");
      }
      options.freeze_at_s = parse_double(arg, text.substr(at + 1), 0.0, 86400.0);
    } else if (arg == "--stop-heartbeat-at") {
      options.faults.stop_heartbeat_at_ns =
          static_cast<std::int64_t>(parse_double(arg, next(), 0.0, 86400.0) * 1.0e9);
    } else if (arg == "--idle-wake-ms") {
      options.idle_wake_ns =
          static_cast<std::int64_t>(std::llround(parse_double(arg, next(), 1.0, 100.0) * 1.0e6));
    } else if (arg == "--priority") {
      options.priority = static_cast<int>(parse_double(arg, next(), 1, 99));
    } else if (arg == "--no-rt") {
      options.priority = 0;
    } else if (arg == "--exit-at") {
      options.exit_at_s = parse_double(arg, next(), 0.0, 86400.0);
    } else {
      fail("unknown option '" + std::string(arg) + "' (see --help)");
    }
  }
  if (options.bus.empty()) {
    fail("--bus: required (socketcan:IFNAME or udp:LOCALPORT:REMOTEPORT)");
  }
  return options;
}

struct LogRow {
  float t_s;
  std::array<float, 3> position_rad;
  std::array<float, 3> velocity_rad_s;
  std::array<float, 3> torque_Nm;
  std::uint8_t locked;  // bit j: joint j held by its valve
};

/// Per-joint hold bookkeeping for the telemetry.
struct JointHold {
  bool locked = true;
  double lock_position_rad = 0.0;
  std::uint64_t hold_events = 0;  ///< Active -> held transitions
  bool ever_active = false;
  double last_demand_position_rad = 0.0;  ///< θ when the latest demand was accepted
  std::int64_t last_demand_ns = 0;
  double last_hold_t_s = -1.0;          ///< plant time of the latest Active -> held
  double last_hold_reaction_ms = -1.0;  ///< that hold minus the latest accepted demand
  bool last_hold_timeout = false;       ///< caused by the command timeout
};

/// Torque that keeps the held joints at zero acceleration given the free joints' torques: the
/// plant's acceleration is affine in the torque, a(τ) = a0 + D⁻¹τ, so with S the selection of the
/// held joints, solve (S D⁻¹ S + I − S) x = −S (a0 + D⁻¹ τ_free).
Vec3 brake_torque(const exc::sim::ArmPlant& plant, const Vec3& free_torque,
                  const std::array<bool, 3>& locked) {
  const Vec3& q = plant.state().position_rad;
  Vec3 qd = plant.state().velocity_rad_s;
  Vec3 tau = free_torque;
  for (std::size_t j = 0; j < 3; ++j) {
    if (locked[j]) {
      qd[static_cast<Eigen::Index>(j)] = 0.0;
      tau[static_cast<Eigen::Index>(j)] = 0.0;
    }
  }
  const Vec3 a = plant.acceleration(q, qd, tau);
  const exc::sim::Mat3 d_inverse = plant.model().inertia(q).inverse();
  exc::sim::Mat3 select = exc::sim::Mat3::Zero();
  for (std::size_t j = 0; j < 3; ++j) {
    const auto k = static_cast<Eigen::Index>(j);
    select(k, k) = locked[j] ? 1.0 : 0.0;
  }
  const exc::sim::Mat3 system = select * d_inverse * select + (exc::sim::Mat3::Identity() - select);
  const Vec3 x = system.partialPivLu().solve(-(select * a));
  return tau + select * x;
}

void write_json(std::int64_t start_ns, const Options& options, const exc::sim::ArmPlant& plant,
                const exc::hal::PlantBus& bus, const exc::sim::FaultInjectingPort& port,
                const std::array<JointHold, 3>& holds, double end_t_s, std::uint64_t steps,
                std::uint64_t max_catch_up, double max_catch_up_t_s, int signal_number) {
  if (options.telemetry_path.empty()) {
    return;
  }
  std::FILE* out = std::fopen(options.telemetry_path.c_str(), "w");
  if (out == nullptr) {
    std::fprintf(stderr, "excavator-plant: --telemetry: cannot open '%s': %s\n",
                 options.telemetry_path.c_str(), std::strerror(errno));
    return;
  }
  const auto& s = plant.state();
  std::fprintf(out, "{\n  \"program\": \"excavator-plant\",\n  \"case\": %d,\n  \"bus\": \"%s\",\n",
               options.case_number, options.bus.c_str());
  std::fprintf(out,
               "  \"time_s\": %.6f,\n  \"steps\": %llu,\n  \"max_catch_up_steps\": %llu,\n"
               "  \"max_catch_up_t_s\": %.6f,\n",
               end_t_s, static_cast<unsigned long long>(steps),
               static_cast<unsigned long long>(max_catch_up), max_catch_up_t_s);
  std::fprintf(out, "  \"start_monotonic_ns\": %lld,\n", static_cast<long long>(start_ns));
  std::fprintf(out, "  \"signal\": %d,\n  \"syncs_answered\": %llu,\n", signal_number,
               static_cast<unsigned long long>(bus.syncs_answered()));
  const auto counters = port.counters();
  std::fprintf(out,
               "  \"port\": {\"frames_sent\": %llu, \"frames_received\": %llu, "
               "\"receive_errors\": %llu},\n",
               static_cast<unsigned long long>(counters.frames_sent),
               static_cast<unsigned long long>(counters.frames_received),
               static_cast<unsigned long long>(counters.receive_errors));
  const auto& f = port.fault_counters();
  std::fprintf(
      out,
      "  \"faults\": {\"dropped\": %llu, \"corrupted\": %llu, \"delayed\": %llu, "
      "\"delay_overflow\": %llu, \"heartbeats_suppressed\": %llu, \"garbage_sent\": "
      "%llu},\n",
      static_cast<unsigned long long>(f.dropped), static_cast<unsigned long long>(f.corrupted),
      static_cast<unsigned long long>(f.delayed), static_cast<unsigned long long>(f.delay_overflow),
      static_cast<unsigned long long>(f.heartbeats_suppressed),
      static_cast<unsigned long long>(f.garbage_sent));
  std::fprintf(out, "  \"rejects\": {");
  for (std::size_t r = 1; r < exc::hal::kRejectReasonCount; ++r) {
    const auto reason = static_cast<exc::hal::RejectReason>(r);
    std::fprintf(out, "%s\"%.*s\": %llu", r == 1 ? "" : ", ",
                 static_cast<int>(exc::hal::to_string(reason).size()),
                 exc::hal::to_string(reason).data(),
                 static_cast<unsigned long long>(bus.rejects()[reason]));
  }
  std::fprintf(out, "},\n  \"joints\": [\n");
  for (std::size_t j = 0; j < 3; ++j) {
    const auto k = static_cast<Eigen::Index>(j);
    const auto& h = holds[j];
    const auto& v = bus.valve(static_cast<Joint>(j));
    std::fprintf(out,
                 "    {\"name\": \"%s\", \"position_rad\": %.9f, \"velocity_rad_s\": %.9f, "
                 "\"locked\": %s, \"mode\": %u, \"command_timeout\": %s, \"ever_active\": %s, "
                 "\"hold_events\": %llu, \"last_hold_t_s\": %.6f, \"last_hold_reaction_ms\": %.3f, "
                 "\"last_hold_timeout\": %s, \"last_demand_position_rad\": %.9f, "
                 "\"sag_since_last_demand_rad\": %.9f}%s\n",
                 exc::hal::kJointNames[j].data(), s.position_rad[k], s.velocity_rad_s[k],
                 h.locked ? "true" : "false", static_cast<unsigned>(v.mode),
                 v.command_timeout ? "true" : "false", h.ever_active ? "true" : "false",
                 static_cast<unsigned long long>(h.hold_events), h.last_hold_t_s,
                 h.last_hold_reaction_ms, h.last_hold_timeout ? "true" : "false",
                 h.last_demand_position_rad, s.position_rad[k] - h.last_demand_position_rad,
                 j + 1 < 3 ? "," : "");
  }
  std::fprintf(out, "  ]\n}\n");
  std::fclose(out);
}

void write_log(const std::string& path, const std::vector<LogRow>& rows) {
  std::FILE* out = std::fopen(path.c_str(), "w");
  if (out == nullptr) {
    std::fprintf(stderr, "excavator-plant: --log: cannot open '%s': %s\n", path.c_str(),
                 std::strerror(errno));
    return;
  }
  std::fputs(
      "t_s,theta_boom_rad,theta_stick_rad,theta_bucket_rad,omega_boom_rad_s,omega_stick_rad_s,"
      "omega_bucket_rad_s,tau_boom_Nm,tau_stick_Nm,tau_bucket_Nm,held_mask\n",
      out);
  for (const LogRow& r : rows) {
    std::fprintf(out, "%.4f,%.7f,%.7f,%.7f,%.6f,%.6f,%.6f,%.1f,%.1f,%.1f,%u\n",
                 static_cast<double>(r.t_s), static_cast<double>(r.position_rad[0]),
                 static_cast<double>(r.position_rad[1]), static_cast<double>(r.position_rad[2]),
                 static_cast<double>(r.velocity_rad_s[0]), static_cast<double>(r.velocity_rad_s[1]),
                 static_cast<double>(r.velocity_rad_s[2]), static_cast<double>(r.torque_Nm[0]),
                 static_cast<double>(r.torque_Nm[1]), static_cast<double>(r.torque_Nm[2]),
                 static_cast<unsigned>(r.locked));
  }
  std::fclose(out);
}

}  // namespace

int main(int argc, char** argv) {
  const Options options = parse(argc, argv);

  const auto case_definition = exc::sim::case_definition(options.case_number);
  const auto parameters =
      case_definition ? exc::sim::parameter_set(case_definition->parameter_set) : std::nullopt;
  if (!parameters) {
    fail("--case: no parameter set for case " + std::to_string(options.case_number));
  }
  exc::sim::SoilParameters soil;
  soil.enabled = options.soil;

  struct sigaction action {};
  action.sa_handler = on_signal;
  sigemptyset(&action.sa_mask);
  sigaction(SIGINT, &action, nullptr);
  sigaction(SIGTERM, &action, nullptr);

  // The encoders of a real machine answer SYNC within microseconds; a plant node that the
  // scheduler delays answers late and the firmware rejects its samples as stale. Same fallback as
  // the firmware (exc/fw/realtime.hpp, not linked here: sim depends on hal only): SCHED_OTHER.
  if (options.priority > 0) {
    if (mlockall(MCL_CURRENT | MCL_FUTURE) != 0) {
      std::fprintf(stderr, "excavator-plant: mlockall refused: %s (memory not locked)\n",
                   std::strerror(errno));
    }
    sched_param scheduling{};
    scheduling.sched_priority = options.priority;
    if (sched_setscheduler(0, SCHED_FIFO, &scheduling) != 0) {
      std::fprintf(stderr,
                   "excavator-plant: SCHED_FIFO priority %d refused: %s (running SCHED_OTHER)\n",
                   options.priority, std::strerror(errno));
    }
  }

  exc::hal::MonotonicClock clock;
  exc::hal::CanPortOpenResult opened = exc::hal::open_can_port(options.bus, clock);
  if (!opened.port) {
    fail("--bus: " + opened.error);
  }
  const std::int64_t start_ns = clock.now_ns();
  exc::sim::FaultInjectingPort port(*opened.port, clock, options.faults, start_ns);
  exc::hal::PlantBusConfig bus_config;
  bus_config.command_timeout_ns =
      static_cast<std::int64_t>(std::llround(options.command_timeout_ms * 1.0e6));
  bus_config.controller_heartbeat_timeout_ns =
      static_cast<std::int64_t>(std::llround(options.controller_heartbeat_timeout_ms * 1.0e6));
  exc::hal::PlantBus bus(port, clock, bus_config);

  exc::sim::ArmPlant plant(*parameters, soil);
  exc::sim::ArmState initial;
  initial.position_rad = options.start_rad;
  plant.set_state(initial);

  std::vector<LogRow> log;
  if (!options.log_path.empty()) {
    const double seconds = options.duration_s > 0.0 ? options.duration_s + 1.0 : 600.0;
    log.reserve(static_cast<std::size_t>(seconds * 1000.0));
  }

  std::array<JointHold, 3> holds{};
  for (std::size_t j = 0; j < 3; ++j) {
    holds[j].lock_position_rad = options.start_rad[static_cast<Eigen::Index>(j)];
    holds[j].last_demand_position_rad = holds[j].lock_position_rad;
  }
  Vec3 demand_Nm = Vec3::Zero();    // what the valves are told (effective, limited)
  Vec3 actuator_Nm = Vec3::Zero();  // after the first-order lag
  Vec3 applied_Nm = Vec3::Zero();   // incl. brake torque of held joints (for the log)
  const double lag_factor =
      options.valve_lag_ms > 0.0 ? 1.0 - std::exp(-kStepS / (options.valve_lag_ms * 1.0e-3)) : 1.0;
  std::int64_t sim_ns = start_ns;  // plant state is at this time
  std::uint64_t steps = 0;
  std::uint64_t max_catch_up = 0;
  double max_catch_up_t_s = 0.0;
  double frozen_rad = 0.0;
  bool frozen = false;
  const int fd = port.native_handle();

  const auto plant_time_s = [&](std::int64_t t_ns) {
    return static_cast<double>(t_ns - start_ns) * 1.0e-9;
  };

  while (g_stop.load(std::memory_order_relaxed) == 0) {
    std::int64_t now_ns = clock.now_ns();
    const double t_s = plant_time_s(now_ns);
    if (options.duration_s > 0.0 && t_s >= options.duration_s) {
      break;
    }
    if (options.exit_at_s >= 0.0 && t_s >= options.exit_at_s) {
      std::_Exit(3);  // like a crash: nothing flushed, no heartbeat, no goodbye
    }

    // Integrate to the wall clock in fixed 1 ms steps (torques held over a step).
    std::uint64_t catch_up = 0;
    while (sim_ns + kStepNs <= now_ns && catch_up < 1000) {
      std::array<bool, 3> locked{};
      for (std::size_t j = 0; j < 3; ++j) {
        locked[j] = holds[j].locked;
      }
      const auto idx = [](std::size_t j) { return static_cast<Eigen::Index>(j); };
      for (std::size_t j = 0; j < 3; ++j) {
        actuator_Nm[idx(j)] += lag_factor * (demand_Nm[idx(j)] - actuator_Nm[idx(j)]);
      }
      applied_Nm = (locked[0] || locked[1] || locked[2]) ? brake_torque(plant, actuator_Nm, locked)
                                                         : actuator_Nm;
      plant.step(applied_Nm, kStepS);
      if (locked[0] || locked[1] || locked[2]) {
        exc::sim::ArmState s = plant.state();
        for (std::size_t j = 0; j < 3; ++j) {
          if (locked[j]) {
            s.position_rad[idx(j)] = holds[j].lock_position_rad;
            s.velocity_rad_s[idx(j)] = 0.0;
          }
        }
        plant.set_state(s);
      }
      sim_ns += kStepNs;
      ++steps;
      ++catch_up;
      if (log.capacity() > log.size()) {
        const auto& s = plant.state();
        LogRow row{};
        row.t_s = static_cast<float>(plant_time_s(sim_ns));
        for (std::size_t j = 0; j < 3; ++j) {
          row.position_rad[j] = static_cast<float>(s.position_rad[idx(j)]);
          row.velocity_rad_s[j] = static_cast<float>(s.velocity_rad_s[idx(j)]);
          row.torque_Nm[j] = static_cast<float>(applied_Nm[idx(j)]);
          row.locked = static_cast<std::uint8_t>(row.locked | (locked[j] ? 1U << j : 0U));
        }
        log.push_back(row);
      }
    }
    if (catch_up == 1000) {
      sim_ns = now_ns - (now_ns - sim_ns) % kStepNs;  // stalled far behind: drop the backlog
    }
    if (catch_up > max_catch_up) {
      max_catch_up = catch_up;
      max_catch_up_t_s = plant_time_s(now_ns);
    }

    // Encoder positions at this instant: the last step extrapolated over the partial step.
    if (catch_up != 0) {
      now_ns = clock.now_ns();
    }
    const double partial_s = static_cast<double>(now_ns - sim_ns) * 1.0e-9;
    const auto& s = plant.state();
    std::array<double, 3> positions{};
    for (std::size_t j = 0; j < 3; ++j) {
      const auto k = static_cast<Eigen::Index>(j);
      positions[j] = s.position_rad[k] + s.velocity_rad_s[k] * partial_s;
    }
    if (options.freeze_joint >= 0 && plant_time_s(now_ns) >= options.freeze_at_s) {
      const auto j = static_cast<std::size_t>(options.freeze_joint);
      if (!frozen) {
        frozen = true;
        frozen_rad = positions[j];
      }
      positions[j] = frozen_rad;
    }
    bus.set_positions(positions);
    port.flush(now_ns);
    bus.poll(now_ns);  // read what is queued: answer SYNC, take demands, run the timers
    if (bus.syncs_answered() > 0) {
      port.arm_garbage(now_ns);
    }

    // Valve state -> actuator model.
    for (std::size_t j = 0; j < 3; ++j) {
      const auto k = static_cast<Eigen::Index>(j);
      const exc::hal::ValveCommand& valve = bus.valve(static_cast<Joint>(j));
      JointHold& h = holds[j];
      if (valve.received && valve.received_ns != h.last_demand_ns) {
        h.last_demand_ns = valve.received_ns;
        h.last_demand_position_rad = plant.state().position_rad[k];
      }
      const bool active = valve.mode == exc::hal::ValveMode::Active;
      if (active) {
        h.ever_active = true;
        h.locked = false;
        demand_Nm[k] = std::clamp(valve.effective_torque_Nm(), -exc::hal::kTorqueLimits_Nm[j],
                                  exc::hal::kTorqueLimits_Nm[j]);
      } else {
        if (!h.locked) {
          // Active -> Hold/Disabled: the load-holding valve locks the joint where it is.
          h.locked = true;
          h.lock_position_rad = plant.state().position_rad[k];
          ++h.hold_events;
          h.last_hold_t_s = plant_time_s(now_ns);
          h.last_hold_reaction_ms = static_cast<double>(now_ns - valve.received_ns) * 1.0e-6;
          h.last_hold_timeout = valve.command_timeout;
        }
        demand_Nm[k] = 0.0;
        actuator_Nm[k] = 0.0;
      }
    }

    // Wait for a frame, the next step boundary or the next delayed/garbage frame.
    const std::int64_t wake_ns = std::min(sim_ns + options.idle_wake_ns, port.next_due_ns());
    const std::int64_t wait_ns = std::max<std::int64_t>(0, wake_ns - now_ns);
    timespec timeout{static_cast<time_t>(wait_ns / 1'000'000'000),
                     static_cast<long>(wait_ns % 1'000'000'000)};
    if (fd >= 0) {
      pollfd descriptor{fd, POLLIN, 0};
      (void)::ppoll(&descriptor, 1, &timeout, nullptr);
    } else {
      (void)::nanosleep(&timeout, nullptr);
    }
  }

  const double end_t_s = plant_time_s(clock.now_ns());
  const int signal_number = g_stop.load(std::memory_order_relaxed);
  write_json(start_ns, options, plant, bus, port, holds, end_t_s, steps, max_catch_up,
             max_catch_up_t_s, signal_number);
  if (!options.log_path.empty()) {
    write_log(options.log_path, log);
  }
  std::fprintf(stderr,
               "excavator-plant: case %d, %.3f s, %llu steps, %llu SYNCs answered, %llu frames "
               "rejected%s\n",
               options.case_number, end_t_s, static_cast<unsigned long long>(steps),
               static_cast<unsigned long long>(bus.syncs_answered()),
               static_cast<unsigned long long>(bus.rejects().total()),
               signal_number != 0 ? " (stopped by signal)" : "");
  return 0;
}
