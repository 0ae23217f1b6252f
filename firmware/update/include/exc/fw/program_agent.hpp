#pragma once
// The ECU's program-download agent (CiA 302-3 over the controller's bus): a CANopen node of its
// own (default 7Dh, exc::canopen::program) next to excavator-fw, which
//   - receives a signed image into 1F50h by SDO (block) download, streamed to the inactive slot
//     and verified as it arrives (ed25519 with the key installed with the package, the target,
//     the payload's ELF machine: update_image.hpp);
//   - on 1F51h "start" after a verified download, switches the slots (an atomic rename of the
//     `current` link), restarts the firmware (FirmwareRunner: systemd or a child process), and
//     watches the controller's state (2F00h sub 1, by SDO from the controller node) for READY;
//   - rolls back to the previous slot when the new firmware is not READY within the bound;
//   - refuses stop, clear and start (0800 0022h) while the controller is in RUN or a run is
//     requested (2F00h sub 3 false; a controller that does not answer is not running). It reads
//     the controller's SDO channel only then and while it watches a new firmware, so a service
//     tool talking to the controller is not disturbed otherwise;
//   - leaves the running firmware untouched by a torn transfer: the download only ever writes
//     `<slot>/excavator-fw.part` in the inactive slot, removed on an abort, a timeout or the
//     agent's next start.
//
// Slots: <slots>/a/excavator-fw, <slots>/b/excavator-fw, each with `info` (version and software
// id), and <slots>/current, a symbolic link to "a" or "b" (the unit runs
// <slots>/current/excavator-fw). docs/deploy.md, "Program download over the bus".
//
// Not real-time: the agent's own process, which may allocate and write files. Its calls are
// bounded in time except the runner's start and stop (a systemctl call) and the fsyncs.
#include <cstdint>
#include <functional>
#include <span>
#include <string>
#include <vector>

#include "exc/canopen/profiles/program_download.hpp"
#include "exc/canopen/sdo.hpp"
#include "exc/fw/update_image.hpp"
#include "exc/hal/can_frame.hpp"

namespace exc::fw::update {

/// Starts and stops the firmware the slot link points to.
class FirmwareRunner {
 public:
  FirmwareRunner() = default;
  FirmwareRunner(const FirmwareRunner&) = delete;
  FirmwareRunner& operator=(const FirmwareRunner&) = delete;
  FirmwareRunner(FirmwareRunner&&) = delete;
  FirmwareRunner& operator=(FirmwareRunner&&) = delete;
  virtual ~FirmwareRunner() = default;
  /// (Re)start the firmware at `executable`; false with `error` when that failed.
  virtual bool restart(const std::string& executable, std::string& error) = 0;
  virtual void stop() = 0;
  /// Called every poll: a runner that owns the process reaps it here.
  virtual void service() {}
};

struct AgentConfig {
  std::string slots;  ///< the slot folder (created if missing)
  PublicKey key{};    ///< the vendor's ed25519 public key
  std::string target{native_target()};
  std::uint8_t controller_node = 1;
  /// A new firmware must be READY (2F00h sub 1 = 2, or RUN) this long after its start [ns].
  std::int64_t ready_timeout_ns = 20'000'000'000;
  /// How often the controller's state is read [ns].
  std::int64_t monitor_period_ns = 100'000'000;
  /// Wait for the controller's SDO answer [ns]; silence means "not running".
  std::int64_t controller_timeout_ns = 200'000'000;
};

/// What the agent knows of the controller, from its last reads of 2F00h.
struct ControllerView {
  bool answered = false;      ///< the last read got an answer (false: silent or aborted)
  std::uint8_t state = 0;     ///< 2F00h sub 1, when answered
  bool writable = false;      ///< 2F00h sub 3: not in RUN, no run requested
  std::int64_t seen_ns = -1;  ///< when the last read ended (-1: never)
  std::uint64_t reads = 0;    ///< SDO reads of 2F00h sent
};

class ProgramAgent final : public exc::canopen::SdoDomainSink {
 public:
  using Log = std::function<void(const std::string&)>;

