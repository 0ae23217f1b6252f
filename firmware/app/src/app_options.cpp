#include "exc/fw/app_options.hpp"

#include <unistd.h>

#include <charconv>
#include <cmath>
#include <cstdio>
#include <optional>

#include "exc/fw/control_laws.hpp"

namespace exc::fw {
namespace {

std::optional<double> to_double(std::string_view text) {
  double value = 0.0;
  const char* end = text.data() + text.size();
  const auto result = std::from_chars(text.data(), end, value);
  if (text.empty() || result.ec != std::errc() || result.ptr != end || !std::isfinite(value)) {
    return std::nullopt;
  }
  return value;
}

std::optional<long long> to_integer(std::string_view text) {
  long long value = 0;
  const char* end = text.data() + text.size();
  const auto result = std::from_chars(text.data(), end, value);
  if (text.empty() || result.ec != std::errc() || result.ptr != end) {
    return std::nullopt;
  }
  return value;
}

std::string range_message(std::string_view option, std::string_view text,
                          std::string_view allowed) {
  return std::string(option) + ": '" + std::string(text) +
         "' is not allowed (allowed: " + std::string(allowed) + ")";
}

/// %g: "5", "0.5", "1e+09" rather than std::to_string's "5.000000".
std::string number_text(double value) {
  char buffer[32];
  std::snprintf(buffer, sizeof buffer, "%g", value);
  return buffer;
}

long cpu_count() {
  const long n = sysconf(_SC_NPROCESSORS_CONF);
  return n > 0 ? n : 1;
}

}  // namespace

std::string_view usage() noexcept {
  return "usage: excavator-fw --bus socketcan:IFNAME|udp:LOCAL:REMOTE [options]\n"
         "  --rate-hz F            control rate, 10..10000 Hz (default 1000)\n"
         "  --controller NAME      adaptive-paper | adaptive | pd (default adaptive)\n"
         "  --duration-s S         0 = until SIGINT/SIGTERM (default), at most 86400\n"
         "  --cycles N             digging cycles of the trajectory, 1..1000 (default 1)\n"
         "  --end-after-trajectory stop cleanly once the trajectory is done\n"
         "  --run-on-signal        in READY, wait for SIGUSR1 (operator enable) before moving\n"
         "  --telemetry FILE.json  cycle statistics, rejects, faults at exit\n"
         "  --csv FILE             the trajectory (reference, state, error, torque) per cycle\n"
         "  --no-rt                skip SCHED_FIFO and mlockall\n"
         "  --priority P           SCHED_FIFO priority 1..99 (default 80)\n"
         "  --cpu N                pin to CPU N (0..CPUs-1; default: no affinity)\n"
         "  --hold-cycles N        hold commands sent when stopping, 1..1000 (default 5)\n"
         "  --encoder-deadline F   encoder receive deadline as a fraction of the period, "
         "0.05..0.95 (default 0.5)\n"
         "  --encoder-missing-max N  supervisor: fault after N+1 cycles without an encoder "
         "sample, 1..1000 (default 5)\n"
         "  --encoder-stale-max N  supervisor: fault after N+1 consecutive stale encoder "
         "samples, 0..1000 (default 3)\n"
         "  --overrun-storm-max N  supervisor: fault beyond N overruns in 1000 cycles, "
         "0..100000 (default 10)\n";
}

std::string parse_arguments(const std::vector<std::string>& arguments, AppOptions& options) {
  for (std::size_t i = 0; i < arguments.size(); ++i) {
    std::string_view arg = arguments[i];
    std::string_view inline_value;
    bool has_inline = false;
    if (const auto eq = arg.find('='); arg.starts_with("--") && eq != std::string_view::npos) {
      inline_value = arg.substr(eq + 1);
      arg = arg.substr(0, eq);
      has_inline = true;
    }
    std::string_view value;
    const auto take = [&]() -> bool {
      if (has_inline) {
        value = inline_value;
        return true;
      }
      if (i + 1 >= arguments.size()) {
        return false;
      }
      value = arguments[++i];
      return true;
    };
    const auto missing = [&] { return std::string(arg) + ": missing value"; };
    const auto flag = [&](bool& target) -> std::string {
      if (has_inline) {
        return std::string(arg) + ": takes no value";
      }
      target = true;
      return {};
    };

    if (arg == "--help" || arg == "-h") {
      options.help = true;
    } else if (arg == "--no-rt") {
      bool skip = false;
      if (auto e = flag(skip); !e.empty()) {
        return e;
      }
      options.realtime = false;
    } else if (arg == "--run-on-signal") {
      if (auto e = flag(options.run_on_signal); !e.empty()) {
        return e;
      }
    } else if (arg == "--end-after-trajectory") {
      if (auto e = flag(options.end_after_trajectory); !e.empty()) {
        return e;
      }
    } else if (arg == "--bus") {
      if (!take()) {
        return missing();
      }
      options.bus = value;
    } else if (arg == "--controller") {
      if (!take()) {
        return missing();
      }
      options.controller = value;
    } else if (arg == "--telemetry") {
      if (!take()) {
        return missing();
      }
      options.telemetry_path = value;
    } else if (arg == "--csv") {
      if (!take()) {
        return missing();
      }
      options.csv_path = value;
    } else if (arg == "--rate-hz" || arg == "--duration-s" || arg == "--encoder-deadline") {
      if (!take()) {
        return missing();
      }
      const auto number = to_double(value);
      if (!number) {
        return range_message(arg, value, "a decimal number");
      }
      (arg == "--rate-hz"      ? options.rate_hz
       : arg == "--duration-s" ? options.duration_s
                               : options.encoder_deadline_fraction) = *number;
    } else if (arg == "--cycles" || arg == "--priority" || arg == "--cpu" ||
               arg == "--hold-cycles" || arg == "--encoder-missing-max" ||
               arg == "--encoder-stale-max" || arg == "--overrun-storm-max") {
      if (!take()) {
        return missing();
      }
      const auto number = to_integer(value);
      if (!number || *number < -1 || *number > 1'000'000) {
        return range_message(arg, value, "an integer");
      }
      if (arg == "--cycles") {
        if (*number < 1) {
          return range_message(arg, value, "1..1000");
        }
        options.cycles = static_cast<std::uint32_t>(*number);
      } else if (arg == "--hold-cycles") {
        if (*number < 1) {
          return range_message(arg, value, "1..1000");
        }
        options.hold_cycles = static_cast<std::uint32_t>(*number);
      } else if (arg == "--encoder-missing-max") {
        if (*number < 1 || *number > 1000) {
          return range_message(arg, value, "1..1000 cycles");
        }
        options.encoder_missing_cycles_max = static_cast<std::uint32_t>(*number);
      } else if (arg == "--encoder-stale-max") {
        if (*number < 0 || *number > 1000) {
          return range_message(arg, value, "0..1000 samples");
        }
        options.encoder_stale_count_max = static_cast<std::uint32_t>(*number);
      } else if (arg == "--overrun-storm-max") {
        if (*number < 0 || *number > 100000) {
          return range_message(arg, value, "0..100000 overruns per window");
        }
        options.overruns_in_window_max = static_cast<std::uint32_t>(*number);
      } else if (arg == "--priority") {
        options.priority = static_cast<int>(*number);
      } else {
        if (*number < 0) {
          return range_message(arg, value, "0..CPUs-1");
        }
        options.cpu = static_cast<int>(*number);
      }
    } else {
      return "unknown option '" + std::string(arguments[i]) + "' (see --help)";
    }
  }
  return {};
}

std::string parse_command_line(int argc, const char* const* argv, AppOptions& options) {
  std::vector<std::string> arguments;
  for (int i = 1; i < argc; ++i) {
    arguments.emplace_back(argv[i]);
  }
  return parse_arguments(arguments, options);
}

std::string validate(const AppOptions& options) {
  if (options.bus.empty()) {
    return "--bus: required (socketcan:IFNAME or udp:LOCALPORT:REMOTEPORT)";
  }
  if (!(options.rate_hz >= 10.0 && options.rate_hz <= 10000.0)) {
    return range_message("--rate-hz", number_text(options.rate_hz), "10..10000");
  }
  bool known = false;
  for (std::string_view name : kControlLawNames) {
    known = known || name == options.controller;
  }
  if (!known) {
    return range_message("--controller", options.controller, "adaptive-paper, adaptive, pd");
  }
  if (!(options.duration_s >= 0.0 && options.duration_s <= 86400.0)) {
    return range_message("--duration-s", number_text(options.duration_s),
                         "0 (until signal) .. 86400");
  }
  if (options.cycles < 1 || options.cycles > 1000) {
    return range_message("--cycles", std::to_string(options.cycles), "1..1000");
  }
  if (options.priority < 1 || options.priority > 99) {
    return range_message("--priority", std::to_string(options.priority), "1..99");
  }
  if (options.cpu < -1 || options.cpu >= cpu_count()) {
    return range_message("--cpu", std::to_string(options.cpu),
                         "0.." + std::to_string(cpu_count() - 1));
  }
  if (options.hold_cycles < 1 || options.hold_cycles > 1000) {
    return range_message("--hold-cycles", std::to_string(options.hold_cycles), "1..1000");
  }
  if (!(options.encoder_deadline_fraction >= 0.05 && options.encoder_deadline_fraction <= 0.95)) {
    return range_message("--encoder-deadline", number_text(options.encoder_deadline_fraction),
                         "0.05..0.95");
  }
  return {};
}

}  // namespace exc::fw
