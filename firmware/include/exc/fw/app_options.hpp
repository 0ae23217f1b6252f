#pragma once
// Start-up options of the ECU program (excavator-fw), in one place: the command line fills an
// AppOptions record, and so can a configuration file (which then gets overridden by the command
// line). validate() checks the whole record; every message names the option and its allowed range.
// Configuration time only (allocates).
#include <cstdint>
#include <string>
#include <string_view>
#include <vector>

namespace exc::fw {

struct AppOptions {
  std::string bus;                      ///< --bus: socketcan:IFNAME | udp:LOCAL:REMOTE (required)
  double rate_hz = 1000.0;              ///< --rate-hz: control rate, 10..10000 [Hz]
  std::string controller = "adaptive";  ///< --controller: adaptive-paper | adaptive | pd
  double duration_s = 0.0;              ///< --duration-s: 0 = until SIGINT/SIGTERM, ≤ 86400 [s]
  std::uint32_t cycles = 1;             ///< --cycles: digging cycles of the trajectory, 1..1000
  bool end_after_trajectory = false;    ///< --end-after-trajectory: stop once it is done
  /// --run-on-signal: in READY, wait for SIGUSR1 (the operator's enable) before RUN, instead of
  /// starting motion as soon as the arm is ready. The installed service uses it.
  bool run_on_signal = false;
  std::string telemetry_path;              ///< --telemetry FILE.json
  std::string csv_path;                    ///< --csv FILE: trajectory record per cycle
  bool realtime = true;                    ///< false: --no-rt
  int priority = 80;                       ///< --priority: SCHED_FIFO priority 1..99
  int cpu = -1;                            ///< --cpu: 0..(CPUs−1), −1 = no affinity
  std::uint32_t hold_cycles = 5;           ///< --hold-cycles: hold commands sent at stop, 1..1000
  double encoder_deadline_fraction = 0.5;  ///< --encoder-deadline: of the period, 0.05..0.95
  /// --encoder-missing-max: SupervisorConfig::encoder_missing_cycles_max, 1..1000 [cycles]
  std::uint32_t encoder_missing_cycles_max = 5;
  /// --overrun-storm-max: SupervisorConfig::overruns_in_window_max, 0..100000 [overruns/window]
  std::uint32_t overruns_in_window_max = 10;
  /// --encoder-stale-max: SupervisorConfig::encoder_stale_count_max, 0..1000 [samples]
  std::uint32_t encoder_stale_count_max = 3;
  bool help = false;  ///< --help
};

/// Parse argv[1..argc) into `options` (starting from what it already holds). Returns an empty
/// string on success, otherwise a message naming the option and the allowed values.
std::string parse_command_line(int argc, const char* const* argv, AppOptions& options);
/// The same for a pre-split argument list (tests, configuration front ends).
std::string parse_arguments(const std::vector<std::string>& arguments, AppOptions& options);

/// Range checks of the whole record; empty string when valid, else a message naming the option.
std::string validate(const AppOptions& options);

/// The --help text.
std::string_view usage() noexcept;

}  // namespace exc::fw