  ProgramAgent(exc::canopen::program::Agent& device, FirmwareRunner& runner, AgentConfig config,
               Log log);
  ProgramAgent(const ProgramAgent&) = delete;
  ProgramAgent& operator=(const ProgramAgent&) = delete;
  ProgramAgent(ProgramAgent&&) = delete;
  ProgramAgent& operator=(ProgramAgent&&) = delete;
  ~ProgramAgent() override;

  /// Start-up: the slot folder, the current slot (created from `initial_firmware` when the
  /// folder is new and it is given), torn downloads removed, 1F56h from the current slot. Then,
  /// when `start_firmware`, the current firmware is started. False with `error` naming the path.
  bool open(const std::string& initial_firmware, bool start_firmware, std::string& error);

  void boot(std::int64_t now_ns);
  void on_frame(const exc::hal::CanFrame& frame, std::int64_t now_ns);
  std::size_t poll(std::int64_t now_ns, std::span<exc::hal::CanFrame> out);

  [[nodiscard]] std::uint32_t flash_status() const noexcept;
  [[nodiscard]] char current_slot() const noexcept { return current_; }
  [[nodiscard]] const ControllerView& controller() const noexcept { return view_; }

  // SdoDomainSink (1F50h sub 1)
  exc::canopen::SdoAbort begin(std::size_t size, bool size_indicated) noexcept override;
  exc::canopen::SdoAbort write(std::span<const std::uint8_t> bytes) noexcept override;
  exc::canopen::SdoAbort finish(std::size_t size) noexcept override;
  void cancel() noexcept override;

 private:
  enum class Pending : std::uint8_t {
    None,
    Stop,
    Clear,
    Start
  };  // a 1F51h write awaiting a verdict
  enum class Watch : std::uint8_t { None, NewFirmware, RolledBack };

  static exc::canopen::SdoAbort filter(void* context, const exc::canopen::Entry& entry,
                                       std::span<const std::uint8_t> value) noexcept;
  exc::canopen::SdoAbort decide(Pending request, std::int64_t now_ns);
  void read_controller(std::uint8_t sub, std::int64_t now_ns);
  void on_read_done(std::int64_t now_ns);
  void watch(std::int64_t now_ns);
  void set_status(exc::canopen::program::FlashError error,
                  exc::canopen::program::FlashDetail detail, bool in_progress = false);
  [[nodiscard]] std::string slot_dir(char slot) const;
  [[nodiscard]] char other_slot() const noexcept { return current_ == 'a' ? 'b' : 'a'; }
  bool switch_to(char slot, std::string& error);
  bool start_current(std::string& error);
  void discard_part();
  void read_software_id();

  exc::canopen::program::Agent& device_;
  FirmwareRunner& runner_;
  AgentConfig config_;
  Log log_;
  exc::canopen::SdoClient client_;
  char current_ = 'a';
  char previous_ = 0;     // the slot to roll back to while a new firmware is watched
  bool running_ = false;  // the firmware was started and not stopped by the agent
  bool cleared_ = false;  // the inactive slot was cleared: a download may begin
  Pending pending_ = Pending::None;
  Watch watch_ = Watch::None;
  std::int64_t watch_deadline_ns_ = 0;
  std::int64_t restarted_ns_ = 0;  // reads started before this say nothing of the new firmware
  bool image_ready_ = false;       // a verified image waits in the inactive slot
  // The download in progress.
  struct Download;
  Download* download_ = nullptr;
  // Controller reads.
  ControllerView view_{};
  std::array<std::uint8_t, 1> read_buffer_{};
  std::uint8_t reading_sub_ = 0;  // 0: no read in flight
  std::int64_t read_started_ns_ = 0;
  std::int64_t next_read_ns_ = 0;
};

}  // namespace exc::fw::update
