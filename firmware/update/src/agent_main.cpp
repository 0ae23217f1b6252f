// excavator-agent: the ECU's program-download agent (CiA 302-3), a CANopen node beside
// excavator-fw on the same bus. docs/deploy.md, "Program download over the bus".
#include <CLI/CLI.hpp>
#include <csignal>
#include <cstdio>
#include <memory>
#include <string>
#include <vector>

#include "exc/fw/firmware_runner.hpp"
#include "exc/fw/program_agent.hpp"
#include "exc/hal/can_port_factory.hpp"
#include "exc/hal/clock.hpp"

namespace {

constexpr int kExitOk = 0;
constexpr int kExitCommandLine = 2;  ///< bad command line, key or slot folder
constexpr int kExitBinding = 3;      ///< the binding could not be opened, or went down

volatile std::sig_atomic_t g_stop = 0;
extern "C" void on_signal(int /*number*/) {
  g_stop = 1;
}

int fail(int status, const std::string& message) {
  (void)std::fprintf(stderr, "excavator-agent: %s\n", message.c_str());
  return status;
}

int run(int argc, char** argv) {
  CLI::App app{
      "excavator-agent: receives signed firmware images over the CAN bus (CiA 302-3 program "
      "download: 1F50h data, 1F51h control, 1F56h software id, 1F57h flash status), keeps two "
      "slots, starts the new firmware and rolls back when it does not reach READY.",
      "excavator-agent"};
  app.footer(
      "Exit status: 0 stopped by SIGTERM/SIGINT or --duration-s, 2 bad command line, key or slot "
      "folder, 3 the binding could not be opened or went down.");
  app.set_version_flag("--version", EXC_PROJECT_VERSION);
  std::string bus;
  int node = exc::canopen::program::kAgentNode;
  int controller = 1;
  exc::fw::update::AgentConfig config;
  config.slots = "/var/lib/excavator-agent";
  std::string key_file = "/etc/excavator/update-key.pub";
  std::string initial;
  std::string unit;
  std::vector<std::string> child_arguments;
  bool child = false;
  bool no_start = false;
  double ready_timeout_s = 20.0;
  double duration_s = 0.0;
  app.add_option("--bus", bus, "the binding: socketcan:IFNAME or udp:LOCAL:REMOTE")->required();
  app.add_option("--node", node, "this agent's node id (default 0x7D)")->check(CLI::Range(1, 127));
  app.add_option("--controller-node", controller, "the controller's node id (default 1)")
      ->check(CLI::Range(1, 127));
  app.add_option("--slots", config.slots, "the slot folder (default /var/lib/excavator-agent)");
  app.add_option("--key", key_file,
                 "the vendor's ed25519 public key, 64 hex digits (default "
                 "/etc/excavator/update-key.pub)");
  app.add_option("--initial", initial,
                 "a new slot folder starts with this firmware in slot a (the installed one)");
  app.add_option("--unit", unit, "run the firmware as this systemd unit (systemctl restart/stop)");
  app.add_flag("--child", child,
               "run the firmware as a child of the agent, with the arguments after --");
  app.add_option("--ready-timeout-s", ready_timeout_s,
                 "a new firmware must be READY this long after its start, else roll back "
                 "(default 20)")
      ->check(CLI::Range(0.5, 600.0));
  app.add_flag("--no-start", no_start, "do not start the current firmware at start-up");
  app.add_option("--duration-s", duration_s, "stop after this long (default 0: run until SIGTERM)")
      ->check(CLI::Range(0.0, 1e6));
  app.add_option("ARGS", child_arguments, "--child: the firmware's arguments (after --)");
  try {
    app.parse(argc, argv);
  } catch (const CLI::ParseError& error) {
    if (error.get_exit_code() == 0) {
      return app.exit(error);
    }
    return fail(kExitCommandLine, std::string(error.what()) + " (see --help)");
  }
  if (child == !unit.empty()) {
    return fail(kExitCommandLine, "give exactly one of --unit UNIT and --child (see --help)");
  }
  if (!child && !child_arguments.empty()) {
    return fail(kExitCommandLine, "firmware arguments are for --child only");
  }
  if (!exc::fw::update::crypto_ready()) {
    return fail(kExitCommandLine, "libsodium could not be initialised");
  }
  if (std::string error = exc::fw::update::load_public_key(key_file, config.key); !error.empty()) {
    return fail(kExitCommandLine, "--key " + error);
  }
  config.controller_node = static_cast<std::uint8_t>(controller);
  config.ready_timeout_ns = static_cast<std::int64_t>(ready_timeout_s * 1e9);

  exc::hal::MonotonicClock clock;
  exc::hal::CanPortOpenResult opened = exc::hal::open_can_port(bus, clock);
  if (!opened.port) {
    return fail(opened.malformed ? kExitCommandLine : kExitBinding, opened.error);
  }
  std::unique_ptr<exc::fw::update::FirmwareRunner> runner;
  if (child) {
    runner = std::make_unique<exc::fw::update::ChildRunner>(child_arguments);
  } else {
    runner = std::make_unique<exc::fw::update::SystemdRunner>(unit);
  }
  auto device = std::make_unique<exc::canopen::program::Agent>(static_cast<std::uint8_t>(node));
  const auto log = [](const std::string& line) {
    (void)std::fprintf(stderr, "excavator-agent: %s\n", line.c_str());
  };
  exc::fw::update::ProgramAgent agent(*device, *runner, config, log);
  std::string error;
  if (!agent.open(initial, !no_start, error)) {
    return fail(kExitCommandLine, error);
  }
  struct sigaction action {};
  action.sa_handler = on_signal;
  sigemptyset(&action.sa_mask);
  (void)sigaction(SIGTERM, &action, nullptr);
  (void)sigaction(SIGINT, &action, nullptr);

  exc::hal::CanPort& port = *opened.port;
  const std::int64_t start_ns = clock.now_ns();
  const std::int64_t end_ns =
      duration_s > 0 ? start_ns + static_cast<std::int64_t>(duration_s * 1e9) : INT64_MAX;
  agent.boot(start_ns);
  std::array<exc::hal::CanFrame, 16> out{};
  constexpr std::int64_t kSliceNs = 1'000'000;  // poll at least every millisecond
  while (g_stop == 0) {
    std::int64_t now_ns = clock.now_ns();
    if (now_ns >= end_ns) {
      break;
    }
    exc::hal::CanFrame frame;
    const exc::hal::ReceiveStatus status = port.receive(frame, now_ns + kSliceNs);
    now_ns = clock.now_ns();
    if (status == exc::hal::ReceiveStatus::Down) {
      return fail(kExitBinding, "the binding went down (" + bus + ")");
    }
    if (status == exc::hal::ReceiveStatus::Frame) {
      agent.on_frame(frame, now_ns);
      // Then whatever else is queued (a block transfer's sub-block arrives in bursts).
      for (int more = 0; more < 256 && port.receive(frame, 0) == exc::hal::ReceiveStatus::Frame;
           ++more) {
        agent.on_frame(frame, now_ns);
      }
    }
    const std::size_t n = agent.poll(now_ns, out);
    for (std::size_t i = 0; i < n; ++i) {
      (void)port.send(out[i]);
    }
  }
  log("stopping (flash status " + std::to_string(agent.flash_status()) + ")");
  return kExitOk;
}

}  // namespace

int main(int argc, char** argv) {
  try {
    return run(argc, argv);
  } catch (const std::exception& error) {
    return fail(kExitBinding, std::string("internal error: ") + error.what());
  }
}
