// excavator-sim: the paper's three cases in closed-loop lockstep (firmware executive + plant on an
// in-memory CAN bus with simulated time). Usage: excavator-sim --help. docs/results.md.
#include <spawn.h>
#include <sys/stat.h>
#include <sys/wait.h>
#include <unistd.h>

#include <chrono>
#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <fstream>
#include <string>
#include <string_view>
#include <vector>

#include "exc/sim/lockstep.hpp"
#include "exc/sim/lockstep_results.hpp"

extern char** environ;

namespace {

constexpr const char* kUsage =
    "usage: excavator-sim [--case 1|2|3|all]\n"
    "                     [--controller adaptive-paper|adaptive|pd|pd-paper|"
    "computed-torque|all]\n"
    "                     [--cycles N] [--out DIR] [--no-soil] [--alpha A2,A3,A4]\n"
    "                     [--csv-every N] [--substep S] [--no-plot]\n"
    "  --case        the paper's case (default all)\n"
    "  --controller  control law (default all); pd has the same K and Upsilon as adaptive,\n"
    "                pd-paper the paper's printed K and Upsilon = I (docs/results.md)\n"
    "  --cycles      digging cycles after the lead-in, >= 2 (default 2); errors are measured\n"
    "                after the first cycle\n"
    "  --out         output folder (default out/): results.json, case<N>_<controller>.csv, PNGs\n"
    "  --no-soil     no soil load while digging\n"
    "  --alpha       plant COM angles alpha2,alpha3,alpha4 [rad] (absolute, every case)\n"
    "  --csv-every   write every N-th 1 ms cycle to the CSV files (default 10; metrics use all)\n"
    "  --substep     plant RK4 substep bound [s] (default 5e-4: 2 substeps per 1 ms cycle)\n"
    "  --no-plot     do not run sim/lockstep/plot_results.py afterwards\n";

struct Arguments {
  std::vector<int> cases{1, 2, 3};
  std::vector<std::string> controllers{exc::sim::kLockstepControllers.begin(),
                                       exc::sim::kLockstepControllers.end()};
  std::uint32_t cycles = 2;
  std::string out = "out";
  bool soil = true;
  std::optional<std::array<double, 3>> alpha;
  std::uint32_t csv_every = 10;
  double substep_s = 5.0e-4;
  bool plot = true;
};

bool parse_unsigned(std::string_view text, std::uint32_t& value) {
  if (text.empty() || text.size() > 9) {
    return false;
  }
  std::uint32_t result = 0;
  for (char c : text) {
    if (c < '0' || c > '9') {
      return false;
    }
    result = result * 10 + static_cast<std::uint32_t>(c - '0');
  }
  value = result;
  return true;
}

bool parse_alpha(const std::string& text, std::array<double, 3>& alpha) {
  std::size_t start = 0;
  for (std::size_t i = 0; i < 3; ++i) {
    const std::size_t end = text.find(',', start);
    if ((i < 2) != (end != std::string::npos)) {
      return false;
    }
    const std::string part =
        text.substr(start, end == std::string::npos ? std::string::npos : end - start);
    char* parse_end = nullptr;
    alpha[i] = std::strtod(part.c_str(), &parse_end);
    if (part.empty() || parse_end != part.c_str() + part.size() || !std::isfinite(alpha[i])) {
      return false;
    }
    start = end + 1;
  }
  return true;
}

/// Returns "" on success, else the message to print with the usage.
std::string parse(int argc, char** argv, Arguments& args) {
  for (int i = 1; i < argc; ++i) {
    const std::string_view arg = argv[i];
    const auto value = [&]() -> const char* { return i + 1 < argc ? argv[++i] : nullptr; };
    if (arg == "--help" || arg == "-h") {
      return "help";
    }
    if (arg == "--no-soil") {
      args.soil = false;
    } else if (arg == "--no-plot") {
      args.plot = false;
    } else if (arg == "--case") {
      const char* v = value();
      if (v == nullptr)
        return "--case needs a value";
      const std::string_view s = v;
      if (s == "all") {
        args.cases = {1, 2, 3};
      } else if (s == "1" || s == "2" || s == "3") {
        args.cases = {s[0] - '0'};
      } else {
        return "--case must be 1, 2, 3 or all, not '" + std::string(s) + "'";
      }
    } else if (arg == "--controller") {
      const char* v = value();
      if (v == nullptr)
        return "--controller needs a value";
      const std::string_view s = v;
      if (s == "all") {
        args.controllers.assign(exc::sim::kLockstepControllers.begin(),
                                exc::sim::kLockstepControllers.end());
      } else {
        bool known = false;
        for (std::string_view name : exc::sim::kLockstepControllers) {
          known = known || name == s;
        }
        if (!known) {
          return "--controller must be adaptive-paper, adaptive, pd, computed-torque or all, not "
                 "'" +
                 std::string(s) + "'";
        }
        args.controllers = {std::string(s)};
      }
    } else if (arg == "--cycles") {
      const char* v = value();
      if (v == nullptr || !parse_unsigned(v, args.cycles) || args.cycles < 2 ||
          args.cycles > 1000) {
        return "--cycles must be an integer in [2, 1000]";
      }
    } else if (arg == "--csv-every") {
      const char* v = value();
      if (v == nullptr || !parse_unsigned(v, args.csv_every) || args.csv_every < 1 ||
          args.csv_every > 100000) {
        return "--csv-every must be an integer in [1, 100000]";
      }
    } else if (arg == "--substep") {
      const char* v = value();
      char* end = nullptr;
      args.substep_s = v == nullptr ? 0.0 : std::strtod(v, &end);
      if (v == nullptr || end == v || *end != '\0' || !(args.substep_s >= 1e-6) ||
          !(args.substep_s <= 1e-3)) {
        return "--substep must be a number in [1e-6, 1e-3] s";
      }
    } else if (arg == "--out") {
      const char* v = value();
      if (v == nullptr || v[0] == '\0')
        return "--out needs a folder";
      args.out = v;
    } else if (arg == "--alpha") {
      const char* v = value();
      std::array<double, 3> alpha{};
      if (v == nullptr || !parse_alpha(v, alpha)) {
        return "--alpha must be three comma-separated numbers in rad, e.g. 0,0.1,-0.1";
      }
      args.alpha = alpha;
    } else {
      return "unknown argument '" + std::string(arg) + "'";
    }
  }
  return {};
}

bool make_directories(const std::string& path) {
  std::string prefix;
  std::size_t pos = 0;
  while (pos != std::string::npos) {
    pos = path.find('/', pos + 1);
    prefix = path.substr(0, pos);
    if (prefix.empty()) {
      continue;
    }
    if (::mkdir(prefix.c_str(), 0755) != 0) {
      struct stat info {};
      if (::stat(prefix.c_str(), &info) != 0 || !S_ISDIR(info.st_mode)) {
        return false;
      }
    }
  }
  return true;
}

bool write_file(const std::string& path, const std::string& content) {
  std::ofstream file(path, std::ios::binary | std::ios::trunc);
  file << content;
  return static_cast<bool>(file);
}

/// Runs argv (no shell), returns the exit status or -1.
int run_program(std::vector<std::string> argv_strings) {
  std::vector<char*> argv;
  for (std::string& s : argv_strings) {
    argv.push_back(s.data());
  }
  argv.push_back(nullptr);
  pid_t pid = 0;
  if (::posix_spawn(&pid, argv[0], nullptr, nullptr, argv.data(), environ) != 0) {
    return -1;
  }
  int status = 0;
  if (::waitpid(pid, &status, 0) != pid) {
    return -1;
  }
  return WIFEXITED(status) ? WEXITSTATUS(status) : -1;
}

}  // namespace

