#pragma once
// The agent's two ways to run the firmware (FirmwareRunner, program_agent.hpp):
//   - SystemdRunner: `systemctl restart UNIT` / `systemctl stop UNIT`; the unit's ExecStart runs
//     <slots>/current/excavator-fw (the packaged ECU, docs/deploy.md);
//   - ChildRunner: the agent starts the firmware itself as its child with the given arguments,
//     stops it with SIGTERM (SIGKILL after a grace time) and reaps it (tests, a system without
//     systemd).
#include <sys/types.h>
#include <string>
#include <vector>

#include "exc/fw/program_agent.hpp"

namespace exc::fw::update {

class SystemdRunner final : public FirmwareRunner {
 public:
  explicit SystemdRunner(std::string unit) : unit_(std::move(unit)) {}
  bool restart(const std::string& executable, std::string& error) override;
  void stop() override;

 private:
  std::string unit_;
};

class ChildRunner final : public FirmwareRunner {
 public:
  /// `arguments`: what the firmware is started with (after its path).
  explicit ChildRunner(std::vector<std::string> arguments) : arguments_(std::move(arguments)) {}
  ChildRunner(const ChildRunner&) = delete;
  ChildRunner& operator=(const ChildRunner&) = delete;
  ChildRunner(ChildRunner&&) = delete;
  ChildRunner& operator=(ChildRunner&&) = delete;
  ~ChildRunner() override { stop(); }
  bool restart(const std::string& executable, std::string& error) override;
  void stop() override;
  void service() override;
  [[nodiscard]] pid_t pid() const noexcept { return pid_; }
  /// The last child's wait status (-1: none ended yet).
  [[nodiscard]] int last_status() const noexcept { return last_status_; }

 private:
  std::vector<std::string> arguments_;
  pid_t pid_ = -1;
  int last_status_ = -1;
};

}  // namespace exc::fw::update
