// excavator-canopen: CANopen service of any node over any binding (exc::hal::open_can_port): SDO
// reads and writes (expedited, segmented, block), NMT commands with the heartbeat's answer, and a
// node's identity. On the project's own CANopen layer (exc::canopen::SdoClient, NMT codecs),
// through exc::tools::ServiceClient; values through exc/tools/canopen_value.hpp. A host tool: it
// blocks, allocates and prints. docs/hil.md, "CANopen service: excavator-canopen".
#include <unistd.h>

#include <CLI/CLI.hpp>
#include <array>
#include <atomic>
#include <csignal>
#include <cstdio>
#include <cstring>
#include <exception>
#include <fstream>
#include <memory>
#include <optional>
#include <sstream>
#include <string>
#include <string_view>
#include <vector>

#include "exc/canopen/communication.hpp"
#include "exc/canopen/profiles/program_download.hpp"
#include "exc/canopen/sdo_abort.hpp"
#include "exc/canopen/types.hpp"
#include "exc/fw/config.hpp"
#include "exc/fw/parameters.hpp"
#include "exc/fw/update_image.hpp"
#include "exc/hal/can_port_factory.hpp"
#include "exc/hal/clock.hpp"
#include "exc/tools/canopen_value.hpp"
#include "exc/tools/frame_decoder.hpp"
#include "exc/tools/service_client.hpp"

namespace {

using exc::canopen::Multiplexer;
using exc::canopen::SdoAbort;
using exc::canopen::SdoTransferMode;
using exc::tools::ServiceStatus;
using exc::tools::TransferReport;
using exc::tools::ValueType;

// Exit statuses (also in --help).
constexpr int kExitOk = 0;
constexpr int kExitNode = 1;           ///< refused (SDO abort), no answer, or an answer not trusted
constexpr int kExitCommandLine = 2;    ///< bad command line: nothing was sent
constexpr int kExitBinding = 3;        ///< the binding could not be opened (or failed)
constexpr int kExitInterrupted = 130;  ///< SIGINT (Ctrl-C): the transfer was aborted

constexpr const char* kFooter = R"(Subcommands (each ends with one result line):
  sdo read NODE INDEX SUB [--type T] [--mode auto|block]
  sdo write NODE INDEX SUB --type T [--mode auto|expedited|segmented|block] VALUE
  nmt start|stop|preop|reset|reset-comm NODE [--wait-heartbeat]     (NODE 0 = all nodes)
  info NODE          1000h, 1008h, 1009h, 100Ah, 1018h sub 1..4 ("absent" where the node has none)
  params dump [--node N]                 the controller's configuration objects (3000h..) as TOML
  params load FILE [--store] [--node N]  make them FILE's (as excavator-fw reads it), then 1010h
  flash IMAGE [--node N] [--no-start] [--ready-timeout-s S]   program download (CiA 302-3) to
                     excavator-agent (node 7Dh): clear, 1F50h block download, start, wait for
                     the new firmware's READY (1F57h); exit 1 when refused or rolled back
NODE 1..127 (decimal or 0x11); INDEX hexadecimal (0x1018 or 1018h); SUB 0..255 (decimal, 0x0A,
0Ah). Types (CiA 301, little-endian): u8 u16 u32 u64 i8 i16 i32 i64 r32 (REAL32) r64 (REAL64)
bool str (VISIBLE_STRING) hex (the bytes as they are: "01 02 0a").
One SDO channel per server (CiA 301): while excavator-fw runs, its SDO clients talk to the six
devices, and a tool talking to a device at the same time collides with them; the controller
(node 1) is safe. An SDO frame this tool did not ask for ends the command with exit status 1.
Exit status: 0 ok, 1 the node refused (SDO abort: code, name, text), did not answer within
--timeout-ms or answered with an SDO frame this tool did not ask for, 2 bad command line (nothing
sent), 3 the binding could not be opened or failed, 130 interrupted (Ctrl-C: the transfer was
aborted).)";

std::atomic<bool> g_interrupt{false};
extern "C" void on_interrupt(int /*number*/) {
  g_interrupt.store(true, std::memory_order_relaxed);
}

int fail(int status, const std::string& message) {
  (void)std::fprintf(stderr, "excavator-canopen: %s\n", message.c_str());
  return status;
}

std::string hex32(std::uint32_t value) {
  char text[16];
  (void)std::snprintf(text, sizeof text, "0x%08X", value);
  return text;
}

std::string node_text(std::uint8_t node) {
  char text[24];
  (void)std::snprintf(text, sizeof text, "node 0x%02X", node);
  return text;
}

std::string object_text(std::uint8_t node, Multiplexer object) {
  char text[48];
  (void)std::snprintf(text, sizeof text, "node 0x%02X %04Xh sub %u", node, object.index,
                      object.subindex);
  return text;
}

/// "SDO abort 0x06010002 read_only: Attempt to write a read only object".
std::string abort_text(SdoAbort code) {
  const auto raw = static_cast<std::uint32_t>(code);
  for (const exc::canopen::SdoAbortInfo& entry : exc::canopen::kSdoAbortCodes) {
    if (entry.code == code) {
      return "SDO abort " + hex32(raw) + " " + std::string(entry.name) + ": " +
             std::string(entry.text);
    }
  }
  return "SDO abort " + hex32(raw) + " (not a code of CiA 301)";
}

