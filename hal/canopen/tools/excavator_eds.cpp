// excavator-eds: writes the CiA 306 EDS of each device type of the arm's CANopen network (CiA 406
// encoder, CiA 408 valve, the CiA 302 controller, the CiA 302-3 program download agent) and the DCF
// of each configured node, from the same constexpr tables the code runs on; dumps a table as JSON
// (for the independent check in tests/unit/canopen/check_eds.py); reads a vendor's EDS/DCF and
// prints what a manager takes from it. A machine valve's DCF carries its joint's settings
// (exc::hal::configure_machine_valve: the torque scale 2101h, the status TPDO's SYNC start), so
// that the CiA 302 boot from these DCFs and from the dictionaries is the same.
//
//   excavator-eds --device encoder|valve|controller|agent [--dcf --node-id N] [-o FILE]
//   excavator-eds --device encoder --tables FILE.json [--node-id N]
//   excavator-eds --machine DIR        the 4 EDS files and the 7 DCF files of the machine
//   excavator-eds --check FILE [--node-id N]
//
// Exit status: 0 ok, 2 bad arguments or a file refused (the message names section and key).
#include <cstdio>
#include <cstring>
#include <fstream>
#include <iostream>
#include <memory>
#include <optional>
#include <sstream>
#include <string>
#include <string_view>

#include "exc/canopen/dcf.hpp"
#include "exc/canopen/eds.hpp"
#include "exc/canopen/profiles/cia406_encoder.hpp"
#include "exc/canopen/profiles/cia408_valve.hpp"
#include "exc/canopen/profiles/controller.hpp"
#include "exc/canopen/profiles/program_download.hpp"
#include "exc/hal/network.hpp"

