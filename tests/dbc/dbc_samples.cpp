// Test helper for the DBC cross-check (check_dbc.js): encodes sample frames of every message with
// the C++ codecs, decodes them again, and prints each frame with its physical values under the
// DBC's signal names as JSON on stdout.
#include <array>
#include <cinttypes>
#include <cstdio>
#include <random>
#include <string>
#include <utility>
#include <vector>

#include "exc/hal/codec.hpp"

namespace {

using exc::hal::CanFrame;
using exc::hal::Joint;

constexpr std::array<const char*, 3> kJointTags{"BOOM", "STICK", "BUCKET"};

struct Sample {
  CanFrame frame;
  std::vector<std::pair<std::string, double>> signals;
};

std::vector<Sample> g_samples;

const char* node_tag(std::uint8_t node) {
  switch (node) {
    case 0x01:
      return "CTRL";
    case 0x11:
      return "ENC_BOOM";
    case 0x12:
      return "ENC_STICK";
    case 0x13:
      return "ENC_BUCKET";
    case 0x21:
      return "VLV_BOOM";
    case 0x22:
      return "VLV_STICK";
    case 0x23:
      return "VLV_BUCKET";
    default:
      return "UNKNOWN";
  }
}

/// Encode, decode with the C++ codec, and record the decoded physical values.
template <typename Message, typename Decode, typename Signals>
void add(const Message& message, Decode decode, Signals signals) {
  const auto encoded = exc::hal::encode(message);
  if (!encoded.ok()) {
    std::fprintf(stderr, "dbc_samples: encode refused a sample (%s)\n",
                 std::string(exc::hal::to_string(encoded.reason)).c_str());
    std::exit(2);
  }
  const auto decoded = decode(encoded.value);
  if (!decoded.ok()) {
    std::fprintf(stderr, "dbc_samples: decode refused a sample (%s)\n",
                 std::string(exc::hal::to_string(decoded.reason)).c_str());
    std::exit(2);
  }
  Sample sample{encoded.value, {}};
  signals(decoded.value, sample.signals);
  g_samples.push_back(std::move(sample));
}

}  // namespace