std::string frame_text(const exc::hal::CanFrame& frame) {
  char text[16];
  (void)std::snprintf(text, sizeof text, "%03X#", frame.id);
  std::string out = text;
  for (std::size_t i = 0; i < frame.dlc && i < frame.data.size(); ++i) {
    (void)std::snprintf(text, sizeof text, "%02X", frame.data[i]);
    out += text;
  }
  const bool request = frame.id >= exc::canopen::kSdoRequestBaseId;
  return out + " (" + exc::tools::sdo_text(frame, request) + ")";
}

/// The message and exit status of a transfer that did not complete.
int report_failure(const TransferReport& report, const std::string& what, int timeout_ms) {
  switch (report.status) {
    case ServiceStatus::Done:
      return kExitOk;
    case ServiceStatus::ServerAbort:
      return fail(kExitNode, what + ": " + abort_text(report.abort) + " (from the node)");
    case ServiceStatus::ClientAbort:
      if (report.abort == SdoAbort::None) {
        return fail(kExitNode, what + ": " + report.detail);
      }
      return fail(kExitNode, what + ": the node's answer broke the SDO protocol; this tool sent " +
                                 abort_text(report.abort));
    case ServiceStatus::Timeout:
      return fail(kExitNode, what + ": no answer within " + std::to_string(timeout_ms) +
                                 " ms; sent the node " + abort_text(SdoAbort::Timeout));
    case ServiceStatus::Unexpected:
      return fail(kExitNode,
                  what + ": unexpected SDO frame " +
                      (report.unexpected_frame ? frame_text(*report.unexpected_frame) : "") + ": " +
                      report.detail +
                      "; nothing of this transfer is trusted (one SDO channel per server: "
                      "docs/hil.md, \"CANopen service\")");
    case ServiceStatus::Interrupted:
      return fail(kExitInterrupted,
                  what + ": interrupted; sent the node " + abort_text(SdoAbort::GeneralError));
    case ServiceStatus::BusError:
      return fail(kExitBinding, what + ": " + report.detail);
  }
  return kExitNode;
}

/// A progress line on stderr, when it is a terminal, for block transfers; at most every 100 ms.
class Progress {
 public:
  Progress(const exc::hal::Clock& clock, bool block, const char* verb)
      : clock_(clock), enabled_(block && isatty(STDERR_FILENO) == 1), verb_(verb) {}
  Progress(const Progress&) = delete;
  Progress& operator=(const Progress&) = delete;
  ~Progress() {
    if (shown_) {
      (void)std::fputs("\r\x1b[K", stderr);  // clear the line
    }
  }
  exc::tools::ProgressCallback callback() {
    if (!enabled_) {
      return {};
    }
    start_ns_ = clock_.now_ns();
    return [this](std::size_t done, std::size_t total) {
      const std::int64_t now_ns = clock_.now_ns();
      if (now_ns - start_ns_ < 100'000'000 || now_ns - shown_ns_ < 100'000'000) {
        return;
      }
      shown_ns_ = now_ns;
      shown_ = true;
      (void)std::fprintf(stderr, "\r%s: %zu of %zu bytes (%.0f %%)", verb_, done, total,
                         100.0 * static_cast<double>(done) / static_cast<double>(total));
      (void)std::fflush(stderr);
    };
  }

 private:
  const exc::hal::Clock& clock_;
  bool enabled_;
  const char* verb_;
  bool shown_ = false;
  std::int64_t start_ns_ = 0;
  std::int64_t shown_ns_ = 0;
};

struct SdoArguments {
  std::string node;
  std::string index;
  std::string subindex;
  std::string type;
  std::string mode = "auto";
  std::string value;
};

struct Target {
  std::uint8_t node = 0;
  Multiplexer object{};
};

/// NODE, INDEX, SUB checked; nothing on error (the message is printed).
std::optional<Target> parse_target(const SdoArguments& arguments) {
  const auto node = exc::tools::parse_node(arguments.node, false);
  if (!node.value) {
    (void)fail(kExitCommandLine, "NODE: " + node.error);
    return std::nullopt;
  }
  const auto index = exc::tools::parse_index(arguments.index);
  if (!index.value) {
    (void)fail(kExitCommandLine, "INDEX: " + index.error);
    return std::nullopt;
  }
  const auto subindex = exc::tools::parse_subindex(arguments.subindex);
  if (!subindex.value) {
    (void)fail(kExitCommandLine, "SUB: " + subindex.error);
    return std::nullopt;
  }
  return Target{*node.value, {*index.value, *subindex.value}};
}

/// --type checked; nothing on error (the message is printed).
std::optional<ValueType> parse_type(const std::string& text) {
  const std::optional<ValueType> type = exc::tools::parse_value_type(text);
  if (!type) {
    (void)fail(kExitCommandLine,
               "--type: '" + text + "' is not a type (" + exc::tools::value_type_names() + ")");
  }
  return type;
}

std::optional<SdoTransferMode> parse_mode(std::string_view text) {
  if (text == "auto") {
    return SdoTransferMode::Auto;
  }
  if (text == "expedited") {
    return SdoTransferMode::Expedited;
  }
  if (text == "segmented") {
    return SdoTransferMode::Segmented;
  }
  if (text == "block") {
    return SdoTransferMode::Block;
  }
  return std::nullopt;
}

std::string bytes_text(std::size_t size) {
  return std::to_string(size) + (size == 1 ? " byte" : " bytes");
}

struct Common {
  std::string bus;
  int timeout_ms = 1000;
};

