#pragma once
// The dictionary of the ECU's program-download agent (excavator-agent, firmware/update): the
// CiA 302-3 program download objects next to the communication objects.
//
//   1F50h sub 1  Program data            DOMAIN, write-only: the signed image, by SDO (block)
//                                        download, streamed to the inactive slot
//   1F51h sub 1  Program control         UNSIGNED8: 0 stop, 1 start, 3 clear (2 reset: refused);
//                                        a read gives the program's state (the last command done)
//   1F56h sub 1  Program software ident. UNSIGNED32, read-only: the running image's software id
//   1F57h sub 1  Flash status            UNSIGNED32, read-only: bit 0 in progress, bits 1..7 the
//                                        CiA 302-3 error (0 none), bits 8..15 this project's
//                                        detail (FlashDetail)
//
// The values, as Zephyr's CANopen program download (subsys/canbus/canopen/canopen_program.c)
// and the canopen Python package's users read them: program control 0 stop, 1 start, 2 reset,
// 3 clear; flash status bit 0 in progress, error codes 1 no valid program, 2 data format unknown,
// 3 data format error or checksum, 4 flash not cleared before write, 5 flash write error,
// 6 general address error, 7 flash secured, 63 unspecified (CiA 302-3 lists them the same way).
#include <array>
#include <cstddef>
#include <cstdint>

#include "exc/canopen/communication.hpp"
#include "exc/canopen/device.hpp"
#include "exc/canopen/object_dictionary.hpp"

namespace exc::canopen::program {

/// The agent's default node id: beside the controller (1) on the same bus, outside the
/// devices' ranges (11h..13h, 21h..23h).
inline constexpr std::uint8_t kAgentNode = 0x7D;

inline constexpr std::uint16_t kProgramData = 0x1F50;
inline constexpr std::uint16_t kProgramControl = 0x1F51;
inline constexpr std::uint16_t kSoftwareIdentification = 0x1F56;
inline constexpr std::uint16_t kFlashStatus = 0x1F57;

enum class Control : std::uint8_t { Stop = 0, Start = 1, Reset = 2, Clear = 3 };

/// 1F57h bits 1..7.
enum class FlashError : std::uint8_t {
  None = 0,
  NoValidProgram = 1,
  DataFormatUnknown = 2,
  DataFormatError = 3,  ///< or checksum: a wrong signature, a wrong target
  NotCleared = 4,
  WriteError = 5,
  AddressError = 6,
  Secured = 7,
  Unspecified = 63,
};

/// 1F57h bits 8..15: what this agent adds to the CiA 302-3 error (manufacturer-specific).
enum class FlashDetail : std::uint8_t {
  None = 0,
  BadMagic = 1,         ///< not an image of this format
  BadHeader = 2,        ///< header version, size or fields wrong
  WrongTarget = 3,      ///< the image is for another processor or ABI
  BadSignature = 4,     ///< the ed25519 signature does not verify with the installed key
  Truncated = 5,        ///< the transfer ended before the image did, or brought more
  Torn = 6,             ///< the transfer was aborted or timed out: nothing installed
  StorageFailed = 7,    ///< writing the slot failed (see the agent's log)
  NotReady = 8,         ///< the new program did not reach READY in time: rolled back
  StartFailed = 9,      ///< the program could not be started: rolled back
  RollbackFailed = 10,  ///< rolled back, and the previous program did not start either
};

inline constexpr std::uint32_t kFlashInProgress = 0x1;

constexpr std::uint32_t flash_status(FlashError error, FlashDetail detail = FlashDetail::None,
                                     bool in_progress = false) noexcept {
  return (static_cast<std::uint32_t>(error) << 1U) | (static_cast<std::uint32_t>(detail) << 8U) |
         (in_progress ? kFlashInProgress : 0U);
}
constexpr FlashError flash_error(std::uint32_t status) noexcept {
  return static_cast<FlashError>((status >> 1U) & 0x7FU);
}
constexpr FlashDetail flash_detail(std::uint32_t status) noexcept {
  return static_cast<FlashDetail>((status >> 8U) & 0xFFU);
}

struct ProgramObjects {
  std::uint8_t data_count = 0;
  DomainStorage<4> data;  // 1F50h sub 1: streamed (SdoServer::set_domain_sink), never stored
  std::uint8_t control_count = 0;
  std::uint8_t control = 0;  // 1F51h sub 1
  std::uint8_t ident_count = 0;
  std::uint32_t software_id = 0;  // 1F56h sub 1
  std::uint8_t status_count = 0;
  std::uint32_t flash_status = 0;  // 1F57h sub 1
};

struct AgentStorage {
  CommunicationStorage comm;
  ProgramObjects app;
};

inline constexpr CommunicationLayout kLayout{.rpdos = 0, .tpdos = 0, .heartbeat_consumers = 0};

constexpr CommunicationDefaults make_defaults() noexcept {
  CommunicationDefaults d;
  d.device_name = "excavator program download agent";
  d.hardware_version = "linux ecu";
  d.software_version = "0.1.0";
  d.vendor_id = 0x00000000;  // none assigned to this project
  d.product_code = 0x03020003;
  d.revision_number = 0x00010000;
  d.heartbeat_producer_ms = 1000;
  return d;
}

namespace detail {
using S = AgentStorage;

/// A one-element CiA 302-3 ARRAY (sub 0 = 1, sub 1 = the program's value).
constexpr std::array<Entry, 2> program_array(std::uint16_t index, std::string_view object,
                                             DataType type, Access access, std::size_t count_offset,
                                             std::size_t value_offset,
                                             std::size_t value_size) noexcept {
  return {
      entry(index, 0, DataType::Unsigned8, Access::Const, "Highest sub-index supported",
            count_offset, 1)
          .defaults(1)
          .in(ObjectCode::Array, object),
      entry(index, 1, type, access, "Program number 1", value_offset, value_size)
          .in(ObjectCode::Array, object),
  };
}

inline constexpr std::array<Entry, 2> kData = [] {
  std::array<Entry, 2> out =
      program_array(kProgramData, "Program data", DataType::Domain, Access::WriteOnly,
                    offsetof(S, app.data_count), offsetof(S, app.data.data), 4);
  out[1] = out[1].with_length_field(offsetof(S, app.data.length));
  return out;
}();

inline constexpr auto kProgram = concat(
    concat(kData,
           program_array(kProgramControl, "Program control", DataType::Unsigned8, Access::ReadWrite,
                         offsetof(S, app.control_count), EXC_CANOPEN_FIELD(S, app.control))),
    concat(program_array(kSoftwareIdentification, "Program software identification",
                         DataType::Unsigned32, Access::ReadOnly, offsetof(S, app.ident_count),
                         EXC_CANOPEN_FIELD(S, app.software_id)),
           program_array(kFlashStatus, "Flash status identification", DataType::Unsigned32,
                         Access::ReadOnly, offsetof(S, app.status_count),
                         EXC_CANOPEN_FIELD(S, app.flash_status))));
}  // namespace detail

inline constexpr auto kTable =
    sort_table(concat(communication_entries<kLayout>(offsetof(AgentStorage, comm), make_defaults()),
                      detail::kProgram));
static_assert(check_table(kTable, sizeof(AgentStorage)).ok);

class Agent : public Device<AgentStorage> {
 public:
  explicit Agent(std::uint8_t node_id = kAgentNode, SdoServerConfig sdo = {}) noexcept
      : Device(kTable, kLayout, node_id, sdo) {}
};

}  // namespace exc::canopen::program