int main() {
  using namespace exc::hal;
  std::mt19937 rng(20261212);
  auto uniform_int = [&](int lo, int hi) {
    return std::uniform_int_distribution<int>(lo, hi)(rng);
  };

  for (auto command : {NmtCommand::Start, NmtCommand::Stop, NmtCommand::EnterPreOperational,
                       NmtCommand::ResetNode, NmtCommand::ResetCommunication}) {
    for (std::uint8_t node : {std::uint8_t{0}, std::uint8_t{0x21}, std::uint8_t{0x7F}}) {
      add(NmtMessage{command, node}, decode_nmt, [](const NmtMessage& m, auto& out) {
        out.emplace_back("NMT_Command", static_cast<double>(m.command));
        out.emplace_back("NMT_Node", m.node);
      });
    }
  }
  for (int counter : {1, 2, 119, 239, 240}) {
    add(SyncMessage{static_cast<std::uint8_t>(counter)}, decode_sync,
        [](const SyncMessage& m, auto& out) { out.emplace_back("SYNC_Counter", m.counter); });
  }
  for (std::size_t j = 0; j < kJointCount; ++j) {
    const std::string enc = std::string("ENC_") + kJointTags[j] + "_";
    const std::string vlv = std::string("VLV_") + kJointTags[j] + "_";
    std::vector<std::int32_t> counts{kEncoderCountsMin, kEncoderCountsMax, -1, 0, 1};
    for (int i = 0; i < 20; ++i) {
      counts.push_back(uniform_int(kEncoderCountsMin, kEncoderCountsMax));
    }
    for (std::size_t i = 0; i < counts.size(); ++i) {
      const auto status = static_cast<std::uint8_t>(i % 8);
      const auto counter = static_cast<std::uint8_t>(uniform_int(1, 240));
      add(EncoderPosition{static_cast<Joint>(j), counts[i], status, counter},
          decode_encoder_position, [&](const EncoderPosition& m, auto& out) {
            out.emplace_back(enc + "PositionCounts", m.position_counts);
            out.emplace_back(enc + "StatusValid", (m.status & kEncoderStatusValid) ? 1 : 0);
            out.emplace_back(enc + "StatusWarning", (m.status & kEncoderStatusWarning) ? 1 : 0);
            out.emplace_back(enc + "StatusError", (m.status & kEncoderStatusError) ? 1 : 0);
            out.emplace_back(enc + "SyncCounter", m.sync_counter);
          });
    }
    const double limit = kTorqueLimits_Nm[j];
    std::vector<double> torques{-limit, limit, 0.0, kTorqueScale_Nm_per_lsb[j], -1234.5};
    for (int i = 0; i < 20; ++i) {
      torques.push_back(std::uniform_real_distribution<double>(-limit, limit)(rng));
    }
    for (std::size_t i = 0; i < torques.size(); ++i) {
      const auto mode = static_cast<ValveMode>(i % 3);
      const auto counter = static_cast<std::uint8_t>(uniform_int(1, 240));
      add(ValveDemand{static_cast<Joint>(j), torques[i], mode, counter}, decode_valve_demand,
          [&](const ValveDemand& m, auto& out) {
            out.emplace_back(vlv + "Torque", m.torque_Nm);
            out.emplace_back(vlv + "Mode", static_cast<double>(m.mode));
            out.emplace_back(vlv + "SyncCounter", m.sync_counter);
          });
    }
    for (int i = 0; i < 12; ++i) {
      const ValveStatus status{static_cast<Joint>(j), static_cast<ValveMode>(i % 3), (i & 4) != 0,
                               (i & 8) != 0, static_cast<std::uint8_t>(uniform_int(0, 240))};
      add(status, decode_valve_status, [&](const ValveStatus& m, auto& out) {
        out.emplace_back(vlv + "ActualMode", static_cast<double>(m.mode));
        out.emplace_back(vlv + "CommandTimeout", m.command_timeout ? 1 : 0);
        out.emplace_back(vlv + "Fault", m.fault ? 1 : 0);
        out.emplace_back(vlv + "LastDemandCounter", m.last_demand_counter);
      });
    }
  }
  std::vector<std::uint8_t> nodes{kControllerNode};
  nodes.insert(nodes.end(), kEncoderNodes.begin(), kEncoderNodes.end());
  nodes.insert(nodes.end(), kValveNodes.begin(), kValveNodes.end());
  for (std::uint8_t node : nodes) {
    const std::string tag = node_tag(node);
    for (auto state :
         {NmtState::BootUp, NmtState::Stopped, NmtState::Operational, NmtState::PreOperational}) {
      add(Heartbeat{node, state}, decode_heartbeat, [&](const Heartbeat& m, auto& out) {
        out.emplace_back("HB_" + tag + "_State", static_cast<double>(m.state));
      });
    }
    for (std::uint16_t code :
         {kEmcyNoError, kEmcyRpdoTimeout, kEmcySensor, std::uint16_t{0xFFFF}}) {
      Emergency emergency{node, code, static_cast<std::uint8_t>(uniform_int(0, 255)), {}};
      for (auto& byte : emergency.manufacturer) {
        byte = static_cast<std::uint8_t>(uniform_int(0, 255));
      }
      add(emergency, decode_emergency, [&](const Emergency& m, auto& out) {
        const std::string prefix = "EMCY_" + tag + "_";
        out.emplace_back(prefix + "ErrorCode", m.error_code);
        out.emplace_back(prefix + "ErrorRegister", m.error_register);
        for (std::size_t i = 0; i < m.manufacturer.size(); ++i) {
          out.emplace_back(prefix + "Manufacturer" + std::to_string(i), m.manufacturer[i]);
        }
      });
    }
  }

  std::printf("[\n");
  for (std::size_t s = 0; s < g_samples.size(); ++s) {
    const Sample& sample = g_samples[s];
    std::printf("  {\"id\": %" PRIu32 ", \"dlc\": %u, \"data\": [", sample.frame.id,
                static_cast<unsigned>(sample.frame.dlc));
    for (std::size_t i = 0; i < sample.frame.dlc; ++i) {
      std::printf("%s%u", i == 0 ? "" : ", ", static_cast<unsigned>(sample.frame.data[i]));
    }
    std::printf("], \"signals\": {");
    for (std::size_t i = 0; i < sample.signals.size(); ++i) {
      std::printf("%s\"%s\": %.17g", i == 0 ? "" : ", ", sample.signals[i].first.c_str(),
                  sample.signals[i].second);
    }
    std::printf("}}%s\n", s + 1 == g_samples.size() ? "" : ",");
  }
  std::printf("]\n");
  return 0;
}