/// Open the binding of --bus and run `use` with a service client on it: what `use` returns, or
/// the exit status of the binding's failure (the message is printed).
template <typename Use>
int with_client(const Common& common, Use use) {
  exc::hal::MonotonicClock clock;
  exc::hal::CanPortOpenResult opened = exc::hal::open_can_port(common.bus, clock);
  if (!opened.port) {
    return fail(opened.malformed ? kExitCommandLine : kExitBinding, "--bus: " + opened.error);
  }
  exc::tools::ServiceClientConfig config;
  config.timeout_ns = static_cast<std::int64_t>(common.timeout_ms) * 1'000'000;
  exc::tools::ServiceClient client(*opened.port, clock, g_interrupt, config);
  return use(client, clock);
}

int sdo_read(const Common& common, const SdoArguments& arguments) {
  const std::optional<Target> target = parse_target(arguments);
  if (!target) {
    return kExitCommandLine;
  }
  const std::optional<ValueType> type =
      arguments.type.empty() ? ValueType::Hex : parse_type(arguments.type);
  if (!type) {
    return kExitCommandLine;
  }
  const std::optional<SdoTransferMode> mode = parse_mode(arguments.mode);
  if (!mode || *mode == SdoTransferMode::Expedited || *mode == SdoTransferMode::Segmented) {
    return fail(kExitCommandLine,
                "--mode: '" + arguments.mode +
                    "' is not a mode of a read (auto: a normal upload, the node chooses "
                    "expedited or segmented; block: a block upload)");
  }
  return with_client(common, [&](exc::tools::ServiceClient& client, exc::hal::Clock& clock) {
    const std::string what = object_text(target->node, target->object);
    TransferReport report;
    {
      Progress progress(clock, *mode == SdoTransferMode::Block, "block upload");
      report = client.upload(target->node, target->object, *mode, progress.callback());
    }
    if (report.status != ServiceStatus::Done) {
      return report_failure(report, what, common.timeout_ms);
    }
    const exc::tools::DecodedValue value = exc::tools::decode_value(*type, report.value);
    if (!value.ok()) {
      return fail(kExitNode, what + ": read " + bytes_text(report.value.size()) + " (" +
                                 exc::tools::hex_bytes(report.value) + ") by " + report.protocol +
                                 " upload, but " + value.error);
    }
    (void)std::printf("%s = %s (%s, %s, %s)\n", what.c_str(), value.text.c_str(),
                      std::string(exc::tools::info(*type).name).c_str(),
                      bytes_text(report.value.size()).c_str(), report.protocol.c_str());
    return kExitOk;
  });
}

int sdo_write(const Common& common, const SdoArguments& arguments) {
  const std::optional<Target> target = parse_target(arguments);
  if (!target) {
    return kExitCommandLine;
  }
  const std::optional<ValueType> type = parse_type(arguments.type);
  if (!type) {
    return kExitCommandLine;
  }
  const exc::tools::EncodedValue value = exc::tools::encode_value(*type, arguments.value);
  if (!value.ok()) {
    return fail(kExitCommandLine, "VALUE: " + value.error);
  }
  const std::optional<SdoTransferMode> mode = parse_mode(arguments.mode);
  if (!mode) {
    return fail(kExitCommandLine, "--mode: '" + arguments.mode +
                                      "' is not a mode (auto, expedited, segmented, block)");
  }
  if (*mode == SdoTransferMode::Expedited && (value.bytes.empty() || value.bytes.size() > 4)) {
    return fail(kExitCommandLine, "--mode expedited: the value has " +
                                      bytes_text(value.bytes.size()) +
                                      "; an expedited download carries 1..4 (use auto)");
  }
  return with_client(common, [&](exc::tools::ServiceClient& client, exc::hal::Clock& clock) {
    const std::string what = object_text(target->node, target->object);
    TransferReport report;
    {
      Progress progress(clock, *mode == SdoTransferMode::Block, "block download");
      report =
          client.download(target->node, target->object, value.bytes, *mode, progress.callback());
    }
    if (report.status != ServiceStatus::Done) {
      return report_failure(report, what, common.timeout_ms);
    }
    const exc::tools::DecodedValue written = exc::tools::decode_value(*type, value.bytes);
    (void)std::printf("%s written: %s (%s, %s, %s)\n", what.c_str(), written.text.c_str(),
                      std::string(exc::tools::info(*type).name).c_str(),
                      bytes_text(value.bytes.size()).c_str(), report.protocol.c_str());
    return kExitOk;
  });
}

struct NmtArguments {
  exc::canopen::NmtCommand command = exc::canopen::NmtCommand::Start;
  std::string name;
  std::string node;
  bool wait_heartbeat = false;
};