namespace {

using namespace exc::canopen;

constexpr const char* kUsage =
    "usage: excavator-eds --device encoder|valve|controller|agent [--dcf] [--node-id N] [-o FILE]\n"
    "       excavator-eds --device TYPE --tables FILE.json [--node-id N]\n"
    "       excavator-eds --machine DIR\n"
    "       excavator-eds --check FILE [--node-id N]\n";

/// One device instance of a type, with its description.
struct Built {
  std::unique_ptr<cia406::Encoder> encoder;
  std::unique_ptr<cia408::Valve> valve;
  std::unique_ptr<manager::Controller> controller;
  std::unique_ptr<program::Agent> agent;
  ObjectDictionary* od = nullptr;
  DeviceDescription description;
};

std::optional<Built> build(std::string_view type, std::uint8_t node_id) {
  Built b;
  if (type == "encoder") {
    b.encoder = std::make_unique<cia406::Encoder>(node_id);
    b.od = &b.encoder->od();
    b.description.file_name = "cia406_encoder.eds";
    b.description.product_name = "Joint encoder (CiA 406, single-turn, 2^18 steps)";
    b.description.description = "Absolute rotary encoder of one arm joint";
    b.description.layout = cia406::kLayout;
  } else if (type == "valve") {
    b.valve = std::make_unique<cia408::Valve>(node_id);
    // A valve of the machine (nodes 0x21..0x23) as its DCF configures it: its joint's torque
    // scale and status SYNC start (exc::hal::configure_machine_valve); the EDS is the type's.
    for (std::size_t j = 0; j < manager::kValveNodes.size(); ++j) {
      if (node_id == manager::kValveNodes[j]) {
        exc::hal::configure_machine_valve(b.valve->storage(), j);
      }
    }
    b.od = &b.valve->od();
    b.description.file_name = "cia408_valve.eds";
    b.description.product_name = "Joint valve (CiA 408)";
    b.description.description = "Proportional valve of one arm joint, joint-torque mode";
    b.description.layout = cia408::kLayout;
  } else if (type == "controller") {
    b.controller = std::make_unique<manager::Controller>(node_id);
    b.od = &b.controller->od();
    b.description.file_name = "controller.eds";
    b.description.product_name = "Excavator arm controller (CiA 302 manager)";
    b.description.description = "Robust adaptive arm controller, NMT manager and SYNC producer";
    b.description.layout = manager::kLayout;
    b.description.simple_boot_up_master = true;
    b.description.simple_boot_up_slave = false;
  } else if (type == "agent") {
    b.agent = std::make_unique<program::Agent>(node_id);
    b.od = &b.agent->od();
    b.description.file_name = "program_agent.eds";
    b.description.product_name = "Excavator ECU program download agent (CiA 302-3)";
    b.description.description = "Receives ed25519-signed firmware images into two slots";
    b.description.layout = program::kLayout;
  } else {
    return std::nullopt;
  }
  return b;
}

std::string json_string(std::string_view text) {
  std::string out = "\"";
  for (char c : text) {
    if (c == '"' || c == '\\') {
      out += '\\';
      out += c;
    } else if (static_cast<unsigned char>(c) < 0x20) {
      char escaped[8];
      (void)std::snprintf(escaped, sizeof(escaped), "\\u%04x", static_cast<unsigned>(c));
      out += escaped;
    } else {
      out += c;
    }
  }
  return out + "\"";
}

std::string real(float value) {
  char text[32];
  (void)std::snprintf(text, sizeof(text), "%.9g", static_cast<double>(value));
  return text;
}

/// The table as JSON: every field of every entry, raw (not in EDS notation), and the value.
std::string tables_json(const ObjectDictionary& od, std::string_view type) {
  std::string out = "{\"device\": " + json_string(type) +
                    ", \"node_id\": " + std::to_string(od.node_id()) + ", \"entries\": [\n";
  bool first = true;
  for (const Entry& e : od.entries()) {
    if (!first) {
      out += ",\n";
    }
    first = false;
    out +=
        "{\"index\": " + std::to_string(e.index) + ", \"subindex\": " + std::to_string(e.subindex) +
        ", \"object_code\": " + std::to_string(static_cast<int>(e.object_code)) +
        ", \"object_name\": " + json_string(e.object_name) + ", \"name\": " + json_string(e.name) +
        ", \"data_type\": " + std::to_string(static_cast<int>(e.type)) +
        ", \"access\": " + json_string(to_string(e.access)) +
        ", \"pdo_mappable\": " + (e.pdo_mappable ? "true" : "false") +
        ", \"unit\": " + json_string(e.unit) +
        ", \"default_integer\": " + std::to_string(e.default_integer) +
        ", \"default_plus_node_id\": " + (e.default_plus_node_id ? "true" : "false") +
        ", \"default_real\": " + real(e.default_real) +
        ", \"default_text\": " + json_string(e.default_text) +
        ", \"has_limits\": " + (e.has_limits ? "true" : "false") +
        ", \"low\": " + std::to_string(e.low) + ", \"high\": " + std::to_string(e.high) +
        ", \"low_real\": " + real(e.low_real) + ", \"high_real\": " + real(e.high_real) +
        ", \"value_hex\": " + json_string([&] {
          std::string hex;
          char pair[4];
          for (std::uint8_t b : od.bytes(e)) {
            (void)std::snprintf(pair, sizeof(pair), "%02X", b);
            hex += pair;
          }
          return hex;
        }()) +
        "}";
  }
  return out + "\n]}\n";
}

bool write_file(const std::string& path, const std::string& text) {
  std::ofstream file(path, std::ios::binary);
  file << text;
  file.close();
  if (!file) {
    std::cerr << "excavator-eds: cannot write " << path << "\n";
    return false;
  }
  return true;
}

std::string node_dcf(std::string_view type, std::uint8_t node_id, std::string_view name) {
  std::optional<Built> b = build(type, node_id);
  Commissioning c;
  c.node_id = node_id;
  c.node_name = std::string(name);
  c.canopen_manager = type == "controller";
  char file[48];
  (void)std::snprintf(file, sizeof(file), "%s_%02X.dcf", std::string(name).c_str(), node_id);
  b->description.file_name = file;
  return write_dcf(*b->od, b->description, c);
}

int machine(const std::string& dir) {
  for (const char* type : {"encoder", "valve", "controller", "agent"}) {
    std::optional<Built> b = build(type, type == std::string_view("controller") ? 1 : 0);
    if (!write_file(dir + "/" + b->description.file_name, write_eds(*b->od, b->description))) {
      return 2;
    }
  }
  struct Node {
    const char* type;
    std::uint8_t id;
    const char* name;
  };
  const Node nodes[] = {{"controller", manager::kControllerNode, "controller"},
                        {"encoder", manager::kEncoderNodes[0], "encoder_boom"},
                        {"encoder", manager::kEncoderNodes[1], "encoder_stick"},
                        {"encoder", manager::kEncoderNodes[2], "encoder_bucket"},
                        {"valve", manager::kValveNodes[0], "valve_boom"},
                        {"valve", manager::kValveNodes[1], "valve_stick"},
                        {"valve", manager::kValveNodes[2], "valve_bucket"}};
  for (const Node& n : nodes) {
    char file[64];
    (void)std::snprintf(file, sizeof(file), "%s/%s_%02X.dcf", dir.c_str(), n.name, n.id);
    if (!write_file(file, node_dcf(n.type, n.id, n.name))) {
      return 2;
    }
  }
  return 0;
}

int check(const std::string& path, std::uint8_t node_id) {
  const DcfResult r = load_dcf(path, node_id);
  if (!r.ok()) {
    std::cerr << "excavator-eds: " << r.error << "\n";
    return 2;
  }
  const DeviceConfiguration& c = r.config;
  (void)std::printf("%s: %s, node %u, %zu sub-indices\n", path.c_str(), c.is_dcf ? "DCF" : "EDS",
                    static_cast<unsigned>(c.node_id), c.objects.size());
  (void)std::printf("  device type 0x%08X  vendor 0x%08X  product 0x%08X  revision 0x%08X\n",
                    c.device_type, c.vendor_id, c.product_code, c.revision_number);
  (void)std::printf("  heartbeat producer %u ms, %zu consumer entries\n", c.heartbeat_producer_ms,
                    c.heartbeat_consumers.size());
  for (int receive = 1; receive >= 0; --receive) {
    const auto& pdos = receive != 0 ? c.rpdo : c.tpdo;
    for (std::size_t n = 0; n < pdos.size(); ++n) {
      const PdoConfiguration& p = pdos[n];
      (void)std::printf("  %s%zu COB-ID 0x%08X type %u, %u mapped:", receive != 0 ? "RPDO" : "TPDO",
                        n + 1, p.cob_id, p.transmission_type, p.count);
      for (std::size_t k = 0; k < p.count; ++k) {
        (void)std::printf(" %04X/%02X/%u", p.mapping[k] >> 16U, (p.mapping[k] >> 8U) & 0xFFU,
                          p.mapping[k] & 0xFFU);
      }
      (void)std::printf("\n");
    }
  }
  return 0;
}

}  // namespace

