#include "exc/sim/lockstep_results.hpp"

#include <cstdio>
#include <numeric>

namespace exc::sim {

namespace {

void append_number(std::string& out, double value) {
  char buffer[64];
  std::snprintf(buffer, sizeof buffer, "%.9g", value);
  out += buffer;
}

template <typename Range>
void append_array(std::string& out, const Range& values) {
  out += '[';
  bool first = true;
  for (double value : values) {
    if (!first) {
      out += ", ";
    }
    first = false;
    append_number(out, value);
  }
  out += ']';
}

}  // namespace

std::string results_json(std::span<const LockstepResult> results) {
  std::string out = "{\"runs\": [";
  bool first = true;
  for (const LockstepResult& r : results) {
    out += first ? "\n  " : ",\n  ";
    first = false;
    out += "{\"case\": " + std::to_string(r.case_number) + ", \"controller\": \"" + r.controller +
           "\", \"max_abs_error_rad\": ";
    append_array(out, r.metrics.max_abs_error_rad);
    out += ", \"rms_error_rad\": ";
    append_array(out, r.metrics.rms_error_rad);
    out += ", \"peak_torque_Nm\": ";
    append_array(out, r.metrics.peak_torque_Nm);
    out += ", \"rho_hat_final\": ";
    append_array(out, r.metrics.rho_hat_final);
    out += '}';
  }
  out += "\n]}\n";
  return out;
}

std::string results_table(std::span<const LockstepResult> results) {
  std::string out;
  char line[256];
  std::snprintf(line, sizeof line, "%-4s %-17s %-6s %12s %12s %12s %10s  %s\n", "case",
                "controller", "joint", "max|e| rad", "rms e rad", "peak|tau| Nm", "sum rho",
                "state");
  out += line;
  static constexpr const char* kJoints[3] = {"boom", "stick", "bucket"};
  for (const LockstepResult& r : results) {
    const double rho_sum =
        std::accumulate(r.metrics.rho_hat_final.begin(), r.metrics.rho_hat_final.end(), 0.0);
    for (std::size_t j = 0; j < 3; ++j) {
      char rho[32] = "-";
      if (j == 0 && !r.metrics.rho_hat_final.empty()) {
        std::snprintf(rho, sizeof rho, "%.4g", rho_sum);
      }
      const std::string state(j == 0 ? exc::fw::to_string(r.final_state) : "");
      std::snprintf(line, sizeof line, "%-4d %-17s %-6s %12.3e %12.3e %12.4g %10s  %s\n",
                    r.case_number, r.controller.c_str(), kJoints[j], r.metrics.max_abs_error_rad[j],
                    r.metrics.rms_error_rad[j], r.metrics.peak_torque_Nm[j], j == 0 ? rho : "",
                    state.c_str());
      out += line;
    }
  }
  return out;
}

std::string series_csv(const LockstepResult& result) {
  std::string out =
      "t_s,theta_d_boom_rad,theta_d_stick_rad,theta_d_bucket_rad,theta_boom_rad,theta_stick_rad,"
      "theta_bucket_rad,e_boom_rad,e_stick_rad,e_bucket_rad,tau_boom_Nm,tau_stick_Nm,"
      "tau_bucket_Nm,rho_hat_1,rho_hat_2,rho_hat_3,rho_hat_4,rho_hat_5,rho_hat_6\n";
  out.reserve(out.size() + result.series.size() * 260);
  char buffer[64];
  for (const SeriesRow& row : result.series) {
    std::snprintf(buffer, sizeof buffer, "%.4f", row.t_s);
    out += buffer;
    const auto put = [&](double value) {
      std::snprintf(buffer, sizeof buffer, ",%.9g", value);
      out += buffer;
    };
    for (double v : row.reference_rad)
      put(v);
    for (double v : row.position_rad)
      put(v);
    for (double v : row.error_rad)
      put(v);
    for (double v : row.torque_Nm)
      put(v);
    for (double v : row.rho_hat)
      put(v);
    out += '\n';
  }
  return out;
}

std::string series_file_name(const LockstepResult& result) {
  return "case" + std::to_string(result.case_number) + "_" + result.controller + ".csv";
}

}  // namespace exc::sim