int nmt(const Common& common, const NmtArguments& arguments) {
  const auto node = exc::tools::parse_node(arguments.node, true);
  if (!node.value) {
    return fail(kExitCommandLine, "NODE: " + node.error);
  }
  using exc::canopen::NmtCommand;
  std::optional<std::uint8_t> wait_state;
  if (arguments.wait_heartbeat) {
    switch (arguments.command) {
      case NmtCommand::Start:
        wait_state = 0x05;
        break;
      case NmtCommand::Stop:
        wait_state = 0x04;
        break;
      case NmtCommand::EnterPreOperational:
        wait_state = 0x7F;
        break;
      case NmtCommand::ResetNode:
      case NmtCommand::ResetCommunication:
        wait_state = 0x00;  // the boot-up message
        break;
    }
  }
  return with_client(common, [&](exc::tools::ServiceClient& client, exc::hal::Clock& /*clock*/) {
    const std::string target = *node.value == 0 ? "all nodes" : node_text(*node.value);
    const exc::tools::NmtReport report = client.nmt(arguments.command, *node.value, wait_state);
    const std::string sent = "NMT " + arguments.name + " sent to " + target;
    std::string heard;
    for (const exc::tools::HeartbeatSeen& seen : report.heartbeats) {
      heard += (heard.empty() ? "" : ", ") + node_text(seen.node) + " " +
               exc::tools::nmt_state_name(seen.state);
    }
    switch (report.status) {
      case ServiceStatus::Done:
        if (!wait_state) {
          (void)std::printf("%s\n", sent.c_str());
        } else if (*node.value == 0) {
          (void)std::printf("%s; heartbeats: %s\n", sent.c_str(), heard.c_str());
        } else {
          (void)std::printf("%s; its heartbeat reports %s\n", sent.c_str(),
                            exc::tools::nmt_state_name(report.heartbeats.front().state).c_str());
        }
        return kExitOk;
      case ServiceStatus::Timeout:
        return fail(kExitNode, sent + "; within " + std::to_string(common.timeout_ms) + " ms " +
                                   (heard.empty() ? std::string("no heartbeat")
                                                  : "the heartbeats report " + heard) +
                                   ", not " + exc::tools::nmt_state_name(*wait_state));
      case ServiceStatus::Interrupted:
        return fail(kExitInterrupted, sent + "; interrupted while waiting for the heartbeat");
      case ServiceStatus::BusError:
        return fail(kExitBinding, "NMT " + arguments.name + ": " + report.detail);
      case ServiceStatus::ServerAbort:
      case ServiceStatus::ClientAbort:
      case ServiceStatus::Unexpected:
        break;
    }
    return kExitNode;
  });
}

struct InfoObject {
  Multiplexer object{};
  const char* name = "";
  ValueType type = ValueType::Hex;
  bool mandatory = false;  ///< CiA 301: every node has it
};
constexpr std::array<InfoObject, 8> kInfoObjects{{
    {{0x1000, 0}, "device type", ValueType::U32, true},
    {{0x1008, 0}, "device name", ValueType::Str, false},
    {{0x1009, 0}, "hardware version", ValueType::Str, false},
    {{0x100A, 0}, "software version", ValueType::Str, false},
    {{0x1018, 1}, "vendor-ID", ValueType::U32, true},
    {{0x1018, 2}, "product code", ValueType::U32, false},
    {{0x1018, 3}, "revision number", ValueType::U32, false},
    {{0x1018, 4}, "serial number", ValueType::U32, false},
}};

int info(const Common& common, const std::string& node_argument) {
  const auto node = exc::tools::parse_node(node_argument, false);
  if (!node.value) {
    return fail(kExitCommandLine, "NODE: " + node.error);
  }
  return with_client(common, [&](exc::tools::ServiceClient& client, exc::hal::Clock& /*clock*/) {
    (void)std::printf("%s\n", node_text(*node.value).c_str());
    std::size_t read = 0;
    std::vector<std::string> absent;
    std::vector<std::string> problems;
    for (const InfoObject& entry : kInfoObjects) {
      char label[40];
      (void)std::snprintf(label, sizeof label, "%04Xh sub %u", entry.object.index,
                          entry.object.subindex);
      const TransferReport report = client.upload(*node.value, entry.object, SdoTransferMode::Auto);
      std::string shown;
      if (report.status == ServiceStatus::Done) {
        const exc::tools::DecodedValue value = exc::tools::decode_value(entry.type, report.value);
        if (!value.ok()) {
          shown = exc::tools::hex_bytes(report.value) + "  (not " +
                  std::string(exc::tools::info(entry.type).cia_name) + ": " + value.error + ")";
          problems.push_back(std::string(label) + " " + value.error);
        } else if (entry.type == ValueType::U32) {
          const std::uint32_t raw = exc::canopen::get_u32(report.value.data());
          shown = hex32(raw);
          if (entry.object.index == 0x1000 && raw == 0) {
            shown += " (no standard device profile)";
          } else if (entry.object.index == 0x1000) {
            char text[96];
            (void)std::snprintf(text, sizeof text,
                                " (device profile %u, additional information 0x%04X)",
                                raw & 0xFFFFU, raw >> 16U);
            shown += text;
          }
        } else {
          shown = value.text;
        }
        ++read;
      } else if (report.status == ServiceStatus::ServerAbort &&
                 (report.abort == SdoAbort::NoObject || report.abort == SdoAbort::NoSubindex)) {
        shown = "absent (" + abort_text(report.abort) + ")";
        absent.emplace_back(label);
        if (entry.mandatory) {
          problems.push_back(std::string(label) + " is absent, and CiA 301 makes it mandatory");
        }
      } else if (report.status == ServiceStatus::ServerAbort) {
        shown = abort_text(report.abort);
        problems.push_back(std::string(label) + ": " + abort_text(report.abort));
      } else {
        (void)std::fflush(stdout);
        return report_failure(report, object_text(*node.value, entry.object), common.timeout_ms);
      }
      (void)std::printf("  %-12s %-17s %s\n", label, entry.name, shown.c_str());
    }
    std::string summary = node_text(*node.value) + ": " + std::to_string(read) + " objects read";
    if (!absent.empty()) {
      summary += ", " + std::to_string(absent.size()) + " absent (";
      for (std::size_t i = 0; i < absent.size(); ++i) {
        summary += (i == 0 ? "" : ", ") + absent[i];
      }
      summary += ")";
    }
    if (!problems.empty()) {
      (void)std::fflush(stdout);
      for (std::size_t i = 0; i < problems.size(); ++i) {
        summary += (i == 0 ? "; " : ", ") + problems[i];
      }
      return fail(kExitNode, summary);
    }
    (void)std::printf("%s\n", summary.c_str());
    return kExitOk;
  });
}