int main(int argc, char** argv) {
  std::string device;
  std::string output;
  std::string tables;
  std::string machine_dir;
  std::string check_path;
  bool dcf = false;
  long node_id = -1;
  for (int i = 1; i < argc; ++i) {
    const std::string_view arg = argv[i];
    const auto next = [&](std::string& into) {
      if (i + 1 >= argc) {
        std::cerr << "excavator-eds: " << arg << " needs a value\n" << kUsage;
        return false;
      }
      into = argv[++i];
      return true;
    };
    std::string value;
    if (arg == "--device") {
      if (!next(device)) {
        return 2;
      }
    } else if (arg == "-o" || arg == "--output") {
      if (!next(output)) {
        return 2;
      }
    } else if (arg == "--tables") {
      if (!next(tables)) {
        return 2;
      }
    } else if (arg == "--machine") {
      if (!next(machine_dir)) {
        return 2;
      }
    } else if (arg == "--check") {
      if (!next(check_path)) {
        return 2;
      }
    } else if (arg == "--dcf") {
      dcf = true;
    } else if (arg == "--node-id") {
      if (!next(value)) {
        return 2;
      }
      const std::optional<std::int64_t> n = parse_number(value, 0);
      if (!n || *n < 1 || *n > 127) {
        std::cerr << "excavator-eds: --node-id " << value << ": allowed 1..127\n";
        return 2;
      }
      node_id = static_cast<long>(*n);
    } else if (arg == "-h" || arg == "--help") {
      std::cout << kUsage;
      return 0;
    } else {
      std::cerr << "excavator-eds: unknown argument " << arg << "\n" << kUsage;
      return 2;
    }
  }
  if (!machine_dir.empty()) {
    return machine(machine_dir);
  }
  if (!check_path.empty()) {
    return check(check_path, static_cast<std::uint8_t>(node_id < 0 ? 0 : node_id));
  }
  if (dcf && node_id < 0) {
    std::cerr << "excavator-eds: --dcf needs --node-id\n";
    return 2;
  }
  const auto id =
      static_cast<std::uint8_t>(node_id < 0 ? (device == "controller" ? 1 : 0) : node_id);
  std::optional<Built> b = build(device, id);
  if (!b) {
    std::cerr << "excavator-eds: --device must be encoder, valve, controller or agent\n" << kUsage;
    return 2;
  }
  if (!tables.empty()) {
    return write_file(tables, tables_json(*b->od, device)) ? 0 : 2;
  }
  std::string text;
  if (dcf) {
    text = node_dcf(device, id, device);
  } else {
    text = write_eds(*b->od, b->description);
  }
  if (output.empty()) {
    std::cout << text;
    return std::cout ? 0 : 2;
  }
  return write_file(output, text) ? 0 : 2;
}
