#include "exc/fw/firmware_runner.hpp"

#include <signal.h>
#include <spawn.h>
#include <sys/wait.h>
#include <time.h>
#include <unistd.h>

#include <cerrno>
#include <system_error>

extern char** environ;

namespace exc::fw::update {
namespace {

/// posix_spawn `argv`; the child's pid, or -1 with `error`.
pid_t spawn(const std::vector<std::string>& argv, bool search_path, std::string& error) {
  std::vector<char*> args;
  args.reserve(argv.size() + 1);
  for (const std::string& a : argv) {
    args.push_back(const_cast<char*>(a.c_str()));
  }
  args.push_back(nullptr);
  pid_t pid = -1;
  const int failed = search_path
                         ? ::posix_spawnp(&pid, args[0], nullptr, nullptr, args.data(), environ)
                         : ::posix_spawn(&pid, args[0], nullptr, nullptr, args.data(), environ);
  if (failed != 0) {
    error = "cannot start " + argv[0] + ": " + std::generic_category().message(failed);
    return -1;
  }
  return pid;
}

int wait_for(pid_t pid) {
  int status = 0;
  while (::waitpid(pid, &status, 0) < 0 && errno == EINTR) {
  }
  return status;
}

bool systemctl(const std::string& verb, const std::string& unit, std::string& error) {
  const pid_t pid = spawn({"systemctl", verb, unit}, true, error);
  if (pid < 0) {
    return false;
  }
  const int status = wait_for(pid);
  if (!WIFEXITED(status) || WEXITSTATUS(status) != 0) {
    error = "systemctl " + verb + " " + unit + " failed (status " + std::to_string(status) + ")";
    return false;
  }
  return true;
}

}  // namespace

bool SystemdRunner::restart(const std::string& /*executable: the unit names it*/,
                            std::string& error) {
  return systemctl("restart", unit_, error);
}

void SystemdRunner::stop() {
  std::string error;
  (void)systemctl("stop", unit_, error);
}

bool ChildRunner::restart(const std::string& executable, std::string& error) {
  stop();
  std::vector<std::string> argv{executable};
  argv.insert(argv.end(), arguments_.begin(), arguments_.end());
  pid_ = spawn(argv, false, error);
  return pid_ > 0;
}

void ChildRunner::stop() {
  if (pid_ <= 0) {
    return;
  }
  (void)::kill(pid_, SIGTERM);
  // Grace: 5 s for the firmware's orderly exit (it stops the valves), then SIGKILL.
  for (int i = 0; i < 500; ++i) {
    int status = 0;
    const pid_t done = ::waitpid(pid_, &status, WNOHANG);
    if (done == pid_) {
      last_status_ = status;
      pid_ = -1;
      return;
    }
    const timespec slice{0, 10'000'000};
    (void)::nanosleep(&slice, nullptr);
  }
  (void)::kill(pid_, SIGKILL);
  last_status_ = wait_for(pid_);
  pid_ = -1;
}

void ChildRunner::service() {
  if (pid_ <= 0) {
    return;
  }
  int status = 0;
  if (::waitpid(pid_, &status, WNOHANG) == pid_) {
    last_status_ = status;
    pid_ = -1;
  }
}

}  // namespace exc::fw::update
