#pragma once
// SDO server and client (CiA 301 SDO protocols): expedited, segmented and block transfer (with the
// CRC of crc16.hpp, block size negotiation and the protocol switch threshold), upload and
// download, the abort codes of sdo_abort.hpp, and timeouts on both sides.
//
// Both are state machines fed with frames and time: on_frame(frame, now_ns) for every received
// frame, poll(now_ns, out) for what to send. No thread, no blocking, no heap; the same code runs
// in the 1 kHz loop, the lockstep simulator and a host tool.
//
// Bounded traffic: one poll() writes at most min(out.size(), config.max_frames_per_poll) frames.
// Expedited and segmented transfers are request/response, one frame per round trip; block
// transfer sends up to max_frames_per_poll segments per poll (default 4: 4 × 135 bits worst case
// = 540 µs of a 1 Mbit/s bus, see docs/canopen.md). SDO identifiers 0x580+node and 0x600+node
// rank below every PDO (0x180..0x57F) and above the heartbeats (0x700+node): a cycle's SDO
// frames never delay its PDOs on the wire.
//
// Real-time: every method of both classes is noexcept, allocation-free and bounded.
#include <array>
#include <cstddef>
#include <cstdint>
#include <span>

#include "exc/canopen/object_dictionary.hpp"
#include "exc/canopen/sdo_abort.hpp"
#include "exc/canopen/types.hpp"
#include "exc/hal/can_frame.hpp"

namespace exc::canopen {

using exc::hal::CanFrame;

inline constexpr std::uint32_t kSdoRequestBaseId = 0x600;   ///< client → server: + server node
inline constexpr std::uint32_t kSdoResponseBaseId = 0x580;  ///< server → client: + server node
inline constexpr std::uint8_t kSdoDlc = 8;
inline constexpr std::uint8_t kMaxBlockSize = 127;  ///< segments per sub-block (CiA 301)
inline constexpr std::size_t kSegmentBytes = 7;
/// Largest value the server transfers (segmented or block); larger objects are refused with
/// OutOfMemory. Also bounds a block sub-block's buffering.
inline constexpr std::size_t kSdoServerBufferBytes = 1024;

/// Counters of an SDO endpoint since construction.
struct SdoCounters {
  std::uint64_t frames_received = 0;  ///< frames with this endpoint's identifier
  std::uint64_t malformed = 0;        ///< DLC other than 8 or RTR: dropped
  std::uint64_t unexpected = 0;       ///< well-formed but no transfer expects it: dropped
  std::uint64_t transfers_completed = 0;
  std::uint64_t aborts_sent = 0;
  std::uint64_t aborts_received = 0;
  std::uint64_t timeouts = 0;
  std::uint64_t retransmitted_segments = 0;  ///< block segments sent again after an ackseq
  std::uint64_t tx_overflows = 0;            ///< responses dropped at a full queue (a bug)
};

struct SdoServerConfig {
  std::uint8_t node_id = 1;
  /// Silence of the client in a segmented/block transfer before the server aborts [ns].
  std::int64_t timeout_ns = 1'000'000'000;
  /// Silence within a block download sub-block before the server acknowledges what it has,
  /// so the client retransmits the rest [ns] (CANopenNode does the same).
  std::int64_t sub_block_timeout_ns = 100'000'000;
  std::uint8_t block_size = kMaxBlockSize;  ///< largest sub-block the server accepts (1..127)
  bool block_crc = true;                    ///< server supports the block CRC
  std::size_t max_frames_per_poll = 4;
};

/// Receives the download of one DOMAIN object as a stream, so that a value of any size can be
/// written (CiA 302-3 program data, 1F50h sub 1): the server hands over each piece once the
/// protocol confirmed it (a segment, a block sub-block) instead of buffering the whole value.
/// Its calls come from SdoServer::on_frame() and poll(): noexcept and bounded like the server;
/// what a sink does with the bytes (a file, a flash) is its owner's business.
class SdoDomainSink {
 public:
  SdoDomainSink() = default;
  SdoDomainSink(const SdoDomainSink&) = delete;
  SdoDomainSink& operator=(const SdoDomainSink&) = delete;
  SdoDomainSink(SdoDomainSink&&) = delete;
  SdoDomainSink& operator=(SdoDomainSink&&) = delete;
  virtual ~SdoDomainSink() = default;