// ---- params: excavator-fw's configuration objects (docs/deploy.md, "Parameters over the bus")

/// Value `element` of `object`'s key in `record`, as a number (for the result lines).
double value_number(const exc::fw::ParameterObject& object, const exc::fw::FirmwareConfig& record,
                    std::size_t element) {
  return exc::fw::parameter_number(object, exc::fw::parameter_bytes(object, record, element))
      .value_or(exc::fw::ParameterNumber{})
      .real;
}

/// Read every configuration object of `node` into a record (the firmware's defaults where a key
/// is not a parameter). Done, or the failing transfer's exit status (printed).
int read_parameters(exc::tools::ServiceClient& client, std::uint8_t node,
                    const exc::fw::ParameterDictionary& objects, exc::fw::FirmwareConfig& record,
                    int timeout_ms) {
  for (const exc::fw::ParameterObject& object : objects.objects()) {
    for (std::size_t element = 0; element < object.values; ++element) {
      const Multiplexer mux{object.index,
                            static_cast<std::uint8_t>(object.array ? element + 1 : 0)};
      const TransferReport report = client.upload(node, mux, SdoTransferMode::Auto);
      const std::string what =
          object_text(node, mux) + " (" + exc::params::value_name(object.field->key, element) + ")";
      if (report.status != ServiceStatus::Done) {
        return report_failure(report, what, timeout_ms);
      }
      if (!exc::fw::set_parameter(object, record, element, report.value)) {
        return fail(kExitNode, what + ": read " + bytes_text(report.value.size()) +
                                   ", not a value of its type");
      }
    }
  }
  return kExitOk;
}

int params_dump(const Common& common, const std::string& node_argument) {
  const auto parsed = exc::tools::parse_node(node_argument, false);
  if (!parsed.value) {
    return fail(kExitCommandLine, "--node: " + parsed.error);
  }
  const std::optional<std::uint8_t> node = parsed.value;
  const exc::fw::ParameterDictionary objects{exc::fw::FirmwareConfig{}};
  return with_client(common, [&](exc::tools::ServiceClient& client, exc::hal::Clock& /*clock*/) {
    exc::fw::FirmwareConfig record;
    if (const int status = read_parameters(client, *node, objects, record, common.timeout_ms);
        status != kExitOk) {
      return status;
    }
    (void)std::fputs(exc::params::write_toml(
                         exc::fw::firmware_schema(), record,
                         [](const exc::params::Key& key) { return exc::fw::parameter_key(key); },
                         "excavator-fw parameters read over CANopen "
                         "(excavator-canopen params dump)")
                         .c_str(),
                     stdout);
    std::size_t values = 0;
    for (const exc::fw::ParameterObject& object : objects.objects()) {
      values += object.values;
    }
    (void)std::fprintf(stderr, "%s: %zu objects, %zu values read\n", node_text(*node).c_str(),
                       objects.objects().size(), values);
    return kExitOk;
  });
}

int params_load(const Common& common, const std::string& node_argument, const std::string& path,
                bool store) {
  const auto parsed = exc::tools::parse_node(node_argument, false);
  if (!parsed.value) {
    return fail(kExitCommandLine, "--node: " + parsed.error);
  }
  const std::optional<std::uint8_t> node = parsed.value;
  // The file as the firmware would read it (defaults, then the file), validated completely
  // before anything is sent.
  const exc::fw::FirmwareConfigResult file = exc::fw::load_firmware_config(path);
  if (!file.ok()) {
    return fail(kExitCommandLine, "params load: " + file.error);
  }
  const exc::fw::ParameterDictionary objects{exc::fw::FirmwareConfig{}};
  return with_client(common, [&](exc::tools::ServiceClient& client, exc::hal::Clock& /*clock*/) {
    exc::fw::FirmwareConfig running;
    if (const int status = read_parameters(client, *node, objects, running, common.timeout_ms);
        status != kExitOk) {
      return status;
    }
    // The values that differ. A write against another key's rule (0604 0043h: e.g. rho_initial
    // above the rho_max still running) may pass once the other keys are written: retried while
    // each pass writes something.
    struct Change {
      const exc::fw::ParameterObject* object;
      std::size_t element;
    };
    std::vector<Change> pending;
    for (const exc::fw::ParameterObject& object : objects.objects()) {
      for (std::size_t element = 0; element < object.values; ++element) {
        if (exc::fw::parameter_bytes(object, running, element) !=
            exc::fw::parameter_bytes(object, file.config, element)) {
          pending.push_back({&object, element});
        }
      }
    }
    std::size_t written = 0;
    while (!pending.empty()) {
      std::vector<Change> again;
      TransferReport last_refusal;
      std::string last_what;
      for (const Change& change : pending) {
        const Multiplexer mux{
            change.object->index,
            static_cast<std::uint8_t>(change.object->array ? change.element + 1 : 0)};
        const std::vector<std::uint8_t> value =
            exc::fw::parameter_bytes(*change.object, file.config, change.element);
        const TransferReport report = client.download(*node, mux, value, SdoTransferMode::Auto);
        const std::string what =
            object_text(*node, mux) + " (" +
            exc::params::value_name(change.object->field->key, change.element) + ")";
        if (report.status == ServiceStatus::ServerAbort &&
            report.abort == SdoAbort::ParameterIncompatible) {
          again.push_back(change);
          last_refusal = report;
          last_what = what;
          continue;
        }
        if (report.status != ServiceStatus::Done) {
          (void)std::fprintf(stderr, "params load: %zu values written before this\n", written);
          return report_failure(report, what, common.timeout_ms);
        }
        (void)std::printf(
            "%s written: %s\n", what.c_str(),
            exc::params::number_text(value_number(*change.object, file.config, change.element))
                .c_str());
        ++written;
      }
      if (again.size() == pending.size()) {
        (void)std::fprintf(stderr, "params load: %zu values written before this\n", written);
        return report_failure(last_refusal, last_what, common.timeout_ms);
      }
      pending = std::move(again);
    }
    if (store) {
      const Multiplexer save{0x1010, 1};
      std::array<std::uint8_t, 4> signature{};
      exc::canopen::put_u32(signature.data(), exc::canopen::kSaveSignature);
      const TransferReport report = client.download(*node, save, signature, SdoTransferMode::Auto);
      if (report.status != ServiceStatus::Done) {
        (void)std::fprintf(stderr, "params load: %zu values written, not stored\n", written);
        return report_failure(report, object_text(*node, save) + " (store)", common.timeout_ms);
      }
    }
    (void)std::printf("%s: %zu values written from %s%s\n", node_text(*node).c_str(), written,
                      path.c_str(), store ? ", stored (1010h)" : "");
    return kExitOk;
  });
}

