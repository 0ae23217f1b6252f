// excavator-fw: the ECU program. A fixed-rate loop on absolute CLOCK_MONOTONIC deadlines around
// exc::fw::Executive::run_cycle() (SYNC -> encoder PDOs against a deadline -> estimate -> control
// law -> valve PDOs), with the real-time set-up of exc/fw/realtime.hpp, overrun skipping, cycle
// statistics and a clean stop on SIGINT/SIGTERM. docs/hil.md.
#include <unistd.h>

#include <algorithm>
#include <array>
#include <cerrno>
#include <cmath>
#include <cstdint>
#include <cstdio>
#include <cstring>
#include <memory>
#include <string>
#include <vector>

#include "allocation_probe.hpp"
#include "exc/fw/app_options.hpp"
#include "exc/fw/config.hpp"
#include "exc/fw/control_laws.hpp"
#include "exc/fw/executive.hpp"
#include "exc/fw/realtime.hpp"
#include "exc/fw/trajectory.hpp"
#include "exc/hal/can_port_factory.hpp"
#include "exc/hal/clock.hpp"
#include "exc/hal/controller_bus.hpp"

namespace {

using exc::fw::MicrosecondHistogram;

/// One row of the --csv record (floats: half the memory of doubles, ample resolution here).
struct CsvRow {
  float t_s;
  float trajectory_t_s;
  std::uint8_t state;
  std::uint8_t phase;
  std::uint8_t complete;
  std::array<float, 3> position_rad;
  std::array<float, 3> reference_rad;
  std::array<float, 3> error_rad;
  std::array<float, 3> torque_Nm;
};
constexpr std::size_t kCsvRowsMax = 300'000;  // 300 s at 1 kHz (~19 MB)

struct Statistics {
  MicrosecondHistogram wake_latency;        // woke - deadline
  MicrosecondHistogram compute;             // finish - collect done (estimate .. valve PDOs)
  MicrosecondHistogram cycle;               // finish - woke
  MicrosecondHistogram sensor_to_actuator;  // latest encoder rx stamp -> valve PDOs sent
  std::uint64_t cycles = 0;
  std::uint64_t overruns = 0;           // cycles that ran past the next boundary
  std::uint64_t skipped = 0;            // boundaries skipped because of them
  std::uint64_t reported_overruns = 0;  // of which reported to the executive by the loop
  std::uint64_t run_cycles = 0;
  std::array<double, 3> max_abs_error_rad{};
  std::array<double, 3> sum_sq_error_rad2{};
  // The same after the first digging cycle (trajectory time ≥ lead-in + one cycle), the window
  // excavator-sim (docs/results.md) measures in, so that the two can be compared.
  std::uint64_t window_cycles = 0;
  std::array<double, 3> window_max_abs_error_rad{};
  std::array<double, 3> window_sum_sq_error_rad2{};
  double run_start_s = -1.0;
  double trajectory_time_s = 0.0;
  bool trajectory_done = false;
  std::int64_t last_complete_cycle = -1;
  std::array<std::int64_t, 3> last_fresh_cycle{-1, -1, -1};  // per joint
  std::int64_t fault_cycle = -1;
  double fault_t_s = -1.0;
  std::int64_t fault_monotonic_ns =
      0;  // CLOCK_MONOTONIC of that cycle (comparable across programs)
  std::int64_t stop_cycle = -1;
  std::uint64_t track_cycles_after_fault = 0;  // cycles that sent Track after the first fault
  std::uint64_t hold_cycles_sent = 0;
  std::uint64_t csv_rows_dropped = 0;
  std::uint64_t loop_heap_allocations = 0;     // operator new calls between loop start and end
  std::uint64_t startup_heap_allocations = 0;  // before the loop (shows the probe counts)
};

void json_histogram(std::FILE* out, const char* name, const MicrosecondHistogram& h,
                    bool last = false) {
  std::fprintf(
      out,
      "  \"%s\": {\"unit\": \"us\", \"count\": %llu, \"min\": %.3f, \"mean\": %.3f, "
      "\"max\": %.3f, \"p50\": %lld, \"p99\": %lld, \"p999\": %lld, \"overflow\": %llu, "
      "\"bins\": [",
      name, static_cast<unsigned long long>(h.count()), static_cast<double>(h.min_ns()) * 1e-3,
      h.mean_ns() * 1e-3, static_cast<double>(h.max_ns()) * 1e-3,
      static_cast<long long>(h.quantile_us(0.5)), static_cast<long long>(h.quantile_us(0.99)),
      static_cast<long long>(h.quantile_us(0.999)), static_cast<unsigned long long>(h.overflow()));
  bool first = true;
  for (std::size_t i = 0; i < MicrosecondHistogram::kBins; ++i) {
    if (h.bins()[i] != 0) {
      std::fprintf(out, "%s[%zu, %llu]", first ? "" : ", ", i,
                   static_cast<unsigned long long>(h.bins()[i]));
      first = false;
    }
  }
  std::fprintf(out, "]}%s\n", last ? "" : ",");
}

std::string fault_names(exc::fw::FaultMask mask) {
  std::string names;
  for (std::size_t i = 0; i < exc::fw::kFaultCount; ++i) {
    const auto fault = static_cast<exc::fw::Fault>(i);
    if (exc::fw::has_fault(mask, fault)) {
      names += std::string(names.empty() ? "\"" : ", \"") + std::string(exc::fw::to_string(fault)) +
               "\"";
    }
  }
  return "[" + names + "]";
}

void write_telemetry(const std::string& path, const exc::fw::AppOptions& options,
                     const exc::fw::RealtimeReport& rt, const exc::fw::Executive& executive,
                     const exc::hal::ControllerBus& bus, const exc::hal::CanPort& port,
                     const Statistics& stats, double end_t_s) {
  std::FILE* out = std::fopen(path.c_str(), "w");
  if (out == nullptr) {
    std::fprintf(stderr, "excavator-fw: --telemetry: cannot open '%s': %s\n", path.c_str(),
                 std::strerror(errno));
    return;
  }
  const auto& counters = executive.counters();
  const auto& first = executive.supervisor().first_fault();
  const auto& last = executive.last_cycle();
  std::string rt_messages;
  for (char c : rt.messages) {
    if (c == '\n') {
      rt_messages += "\\n";
    } else if (c == '"' || c == '\\') {
      rt_messages += '\\';
      rt_messages += c;
    } else {
      rt_messages += c;
    }
  }
  std::fprintf(out, "{\n  \"program\": \"excavator-fw\",\n  \"bus\": \"%s\",\n",
               options.bus.c_str());
  std::fprintf(out,
               "  \"rate_hz\": %.3f,\n  \"period_ns\": %lld,\n  \"encoder_deadline_ns\": %lld,\n"
               "  \"controller\": \"%s\",\n  \"trajectory_cycles\": %u,\n"
               "  \"encoder_missing_cycles_max\": %u,\n  \"overruns_in_window_max\": %u,\n"
               "  \"encoder_stale_count_max\": %u,\n",
               options.rate_hz, static_cast<long long>(executive.config().period_ns),
               static_cast<long long>(executive.config().encoder_deadline_offset_ns),
               options.controller.c_str(), options.cycles,
               executive.config().supervisor.encoder_missing_cycles_max,
               executive.config().supervisor.overruns_in_window_max,
               executive.config().supervisor.encoder_stale_count_max);
  std::fprintf(out,
               "  \"realtime\": {\"requested\": %s, \"memory_locked\": %s, \"fifo\": %s, "
               "\"priority\": %d, \"affinity_set\": %s, \"cpu\": %d, \"timer_slack_set\": %s, "
               "\"messages\": \"%s\"},\n",
               options.realtime ? "true" : "false", rt.memory_locked ? "true" : "false",
               rt.fifo ? "true" : "false", rt.priority, rt.affinity_set ? "true" : "false", rt.cpu,
               rt.timer_slack_set ? "true" : "false", rt_messages.c_str());
  std::fprintf(out,
               "  \"time_s\": %.6f,\n  \"cycles\": %llu,\n  \"overruns\": %llu,\n"
               "  \"skipped_periods\": %llu,\n  \"reported_overruns\": %llu,\n",
               end_t_s, static_cast<unsigned long long>(stats.cycles),
               static_cast<unsigned long long>(stats.overruns),
               static_cast<unsigned long long>(stats.skipped),
               static_cast<unsigned long long>(stats.reported_overruns));
  std::fprintf(out,
               "  \"executive\": {\"cycles\": %llu, \"incomplete_cycles\": %llu, \"overruns\": "
               "%llu, \"faults_raised\": %llu, \"send_failures\": %llu, \"frames_received\": "
               "%llu, \"frames_rejected\": %llu},\n",
               static_cast<unsigned long long>(counters.cycles),
               static_cast<unsigned long long>(counters.incomplete_cycles),
               static_cast<unsigned long long>(counters.overruns),
               static_cast<unsigned long long>(counters.faults_raised),
               static_cast<unsigned long long>(counters.send_failures),
               static_cast<unsigned long long>(counters.frames_received),
               static_cast<unsigned long long>(counters.frames_rejected));
  const auto port_counters = port.counters();
  std::fprintf(out,
               "  \"port\": {\"frames_sent\": %llu, \"frames_received\": %llu, \"receive_errors\": "
               "%llu, \"send_would_block\": %llu, \"send_errors\": %llu},\n",
               static_cast<unsigned long long>(port_counters.frames_sent),
               static_cast<unsigned long long>(port_counters.frames_received),
               static_cast<unsigned long long>(port_counters.receive_errors),
               static_cast<unsigned long long>(port_counters.send_would_block),
               static_cast<unsigned long long>(port_counters.send_errors));
  std::fprintf(out, "  \"frames_accepted\": %llu,\n  \"rejects\": {",
               static_cast<unsigned long long>(bus.frames_accepted()));
  for (std::size_t r = 1; r < exc::hal::kRejectReasonCount; ++r) {
    const auto reason = static_cast<exc::hal::RejectReason>(r);
    const std::string_view name = exc::hal::to_string(reason);
    std::fprintf(out, "%s\"%.*s\": %llu", r == 1 ? "" : ", ", static_cast<int>(name.size()),
                 name.data(), static_cast<unsigned long long>(bus.rejects()[reason]));
  }
  std::fprintf(out, "},\n");
  json_histogram(out, "wake_latency", stats.wake_latency);
  json_histogram(out, "compute", stats.compute);
  json_histogram(out, "cycle", stats.cycle);
  json_histogram(out, "sensor_to_actuator", stats.sensor_to_actuator);
  const std::string_view state_name = exc::fw::to_string(executive.state());
  std::fprintf(out,
               "  \"supervisor\": {\"final_state\": \"%.*s\", \"final_command_mode\": \"%.*s\", "
               "\"latched_faults\": %s, \"faults_seen\": %s,\n",
               static_cast<int>(state_name.size()), state_name.data(),
               static_cast<int>(exc::fw::to_string(last.command_mode).size()),
               exc::fw::to_string(last.command_mode).data(),
               fault_names(executive.supervisor().latched_faults()).c_str(),
               fault_names(last.latched_faults).c_str());
  const std::string_view first_name = first.valid ? exc::fw::to_string(first.fault) : "";
  std::fprintf(out,
               "    \"first_fault\": {\"valid\": %s, \"fault\": \"%.*s\", \"subject\": %u, "
               "\"index\": %u, \"detail\": %u, \"t_s\": %.6f, \"monotonic_ns\": %lld, "
               "\"cycle\": %lld},\n",
               first.valid ? "true" : "false", static_cast<int>(first_name.size()),
               first_name.data(), static_cast<unsigned>(first.subject),
               static_cast<unsigned>(first.index), first.detail, stats.fault_t_s,
               static_cast<long long>(stats.fault_monotonic_ns),
               static_cast<long long>(stats.fault_cycle));
  std::fprintf(out,
               "    \"last_complete_cycle\": %lld, \"last_fresh_cycle\": [%lld, %lld, %lld], "
               "\"stop_cycle\": %lld, \"hold_cycles_sent\": "
               "%llu, \"track_cycles_after_fault\": %llu},\n",
               static_cast<long long>(stats.last_complete_cycle),
               static_cast<long long>(stats.last_fresh_cycle[0]),
               static_cast<long long>(stats.last_fresh_cycle[1]),
               static_cast<long long>(stats.last_fresh_cycle[2]),
               static_cast<long long>(stats.stop_cycle),
               static_cast<unsigned long long>(stats.hold_cycles_sent),
               static_cast<unsigned long long>(stats.track_cycles_after_fault));
  std::fprintf(
      out,
      "  \"tracking\": {\"run_cycles\": %llu, \"run_start_s\": %.6f, "
      "\"trajectory_time_s\": %.6f, \"trajectory_total_s\": %.6f, \"trajectory_done\": %s, "
      "\"max_abs_error_rad\": [%.9f, %.9f, %.9f], \"rms_error_rad\": [%.9f, %.9f, %.9f]},\n",
      static_cast<unsigned long long>(stats.run_cycles), stats.run_start_s, stats.trajectory_time_s,
      executive.trajectory().total_time_s(), stats.trajectory_done ? "true" : "false",
      stats.max_abs_error_rad[0], stats.max_abs_error_rad[1], stats.max_abs_error_rad[2],
      stats.run_cycles != 0
          ? std::sqrt(stats.sum_sq_error_rad2[0] / static_cast<double>(stats.run_cycles))
          : 0.0,
      stats.run_cycles != 0
          ? std::sqrt(stats.sum_sq_error_rad2[1] / static_cast<double>(stats.run_cycles))
          : 0.0,
      stats.run_cycles != 0
          ? std::sqrt(stats.sum_sq_error_rad2[2] / static_cast<double>(stats.run_cycles))
          : 0.0);
  const auto window_rms = [&](std::size_t j) {
    return stats.window_cycles != 0 ? std::sqrt(stats.window_sum_sq_error_rad2[j] /
                                                static_cast<double>(stats.window_cycles))
                                    : 0.0;
  };
  std::fprintf(
      out,
      "  \"tracking_after_first_cycle\": {\"cycles\": %llu, \"start_s\": %.6f, "
      "\"max_abs_error_rad\": [%.9f, %.9f, %.9f], \"rms_error_rad\": [%.9f, %.9f, "
      "%.9f]},\n",
      static_cast<unsigned long long>(stats.window_cycles),
      executive.trajectory().lead_in_time_s() + executive.trajectory().config().cycle_time_s,
      stats.window_max_abs_error_rad[0], stats.window_max_abs_error_rad[1],
      stats.window_max_abs_error_rad[2], window_rms(0), window_rms(1), window_rms(2));
  std::fprintf(out, "  \"startup_heap_allocations\": %llu,\n  \"loop_heap_allocations\": %llu,\n",
               static_cast<unsigned long long>(stats.startup_heap_allocations),
               static_cast<unsigned long long>(stats.loop_heap_allocations));
  std::fprintf(out, "  \"csv_rows_dropped\": %llu,\n  \"signal\": %d\n}\n",
               static_cast<unsigned long long>(stats.csv_rows_dropped), exc::fw::stop_signal());
  std::fclose(out);
}

void write_csv(const std::string& path, const std::vector<CsvRow>& rows) {
  std::FILE* out = std::fopen(path.c_str(), "w");
  if (out == nullptr) {
    std::fprintf(stderr, "excavator-fw: --csv: cannot open '%s': %s\n", path.c_str(),
                 std::strerror(errno));
    return;
  }
  std::fputs(
      "t_s,trajectory_t_s,state,phase,complete,theta_boom_rad,theta_stick_rad,theta_bucket_rad,"
      "ref_boom_rad,ref_stick_rad,ref_bucket_rad,e_boom_rad,e_stick_rad,e_bucket_rad,"
      "tau_boom_Nm,tau_stick_Nm,tau_bucket_Nm\n",
      out);
  for (const CsvRow& r : rows) {
    const std::string_view state =
        exc::fw::to_string(static_cast<exc::fw::SupervisorState>(r.state));
    const std::string_view phase = exc::fw::phase_name(static_cast<exc::fw::DiggingPhase>(r.phase));
    std::fprintf(out, "%.4f,%.4f,%.*s,%.*s,%u", static_cast<double>(r.t_s),
                 static_cast<double>(r.trajectory_t_s), static_cast<int>(state.size()),
                 state.data(), static_cast<int>(phase.size()), phase.data(),
                 static_cast<unsigned>(r.complete));
    for (const auto* v : {&r.position_rad, &r.reference_rad, &r.error_rad}) {
      for (float x : *v) {
        std::fprintf(out, ",%.7f", static_cast<double>(x));
      }
    }
    for (float x : r.torque_Nm) {
      std::fprintf(out, ",%.1f", static_cast<double>(x));
    }
    std::fputc('\n', out);
  }
  std::fclose(out);
}

void print_summary(const Statistics& stats, const exc::fw::Executive& executive,
                   const exc::hal::ControllerBus& bus) {
  const auto us = [](std::int64_t ns) { return static_cast<double>(ns) * 1e-3; };
  std::fprintf(stderr,
               "excavator-fw: %llu cycles, %llu overruns (%llu periods skipped), state %.*s, "
               "%llu frames rejected, %llu heap allocations in the loop\n",
               static_cast<unsigned long long>(stats.cycles),
               static_cast<unsigned long long>(stats.overruns),
               static_cast<unsigned long long>(stats.skipped),
               static_cast<int>(exc::fw::to_string(executive.state()).size()),
               exc::fw::to_string(executive.state()).data(),
               static_cast<unsigned long long>(bus.rejects().total()),
               static_cast<unsigned long long>(stats.loop_heap_allocations));
  const auto line = [&](const char* name, const MicrosecondHistogram& h) {
    std::fprintf(
        stderr, "  %-19s n=%llu min=%.1f mean=%.1f p50<=%lld p99<=%lld p99.9<=%lld max=%.1f us\n",
        name, static_cast<unsigned long long>(h.count()), us(h.min_ns()), h.mean_ns() * 1e-3,
        static_cast<long long>(h.quantile_us(0.5)), static_cast<long long>(h.quantile_us(0.99)),
        static_cast<long long>(h.quantile_us(0.999)), us(h.max_ns()));
  };
  for (std::size_t r = 1; r < exc::hal::kRejectReasonCount; ++r) {
    const auto reason = static_cast<exc::hal::RejectReason>(r);
    if (bus.rejects()[reason] != 0) {
      std::fprintf(stderr, "  rejected %-20.*s %llu\n",
                   static_cast<int>(exc::hal::to_string(reason).size()),
                   exc::hal::to_string(reason).data(),
                   static_cast<unsigned long long>(bus.rejects()[reason]));
    }
  }
  line("wake-up latency", stats.wake_latency);
  line("compute", stats.compute);
  line("cycle", stats.cycle);
  line("sensor-to-actuator", stats.sensor_to_actuator);
  if (stats.run_cycles != 0) {
    std::fprintf(stderr, "  tracking: %llu RUN cycles, max |e| = %.5f %.5f %.5f rad\n",
                 static_cast<unsigned long long>(stats.run_cycles), stats.max_abs_error_rad[0],
                 stats.max_abs_error_rad[1], stats.max_abs_error_rad[2]);
  }
  const auto& first = executive.supervisor().first_fault();
  if (first.valid) {
    std::fprintf(stderr, "  first fault: %.*s at cycle %lld\n",
                 static_cast<int>(exc::fw::to_string(first.fault).size()),
                 exc::fw::to_string(first.fault).data(), static_cast<long long>(stats.fault_cycle));
  }
}

}  // namespace