  /// A download starts: `size` bytes when the client indicated it (`size_indicated`), else 0.
  /// None accepts; any other code refuses the transfer with that abort.
  virtual SdoAbort begin(std::size_t size, bool size_indicated) noexcept = 0;
  /// The next bytes of the value, in order, each byte once. A refusal aborts the transfer.
  virtual SdoAbort write(std::span<const std::uint8_t> bytes) noexcept = 0;
  /// Every byte arrived: `size` in all, the indicated size and (block transfer) the CRC checked.
  /// None confirms the transfer to the client, anything else aborts it with that code.
  virtual SdoAbort finish(std::size_t size) noexcept = 0;
  /// The transfer ended without finish(): aborted by either side, timed out, the server disabled.
  virtual void cancel() noexcept = 0;
};

/// The SDO server of one node, serving one ObjectDictionary (default SDO: COB-IDs 0x600+node in,
/// 0x580+node out) and optionally an extension dictionary for the objects the first lacks (an
/// application's objects built at configuration time: the firmware's configuration parameters).
/// Writes go through ObjectDictionary::write() (access, length, limits, the device's write
/// filter, the entry's validator), so an SDO can never store what the table refuses.
///
/// Deferred writes: when the filter or validator answers kSdoDeferred, the server keeps the value
/// and the transfer's final response and waits (awaiting_application()) until the owner calls
/// complete_deferred() with the verdict; the client sees the response or the abort then. If no
/// verdict comes within config.timeout_ns, the server aborts with CannotStore (0800 0020h).
class SdoServer {
 public:
  SdoServer(ObjectDictionary& od, const SdoServerConfig& config) noexcept;

  /// Feed a received frame. Returns true when it had this server's request identifier (then it
  /// is consumed, even when malformed or refused).
  bool on_frame(const CanFrame& frame, std::int64_t now_ns) noexcept;
  /// Responses, block segments and timeout aborts due now; returns how many were written.
  std::size_t poll(std::int64_t now_ns, std::span<CanFrame> out) noexcept;

  /// Configuration time: serve `extension`'s objects too (those the node's own dictionary lacks);
  /// nullptr: none. It must outlive the server.
  void set_extension(ObjectDictionary* extension) noexcept { extension_ = extension; }
  /// Configuration time: downloads to `object` (a writable DOMAIN entry of the dictionary) go to
  /// `sink` as a stream, of any size, instead of through ObjectDictionary::write(); nullptr: none.
  /// The sink must outlive the server or be replaced first: a streamed transfer in progress is
  /// aborted (0800 0000h, the old sink's cancel()). Uploads of the object are served from the
  /// dictionary.
  void set_domain_sink(Multiplexer object, SdoDomainSink* sink) noexcept;
  /// A deferred write waits for complete_deferred().
  [[nodiscard]] bool awaiting_application() const noexcept {
    return state_ == State::AwaitApplication;
  }
  /// The verdict on the deferred write: None stores the value (ObjectDictionary::accept_deferred)
  /// and sends the transfer's final response, anything else aborts with that code. Returns
  /// false, doing nothing, when no write waits (it was aborted by the client, timed out or the
  /// server was disabled meanwhile): then the owner must not apply the value either.
  bool complete_deferred(SdoAbort verdict) noexcept;

  /// SDO is served only in NMT Pre-operational and Operational (CiA 301; CANopenNode too);
  /// disabling drops a transfer in progress without a frame.
  void set_enabled(bool enabled) noexcept;
  [[nodiscard]] bool enabled() const noexcept { return enabled_; }
  [[nodiscard]] bool busy() const noexcept { return state_ != State::Idle; }
  [[nodiscard]] const SdoCounters& counters() const noexcept { return counters_; }
  /// The abort code this server sent last (None before any).
  [[nodiscard]] SdoAbort last_abort() const noexcept { return last_abort_; }

 private:
  enum class State : std::uint8_t {
    Idle,
    DownloadSegment,
    UploadSegment,
    BlockDownloadSubBlock,
    BlockDownloadEnd,
    BlockUploadStart,
    BlockUploadSubBlock,
    BlockUploadAwaitAck,
    BlockUploadEnd,
    AwaitApplication,  // a deferred write waits for complete_deferred()
  };