int main(int argc, char** argv) {
  Arguments args;
  if (const std::string message = parse(argc, argv, args); !message.empty()) {
    if (message == "help") {
      std::fputs(kUsage, stdout);
      return 0;
    }
    std::fprintf(stderr, "excavator-sim: %s\n%s", message.c_str(), kUsage);
    return 2;
  }
  if (!make_directories(args.out)) {
    std::fprintf(stderr, "excavator-sim: cannot create output folder '%s'\n", args.out.c_str());
    return 1;
  }

  std::vector<exc::sim::LockstepResult> results;
  std::vector<std::string> written;
  const std::size_t total = args.cases.size() * args.controllers.size();
  bool all_ran = true;
  for (int case_number : args.cases) {
    for (const std::string& controller : args.controllers) {
      exc::sim::LockstepOptions options;
      options.case_number = case_number;
      options.controller = controller;
      options.cycles = args.cycles;
      options.soil = args.soil;
      options.com_angle_rad = args.alpha;
      options.record_every = args.csv_every;
      options.max_substep_s = args.substep_s;
      if (const std::string error = exc::sim::validate(options); !error.empty()) {
        std::fprintf(stderr, "excavator-sim: %s\n", error.c_str());
        return 2;
      }
      std::fprintf(stderr, "[%zu/%zu] case %d, %s ...", results.size() + 1, total, case_number,
                   controller.c_str());
      std::fflush(stderr);
      const auto start = std::chrono::steady_clock::now();
      exc::sim::LockstepSimulation simulation(options);
      exc::sim::LockstepResult result = simulation.run();
      const double wall_s =
          std::chrono::duration<double>(std::chrono::steady_clock::now() - start).count();
      const double sim_s = static_cast<double>(result.boot_cycles + result.run_cycles) * 1e-3;
      std::fprintf(stderr, " %.1f s simulated in %.2f s (%.0fx real time), %s\n", sim_s, wall_s,
                   wall_s > 0 ? sim_s / wall_s : 0.0,
                   std::string(exc::fw::to_string(result.final_state)).c_str());
      if (!result.reached_run) {
        std::fprintf(stderr, "excavator-sim: case %d %s never reached RUN\n", case_number,
                     controller.c_str());
        all_ran = false;
      } else if (result.final_state != exc::fw::SupervisorState::Run) {
        std::fprintf(stderr, "excavator-sim: case %d %s left RUN (faults 0x%x) at t = %.3f s\n",
                     case_number, controller.c_str(), result.latched_faults,
                     result.series.empty() ? 0.0 : result.series.back().t_s);
      }
      const std::string csv_path = args.out + "/" + exc::sim::series_file_name(result);
      if (!write_file(csv_path, exc::sim::series_csv(result))) {
        std::fprintf(stderr, "excavator-sim: cannot write %s\n", csv_path.c_str());
        return 1;
      }
      written.push_back(csv_path);
      result.series.clear();
      result.series.shrink_to_fit();
      results.push_back(std::move(result));
    }
  }

  std::fputs(exc::sim::results_table(results).c_str(), stdout);
  const std::string json_path = args.out + "/results.json";
  if (!write_file(json_path, exc::sim::results_json(results))) {
    std::fprintf(stderr, "excavator-sim: cannot write %s\n", json_path.c_str());
    return 1;
  }
  written.insert(written.begin(), json_path);

  std::fflush(stdout);
  if (args.plot) {
    const char* python = "/usr/bin/python3";
    if (::access(EXC_PLOT_SCRIPT, R_OK) != 0) {
      std::fprintf(stderr, "excavator-sim: plotting script %s not found: no figures\n",
                   EXC_PLOT_SCRIPT);
    } else if (::access(python, X_OK) != 0 ||
               run_program({python, "-c", "import matplotlib"}) != 0) {
      std::fprintf(stderr,
                   "excavator-sim: /usr/bin/python3 with matplotlib not available: no figures "
                   "(install python3-matplotlib, or run %s %s later)\n",
                   EXC_PLOT_SCRIPT, args.out.c_str());
    } else {
      const int status = run_program({python, EXC_PLOT_SCRIPT, args.out});
      if (status != 0) {
        std::fprintf(stderr, "excavator-sim: plot_results.py failed (status %d)\n", status);
      } else {
        written.push_back(args.out + "/*.png");
      }
    }
  }
  std::fprintf(stderr, "wrote:\n");
  for (const std::string& path : written) {
    std::fprintf(stderr, "  %s\n", path.c_str());
  }
  return all_ran ? 0 : 1;
}