std::string flash_status_text(std::uint32_t status) {
  using exc::canopen::program::FlashDetail;
  using exc::canopen::program::FlashError;
  static constexpr std::array<const char*, 8> kErrors{
      "no error",          "no valid program",  "data format unknown",   "data format error",
      "flash not cleared", "flash write error", "general address error", "flash secured"};
  static constexpr std::array<const char*, 11> kDetails{
      "",
      "not an image (magic)",
      "malformed header",
      "wrong target",
      "bad signature",
      "truncated",
      "transfer aborted: nothing installed",
      "storing the slot failed",
      "the new firmware was not READY in time: rolled back",
      "the new firmware could not be started: rolled back",
      "rolled back, and the previous firmware did not start either"};
  const auto error = static_cast<std::size_t>(exc::canopen::program::flash_error(status));
  const auto detail = static_cast<std::size_t>(exc::canopen::program::flash_detail(status));
  std::string text = hex32(status) + " (";
  text += error < kErrors.size() ? kErrors[error]
          : error == static_cast<std::size_t>(FlashError::Unspecified)
              ? "unspecified error"
              : "error " + std::to_string(error);
  if (detail != static_cast<std::size_t>(FlashDetail::None)) {
    text += ": ";
    text += detail < kDetails.size() ? kDetails[detail] : "detail " + std::to_string(detail);
  }
  if ((status & exc::canopen::program::kFlashInProgress) != 0) {
    text += ", in progress";
  }
  return text + ")";
}

struct FlashArguments {
  std::string image;
  std::string node = "0x7D";
  bool no_start = false;
  double ready_timeout_s = 60.0;
};