  void handle_idle(const CanFrame& frame) noexcept;
  void initiate_download(const CanFrame& frame) noexcept;
  void download_segment(const CanFrame& frame) noexcept;
  void initiate_upload(const CanFrame& frame, bool block, std::uint8_t pst) noexcept;
  void upload_segment(const CanFrame& frame) noexcept;
  void initiate_block_download(const CanFrame& frame) noexcept;
  void block_download_segment(const CanFrame& frame) noexcept;
  void acknowledge_sub_block() noexcept;
  void end_block_download(const CanFrame& frame) noexcept;
  void block_upload_ack(const CanFrame& frame) noexcept;
  void send_block_segments(std::span<CanFrame> out, std::size_t& written,
                           std::size_t limit) noexcept;
  [[nodiscard]] SdoAbort select(const CanFrame& frame, bool for_write) noexcept;
  [[nodiscard]] std::uint8_t next_block_size() const noexcept;
  /// Write the transfer's `size` bytes; on success respond `response`. Deferred: wait.
  void finish_write(std::size_t size, const std::array<std::uint8_t, 8>& response) noexcept;
  /// A segmented or block download's limit_ from size_indicated_, size_ and the entry: a
  /// streamed object (its sink begun) takes any size, a buffered one its type's size or its
  /// capacity, within the buffer. False after aborting.
  [[nodiscard]] bool set_download_limit() noexcept;
  /// Streaming: begin the sink's transfer (size_, size_indicated_); false when it refused.
  [[nodiscard]] bool begin_stream() noexcept;
  /// Streaming: hand `bytes` to the sink (and the running CRC); false when it refused.
  [[nodiscard]] bool stream(std::span<const std::uint8_t> bytes) noexcept;
  void finish_stream(std::size_t size, const std::array<std::uint8_t, 8>& response) noexcept;
  void cancel_stream() noexcept;
  void abort(SdoAbort code) noexcept;
  void respond(const std::array<std::uint8_t, 8>& data) noexcept;
  [[nodiscard]] std::array<std::uint8_t, 8> header(std::uint8_t command) const noexcept;

  ObjectDictionary& od_;
  ObjectDictionary* extension_ = nullptr;
  ObjectDictionary* target_ = &od_;  // the dictionary of the transfer's entry
  SdoServerConfig config_;
  State state_ = State::Idle;
  bool enabled_ = true;
  const Entry* entry_ = nullptr;
  Multiplexer mux_{};
  std::array<std::uint8_t, kSdoServerBufferBytes + kSegmentBytes> buffer_{};
  std::size_t size_ = 0;  // indicated (download) or actual (upload) size
  bool size_indicated_ = false;
  std::size_t limit_ = 0;   // most bytes this download may bring
  std::size_t offset_ = 0;  // bytes received (download) or sent and acknowledged (upload)
  std::uint8_t toggle_ = 0;
  bool crc_ = false;
  std::uint8_t block_size_ = 0;
  std::uint8_t sequence_ = 0;  // last good seqno received / seqno sent in this sub-block
  bool last_segment_ = false;  // block: the segment with c = 1 was received in order / sent
  bool silence_acknowledged_ = false;
  std::int64_t last_activity_ns_ = 0;
  std::array<std::uint8_t, 8> deferred_response_{};
  std::size_t deferred_size_ = 0;
  std::array<CanFrame, 4> tx_{};
  std::size_t tx_head_ = 0;
  std::size_t tx_count_ = 0;
  SdoCounters counters_{};
  SdoAbort last_abort_ = SdoAbort::None;
  SdoDomainSink* sink_ = nullptr;
  Multiplexer sink_object_{};
  bool streaming_ = false;        // this transfer goes to sink_
  std::uint16_t stream_crc_ = 0;  // block CRC of the bytes streamed so far
  std::size_t pending_ = 0;       // streaming: bytes of the last sub-block not yet streamed
};

struct SdoClientConfig {
  std::uint8_t server_node = 1;
  /// Wait for each server response (and, in a block upload, each sub-block) before aborting
  /// with Timeout [ns].
  std::int64_t timeout_ns = 500'000'000;
  /// Silence within a block upload sub-block before the client acknowledges what it has [ns].
  std::int64_t sub_block_timeout_ns = 100'000'000;
  std::uint8_t block_size = kMaxBlockSize;  ///< sub-block size the client asks for (1..127)
  bool block_crc = true;                    ///< client supports the block CRC
  /// Block upload: values of at most this many bytes may be sent by the server as a normal
  /// upload instead (CiA 301 pst); 0 = never.
  std::uint8_t protocol_switch_threshold = 0;
  std::size_t max_frames_per_poll = 4;
};

enum class SdoTransferMode : std::uint8_t {
  Auto,       ///< download: expedited up to 4 bytes, segmented above; upload: as the server likes
  Expedited,  ///< download of 1..4 bytes only
  Segmented,  ///< download segmented even when 4 bytes or fewer
  Block,      ///< block download / block upload
};

enum class SdoClientStatus : std::uint8_t { Idle, Busy, Done, Aborted };

struct SdoClientResult {
  SdoClientStatus status = SdoClientStatus::Idle;
  SdoAbort abort = SdoAbort::None;
  bool aborted_by_server = false;  ///< the abort code came from the server
  Multiplexer object{};
  std::size_t size = 0;  ///< bytes transferred (upload: written to the destination)
};

/// An SDO client talking to one server. One transfer at a time; the data of a download and the
/// destination of an upload are the caller's and must stay valid until the transfer ends.
class SdoClient {
 public:
  explicit SdoClient(const SdoClientConfig& config) noexcept;

