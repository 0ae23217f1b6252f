// How long a program download takes on a real bus (docs/deploy.md, "Flash time"): the tool's
// SdoClient and the agent (the real ProgramAgent, files and signature check included) on a model
// of one CAN wire at a bit rate, where every frame occupies the wire for its exact length (its
// bits, the stuff bits its content needs, CRC, delimiters, end of frame, interframe space) and
// the nodes answer at once. The figures are the bus's limit, what an ECU whose agent keeps up
// achieves; a slower node only adds to them.
//
//   EXC_FLASH_IMAGE=IMAGE build/debug/tests/unit/update/update_unit_tests
//   --gtest_filter=FlashTime.*
// measures IMAGE's payload (an image, e.g. of the packaged aarch64 excavator-fw, or a bare
// executable), signed here for this host's agent; without it a random 2 MiB payload.
#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <deque>
#include <filesystem>
#include <fstream>
#include <random>
#include <string>
#include <vector>

#include "exc/canopen/profiles/program_download.hpp"
#include "exc/canopen/sdo.hpp"
#include "exc/fw/program_agent.hpp"

namespace exc::fw::update {
namespace {

namespace fs = std::filesystem;
using exc::canopen::SdoClient;
using exc::canopen::SdoClientStatus;
using exc::canopen::SdoTransferMode;
using exc::hal::CanFrame;

/// Length on the wire [bits] of a classic base frame: stuffing counted on its real bits (SOF to
/// CRC: after 5 equal bits one of the other value), then CRC delimiter, ACK slot and delimiter,
/// 7 bits end of frame, 3 bits interframe space.
int exact_frame_bits(const CanFrame& frame) {
  std::vector<int> bits;
  const auto put = [&bits](std::uint32_t value, int count) {
    for (int i = count - 1; i >= 0; --i) {
      bits.push_back(static_cast<int>((value >> static_cast<unsigned>(i)) & 1U));
    }
  };
  put(0, 1);  // SOF
  put(frame.id, 11);
  put(0, 1);  // RTR
  put(0, 1);  // IDE
  put(0, 1);  // r0
  put(frame.dlc, 4);
  for (std::size_t i = 0; i < frame.dlc; ++i) {
    put(frame.data[i], 8);
  }
  std::uint32_t crc = 0;  // CRC-15, polynomial 0x4599
  for (int bit : bits) {
    const std::uint32_t next = static_cast<std::uint32_t>(bit) ^ ((crc >> 14U) & 1U);
    crc = (crc << 1U) & 0x7FFFU;
    if (next != 0) {
      crc ^= 0x4599U;
    }
  }
  put(crc, 15);
  int stuffed = 0;
  int run = 0;
  int last = -1;
  for (int bit : bits) {
    if (bit == last) {
      ++run;
    } else {
      run = 1;
      last = bit;
    }
    if (run == 5) {
      ++stuffed;
      last = 1 - bit;  // the stuff bit starts a new run
      run = 1;
    }
  }
  return static_cast<int>(bits.size()) + stuffed + 1 + 2 + 7 + 3;
}

struct NullRunner final : FirmwareRunner {
  bool restart(const std::string& /*executable*/, std::string& /*error*/) override { return true; }
  void stop() override {}
};

struct Measured {
  double seconds = 0.0;
  std::size_t frames = 0;
  std::uint64_t bits = 0;
  bool done = false;
};

/// One download of `image` (signed with the secret half of `key`) to the agent's 1F50h over a
/// wire of `bit_rate` [bit/s].
Measured measure(const std::vector<std::uint8_t>& image, const PublicKey& key, double bit_rate) {
  const fs::path slots =
      fs::temp_directory_path() / ("exc-flash-time-" + std::to_string(::getpid()));
  fs::remove_all(slots);
  EXPECT_TRUE(crypto_ready());
  AgentConfig config;
  config.slots = slots.string();
  config.key = key;
  exc::canopen::program::Agent device;
  NullRunner runner;
  ProgramAgent agent(device, runner, config, [](const std::string&) {});
  {
    std::ofstream(slots.string() + ".fw") << "installed";
    std::string error;
    EXPECT_TRUE(agent.open(slots.string() + ".fw", false, error)) << error;
  }
  exc::canopen::SdoClientConfig client_config;
  client_config.server_node = exc::canopen::program::kAgentNode;
  SdoClient tool(client_config);
  std::int64_t now_ns = 0;
  agent.boot(now_ns);

  // The wire: frames wait in their sender's queue; the lowest identifier wins arbitration.
  std::deque<CanFrame> from_tool;
  std::deque<CanFrame> from_agent;
  std::array<CanFrame, 16> out{};
  const auto poll_all = [&] {
    std::size_t n = agent.poll(now_ns, out);
    from_agent.insert(from_agent.end(), out.begin(), out.begin() + static_cast<long>(n));
    n = tool.poll(now_ns, out);
    from_tool.insert(from_tool.end(), out.begin(), out.begin() + static_cast<long>(n));
  };
  Measured m;
  // Clear first (the agent's verdict waits for its read of the controller, who is absent here:
  // 200 ms of silence; not part of the transfer's time).
  const std::array<std::uint8_t, 1> clear{
      static_cast<std::uint8_t>(exc::canopen::program::Control::Clear)};
  bool downloading = false;
  EXPECT_TRUE(tool.download({exc::canopen::program::kProgramControl, 1}, clear,
                            SdoTransferMode::Expedited, now_ns));
  std::int64_t start_ns = 0;
  for (int guard = 0; guard < 50'000'000; ++guard) {
    poll_all();
    if (!tool.busy()) {
      if (downloading) {
        m.done = tool.result().status == SdoClientStatus::Done;
        break;
      }
      EXPECT_EQ(tool.result().status, SdoClientStatus::Done);
      downloading = true;
      start_ns = now_ns;
      m = {};
      EXPECT_TRUE(tool.download({exc::canopen::program::kProgramData, 1}, image,
                                SdoTransferMode::Block, now_ns));
      continue;
    }
    std::deque<CanFrame>* queue = nullptr;
    if (!from_tool.empty() &&
        (from_agent.empty() || from_tool.front().id < from_agent.front().id)) {
      queue = &from_tool;
    } else if (!from_agent.empty()) {
      queue = &from_agent;
    }
    if (queue == nullptr) {
      now_ns += 10'000;  // the wire is idle: time goes on (the agent's 200 ms read timeout)
      continue;
    }
    const CanFrame frame = queue->front();
    queue->pop_front();
    const int bits = exact_frame_bits(frame);
    now_ns += static_cast<std::int64_t>(static_cast<double>(bits) / bit_rate * 1e9);
    // The transfer's frames (the agent's heartbeats share the wire and its time).
    const bool sdo =
        frame.id == exc::canopen::kSdoRequestBaseId + exc::canopen::program::kAgentNode ||
        frame.id == exc::canopen::kSdoResponseBaseId + exc::canopen::program::kAgentNode;
    if (downloading && sdo) {
      ++m.frames;
      m.bits += static_cast<std::uint64_t>(bits);
    }
    if (queue == &from_tool) {
      agent.on_frame(frame, now_ns);
    } else {
      (void)tool.on_frame(frame, now_ns);
    }
  }
  m.seconds = static_cast<double>(now_ns - start_ns) * 1e-9;
  fs::remove_all(slots);
  fs::remove(slots.string() + ".fw");
  return m;
}

/// The payload to measure: EXC_FLASH_IMAGE's (an image's payload, or an executable), else
/// 2 MiB of random bytes; its ELF header made this host's, so that the agent here accepts it
/// (2 bytes of the header: the bus time changes by a few stuff bits at most).
std::vector<std::uint8_t> payload_to_measure(std::string& what) {
  std::vector<std::uint8_t> payload;
  // NOLINTNEXTLINE(concurrency-mt-unsafe): read once, before the test starts any thread
  if (const char* path = std::getenv("EXC_FLASH_IMAGE"); path != nullptr && *path != '\0') {
    // (read(), not istreambuf_iterator: GCC 12 -O2 reports a null dereference inside it.)
    std::ifstream in(path, std::ios::binary | std::ios::ate);
    what = path;
    payload.resize(in ? static_cast<std::size_t>(in.tellg()) : 0);
    in.seekg(0);
    in.read(reinterpret_cast<char*>(payload.data()), static_cast<std::streamsize>(payload.size()));
    ImageHeader header;
    if (decode_header(payload, header) == ImageError::None &&
        payload.size() == kHeaderBytes + header.payload_size + kSignatureBytes) {
      payload = {payload.begin() + kHeaderBytes, payload.end() - kSignatureBytes};
    }
  } else {
    what = "a random 2 MiB payload";
    payload.resize(2U << 20U);
    std::mt19937 random(7);
    for (auto& byte : payload) {
      byte = static_cast<std::uint8_t>(random());
    }
  }
  if (payload.size() < 20) {
    return {};
  }
  const std::array<std::uint8_t, 4> magic{0x7F, 'E', 'L', 'F'};
  std::copy(magic.begin(), magic.end(), payload.begin());
  const std::string native(native_target());
  payload[4] = native == "arm-linux-gnueabihf" ? 1 : 2;
  payload[5] = 1;
  payload[16] = 3;
  payload[17] = 0;
  payload[18] = native == "x86_64-linux-gnu" ? 62 : native == "aarch64-linux-gnu" ? 183 : 40;
  payload[19] = 0;
  return payload;
}

TEST(FlashTime, BlockTransferAtOneMegabitAnd250Kilobit) {
  std::string what;
  const std::vector<std::uint8_t> payload = payload_to_measure(what);
  ASSERT_FALSE(payload.empty()) << what;
  ASSERT_TRUE(crypto_ready());
  PublicKey key{};
  SecretKey secret{};
  generate_keys(key, secret);
  ImageHeader header;
  header.target = std::string(native_target());
  header.version = "flash-time";
  const std::vector<std::uint8_t> image = sign_image(header, payload, secret);
  const Measured fast = measure(image, key, 1e6);
  const Measured slow = measure(image, key, 250e3);
  ASSERT_TRUE(fast.done);
  ASSERT_TRUE(slow.done);
  std::printf("flash time of %s (%zu bytes), block transfer, 127 segments per sub-block:\n",
              what.c_str(), image.size());
  for (const auto& [rate, m] : {std::pair{"1 Mbit/s", fast}, std::pair{"250 kbit/s", slow}}) {
    std::printf("  %-10s %8.2f s  %6.1f kB/s  %zu SDO frames, %.1f bits each on average\n", rate,
                m.seconds, static_cast<double>(image.size()) / m.seconds / 1000.0, m.frames,
                static_cast<double>(m.bits) / static_cast<double>(m.frames));
  }
  // Bounds from the protocol: every 7 bytes take one 8-byte frame (111..135 bits with stuffing),
  // one acknowledgement per 127 segments, a handful of frames to begin and end.
  const double segments = std::ceil(static_cast<double>(image.size()) / 7.0);
  EXPECT_GE(static_cast<double>(fast.frames), segments + segments / 127.0);
  EXPECT_LE(static_cast<double>(fast.frames), segments + segments / 127.0 + 8.0);
  EXPECT_GE(fast.seconds, segments * 111e-6);
  EXPECT_LE(fast.seconds, (segments + segments / 127.0 + 8.0) * 135e-6);
  EXPECT_NEAR(slow.seconds / fast.seconds, 4.0, 0.01);
  EXPECT_EQ(slow.frames, fast.frames);
}

}  // namespace
}  // namespace exc::fw::update