int main(int argc, char** argv) {
  exc::fw::AppOptions options;
  // --- configuration file (exc_fw_config, docs/deploy.md): --config FILE.toml seeds the options,
  // the command line overrides them; --check-config validates, prints the result and exits.
  const exc::fw::ConfigArguments config_arguments = exc::fw::split_config_arguments(argc, argv);
  if (!config_arguments.error.empty()) {
    std::fprintf(stderr, "excavator-fw: %s\n", config_arguments.error.c_str());
    return 2;
  }
  const std::string& config_path = config_arguments.config_path;
  if (!config_path.empty()) {
    const exc::fw::FirmwareConfigResult file = exc::fw::load_firmware_config(config_path);
    if (!file.ok()) {
      std::fprintf(stderr, "excavator-fw: configuration refused:\n%s\n", file.error.c_str());
      return 2;
    }
    options.bus = file.config.bus;
    options.rate_hz = file.config.rate_hz;
    options.controller = file.config.controller;
    options.encoder_deadline_fraction = file.config.encoder_deadline_fraction;
    options.cycles = file.config.trajectory.cycle_count;
    options.encoder_missing_cycles_max = file.config.supervisor.encoder_missing_cycles_max;
    options.overruns_in_window_max = file.config.supervisor.overruns_in_window_max;
    options.encoder_stale_count_max = file.config.supervisor.encoder_stale_count_max;
  } else if (config_arguments.check_only) {
    std::fprintf(stderr, "excavator-fw: --check-config needs --config FILE.toml\n");
    return 2;
  }
  // --- end of the configuration file part
  if (std::string error = exc::fw::parse_arguments(config_arguments.rest, options);
      !error.empty()) {
    std::fprintf(stderr, "excavator-fw: %s\n", error.c_str());
    return 2;
  }
  if (options.help) {
    std::fputs(exc::fw::usage().data(), stdout);
    std::fputs(
        "  --config FILE.toml     configuration file (docs/deploy.md); flags override it\n"
        "  --check-config         with --config: validate, print the effective file, exit\n",
        stdout);
    return 0;
  }
  if (std::string error = exc::fw::validate(options); !error.empty()) {
    std::fprintf(stderr, "excavator-fw: %s\n", error.c_str());
    return 2;
  }

  std::unique_ptr<exc::fw::ControlLaw> law;
  exc::fw::ExecutiveConfig config;
  if (!config_path.empty()) {
    // The file again with the final options as overrides: the law's section follows --controller.
    exc::fw::ConfigOverrides overrides;
    overrides.bus = options.bus;
    overrides.rate_hz = options.rate_hz;
    overrides.controller = options.controller;
    overrides.encoder_deadline_fraction = options.encoder_deadline_fraction;
    overrides.cycle_count = options.cycles;
    const exc::fw::FirmwareConfigResult file =
        exc::fw::load_firmware_config(config_path, overrides);
    if (!file.ok()) {
      std::fprintf(stderr, "excavator-fw: configuration refused:\n%s\n", file.error.c_str());
      return 2;
    }
    if (config_arguments.check_only) {
      std::fputs(exc::fw::to_toml(file.config).c_str(), stdout);
      return 0;
    }
    law = exc::fw::make_configured_law(file.config);
    config = exc::fw::executive_config(file.config);
  } else {
    law = exc::fw::make_control_law(options.controller);
    config.period_ns = static_cast<std::int64_t>(std::llround(1.0e9 / options.rate_hz));
    config.encoder_deadline_offset_ns = static_cast<std::int64_t>(
        std::llround(static_cast<double>(config.period_ns) * options.encoder_deadline_fraction));
    config.trajectory.cycle_count = options.cycles;
  }
  if (!law) {
    std::fprintf(stderr, "excavator-fw: --controller: '%s' could not be built\n",
                 options.controller.c_str());
    return 2;
  }
  config.supervisor.encoder_missing_cycles_max = options.encoder_missing_cycles_max;
  config.supervisor.overruns_in_window_max = options.overruns_in_window_max;
  config.supervisor.encoder_stale_count_max = options.encoder_stale_count_max;
  if (const std::string_view error = exc::fw::validate(config); !error.empty()) {
    std::fprintf(stderr, "excavator-fw: configuration (from --rate-hz/--cycles): %.*s\n",
                 static_cast<int>(error.size()), error.data());
    return 2;
  }

  exc::hal::MonotonicClock clock;
  exc::hal::CanPortOpenResult opened = exc::hal::open_can_port(options.bus, clock);
  if (!opened.port) {
    std::fprintf(stderr, "excavator-fw: --bus: %s\n", opened.error.c_str());
    return 2;
  }
  exc::hal::CanPort& port = *opened.port;
  exc::hal::ControllerBus bus(port, clock);
  auto executive = std::make_unique<exc::fw::Executive>(bus, clock, *law, config);
  auto stats = std::make_unique<Statistics>();
  std::vector<CsvRow> csv;
  if (!options.csv_path.empty()) {
    const double seconds = options.duration_s > 0.0 ? options.duration_s + 1.0 : 300.0;
    csv.reserve(std::min(kCsvRowsMax, static_cast<std::size_t>(seconds * options.rate_hz)));
  }

  if (!exc::fw::install_stop_signal_handlers()) {
    std::fprintf(stderr, "excavator-fw: sigaction(SIGINT/SIGTERM) failed: %s\n",
                 std::strerror(errno));
    return 2;
  }
  // Always installed: an unexpected SIGUSR1 must never kill the controller (default action).
  if (!exc::fw::install_run_signal_handler()) {
    std::fprintf(stderr, "excavator-fw: sigaction(SIGUSR1) failed: %s\n", std::strerror(errno));
    return 2;
  }
  exc::fw::RealtimeRequest request;
  request.enabled = options.realtime;
  request.priority = options.priority;
  request.cpu = options.cpu;
  const exc::fw::RealtimeReport rt = exc::fw::apply_realtime(request);
  if (!rt.messages.empty()) {
    std::fprintf(stderr, "excavator-fw: real-time set-up:\n%s", rt.messages.c_str());
  }
  std::fprintf(stderr, "excavator-fw: %s, %.0f Hz, controller %s, %s%s, memory %s\n",
               options.bus.c_str(), options.rate_hz, options.controller.c_str(),
               rt.fifo ? "SCHED_FIFO " : "SCHED_OTHER",
               rt.fifo ? std::to_string(rt.priority).c_str() : "",
               rt.memory_locked ? "locked" : "not locked");
  const bool live_status = isatty(STDERR_FILENO) == 1;

  // --- the loop: everything below allocates nothing until it ends ---
  const std::int64_t period_ns = config.period_ns;
  const std::int64_t start_ns = clock.now_ns() + period_ns;
  const auto seconds_since_start = [&](std::int64_t t_ns) {
    return static_cast<double>(t_ns - start_ns) * 1.0e-9;
  };
  exc::fw::PeriodicSchedule schedule(start_ns, period_ns);
  bool run_requested = false;
  bool stopping = false;
  std::uint32_t hold_left = options.hold_cycles;
  std::int64_t next_status_ns = start_ns + 1'000'000'000;
  std::int64_t previous_finish_late = 0;
  const std::uint64_t allocations_before_loop = exc::fw::heap_allocation_count();
  stats->startup_heap_allocations = allocations_before_loop;

  while (true) {
    const exc::fw::WakeUp wake = schedule.wait(clock);
    if (wake.skipped != 0) {
      ++stats->overruns;
      stats->skipped += wake.skipped;
      if (previous_finish_late == 0) {
        // The executive did not see it (its cycle ended in time, the loop's bookkeeping did not).
        executive->report_overrun();
        ++stats->reported_overruns;
      }
    }
    stats->wake_latency.record(wake.latency_ns());
    executive->run_cycle(wake.deadline_ns);
    const exc::fw::CycleRecord& record = executive->last_cycle();
    ++stats->cycles;
    previous_finish_late = record.finish_ns > wake.deadline_ns + period_ns ? 1 : 0;
    stats->compute.record(record.finish_ns - record.collect_done_ns);
    stats->cycle.record(record.finish_ns - wake.woke_ns);
    for (std::size_t j = 0; j < 3; ++j) {
      if (record.sample_fresh[j]) {
        stats->last_fresh_cycle[j] = static_cast<std::int64_t>(record.cycle);
      }
    }
    if (record.complete) {
      stats->last_complete_cycle = static_cast<std::int64_t>(record.cycle);
      std::int64_t latest_rx_ns = 0;
      for (const exc::hal::EncoderSample& sample : bus.encoders()) {
        latest_rx_ns = std::max(latest_rx_ns, sample.timestamp_ns);
      }
      if (latest_rx_ns > 0) {
        stats->sensor_to_actuator.record(record.finish_ns - latest_rx_ns);
      }
    }
    if (record.latched_faults != 0 && stats->fault_cycle < 0) {
      stats->fault_cycle = static_cast<std::int64_t>(record.cycle);
      stats->fault_t_s = seconds_since_start(record.cycle_start_ns);
      stats->fault_monotonic_ns = record.cycle_start_ns;
    }
    if (stats->fault_cycle >= 0 && record.command_mode == exc::fw::CommandMode::Track) {
      ++stats->track_cycles_after_fault;
    }
    if (record.state_supervisor == exc::fw::SupervisorState::Run) {
      if (stats->run_start_s < 0.0) {
        stats->run_start_s = seconds_since_start(record.cycle_start_ns);
      }
      ++stats->run_cycles;
      stats->trajectory_time_s = record.trajectory_time_s;
      for (std::size_t j = 0; j < 3; ++j) {
        const double e = record.tracking_error_rad[static_cast<Eigen::Index>(j)];
        stats->max_abs_error_rad[j] = std::max(stats->max_abs_error_rad[j], std::abs(e));
        stats->sum_sq_error_rad2[j] += e * e;
      }
      const double window_start_s =
          executive->trajectory().lead_in_time_s() + executive->trajectory().config().cycle_time_s;
      if (record.trajectory_time_s >= window_start_s - 1e-9 &&
          record.trajectory_time_s <= executive->trajectory().total_time_s() + 1e-9) {
        ++stats->window_cycles;
        for (std::size_t j = 0; j < 3; ++j) {
          const double e = record.tracking_error_rad[static_cast<Eigen::Index>(j)];
          stats->window_max_abs_error_rad[j] =
              std::max(stats->window_max_abs_error_rad[j], std::abs(e));
          stats->window_sum_sq_error_rad2[j] += e * e;
        }
      }
      if (record.trajectory_time_s >= executive->trajectory().total_time_s()) {
        stats->trajectory_done = true;
      }
    }
    if (!options.csv_path.empty()) {
      if (csv.size() < csv.capacity()) {
        CsvRow row{};
        row.t_s = static_cast<float>(seconds_since_start(record.cycle_start_ns));
        row.trajectory_t_s = static_cast<float>(record.trajectory_time_s);
        row.state = static_cast<std::uint8_t>(record.state_supervisor);
        row.phase = static_cast<std::uint8_t>(record.phase);
        row.complete = record.complete ? 1 : 0;
        for (std::size_t j = 0; j < 3; ++j) {
          const auto k = static_cast<Eigen::Index>(j);
          row.position_rad[j] = static_cast<float>(record.state.position_rad[k]);
          row.reference_rad[j] = static_cast<float>(record.reference.position_rad[k]);
          row.error_rad[j] = static_cast<float>(record.tracking_error_rad[k]);
          row.torque_Nm[j] = static_cast<float>(record.torque_Nm[k]);
        }
        csv.push_back(row);  // within the reserved capacity: no allocation
      } else {
        ++stats->csv_rows_dropped;
      }
    }

    if (stopping) {
      ++stats->hold_cycles_sent;  // STOPPED: this cycle sent Hold to every valve
      if (--hold_left == 0) {
        break;
      }
      continue;
    }
    if (!run_requested && executive->state() == exc::fw::SupervisorState::Ready &&
        (!options.run_on_signal || exc::fw::run_signal_received())) {
      executive->request_run();
      run_requested = true;
    }
    const bool duration_over =
        options.duration_s > 0.0 && seconds_since_start(wake.woke_ns) >= options.duration_s;
    if (exc::fw::stop_requested() || duration_over ||
        (options.end_after_trajectory && stats->trajectory_done)) {
      executive->request_stop();
      stopping = true;
      stats->stop_cycle = static_cast<std::int64_t>(record.cycle);
    }
    if (live_status && wake.woke_ns >= next_status_ns) {
      next_status_ns += 1'000'000'000;
      const std::string_view state = exc::fw::to_string(record.state_supervisor);
      std::fprintf(stderr,
                   "\r%8.1f s  %-14.*s cycles %llu  overruns %llu  wake p99<=%lld us  "
                   "|e| %.4f %.4f %.4f rad   ",
                   seconds_since_start(wake.woke_ns), static_cast<int>(state.size()), state.data(),
                   static_cast<unsigned long long>(stats->cycles),
                   static_cast<unsigned long long>(stats->overruns),
                   static_cast<long long>(stats->wake_latency.quantile_us(0.99)),
                   std::abs(record.tracking_error_rad[0]), std::abs(record.tracking_error_rad[1]),
                   std::abs(record.tracking_error_rad[2]));
    }
  }
  // --- end of the loop ---
  stats->loop_heap_allocations = exc::fw::heap_allocation_count() - allocations_before_loop;
  if (live_status) {
    std::fputc('\n', stderr);
  }
  const double end_t_s = seconds_since_start(clock.now_ns());
  print_summary(*stats, *executive, bus);
  if (!options.telemetry_path.empty()) {
    write_telemetry(options.telemetry_path, options, rt, *executive, bus, port, *stats, end_t_s);
  }
  if (!options.csv_path.empty()) {
    write_csv(options.csv_path, csv);
  }
  return 0;
}