  /// Start writing `data` to the server's object. False (nothing started) when a transfer is in
  /// progress, `data` is empty for Expedited, or longer than 4 bytes for Expedited.
  bool download(Multiplexer object, std::span<const std::uint8_t> data, SdoTransferMode mode,
                std::int64_t now_ns) noexcept;
  /// Start reading the server's object into `destination`. Block mode uses block upload; the
  /// other modes a normal upload (the server picks expedited or segmented).
  bool upload(Multiplexer object, std::span<std::uint8_t> destination, SdoTransferMode mode,
              std::int64_t now_ns) noexcept;
  /// Abort the transfer in progress with `code` (the abort frame goes out at the next poll).
  void abort(SdoAbort code) noexcept;

  /// Feed a received frame. True when it had this client's response identifier.
  bool on_frame(const CanFrame& frame, std::int64_t now_ns) noexcept;
  /// Requests, segments and aborts due now; returns how many were written (see the bound above).
  std::size_t poll(std::int64_t now_ns, std::span<CanFrame> out) noexcept;

  [[nodiscard]] bool busy() const noexcept { return result_.status == SdoClientStatus::Busy; }
  /// A request, segment or abort is waiting for the next poll() with room for it.
  [[nodiscard]] bool has_pending() const noexcept { return has_pending_; }
  [[nodiscard]] const SdoClientResult& result() const noexcept { return result_; }
  [[nodiscard]] const SdoCounters& counters() const noexcept { return counters_; }
  [[nodiscard]] const SdoClientConfig& config() const noexcept { return config_; }

 private:
  enum class State : std::uint8_t {
    Idle,
    DownloadInitiate,
    DownloadSegment,
    UploadInitiate,
    UploadSegment,
    BlockDownloadInitiate,
    BlockDownloadSubBlock,
    BlockDownloadAwaitAck,
    BlockDownloadEnd,
    BlockUploadInitiate,
    BlockUploadSubBlock,
    BlockUploadEnd,
  };

  bool start(Multiplexer object, std::int64_t now_ns) noexcept;
  void handle(const CanFrame& frame) noexcept;
  void on_upload_initiate(const std::array<std::uint8_t, 8>& data) noexcept;
  void on_upload_segment(const std::array<std::uint8_t, 8>& data) noexcept;
  void on_block_upload_segment(const std::array<std::uint8_t, 8>& data) noexcept;
  void on_block_upload_end(const std::array<std::uint8_t, 8>& data) noexcept;
  void on_block_download_ack(const std::array<std::uint8_t, 8>& data) noexcept;
  void queue_download_segment() noexcept;
  void queue_block_upload_ack() noexcept;
  void send_block_segments(std::int64_t now_ns, std::span<CanFrame> out, std::size_t& written,
                           std::size_t limit) noexcept;
  [[nodiscard]] bool matches(const std::array<std::uint8_t, 8>& data) const noexcept;
  void queue(const std::array<std::uint8_t, 8>& data, bool expect_response) noexcept;
  void finish(std::size_t size) noexcept;
  void fail(SdoAbort code, bool send_frame) noexcept;
  [[nodiscard]] std::array<std::uint8_t, 8> header(std::uint8_t command) const noexcept;

  SdoClientConfig config_;
  State state_ = State::Idle;
  SdoClientResult result_{};
  std::span<const std::uint8_t> source_;
  std::span<std::uint8_t> destination_;
  std::size_t size_ = 0;  // download: bytes to send; upload: indicated size
  bool size_indicated_ = false;
  bool expedited_ = false;
  std::size_t offset_ = 0;  // bytes sent/received (block: acknowledged)
  std::uint8_t toggle_ = 0;
  bool crc_ = false;
  std::uint8_t block_size_ = 0;
  std::uint8_t sequence_ = 0;  // seqno sent (download) / last good received (upload)
  bool last_segment_ = false;
  bool done_after_send_ = false;  // the pending frame ends the transfer (block upload 0xA1)
  std::array<std::uint8_t, 8> pending_{};
  bool has_pending_ = false;
  bool pending_expects_response_ = false;
  std::int64_t deadline_ns_ = 0;  // waiting for the server until then (0: not waiting)
  std::int64_t last_segment_ns_ = 0;
  std::int64_t now_ns_ = 0;
  SdoCounters counters_{};
};

}  // namespace exc::canopen
