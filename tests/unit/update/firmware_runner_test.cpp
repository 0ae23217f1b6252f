// The agent's two firmware runners (firmware_runner.hpp) with real processes: SystemdRunner
// against a stand-in `systemctl` first on PATH (a script that records its arguments and the slot
// link it finds, and exits with the status it is told), ChildRunner with a script as the
// firmware. What systemd itself does with the unit is not tested here (no systemd as PID 1 on
// this project's machines): these show what the agent asks of it.
#include <gtest/gtest.h>
#include <unistd.h>

#include <chrono>
#include <csignal>
#include <cstdlib>
#include <filesystem>
#include <fstream>
#include <string>
#include <thread>

#include "exc/fw/firmware_runner.hpp"

namespace exc::fw::update {
namespace {

namespace fs = std::filesystem;

std::string read_all(const fs::path& path) {
  std::ifstream in(path, std::ios::binary | std::ios::ate);
  std::string text(in ? static_cast<std::size_t>(in.tellg()) : 0, '\0');
  in.seekg(0);
  in.read(text.data(), static_cast<std::streamsize>(text.size()));
  return text;
}

void write_script(const fs::path& path, const std::string& body) {
  {
    std::ofstream out(path);
    out << "#!/bin/sh\n" << body;
  }
  fs::permissions(path, fs::perms::owner_all);
}

class RunnerTest : public ::testing::Test {
 protected:
  void SetUp() override {
    dir_ = fs::temp_directory_path() /
           ("exc-runner-" + std::to_string(::getpid()) + "-" +
            ::testing::UnitTest::GetInstance()->current_test_info()->name());
    fs::remove_all(dir_);
    fs::create_directories(dir_ / "bin");
    fs::create_directories(dir_ / "slots" / "b");
    fs::create_symlink("b", dir_ / "slots" / "current");
    // NOLINTNEXTLINE(concurrency-mt-unsafe): the test is single-threaded
    const char* path = std::getenv("PATH");
    saved_path_ = path != nullptr ? path : "";
  }
  void TearDown() override {
    (void)::setenv("PATH", saved_path_.c_str(), 1);  // NOLINT(concurrency-mt-unsafe)
    fs::remove_all(dir_);
  }
  /// A `systemctl` first on PATH: appends "ARGS -> LINK" to calls.log, exits with `status`.
  void fake_systemctl(int status) {
    write_script(dir_ / "bin" / "systemctl",
                 "echo \"$* -> $(readlink " + (dir_ / "slots" / "current").string() + ")\" >> " +
                     (dir_ / "calls.log").string() + "\nexit " + std::to_string(status) + "\n");
    const std::string path = (dir_ / "bin").string() + ":" + saved_path_;
    (void)::setenv("PATH", path.c_str(), 1);  // NOLINT(concurrency-mt-unsafe)
  }
  fs::path dir_;
  std::string saved_path_;
};

TEST_F(RunnerTest, SystemdRunnerRestartsAndStopsTheUnit) {
  fake_systemctl(0);
  SystemdRunner runner("excavator-fw.service");
  std::string error;
  // The stand-in records the slot link it sees at each call (the agent switches it before it
  // restarts; that order is AgentRig's, program_agent_test.cpp).
  EXPECT_TRUE(runner.restart((dir_ / "slots" / "current" / "excavator-fw").string(), error))
      << error;
  fs::remove(dir_ / "slots" / "current");
  fs::create_symlink("a", dir_ / "slots" / "current");
  EXPECT_TRUE(runner.restart("ignored: the unit names the executable", error)) << error;
  runner.stop();
  EXPECT_EQ(read_all(dir_ / "calls.log"),
            "restart excavator-fw.service -> b\n"
            "restart excavator-fw.service -> a\n"
            "stop excavator-fw.service -> a\n");
}

TEST_F(RunnerTest, SystemdRunnerReportsAFailingSystemctl) {
  fake_systemctl(5);  // e.g. the unit does not exist
  SystemdRunner runner("excavator-fw.service");
  std::string error;
  EXPECT_FALSE(runner.restart("x", error));
  EXPECT_NE(error.find("systemctl restart excavator-fw.service failed"), std::string::npos)
      << error;
}

TEST_F(RunnerTest, SystemdRunnerReportsAMissingSystemctl) {
  (void)::setenv("PATH", (dir_ / "bin").string().c_str(), 1);  // NOLINT(concurrency-mt-unsafe)
  SystemdRunner runner("excavator-fw.service");
  std::string error;
  EXPECT_FALSE(runner.restart("x", error));
  EXPECT_FALSE(error.empty());
}

TEST_F(RunnerTest, ChildRunnerStartsTheExecutableWithItsArgumentsAndStopsItWithSigterm) {
  const fs::path fw = dir_ / "slots" / "b" / "excavator-fw";
  const fs::path out = dir_ / "child.log";
  // A firmware that exits 4 on SIGTERM (as excavator-fw does after a latched fault; the trap is
  // set before it says it runs), records its arguments and otherwise runs until stopped.
  write_script(fw, "trap 'exit 4' TERM\necho \"$*\" > " + out.string() + "\n" +
                       "while :; do sleep 0.05; done\n");
  ChildRunner runner({"--bus", "socketcan:vcan0", "--run-on-signal"});
  std::string error;
  ASSERT_TRUE(runner.restart(fw.string(), error)) << error;
  EXPECT_GT(runner.pid(), 0);
  for (int i = 0; i < 500 && read_all(out).empty(); ++i) {
    std::this_thread::sleep_for(std::chrono::milliseconds(10));
  }
  EXPECT_EQ(read_all(out), "--bus socketcan:vcan0 --run-on-signal\n");
  runner.stop();
  EXPECT_EQ(runner.pid(), -1);
  ASSERT_TRUE(WIFEXITED(runner.last_status()));
  EXPECT_EQ(WEXITSTATUS(runner.last_status()), 4);
}

TEST_F(RunnerTest, ChildRunnerNoticesAFirmwareThatEnds) {
  const fs::path fw = dir_ / "slots" / "b" / "excavator-fw";
  write_script(fw, "exit 3\n");
  ChildRunner runner({});
  std::string error;
  ASSERT_TRUE(runner.restart(fw.string(), error)) << error;
  for (int i = 0; i < 500 && runner.pid() > 0; ++i) {
    runner.service();
    std::this_thread::sleep_for(std::chrono::milliseconds(10));
  }
  EXPECT_EQ(runner.pid(), -1);
  ASSERT_TRUE(WIFEXITED(runner.last_status()));
  EXPECT_EQ(WEXITSTATUS(runner.last_status()), 3);
}

}  // namespace
}  // namespace exc::fw::update