/// Program download per CiA 302-3 to excavator-agent: 1F51h clear, 1F50h block download, 1F57h,
/// 1F51h start, 1F57h until no longer in progress; 1F56h before and after.
int flash(const Common& common, const FlashArguments& arguments) {
  namespace program = exc::canopen::program;
  const auto parsed = exc::tools::parse_node(arguments.node, false);
  if (!parsed.value) {
    return fail(kExitCommandLine, "--node: " + parsed.error);
  }
  const std::uint8_t node = *parsed.value;
  std::ifstream in(arguments.image, std::ios::binary);
  const std::vector<std::uint8_t> image((std::istreambuf_iterator<char>(in)),
                                        std::istreambuf_iterator<char>());
  if (!in.good() && !in.eof()) {
    return fail(kExitCommandLine, "cannot read " + arguments.image);
  }
  exc::fw::update::ImageHeader header;
  if (const auto error = exc::fw::update::decode_header(image, header);
      error != exc::fw::update::ImageError::None) {
    return fail(kExitCommandLine, arguments.image + ": " +
                                      std::string(exc::fw::update::image_error_text(error)) +
                                      " (sign it with excavator-image sign)");
  }
  return with_client(common, [&](exc::tools::ServiceClient& client, exc::hal::Clock& clock) {
    const auto read_u32 = [&](std::uint16_t index, std::uint32_t& value) {
      TransferReport report = client.upload(node, {index, 1}, SdoTransferMode::Auto);
      if (report.status != ServiceStatus::Done) {
        return report_failure(report, object_text(node, {index, 1}), common.timeout_ms);
      }
      if (report.value.size() != 4) {
        return fail(kExitNode, object_text(node, {index, 1}) + ": " +
                                   bytes_text(report.value.size()) + ", not an UNSIGNED32");
      }
      value = exc::canopen::get_u32(report.value.data());
      return kExitOk;
    };
    const auto control = [&](program::Control command, const char* name) {
      const std::array<std::uint8_t, 1> value{static_cast<std::uint8_t>(command)};
      TransferReport report =
          client.download(node, {program::kProgramControl, 1}, value, SdoTransferMode::Expedited);
      if (report.status != ServiceStatus::Done) {
        return report_failure(report, std::string("program control ") + name, common.timeout_ms);
      }
      return kExitOk;
    };
    std::uint32_t before = 0;
    if (const int status = read_u32(program::kSoftwareIdentification, before); status != kExitOk) {
      return status;
    }
    (void)std::printf(
        "flash: %s runs software id %u; sending %s version %s (software id "
        "%u, %zu bytes)\n",
        node_text(node).c_str(), before, header.target.c_str(), header.version.c_str(),
        header.software_id, image.size());
    (void)std::fflush(stdout);
    if (const int status = control(program::Control::Clear, "clear"); status != kExitOk) {
      return status;
    }
    const std::int64_t start_ns = clock.now_ns();
    TransferReport report;
    {
      Progress progress(clock, true, "program download");
      report = client.download(node, {program::kProgramData, 1}, image, SdoTransferMode::Block,
                               progress.callback());
    }
    const double seconds = static_cast<double>(clock.now_ns() - start_ns) * 1e-9;
    std::uint32_t status_word = 0;
    if (report.status != ServiceStatus::Done) {
      const int status = report_failure(report, "program data 1F50h", common.timeout_ms);
      if (report.status == ServiceStatus::ServerAbort &&
          read_u32(program::kFlashStatus, status_word) == kExitOk) {
        (void)fail(status, "flash status " + flash_status_text(status_word));
      }
      return status;
    }
    (void)std::printf("flash: %zu bytes in %.2f s (%.1f kB/s, block transfer)\n", image.size(),
                      seconds, static_cast<double>(image.size()) / seconds / 1000.0);
    if (const int status = read_u32(program::kFlashStatus, status_word); status != kExitOk) {
      return status;
    }
    if (status_word != 0) {
      return fail(kExitNode,
                  "the agent refused the image: flash status " + flash_status_text(status_word));
    }
    if (arguments.no_start) {
      (void)std::printf("flash: image verified and stored; not started (--no-start)\n");
      return kExitOk;
    }
    if (const int status = control(program::Control::Start, "start"); status != kExitOk) {
      return status;
    }
    const std::int64_t give_up_ns =
        clock.now_ns() + static_cast<std::int64_t>(arguments.ready_timeout_s * 1e9);
    while (true) {
      if (const int status = read_u32(program::kFlashStatus, status_word); status != kExitOk) {
        return status;
      }
      if ((status_word & program::kFlashInProgress) == 0) {
        break;
      }
      if (clock.now_ns() > give_up_ns || g_interrupt.load()) {
        return fail(kExitNode, "the agent is still waiting for the new firmware after " +
                                   std::to_string(arguments.ready_timeout_s) + " s (flash status " +
                                   flash_status_text(status_word) + ")");
      }
      clock.sleep_until(clock.now_ns() + 200'000'000);
    }
    std::uint32_t after = 0;
    if (const int status = read_u32(program::kSoftwareIdentification, after); status != kExitOk) {
      return status;
    }
    if (status_word != 0) {
      return fail(kExitNode, "flash status " + flash_status_text(status_word) +
                                 "; node runs software id " + std::to_string(after));
    }
    (void)std::printf("flash: ok: %s runs software id %u (version %s), READY, %.1f s in all\n",
                      node_text(node).c_str(), after, header.version.c_str(),
                      static_cast<double>(clock.now_ns() - start_ns) * 1e-9);
    return kExitOk;
  });
}

