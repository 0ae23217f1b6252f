#include "exc/fw/program_agent.hpp"

#include <fcntl.h>
#include <sys/stat.h>
#include <unistd.h>

#include <cerrno>
#include <filesystem>
#include <fstream>
#include <memory>
#include <sstream>
#include <system_error>

namespace exc::fw::update {
namespace {

namespace fs = std::filesystem;
using exc::canopen::Multiplexer;
using exc::canopen::SdoAbort;
using exc::canopen::SdoClientConfig;
using exc::canopen::SdoClientStatus;
using exc::canopen::SdoTransferMode;
using exc::canopen::program::Control;
using exc::canopen::program::FlashDetail;
using exc::canopen::program::FlashError;

constexpr const char* kExecutable = "excavator-fw";
constexpr const char* kPart = "excavator-fw.part";
constexpr const char* kInfo = "info";
constexpr std::uint16_t kControllerStatus = 0x2F00;  // the firmware's status record
constexpr std::uint8_t kStatusState = 1;
constexpr std::uint8_t kStatusWritable = 3;
constexpr std::uint8_t kStateReady = 2;
constexpr std::uint8_t kStateRun = 3;

SdoClientConfig client_config(const AgentConfig& config) {
  SdoClientConfig c;
  c.server_node = config.controller_node;
  c.timeout_ns = config.controller_timeout_ns;
  return c;
}

std::string errno_text() {
  return std::generic_category().message(errno);
}

/// fsync a folder: a rename or a new file in it survives a power cut.
bool sync_folder(const std::string& folder) {
  const int fd = ::open(folder.c_str(), O_RDONLY | O_DIRECTORY | O_CLOEXEC);
  if (fd < 0) {
    return false;
  }
  const bool ok = ::fsync(fd) == 0 || errno == EINVAL;
  ::close(fd);
  return ok;
}

bool write_file(const std::string& path, std::span<const std::uint8_t> bytes, mode_t mode,
                std::string& error) {
  const int fd = ::open(path.c_str(), O_WRONLY | O_CREAT | O_TRUNC | O_CLOEXEC, mode);
  if (fd < 0) {
    error = "cannot create " + path + ": " + errno_text();
    return false;
  }
  std::size_t done = 0;
  while (done < bytes.size()) {
    const ssize_t n = ::write(fd, bytes.data() + done, bytes.size() - done);
    if (n < 0 && errno == EINTR) {
      continue;
    }
    if (n <= 0) {
      error = "cannot write " + path + ": " + errno_text();
      ::close(fd);
      return false;
    }
    done += static_cast<std::size_t>(n);
  }
  if (::fchmod(fd, mode) != 0 || ::fsync(fd) != 0) {
    error = "cannot sync " + path + ": " + errno_text();
    ::close(fd);
    return false;
  }
  ::close(fd);
  return true;
}

std::string info_text(const std::string& version, std::uint32_t software_id) {
  std::ostringstream text;
  text << "version=" << version << "\nsoftware_id=" << software_id << "\n";
  return text.str();
}

FlashDetail detail_of(ImageError error) {
  switch (error) {
    case ImageError::BadMagic:
      return FlashDetail::BadMagic;
    case ImageError::BadHeader:
      return FlashDetail::BadHeader;
    case ImageError::WrongTarget:
    case ImageError::NotExecutable:
      return FlashDetail::WrongTarget;
    case ImageError::Truncated:
      return FlashDetail::Truncated;
    case ImageError::BadSignature:
      return FlashDetail::BadSignature;
    case ImageError::None:
      break;
  }
  return FlashDetail::None;
}

}  // namespace

struct ProgramAgent::Download {
  Download(const PublicKey& key, const std::string& target) : verifier(key, target) {}
  ImageVerifier verifier;
  int fd = -1;
  std::string part;
  std::vector<std::uint8_t> payload;
  std::uint64_t received = 0;
};

ProgramAgent::ProgramAgent(exc::canopen::program::Agent& device, FirmwareRunner& runner,
                           AgentConfig config, Log log)
    : device_(device),
      runner_(runner),
      config_(std::move(config)),
      log_(std::move(log)),
      client_(client_config(config_)) {
  device_.node().sdo().set_domain_sink({exc::canopen::program::kProgramData, 1}, this);
  device_.od().set_write_filter(&ProgramAgent::filter, this);
}

ProgramAgent::~ProgramAgent() {
  device_.node().sdo().set_domain_sink({}, nullptr);  // aborts a transfer in progress
  discard_part();
  device_.od().set_write_filter(nullptr, nullptr);
}

std::string ProgramAgent::slot_dir(char slot) const {
  return (fs::path(config_.slots) / std::string(1, slot)).string();
}

std::uint32_t ProgramAgent::flash_status() const noexcept {
  return device_.storage().app.flash_status;
}

void ProgramAgent::set_status(FlashError error, FlashDetail detail, bool in_progress) {
  device_.storage().app.flash_status =
      exc::canopen::program::flash_status(error, detail, in_progress);
}

void ProgramAgent::read_software_id() {
  std::ifstream info(fs::path(slot_dir(current_)) / kInfo);
  std::string line;
  std::uint32_t id = 0;
  std::string version = "unknown";
  while (std::getline(info, line)) {
    if (line.rfind("software_id=", 0) == 0) {
      id = static_cast<std::uint32_t>(std::stoul(line.substr(12)));
    } else if (line.rfind("version=", 0) == 0) {
      version = line.substr(8);
    }
  }
  device_.storage().app.software_id = id;
  log_("slot " + std::string(1, current_) + " runs version " + version + ", software id " +
       std::to_string(id));
}

bool ProgramAgent::open(const std::string& initial_firmware, bool start_firmware,
                        std::string& error) {
  std::error_code ec;
  fs::create_directories(config_.slots, ec);
  for (const char slot : {'a', 'b'}) {
    fs::create_directories(slot_dir(slot), ec);
    if (ec) {
      error = "cannot create " + slot_dir(slot) + ": " + ec.message();
      return false;
    }
    const fs::path part = fs::path(slot_dir(slot)) / kPart;
    if (fs::exists(part, ec)) {
      fs::remove(part, ec);
      log_("removed a torn download: " + part.string());
    }
  }
  const fs::path link = fs::path(config_.slots) / "current";
  if (!fs::is_symlink(link, ec)) {
    if (initial_firmware.empty()) {
      error = link.string() + ": no current slot (give the installed firmware to start from)";
      return false;
    }
    // Slot a is the installed firmware itself (a link to it), so that a package upgrade takes
    // effect while slot a is current; a download into slot a replaces the link by a file.
    std::error_code link_error;
    const fs::path installed = fs::absolute(initial_firmware, link_error);
    if (link_error || !fs::is_regular_file(installed, link_error)) {
      error = "--initial " + initial_firmware + ": no such file";
      return false;
    }
    const std::string info = info_text("installed", 0);
    const fs::path executable = fs::path(slot_dir('a')) / kExecutable;
    fs::remove(executable, link_error);
    fs::create_symlink(installed, executable, link_error);
    if (link_error) {
      error = "cannot link " + executable.string() + ": " + link_error.message();
      return false;
    }
    if (!write_file((fs::path(slot_dir('a')) / kInfo).string(),
                    {reinterpret_cast<const std::uint8_t*>(info.data()), info.size()}, 0644,
                    error)) {
      return false;
    }
    current_ = 'b';  // switch_to('a') below writes the link
    if (!switch_to('a', error)) {
      return false;
    }
    log_("slot a is the installed firmware " + installed.string());
  }
  const fs::path target = fs::read_symlink(link, ec);
  if (ec || (target != "a" && target != "b")) {
    error = link.string() + ": not a link to slot a or b";
    return false;
  }
  current_ = target.string()[0];
  read_software_id();
  if (start_firmware && !start_current(error)) {
    return false;
  }
  running_ = start_firmware;
  device_.storage().app.control =
      static_cast<std::uint8_t>(start_firmware ? Control::Start : Control::Stop);
  return true;
}

bool ProgramAgent::switch_to(char slot, std::string& error) {
  const fs::path link = fs::path(config_.slots) / "current";
  const fs::path staged = fs::path(config_.slots) / "current.new";
  std::error_code ec;
  fs::remove(staged, ec);
  fs::create_symlink(std::string(1, slot), staged, ec);
  if (!ec) {
    fs::rename(staged, link, ec);  // atomic: the link names one slot or the other
  }
  if (ec) {
    error =
        "cannot point " + link.string() + " at slot " + std::string(1, slot) + ": " + ec.message();
    return false;
  }
  if (!sync_folder(config_.slots)) {
    error = "cannot sync " + config_.slots + ": " + errno_text();
    return false;
  }
  current_ = slot;
  return true;
}

bool ProgramAgent::start_current(std::string& error) {
  const std::string executable = (fs::path(config_.slots) / "current" / kExecutable).string();
  return runner_.restart(executable, error);
}

void ProgramAgent::boot(std::int64_t now_ns) {
  device_.node().boot(now_ns);
}

void ProgramAgent::on_frame(const exc::hal::CanFrame& frame, std::int64_t now_ns) {
  device_.node().on_frame(frame, now_ns);
  client_.on_frame(frame, now_ns);
}

std::size_t ProgramAgent::poll(std::int64_t now_ns, std::span<exc::hal::CanFrame> out) {
  runner_.service();
  if (reading_sub_ != 0 && !client_.busy()) {
    on_read_done(now_ns);
  }
  watch(now_ns);
  std::size_t written = device_.node().poll(now_ns, out);
  written += client_.poll(now_ns, out.subspan(written));
  return written;
}

SdoAbort ProgramAgent::filter(void* context, const exc::canopen::Entry& entry,
                              std::span<const std::uint8_t> value) noexcept {
  auto* self = static_cast<ProgramAgent*>(context);
  if (entry.index != exc::canopen::program::kProgramControl || entry.subindex != 1 ||
      value.size() != 1) {
    return SdoAbort::None;
  }
  if (self->pending_ != Pending::None || self->download_ != nullptr ||
      self->watch_ != Watch::None) {
    return SdoAbort::DeviceState;  // one command at a time, none during a download or a watch
  }
  switch (static_cast<Control>(value[0])) {
    case Control::Stop:
      self->pending_ = Pending::Stop;
      break;
    case Control::Clear:
      self->pending_ = Pending::Clear;
      break;
    case Control::Start:
      self->pending_ = Pending::Start;
      break;
    case Control::Reset:
    default:
      return SdoAbort::InvalidValue;  // reset (2) is not offered: stop, then start
  }
  // The verdict needs the controller's state: read 2F00h sub 3 first (poll() starts it).
  return exc::canopen::kSdoDeferred;
}

void ProgramAgent::read_controller(std::uint8_t sub, std::int64_t now_ns) {
  read_buffer_ = {};
  if (client_.upload({kControllerStatus, sub}, read_buffer_, SdoTransferMode::Auto, now_ns)) {
    reading_sub_ = sub;
    read_started_ns_ = now_ns;
    ++view_.reads;
  }
}

void ProgramAgent::on_read_done(std::int64_t now_ns) {
  const std::uint8_t sub = reading_sub_;
  reading_sub_ = 0;
  // A controller that answers with an abort is running but says nothing: it counts as
  // answered and not writable (refuse), and not READY.
  const bool done = client_.result().status == SdoClientStatus::Done;
  const bool answered = done || client_.result().aborted_by_server;
  view_.answered = answered;
  view_.seen_ns = now_ns;
  if (sub == kStatusState) {
    view_.state = done ? read_buffer_[0] : 0;
  } else if (sub == kStatusWritable) {
    view_.writable = done && read_buffer_[0] != 0;
  }
  if (sub == kStatusWritable && pending_ != Pending::None) {
    const Pending request = pending_;
    pending_ = Pending::None;
    // The tool may have given up meanwhile (its abort, the server's timeout): then nothing is
    // done, as nothing was confirmed.
    if (device_.node().sdo().awaiting_application()) {
      (void)device_.node().sdo().complete_deferred(decide(request, now_ns));
    }
    return;
  }
  if (sub == kStatusState && watch_ != Watch::None && done && read_started_ns_ >= restarted_ns_ &&
      (view_.state == kStateReady || view_.state == kStateRun)) {
    if (watch_ == Watch::NewFirmware) {
      set_status(FlashError::None, FlashDetail::None);
      log_("the new firmware in slot " + std::string(1, current_) + " is READY");
    } else {
      log_("the previous firmware in slot " + std::string(1, current_) + " is READY again");
    }
    watch_ = Watch::None;
    previous_ = 0;
  }
}

SdoAbort ProgramAgent::decide(Pending request, std::int64_t now_ns) {
  // A controller that does not answer is not running (nothing to protect); one that answers
  // must say that parameters may be written: not in RUN, no run requested.
  if (view_.answered && !view_.writable) {
    log_("refused: the controller is in RUN or a run is requested (2F00h sub 3 = 0)");
    return SdoAbort::DeviceState;
  }
  std::string error;
  switch (request) {
    case Pending::Stop:
      runner_.stop();
      running_ = false;
      log_("firmware stopped");
      return SdoAbort::None;
    case Pending::Clear: {
      std::error_code ec;
      const fs::path inactive = slot_dir(other_slot());
      fs::remove(inactive / kExecutable, ec);
      fs::remove(inactive / kInfo, ec);
      image_ready_ = false;
      cleared_ = true;
      set_status(FlashError::None, FlashDetail::None);
      log_("slot " + std::string(1, other_slot()) + " cleared");
      return SdoAbort::None;
    }
    case Pending::Start:
      break;
    case Pending::None:
      return SdoAbort::None;
  }
  if (!image_ready_) {
    if (running_) {
      return SdoAbort::None;  // already running
    }
    if (!start_current(error)) {
      log_("cannot start the firmware: " + error);
      return SdoAbort::CannotStore;
    }
    running_ = true;
    return SdoAbort::None;
  }
  previous_ = current_;
  if (!switch_to(other_slot(), error)) {
    log_(error);
    set_status(FlashError::WriteError, FlashDetail::StorageFailed);
    return SdoAbort::CannotStore;
  }
  image_ready_ = false;
  running_ = true;
  read_software_id();
  restarted_ns_ = now_ns;
  watch_deadline_ns_ = now_ns + config_.ready_timeout_ns;
  next_read_ns_ = now_ns + config_.monitor_period_ns;
  if (!start_current(error)) {
    log_("cannot start the new firmware: " + error);
    watch_deadline_ns_ = now_ns;  // roll back at the next poll
  }
  watch_ = Watch::NewFirmware;
  set_status(FlashError::None, FlashDetail::None, true);
  log_("switched to slot " + std::string(1, current_) + ", waiting for READY");
  return SdoAbort::None;
}

void ProgramAgent::watch(std::int64_t now_ns) {
  if (pending_ != Pending::None) {
    if (reading_sub_ == 0 && !client_.busy()) {
      read_controller(kStatusWritable, now_ns);
    }
    return;
  }
  if (watch_ == Watch::None) {
    return;
  }
  if (now_ns >= watch_deadline_ns_) {
    std::string error;
    if (watch_ == Watch::NewFirmware && previous_ != 0) {
      log_("the new firmware was not READY within the bound: rolling back to slot " +
           std::string(1, previous_));
      const char back = previous_;
      previous_ = 0;
      if (!switch_to(back, error)) {
        log_(error);
        set_status(FlashError::Unspecified, FlashDetail::RollbackFailed);
        watch_ = Watch::None;
        return;
      }
      read_software_id();
      restarted_ns_ = now_ns;
      watch_deadline_ns_ = now_ns + config_.ready_timeout_ns;
      set_status(FlashError::NoValidProgram, FlashDetail::NotReady);
      watch_ = Watch::RolledBack;
      if (!start_current(error)) {
        log_("cannot start the previous firmware: " + error);
        set_status(FlashError::Unspecified, FlashDetail::RollbackFailed);
        watch_ = Watch::None;
      }
      return;
    }
    log_("the previous firmware was not READY within the bound either");
    set_status(FlashError::Unspecified, FlashDetail::RollbackFailed);
    watch_ = Watch::None;
    return;
  }
  if (reading_sub_ == 0 && !client_.busy() && now_ns >= next_read_ns_) {
    read_controller(kStatusState, now_ns);
    next_read_ns_ = now_ns + config_.monitor_period_ns;
  }
}

SdoAbort ProgramAgent::begin(std::size_t size, bool size_indicated) noexcept {
  if (!cleared_ || pending_ != Pending::None || watch_ != Watch::None) {
    set_status(FlashError::NotCleared, FlashDetail::None);
    return SdoAbort::DeviceState;
  }
  if (size_indicated && size > kMaxPayloadBytes + kHeaderBytes + kSignatureBytes) {
    set_status(FlashError::DataFormatError, FlashDetail::BadHeader);
    return SdoAbort::OutOfMemory;
  }
  discard_part();
  image_ready_ = false;
  auto download = std::make_unique<Download>(config_.key, config_.target);
  download->part = (fs::path(slot_dir(other_slot())) / kPart).string();
  download->fd = ::open(download->part.c_str(), O_WRONLY | O_CREAT | O_TRUNC | O_CLOEXEC, 0700);
  if (download->fd < 0) {
    log_("cannot create " + download->part + ": " + errno_text());
    set_status(FlashError::WriteError, FlashDetail::StorageFailed);
    return SdoAbort::HardwareError;
  }
  download_ = download.release();
  set_status(FlashError::None, FlashDetail::None, true);
  log_("download to slot " + std::string(1, other_slot()) + " started" +
       (size_indicated ? " (" + std::to_string(size) + " bytes)" : ""));
  return SdoAbort::None;
}

SdoAbort ProgramAgent::write(std::span<const std::uint8_t> bytes) noexcept {
  if (download_ == nullptr) {
    return SdoAbort::GeneralError;
  }
  download_->received += bytes.size();
  const ImageError error = download_->verifier.feed(bytes, download_->payload);
  if (error != ImageError::None) {
    log_("image refused after " + std::to_string(download_->received) +
         " bytes: " + std::string(image_error_text(error)));
    discard_part();
    set_status(
        error == ImageError::BadMagic ? FlashError::DataFormatUnknown : FlashError::DataFormatError,
        detail_of(error));
    return SdoAbort::CannotStore;
  }
  std::size_t done = 0;
  while (done < download_->payload.size()) {
    const ssize_t n =
        ::write(download_->fd, download_->payload.data() + done, download_->payload.size() - done);
    if (n < 0 && errno == EINTR) {
      continue;
    }
    if (n <= 0) {
      log_("cannot write " + download_->part + ": " + errno_text());
      discard_part();
      set_status(FlashError::WriteError, FlashDetail::StorageFailed);
      return SdoAbort::HardwareError;
    }
    done += static_cast<std::size_t>(n);
  }
  return SdoAbort::None;
}

SdoAbort ProgramAgent::finish(std::size_t size) noexcept {
  if (download_ == nullptr) {
    return SdoAbort::GeneralError;
  }
  const ImageError error = download_->verifier.finish();
  if (error != ImageError::None) {
    log_("image of " + std::to_string(size) +
         " bytes refused: " + std::string(image_error_text(error)));
    discard_part();
    set_status(
        error == ImageError::BadMagic ? FlashError::DataFormatUnknown : FlashError::DataFormatError,
        detail_of(error));
    return SdoAbort::CannotStore;
  }
  const ImageHeader header = *download_->verifier.header();
  const std::string slot = slot_dir(other_slot());
  const std::string executable = (fs::path(slot) / kExecutable).string();
  std::string failure;
  if (::fchmod(download_->fd, 0755) != 0 || ::fsync(download_->fd) != 0) {
    failure = "cannot sync " + download_->part + ": " + errno_text();
  } else if (::rename(download_->part.c_str(), executable.c_str()) != 0) {
    failure = "cannot rename " + download_->part + ": " + errno_text();
  } else {
    const std::string info = info_text(header.version, header.software_id);
    if (write_file((fs::path(slot) / kInfo).string(),
                   {reinterpret_cast<const std::uint8_t*>(info.data()), info.size()}, 0644,
                   failure) &&
        !sync_folder(slot)) {
      failure = "cannot sync " + slot + ": " + errno_text();
    }
  }
  ::close(download_->fd);
  delete download_;
  download_ = nullptr;
  if (!failure.empty()) {
    log_(failure);
    std::error_code ec;
    fs::remove(fs::path(slot) / kPart, ec);
    fs::remove(executable, ec);
    set_status(FlashError::WriteError, FlashDetail::StorageFailed);
    return SdoAbort::HardwareError;
  }
  image_ready_ = true;
  cleared_ = false;  // a further download needs another clear
  set_status(FlashError::None, FlashDetail::None);
  log_("image verified and stored in slot " + std::string(1, other_slot()) + ": version " +
       header.version + ", software id " + std::to_string(header.software_id) + ", " +
       std::to_string(header.payload_size) + " bytes");
  return SdoAbort::None;
}

void ProgramAgent::cancel() noexcept {
  if (download_ != nullptr) {
    log_("download aborted after " + std::to_string(download_->received) +
         " bytes: nothing installed");
    discard_part();
    set_status(FlashError::Unspecified, FlashDetail::Torn);
  }
}

void ProgramAgent::discard_part() {
  if (download_ == nullptr) {
    return;
  }
  if (download_->fd >= 0) {
    ::close(download_->fd);
  }
  (void)::unlink(download_->part.c_str());
  delete download_;
  download_ = nullptr;
}

}  // namespace exc::fw::update
