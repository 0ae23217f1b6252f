// The program-download agent (program_agent.hpp) on the in-memory bus: a service tool's SDO
// client drives CiA 302-3 (1F51h clear, 1F50h block download, 1F51h start, 1F57h), a fake
// controller answers 2F00h, and a fake runner "runs" what the slot link points to. Real files in
// a temporary slot folder.
#include <gtest/gtest.h>

#include <cstdio>
#include <filesystem>
#include <fstream>
#include <string>
#include <vector>

#include "exc/canopen/object_dictionary.hpp"
#include "exc/canopen/sdo.hpp"
#include "exc/fw/program_agent.hpp"
#include "exc/hal/clock.hpp"
#include "exc/hal/memory_bus.hpp"

namespace exc::fw::update {
namespace {

namespace fs = std::filesystem;
using exc::canopen::Access;
using exc::canopen::DataType;
using exc::canopen::Entry;
using exc::canopen::Multiplexer;
using exc::canopen::ObjectCode;
using exc::canopen::SdoAbort;
using exc::canopen::SdoClient;
using exc::canopen::SdoClientStatus;
using exc::canopen::SdoTransferMode;
using exc::canopen::program::FlashDetail;
using exc::canopen::program::FlashError;
using exc::hal::CanFrame;

std::vector<std::uint8_t> fake_elf(const std::string& marker) {
  std::vector<std::uint8_t> out{0x7F, 'E', 'L', 'F', 2, 1, 1, 0, 0, 0, 0, 0, 0, 0, 0, 0, 3, 0};
  const std::string target(native_target());
  if (target == "x86_64-linux-gnu") {
    out.insert(out.end(), {62, 0});
  } else if (target == "aarch64-linux-gnu") {
    out.insert(out.end(), {183, 0});
  } else {
    out[4] = 1;
    out.insert(out.end(), {40, 0});
  }
  out.insert(out.end(), marker.begin(), marker.end());
  out.resize(out.size() + 20'000, 0x5A);  // a few sub-blocks of body
  return out;
}

std::string read_all(const fs::path& path) {
  // (read(), not istreambuf_iterator: GCC 12 -O2 reports a null dereference inside it.)
  std::ifstream in(path, std::ios::binary | std::ios::ate);
  std::string text(in ? static_cast<std::size_t>(in.tellg()) : 0, '\0');
  in.seekg(0);
  in.read(text.data(), static_cast<std::streamsize>(text.size()));
  return text;
}

/// The controller's status record 2F00h (sub 1 state, sub 3 parameters writable).
struct ControllerStorage {
  std::uint8_t count = 3;
  std::uint8_t state = 2;
  std::uint32_t faults = 0;
  std::uint8_t writable = 1;
};
inline constexpr std::array<Entry, 4> kControllerTable{{
    exc::canopen::entry(0x2F00, 0, DataType::Unsigned8, Access::Const, "count",
                        offsetof(ControllerStorage, count), 1)
        .defaults(3)
        .in(ObjectCode::Record, "status"),
    exc::canopen::entry(0x2F00, 1, DataType::Unsigned8, Access::ReadOnly, "state",
                        offsetof(ControllerStorage, state), 1)
        .in(ObjectCode::Record, "status"),
    exc::canopen::entry(0x2F00, 2, DataType::Unsigned32, Access::ReadOnly, "faults",
                        offsetof(ControllerStorage, faults), 4)
        .in(ObjectCode::Record, "status"),
    exc::canopen::entry(0x2F00, 3, DataType::Boolean, Access::ReadOnly, "writable",
                        offsetof(ControllerStorage, writable), 1)
        .in(ObjectCode::Record, "status"),
}};

/// Runs nothing; remembers what it was asked to run. A "firmware" whose file holds "healthy"
/// makes the fake controller READY 300 ms after its start; any other stays silent.
struct FakeRunner final : FirmwareRunner {
  bool restart(const std::string& executable, std::string& /*error*/) override {
    started.push_back(read_all(executable));
    running = started.back();
    ++restarts;
    return true;
  }
  void stop() override {
    running.clear();
    ++stops;
  }
  std::vector<std::string> started;
  std::string running;
  int restarts = 0;
  int stops = 0;
};

class AgentRig : public ::testing::Test {
 protected:
  AgentRig()
      : slots_(fs::temp_directory_path() /
               ("exc-agent-test-" + std::to_string(::getpid()) + "-" +
                ::testing::UnitTest::GetInstance()->current_test_info()->name())),
        tool_port_(bus_.add_endpoint(clock_)),
        agent_port_(bus_.add_endpoint(clock_)),
        controller_port_(bus_.add_endpoint(clock_)),
        controller_od_(kControllerTable, exc::canopen::storage_bytes(controller_), 1),
        controller_sdo_(controller_od_, {.node_id = 1}),
        tool_(tool_config()) {
    fs::remove_all(slots_);
    controller_.state = 2;  // READY (the dictionary set its defaults, 0, at construction)
    controller_.writable = 1;
    EXPECT_TRUE(crypto_ready());
    generate_keys(public_key_, secret_key_);
    config_.slots = slots_.string();
    config_.key = public_key_;
    config_.ready_timeout_ns = 2'000'000'000;
  }
  ~AgentRig() override {
    if (HasFailure()) {
      for (const std::string& line : log_) {
        std::printf("  agent: %s\n", line.c_str());
      }
    }
    agent_.reset();
    fs::remove_all(slots_);
    fs::remove(slots_.parent_path() / (slots_.filename().string() + ".installed"));
  }

  static exc::canopen::SdoClientConfig tool_config() {
    exc::canopen::SdoClientConfig c;
    c.server_node = exc::canopen::program::kAgentNode;
    c.timeout_ns = 2'000'000'000;
    return c;
  }

  void open_agent() {
    const fs::path installed = slots_.parent_path() / (slots_.filename().string() + ".installed");
    {
      const auto elf = fake_elf("healthy installed");
      std::ofstream(installed, std::ios::binary)
          .write(reinterpret_cast<const char*>(elf.data()),
                 static_cast<std::streamsize>(elf.size()));
    }
    agent_ = std::make_unique<ProgramAgent>(
        device_, runner_, config_, [this](const std::string& line) { log_.push_back(line); });
    std::string error;
    ASSERT_TRUE(agent_->open(installed.string(), true, error)) << error;
    agent_->boot(clock_.now_ns());
    firmware_since_ns_ = clock_.now_ns();
  }

  /// One millisecond: everyone polls, sends, receives. The fake controller follows the runner.
  void cycle() {
    const std::int64_t now = clock_.now_ns();
    if (runner_.restarts != seen_restarts_) {
      seen_restarts_ = runner_.restarts;
      firmware_since_ns_ = now;
    }
    const bool healthy = runner_.running.find("healthy") != std::string::npos;
    const bool up = healthy && now - firmware_since_ns_ >= 300'000'000;
    std::array<CanFrame, 16> out{};
    std::size_t n = agent_->poll(now, out);
    for (std::size_t i = 0; i < n; ++i) {
      (void)agent_port_.send(out[i]);
    }
    n = tool_.poll(now, out);
    for (std::size_t i = 0; i < n; ++i) {
      (void)tool_port_.send(out[i]);
    }
    if (up || controller_forced_) {
      n = controller_sdo_.poll(now, out);
      for (std::size_t i = 0; i < n; ++i) {
        if (controller_aborts_) {  // a controller without 2F00h: abort 0602 0000h instead
          out[i].data[0] = 0x80;
          exc::canopen::put_u32(&out[i].data[4], 0x06020000);
        }
        (void)controller_port_.send(out[i]);
      }
    }
    CanFrame frame;
    while (agent_port_.receive(frame, now) == exc::hal::ReceiveStatus::Frame) {
      agent_->on_frame(frame, now);
    }
    while (tool_port_.receive(frame, now) == exc::hal::ReceiveStatus::Frame) {
      (void)tool_.on_frame(frame, now);
    }
    while (controller_port_.receive(frame, now) == exc::hal::ReceiveStatus::Frame) {
      if (up || controller_forced_) {
        (void)controller_sdo_.on_frame(frame, now);
      }
    }
    clock_.advance(1'000'000);
  }

  void run(int limit = 100'000) {
    int n = 0;
    while (n++ < limit && tool_.busy()) {
      cycle();
    }
    for (int k = 0; k < 5; ++k) {
      cycle();
    }
  }
  void idle(int ms) {
    for (int i = 0; i < ms; ++i) {
      cycle();
    }
  }

  SdoAbort control(exc::canopen::program::Control command) {
    const std::array<std::uint8_t, 1> value{static_cast<std::uint8_t>(command)};
    EXPECT_TRUE(tool_.download({exc::canopen::program::kProgramControl, 1}, value,
                               SdoTransferMode::Expedited, clock_.now_ns()));
    run();
    return result_abort();
  }
  SdoAbort download(const std::vector<std::uint8_t>& image) {
    EXPECT_TRUE(tool_.download({exc::canopen::program::kProgramData, 1}, image,
                               SdoTransferMode::Block, clock_.now_ns()));
    run();
    return result_abort();
  }
  std::uint32_t read_u32(std::uint16_t index) {
    std::array<std::uint8_t, 4> value{};
    EXPECT_TRUE(tool_.upload({index, 1}, value, SdoTransferMode::Auto, clock_.now_ns()));
    run();
    EXPECT_EQ(tool_.result().status, SdoClientStatus::Done);
    return exc::canopen::get_u32(value.data());
  }
  SdoAbort result_abort() const {
    return tool_.result().status == SdoClientStatus::Done ? SdoAbort::None : tool_.result().abort;
  }
  std::vector<std::uint8_t> image(const std::string& marker, std::uint32_t id,
                                  const SecretKey* key = nullptr) {
    ImageHeader h;
    h.target = std::string(native_target());
    h.version = "v" + std::to_string(id);
    h.software_id = id;
    return sign_image(h, fake_elf(marker), key != nullptr ? *key : secret_key_);
  }
  /// Polls 1F57h until bit 0 (in progress) clears; the final status.
  std::uint32_t wait_flash(int limit_ms = 10'000) {
    std::uint32_t status = 0;
    for (int waited = 0; waited < limit_ms; waited += 100) {
      status = read_u32(exc::canopen::program::kFlashStatus);
      if ((status & exc::canopen::program::kFlashInProgress) == 0) {
        return status;
      }
      idle(100);
    }
    return status;
  }
  std::string link() const { return fs::read_symlink(slots_ / "current").string(); }
  void expect_untouched(const std::string& what) {
    SCOPED_TRACE(what);
    EXPECT_EQ(link(), "a");
    EXPECT_EQ(runner_.restarts, 1);  // the start-up only
    EXPECT_NE(runner_.running.find("healthy installed"), std::string::npos);
    EXPECT_FALSE(fs::exists(slots_ / "b" / "excavator-fw.part"));
    EXPECT_FALSE(fs::exists(slots_ / "b" / "excavator-fw"));
  }

  fs::path slots_;
  exc::hal::SimulatedClock clock_;
  exc::hal::MemoryBus bus_;
  exc::hal::MemoryBus::Endpoint& tool_port_;
  exc::hal::MemoryBus::Endpoint& agent_port_;
  exc::hal::MemoryBus::Endpoint& controller_port_;
  ControllerStorage controller_{};
  exc::canopen::ObjectDictionary controller_od_;
  exc::canopen::SdoServer controller_sdo_;
  bool controller_forced_ = false;  // answers whatever runs
  bool controller_aborts_ = false;  // answers every read with an SDO abort
  SdoClient tool_;
  PublicKey public_key_{};
  SecretKey secret_key_{};
  AgentConfig config_;
  exc::canopen::program::Agent device_;
  FakeRunner runner_;
  std::unique_ptr<ProgramAgent> agent_;
  std::vector<std::string> log_;
  int seen_restarts_ = 0;
  std::int64_t firmware_since_ns_ = 0;
};

using exc::canopen::program::Control;
using exc::canopen::program::flash_detail;
using exc::canopen::program::flash_error;

TEST_F(AgentRig, FlashingANewImageSwitchesSlotsAndRunsIt) {
  open_agent();
  idle(400);  // the installed firmware is READY
  EXPECT_EQ(link(), "a");
  EXPECT_EQ(control(Control::Clear), SdoAbort::None);
  const auto new_image = image("healthy new", 42);
  EXPECT_EQ(download(new_image), SdoAbort::None);
  EXPECT_EQ(read_u32(exc::canopen::program::kFlashStatus), 0U);
  EXPECT_TRUE(fs::exists(slots_ / "b" / "excavator-fw"));
  EXPECT_EQ(link(), "a") << "nothing switches before start";
  EXPECT_EQ(control(Control::Start), SdoAbort::None);
  EXPECT_EQ(wait_flash(), 0U);
  EXPECT_EQ(link(), "b");
  EXPECT_EQ(runner_.restarts, 2);
  EXPECT_NE(runner_.running.find("healthy new"), std::string::npos);
  EXPECT_EQ(read_u32(exc::canopen::program::kSoftwareIdentification), 42U);
  // The slot holds exactly the payload.
  const auto payload = fake_elf("healthy new");
  EXPECT_EQ(read_all(slots_ / "b" / "excavator-fw"), std::string(payload.begin(), payload.end()));
  EXPECT_EQ(fs::status(slots_ / "b" / "excavator-fw").permissions() & fs::perms::owner_exec,
            fs::perms::owner_exec);
}

TEST_F(AgentRig, BadImagesAreRefusedWithNothingChanged) {
  open_agent();
  idle(400);
  struct Case {
    const char* what;
    std::vector<std::uint8_t> bytes;
    FlashError error;
    FlashDetail detail;
  };
  const SecretKey other = [] {
    PublicKey p{};
    SecretKey s{};
    generate_keys(p, s);
    return s;
  }();
  auto corrupted = image("healthy corrupted", 7);
  corrupted[5000] ^= 0x20U;
  ImageHeader foreign;
  foreign.target =
      native_target() == "aarch64-linux-gnu" ? "x86_64-linux-gnu" : "aarch64-linux-gnu";
  foreign.version = "foreign";
  std::vector<std::uint8_t> foreign_elf = fake_elf("healthy foreign");
  foreign_elf[18] = foreign.target == "x86_64-linux-gnu" ? 62 : 183;
  const std::vector<Case> cases{
      {"signed with another key", image("healthy other key", 8, &other),
       FlashError::DataFormatError, FlashDetail::BadSignature},
      {"one byte changed", corrupted, FlashError::DataFormatError, FlashDetail::BadSignature},
      {"for another target", sign_image(foreign, foreign_elf, secret_key_),
       FlashError::DataFormatError, FlashDetail::WrongTarget},
      {"unsigned (the bare executable)", fake_elf("healthy bare"), FlashError::DataFormatUnknown,
       FlashDetail::BadMagic},
  };
  for (const Case& c : cases) {
    ASSERT_EQ(control(Control::Clear), SdoAbort::None) << c.what;
    EXPECT_EQ(download(c.bytes), SdoAbort::CannotStore) << c.what;
    const std::uint32_t status = read_u32(exc::canopen::program::kFlashStatus);
    EXPECT_EQ(flash_error(status), c.error) << c.what;
    EXPECT_EQ(flash_detail(status), c.detail) << c.what;
    // start after a refused download starts nothing new
    EXPECT_EQ(control(Control::Start), SdoAbort::None) << c.what;
    idle(100);
    expect_untouched(c.what);
  }
}

TEST_F(AgentRig, ATornTransferLeavesTheRunningFirmwareAlone) {
  open_agent();
  idle(400);
  ASSERT_EQ(control(Control::Clear), SdoAbort::None);
  const auto new_image = image("healthy torn", 9);
  ASSERT_TRUE(tool_.download({exc::canopen::program::kProgramData, 1}, new_image,
                             SdoTransferMode::Block, clock_.now_ns()));
  idle(200);  // part of it
  EXPECT_TRUE(fs::exists(slots_ / "b" / "excavator-fw.part"));
  tool_.abort(SdoAbort::GeneralError);  // the tool is interrupted
  run();
  EXPECT_EQ(flash_detail(read_u32(exc::canopen::program::kFlashStatus)), FlashDetail::Torn);
  expect_untouched("aborted by the tool");

  // The bus is lost mid-transfer: the agent's server times out.
  ASSERT_TRUE(tool_.download({exc::canopen::program::kProgramData, 1}, new_image,
                             SdoTransferMode::Block, clock_.now_ns()));
  idle(200);
  bus_.set_hook([](CanFrame&, std::size_t sender, std::size_t) {
    return exc::hal::FrameFate{sender == 0, 0};
  });
  idle(3'000);
  bus_.set_hook({});
  EXPECT_EQ(flash_detail(read_u32(exc::canopen::program::kFlashStatus)), FlashDetail::Torn);
  expect_untouched("bus lost");

  // The agent is killed mid-transfer: its restart removes the part file.
  ASSERT_TRUE(tool_.download({exc::canopen::program::kProgramData, 1}, new_image,
                             SdoTransferMode::Block, clock_.now_ns()));
  idle(200);
  ASSERT_TRUE(fs::exists(slots_ / "b" / "excavator-fw.part"));
  fs::copy_file(slots_ / "b" / "excavator-fw.part", slots_ / "stale");
  agent_.reset();  // (a kill would not even clean up: the copy stands for that)
  fs::rename(slots_ / "stale", slots_ / "b" / "excavator-fw.part");
  agent_ = std::make_unique<ProgramAgent>(
      device_, runner_, config_, [this](const std::string& line) { log_.push_back(line); });
  std::string error;
  ASSERT_TRUE(agent_->open("", false, error)) << error;
  EXPECT_FALSE(fs::exists(slots_ / "b" / "excavator-fw.part"));
  EXPECT_EQ(link(), "a");
}

TEST_F(AgentRig, AFirmwareThatNeverGetsReadyIsRolledBack) {
  open_agent();
  idle(400);
  ASSERT_EQ(control(Control::Clear), SdoAbort::None);
  ASSERT_EQ(download(image("broken", 13)), SdoAbort::None);
  ASSERT_EQ(control(Control::Start), SdoAbort::None);
  EXPECT_EQ(link(), "b");
  const std::uint32_t status = wait_flash();
  EXPECT_EQ(flash_error(status), FlashError::NoValidProgram);
  EXPECT_EQ(flash_detail(status), FlashDetail::NotReady);
  EXPECT_EQ(link(), "a");
  EXPECT_EQ(runner_.restarts, 3);  // start-up, the new one, the old one again
  EXPECT_NE(runner_.running.find("healthy installed"), std::string::npos);
  EXPECT_EQ(read_u32(exc::canopen::program::kSoftwareIdentification), 0U);
}

TEST_F(AgentRig, NothingIsStoppedClearedOrStartedWhileTheArmRuns) {
  open_agent();
  idle(400);
  controller_.state = 3;  // RUN
  controller_.writable = 0;
  EXPECT_EQ(control(Control::Clear), SdoAbort::DeviceState);
  EXPECT_EQ(control(Control::Stop), SdoAbort::DeviceState);
  EXPECT_EQ(control(Control::Start), SdoAbort::DeviceState);
  EXPECT_EQ(runner_.stops, 0);
  // Without a clear, a download is refused whatever the state.
  EXPECT_EQ(download(image("healthy", 5)), SdoAbort::DeviceState);
  EXPECT_EQ(flash_error(read_u32(exc::canopen::program::kFlashStatus)), FlashError::NotCleared);
  // Back in READY: clear, download and start go through.
  controller_.state = 2;
  controller_.writable = 1;
  ASSERT_EQ(control(Control::Clear), SdoAbort::None);
  ASSERT_EQ(download(image("healthy later", 6)), SdoAbort::None);
  // The operator enables the arm between the download and the start: refused.
  controller_.state = 3;
  controller_.writable = 0;
  EXPECT_EQ(control(Control::Start), SdoAbort::DeviceState);
  EXPECT_EQ(link(), "a");
  controller_.state = 2;
  controller_.writable = 1;
  EXPECT_EQ(control(Control::Start), SdoAbort::None);
  EXPECT_EQ(wait_flash(), 0U);
  EXPECT_EQ(link(), "b");
}

TEST_F(AgentRig, AControllerThatAnswersWithAnAbortIsNotTakenForAStoppedOne) {
  open_agent();
  idle(400);
  controller_aborts_ = true;  // running, but its state cannot be read
  EXPECT_EQ(control(Control::Clear), SdoAbort::DeviceState);
  EXPECT_EQ(control(Control::Stop), SdoAbort::DeviceState);
  EXPECT_EQ(runner_.stops, 0);
  controller_aborts_ = false;
  EXPECT_EQ(control(Control::Clear), SdoAbort::None);
  ASSERT_EQ(download(image("healthy aborting", 11)), SdoAbort::None);
  // The new firmware starts, then answers every read with an abort: never READY, rolled back.
  controller_forced_ = true;
  EXPECT_EQ(control(Control::Start), SdoAbort::None);
  controller_aborts_ = true;
  const std::uint32_t status = wait_flash();
  EXPECT_EQ(flash_detail(status), FlashDetail::NotReady);
  EXPECT_EQ(link(), "a");
}

TEST_F(AgentRig, StopAndStartOfTheInstalledFirmwareAndUnsupportedCommands) {
  open_agent();
  idle(400);
  EXPECT_EQ(control(Control::Stop), SdoAbort::None);
  EXPECT_EQ(runner_.stops, 1);
  EXPECT_TRUE(runner_.running.empty());
  EXPECT_EQ(control(Control::Start), SdoAbort::None);
  EXPECT_EQ(runner_.restarts, 2);
  EXPECT_EQ(link(), "a");
  EXPECT_EQ(control(Control::Reset), SdoAbort::InvalidValue);
  const std::array<std::uint8_t, 1> nine{9};
  ASSERT_TRUE(tool_.download({exc::canopen::program::kProgramControl, 1}, nine,
                             SdoTransferMode::Expedited, clock_.now_ns()));
  run();
  EXPECT_EQ(result_abort(), SdoAbort::InvalidValue);
  // A controller that does not answer at all (the firmware is not running) does not block.
  runner_.running.clear();
  EXPECT_EQ(control(Control::Clear), SdoAbort::None);
}

}  // namespace
}  // namespace exc::fw::update