int run(int argc, char** argv) {
  CLI::App app{
      "excavator-canopen: CANopen service of one node over any binding (SocketCAN, UDP tunnel):\n"
      "SDO reads and writes (expedited, segmented, block), NMT commands, the node's identity.",
      "excavator-canopen"};
  app.footer(kFooter);
  app.set_version_flag("--version", EXC_PROJECT_VERSION);
  app.fallthrough();  // the common options may follow a subcommand's arguments (inherited)
  Common common;
  app.add_option("--bus", common.bus,
                 "the binding: socketcan:IFNAME (e.g. can0) or udp:LOCAL:REMOTE (the UDP tunnel on "
                 "127.0.0.1, in place of a program's peer)")
      ->required();
  app.add_option("--timeout-ms", common.timeout_ms,
                 "wait for each answer of the node (and, nmt --wait-heartbeat, for the heartbeat) "
                 "[ms] (1..600000, default 1000)")
      ->check(CLI::Range(1, 600000));

  SdoArguments sdo_arguments;
  CLI::App* sdo = app.add_subcommand("sdo", "SDO transfers (read, write)");
  CLI::App* read = sdo->add_subcommand("read", "upload an object and print its value");
  CLI::App* write = sdo->add_subcommand("write", "download a value to an object");
  for (CLI::App* command : {read, write}) {
    command->add_option("NODE", sdo_arguments.node, "node id 1..127 (decimal or 0x11)")->required();
    command->add_option("INDEX", sdo_arguments.index, "object index, hexadecimal (0x1018, 1018h)")
        ->required();
    command->add_option("SUB", sdo_arguments.subindex, "sub-index 0..255 (decimal, 0x0A, 0Ah)")
        ->required();
  }
  read->add_option(
      "--type", sdo_arguments.type,
      "decode the value as T (" + exc::tools::value_type_names() + "; default: hex bytes)");
  read->add_option("--mode", sdo_arguments.mode,
                   "auto (a normal upload: the node chooses expedited or segmented) or block (a "
                   "block upload; progress on a terminal)");
  write
      ->add_option("--type", sdo_arguments.type,
                   "encode VALUE as T (" + exc::tools::value_type_names() + ")")
      ->required();
  write->add_option("--mode", sdo_arguments.mode,
                    "auto (expedited up to 4 bytes, segmented above), expedited, segmented or "
                    "block (progress on a terminal)");
  write->add_option("VALUE", sdo_arguments.value, "the value, checked against --type")->required();

  NmtArguments nmt_arguments;
  CLI::App* nmt_command = app.add_subcommand("nmt", "send an NMT command (NODE 0: all nodes)");
  struct NmtName {
    const char* name;
    exc::canopen::NmtCommand command;
    const char* help;
  };
  constexpr std::array<NmtName, 5> kNmtCommands{{
      {"start", exc::canopen::NmtCommand::Start, "start remote node (to operational)"},
      {"stop", exc::canopen::NmtCommand::Stop, "stop remote node (to stopped)"},
      {"preop", exc::canopen::NmtCommand::EnterPreOperational, "enter pre-operational"},
      {"reset", exc::canopen::NmtCommand::ResetNode, "reset node (boot-up follows)"},
      {"reset-comm", exc::canopen::NmtCommand::ResetCommunication,
       "reset communication (boot-up follows)"},
  }};
  std::vector<std::pair<CLI::App*, const NmtName*>> nmt_subcommands;
  for (const NmtName& entry : kNmtCommands) {
    CLI::App* command = nmt_command->add_subcommand(entry.name, entry.help);
    command->add_option("NODE", nmt_arguments.node, "node id 0..127 (0 = all nodes)")->required();
    command->add_flag("--wait-heartbeat", nmt_arguments.wait_heartbeat,
                      "wait (--timeout-ms) for the node's heartbeat in the new state (the boot-up "
                      "message after a reset) and print it");
    nmt_subcommands.emplace_back(command, &entry);
  }

  std::string info_node;
  CLI::App* info_command =
      app.add_subcommand("info", "read the node's device type, name, versions and identity");
  info_command->add_option("NODE", info_node, "node id 1..127")->required();

  std::string params_node = "1";
  std::string params_file;
  bool params_store = false;
  CLI::App* params = app.add_subcommand(
      "params", "excavator-fw's configuration objects (3000h..): dump as TOML, load a file");
  CLI::App* dump = params->add_subcommand("dump", "read every configuration object, print TOML");
  CLI::App* load = params->add_subcommand(
      "load", "write the objects whose value differs from FILE's (validated here first)");
  for (CLI::App* command : {dump, load}) {
    command->add_option("--node", params_node, "the controller's node id (default 1)");
  }
  load->add_option("FILE", params_file, "a configuration file (excavator-fw --config)")->required();
  load->add_flag("--store", params_store, "then store them (1010h sub 1, \"save\")");

  FlashArguments flash_arguments;
  CLI::App* flash_command = app.add_subcommand(
      "flash", "program download (CiA 302-3) of a signed image to excavator-agent");
  flash_command->add_option("IMAGE", flash_arguments.image, "the image (excavator-image sign)")
      ->required();
  flash_command->add_option("--node", flash_arguments.node, "the agent's node id (default 0x7D)");
  flash_command->add_flag("--no-start", flash_arguments.no_start,
                          "download and verify only; start later with 1F51h = 1");
  flash_command
      ->add_option("--ready-timeout-s", flash_arguments.ready_timeout_s,
                   "wait this long for the agent's verdict after start (default 60)")
      ->check(CLI::Range(1.0, 3600.0));

  try {
    app.parse(argc, argv);
  } catch (const CLI::ParseError& error) {
    if (error.get_exit_code() == 0) {
      return app.exit(error);  // --help, --version
    }
    return fail(kExitCommandLine, std::string(error.what()) + " (see --help)");
  }

  struct sigaction action {};
  action.sa_handler = on_interrupt;
  sigemptyset(&action.sa_mask);
  (void)sigaction(SIGINT, &action, nullptr);

  if (read->parsed()) {
    return sdo_read(common, sdo_arguments);
  }
  if (write->parsed()) {
    return sdo_write(common, sdo_arguments);
  }
  for (const auto& [command, entry] : nmt_subcommands) {
    if (command->parsed()) {
      nmt_arguments.command = entry->command;
      nmt_arguments.name = entry->name;
      return nmt(common, nmt_arguments);
    }
  }
  if (info_command->parsed()) {
    return info(common, info_node);
  }
  if (dump->parsed()) {
    return params_dump(common, params_node);
  }
  if (load->parsed()) {
    return params_load(common, params_node, params_file, params_store);
  }
  if (flash_command->parsed()) {
    return flash(common, flash_arguments);
  }
  if (params->parsed()) {
    return fail(kExitCommandLine, "params: a subcommand is required: dump or load (see --help)");
  }
  // CLI11's require_subcommand() would refuse an unknown word as "a subcommand is required"
  // before naming it; so the words are checked above and the missing subcommand here.
  if (sdo->parsed()) {
    return fail(kExitCommandLine, "sdo: a subcommand is required: read or write (see --help)");
  }
  if (nmt_command->parsed()) {
    return fail(kExitCommandLine,
                "nmt: a subcommand is required: start, stop, preop, reset or reset-comm (see "
                "--help)");
  }
  return fail(kExitCommandLine,
              "a subcommand is required: sdo, nmt, info, params or flash (see --help)");
}

}  // namespace

int main(int argc, char** argv) {
  try {
    return run(argc, argv);
  } catch (const std::exception& error) {  // CLI11's set-up, std::bad_alloc: not expected
    return fail(kExitBinding, std::string("internal error: ") + error.what());
  }
}
