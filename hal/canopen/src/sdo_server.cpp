#include <algorithm>
#include <cstring>

#include "exc/canopen/crc16.hpp"
#include "exc/canopen/sdo.hpp"

namespace exc::canopen {
namespace {

// Command bytes (CiA 301 SDO protocols): bits 7..5 are the command specifier.
constexpr std::uint8_t kAbort = 0x80;
constexpr std::uint8_t kCcsDownloadSegment = 0;
constexpr std::uint8_t kCcsInitiateDownload = 1;
constexpr std::uint8_t kCcsInitiateUpload = 2;
constexpr std::uint8_t kCcsBlockUpload = 5;
constexpr std::uint8_t kCcsBlockDownload = 6;

constexpr std::uint8_t specifier(std::uint8_t command) noexcept {
  return static_cast<std::uint8_t>(command >> 5U);
}

/// Most bytes a streamed download without an indicated size may bring (SDO sizes are 32-bit).
constexpr std::size_t kStreamLimitBytes = 0xFFFFFFFFU;

}  // namespace

SdoServer::SdoServer(ObjectDictionary& od, const SdoServerConfig& config) noexcept
    : od_(od), config_(config) {
  config_.block_size = std::clamp<std::uint8_t>(config_.block_size, 1, kMaxBlockSize);
  config_.max_frames_per_poll = std::max<std::size_t>(config_.max_frames_per_poll, 1);
}

void SdoServer::set_enabled(bool enabled) noexcept {
  enabled_ = enabled;
  if (!enabled) {
    cancel_stream();
    state_ = State::Idle;
    tx_count_ = 0;
  }
}

std::array<std::uint8_t, 8> SdoServer::header(std::uint8_t command) const noexcept {
  std::array<std::uint8_t, 8> data{};
  data[0] = command;
  put_u16(&data[1], mux_.index);
  data[3] = mux_.subindex;
  return data;
}

void SdoServer::respond(const std::array<std::uint8_t, 8>& data) noexcept {
  if (tx_count_ == tx_.size()) {
    ++counters_.tx_overflows;
    return;
  }
  CanFrame& frame = tx_[(tx_head_ + tx_count_) % tx_.size()];
  frame = CanFrame{};
  frame.id = kSdoResponseBaseId + config_.node_id;
  frame.dlc = kSdoDlc;
  std::memcpy(frame.data.data(), data.data(), data.size());
  ++tx_count_;
}

void SdoServer::abort(SdoAbort code) noexcept {
  std::array<std::uint8_t, 8> data = header(kAbort);
  put_u32(&data[4], static_cast<std::uint32_t>(code));
  respond(data);
  ++counters_.aborts_sent;
  last_abort_ = code;
  state_ = State::Idle;
  cancel_stream();
}

void SdoServer::set_domain_sink(Multiplexer object, SdoDomainSink* sink) noexcept {
  if (streaming_) {
    abort(SdoAbort::GeneralError);
  }
  sink_object_ = object;
  sink_ = sink;
}

bool SdoServer::set_download_limit() noexcept {
  if (sink_ != nullptr && mux_ == sink_object_) {
    limit_ = size_indicated_ ? size_ : kStreamLimitBytes;
    return begin_stream();
  }
  const std::size_t fixed = fixed_size(entry_->type);
  const std::size_t expected = fixed != 0 ? fixed : entry_->capacity;
  if (size_indicated_) {
    if (size_ > expected) {
      abort(SdoAbort::LengthTooHigh);
      return false;
    }
    if (!is_variable_length(entry_->type) && size_ < expected) {
      abort(SdoAbort::LengthTooLow);
      return false;
    }
  }
  limit_ = size_indicated_ ? size_ : expected;
  if (limit_ > kSdoServerBufferBytes) {
    abort(SdoAbort::OutOfMemory);
    return false;
  }
  return true;
}

void SdoServer::cancel_stream() noexcept {
  if (streaming_) {
    streaming_ = false;
    if (sink_ != nullptr) {  // always set while streaming (set_domain_sink aborts first)
      sink_->cancel();
    }
  }
}

bool SdoServer::begin_stream() noexcept {
  stream_crc_ = 0;
  if (const SdoAbort refused = sink_->begin(size_indicated_ ? size_ : 0, size_indicated_);
      refused != SdoAbort::None) {
    abort(refused);
    return false;
  }
  streaming_ = true;
  return true;
}

bool SdoServer::stream(std::span<const std::uint8_t> bytes) noexcept {
  stream_crc_ = crc16(bytes, stream_crc_);
  if (const SdoAbort refused = sink_->write(bytes); refused != SdoAbort::None) {
    abort(refused);
    return false;
  }
  return true;
}

void SdoServer::finish_stream(std::size_t size,
                              const std::array<std::uint8_t, 8>& response) noexcept {
  streaming_ = false;  // finish() ends the sink's transfer either way: no cancel() after it
  if (const SdoAbort refused = sink_->finish(size); refused != SdoAbort::None) {
    abort(refused);
    return;
  }
  ++counters_.transfers_completed;
  state_ = State::Idle;
  respond(response);
}

SdoAbort SdoServer::select(const CanFrame& frame, bool for_write) noexcept {
  mux_ = {get_u16(&frame.data[1]), frame.data[3]};
  entry_ = nullptr;
  target_ = &od_;
  SdoAbort miss = od_.locate(mux_.index, mux_.subindex, entry_);
  if (miss == SdoAbort::NoObject && extension_ != nullptr) {
    target_ = extension_;
    miss = extension_->locate(mux_.index, mux_.subindex, entry_);
  }
  if (miss != SdoAbort::None) {
    return miss;
  }
  if (for_write && !writable(entry_->access)) {
    return SdoAbort::ReadOnly;
  }
  if (!for_write && !readable(entry_->access)) {
    return SdoAbort::WriteOnly;
  }
  return SdoAbort::None;
}

bool SdoServer::on_frame(const CanFrame& frame, std::int64_t now_ns) noexcept {
  if (frame.extended() || frame.error() || frame.id != kSdoRequestBaseId + config_.node_id) {
    return false;
  }
  ++counters_.frames_received;
  if (frame.remote() || frame.dlc != kSdoDlc) {
    ++counters_.malformed;
    return true;
  }
  if (!enabled_) {
    ++counters_.unexpected;
    return true;
  }
  last_activity_ns_ = now_ns;
  silence_acknowledged_ = false;
  const std::uint8_t command = frame.data[0];
  if (command == kAbort) {
    // An abort from the client ends any transfer; in a block download sub-block 0x80 would be
    // seqno 0 with c = 1, which is no valid segment either.
    if (state_ != State::Idle) {
      ++counters_.aborts_received;
      state_ = State::Idle;
      cancel_stream();
    } else {
      ++counters_.unexpected;
    }
    return true;
  }
  switch (state_) {
    case State::Idle:
      handle_idle(frame);
      break;
    case State::DownloadSegment:
      if (specifier(command) == kCcsDownloadSegment) {
        download_segment(frame);
      } else {
        abort(SdoAbort::CommandSpecifier);
      }
      break;
    case State::UploadSegment:
      if ((command & 0xEFU) == 0x60U) {
        upload_segment(frame);
      } else {
        abort(SdoAbort::CommandSpecifier);
      }
      break;
    case State::BlockDownloadSubBlock:
      block_download_segment(frame);
      break;
    case State::BlockDownloadEnd:
      if ((command & 0xE3U) == 0xC1U) {
        end_block_download(frame);
      } else {
        abort(SdoAbort::CommandSpecifier);
      }
      break;
    case State::BlockUploadStart:
      if (command == 0xA3U) {
        state_ = State::BlockUploadSubBlock;
        sequence_ = 0;
        last_segment_ = false;
      } else {
        abort(SdoAbort::CommandSpecifier);
      }
      break;
    case State::BlockUploadSubBlock:
    case State::BlockUploadAwaitAck:
      if (command == 0xA2U) {
        block_upload_ack(frame);
      } else {
        abort(SdoAbort::CommandSpecifier);
      }
      break;
    case State::BlockUploadEnd:
      if (command == 0xA1U) {
        state_ = State::Idle;
        ++counters_.transfers_completed;
      } else {
        abort(SdoAbort::CommandSpecifier);
      }
      break;
    case State::AwaitApplication:
      abort(SdoAbort::CommandSpecifier);  // the client speaks before the response: no protocol
      break;
  }
  return true;
}

void SdoServer::handle_idle(const CanFrame& frame) noexcept {
  const std::uint8_t command = frame.data[0];
  switch (specifier(command)) {
    case kCcsInitiateDownload:
      initiate_download(frame);
      return;
    case kCcsInitiateUpload:
      initiate_upload(frame, false, 0);
      return;
    case kCcsBlockDownload:
      if ((command & 0x01U) == 0) {  // cs = 0: initiate
        initiate_block_download(frame);
        return;
      }
      break;
    case kCcsBlockUpload:
      if ((command & 0x03U) == 0) {  // cs = 0: initiate
        initiate_upload(frame, true, frame.data[5]);
        return;
      }
      break;
    default:
      break;
  }
  mux_ = {get_u16(&frame.data[1]), frame.data[3]};
  abort(SdoAbort::CommandSpecifier);
}

void SdoServer::finish_write(std::size_t size,
                             const std::array<std::uint8_t, 8>& response) noexcept {
  const SdoAbort refused = target_->write(*entry_, {buffer_.data(), size});
  if (refused == kSdoDeferred) {
    deferred_size_ = size;
    deferred_response_ = response;
    state_ = State::AwaitApplication;
    return;
  }
  if (refused != SdoAbort::None) {
    abort(refused);
    return;
  }
  ++counters_.transfers_completed;
  state_ = State::Idle;
  respond(response);  // confirmed only once the value is written
}

bool SdoServer::complete_deferred(SdoAbort verdict) noexcept {
  if (state_ != State::AwaitApplication) {
    return false;
  }
  if (verdict != SdoAbort::None) {
    abort(verdict);
    return true;
  }
  target_->accept_deferred(*entry_, {buffer_.data(), deferred_size_});
  ++counters_.transfers_completed;
  state_ = State::Idle;
  respond(deferred_response_);
  return true;
}

void SdoServer::initiate_download(const CanFrame& frame) noexcept {
  const std::uint8_t command = frame.data[0];
  if (const SdoAbort refused = select(frame, true); refused != SdoAbort::None) {
    abort(refused);
    return;
  }
  const bool expedited = (command & 0x02U) != 0;
  const bool size_indicated = (command & 0x01U) != 0;
  const std::size_t fixed = fixed_size(entry_->type);
  const bool to_sink = sink_ != nullptr && mux_ == sink_object_;
  if (expedited) {
    std::size_t size = 4;
    if (size_indicated) {
      size = 4U - ((command >> 2U) & 0x03U);
    } else if (fixed != 0 && fixed < 4) {
      size = fixed;  // no size given: the object's own (as CANopenNode)
    }
    if (to_sink) {
      size_ = size;
      size_indicated_ = true;
      if (begin_stream() && stream({&frame.data[4], size})) {
        finish_stream(size, header(0x60));
      }
      return;
    }
    std::memcpy(buffer_.data(), &frame.data[4], size);
    finish_write(size, header(0x60));
    return;
  }
  size_indicated_ = size_indicated;
  size_ = size_indicated ? get_u32(&frame.data[4]) : 0;
  if (!set_download_limit()) {
    return;
  }
  offset_ = 0;
  toggle_ = 0;
  state_ = State::DownloadSegment;
  respond(header(0x60));
}

void SdoServer::download_segment(const CanFrame& frame) noexcept {
  const std::uint8_t command = frame.data[0];
  const auto toggle = static_cast<std::uint8_t>((command >> 4U) & 1U);
  if (toggle != toggle_) {
    abort(SdoAbort::ToggleBit);
    return;
  }
  const std::size_t count = 7U - ((command >> 1U) & 0x07U);
  const bool last = (command & 0x01U) != 0;
  if (offset_ + count > limit_) {
    abort(SdoAbort::LengthTooHigh);
    return;
  }
  if (streaming_) {
    if (!stream({&frame.data[1], count})) {
      return;
    }
  } else {
    std::memcpy(buffer_.data() + offset_, &frame.data[1], count);
  }
  offset_ += count;
  std::array<std::uint8_t, 8> data{};
  data[0] = static_cast<std::uint8_t>(0x20U | (static_cast<unsigned>(toggle) << 4U));
  if (last) {
    if (size_indicated_ && offset_ != size_) {
      abort(offset_ < size_ ? SdoAbort::LengthTooLow : SdoAbort::LengthTooHigh);
      return;
    }
    if (streaming_) {
      finish_stream(offset_, data);
    } else {
      finish_write(offset_, data);
    }
    return;
  }
  respond(data);
  toggle_ ^= 1U;
}

void SdoServer::initiate_upload(const CanFrame& frame, bool block, std::uint8_t pst) noexcept {
  const std::uint8_t command = frame.data[0];
  if (const SdoAbort refused = select(frame, false); refused != SdoAbort::None) {
    abort(refused);
    return;
  }
  size_ = target_->size_of(*entry_);
  if (size_ > kSdoServerBufferBytes) {
    abort(SdoAbort::OutOfMemory);
    return;
  }
  // Snapshot: the value cannot change under a running transfer.
  const std::span<const std::uint8_t> value = target_->bytes(*entry_);
  if (!value.empty()) {
    std::memcpy(buffer_.data(), value.data(), value.size());
  }
  offset_ = 0;
  toggle_ = 0;
  if (block) {
    const std::uint8_t requested = frame.data[4];
    if (requested < 1 || requested > kMaxBlockSize) {
      abort(SdoAbort::InvalidBlockSize);
      return;
    }
    if (pst == 0 || size_ > pst) {
      crc_ = (command & 0x04U) != 0 && config_.block_crc;
      block_size_ = requested;
      std::array<std::uint8_t, 8> data =
          header(static_cast<std::uint8_t>(0xC2U | (config_.block_crc ? 0x04U : 0U)));
      put_u32(&data[4], static_cast<std::uint32_t>(size_));
      respond(data);
      state_ = State::BlockUploadStart;
      return;
    }
    // Protocol switch (CiA 301): small enough for a normal upload.
  }
  if (size_ >= 1 && size_ <= 4) {
    std::array<std::uint8_t, 8> data =
        header(static_cast<std::uint8_t>(0x43U | ((4U - size_) << 2U)));
    std::memcpy(&data[4], buffer_.data(), size_);
    respond(data);
    ++counters_.transfers_completed;
    state_ = State::Idle;
    return;
  }
  std::array<std::uint8_t, 8> data = header(0x41);
  put_u32(&data[4], static_cast<std::uint32_t>(size_));
  respond(data);
  state_ = State::UploadSegment;
}

void SdoServer::upload_segment(const CanFrame& frame) noexcept {
  const auto toggle = static_cast<std::uint8_t>((frame.data[0] >> 4U) & 1U);
  if (toggle != toggle_) {
    abort(SdoAbort::ToggleBit);
    return;
  }
  const std::size_t count = std::min(kSegmentBytes, size_ - offset_);
  const bool last = offset_ + count >= size_;
  std::array<std::uint8_t, 8> data{};
  data[0] = static_cast<std::uint8_t>((static_cast<unsigned>(toggle) << 4U) | ((7U - count) << 1U) |
                                      (last ? 1U : 0U));
  std::memcpy(&data[1], buffer_.data() + offset_, count);
  respond(data);
  offset_ += count;
  toggle_ ^= 1U;
  if (last) {
    ++counters_.transfers_completed;
    state_ = State::Idle;
  }
}

std::uint8_t SdoServer::next_block_size() const noexcept {
  const std::size_t room = (limit_ - std::min(offset_, limit_)) / kSegmentBytes + 1;
  return static_cast<std::uint8_t>(
      std::clamp<std::size_t>(room, 1, std::size_t{config_.block_size}));
}

void SdoServer::initiate_block_download(const CanFrame& frame) noexcept {
  const std::uint8_t command = frame.data[0];
  if (const SdoAbort refused = select(frame, true); refused != SdoAbort::None) {
    abort(refused);
    return;
  }
  size_indicated_ = (command & 0x02U) != 0;
  size_ = size_indicated_ ? get_u32(&frame.data[4]) : 0;
  if (!set_download_limit()) {
    return;
  }
  crc_ = (command & 0x04U) != 0 && config_.block_crc;
  offset_ = 0;
  sequence_ = 0;
  last_segment_ = false;
  block_size_ = next_block_size();
  std::array<std::uint8_t, 8> data =
      header(static_cast<std::uint8_t>(0xA0U | (config_.block_crc ? 0x04U : 0U)));
  data[4] = block_size_;
  respond(data);
  state_ = State::BlockDownloadSubBlock;
}

void SdoServer::block_download_segment(const CanFrame& frame) noexcept {
  const std::uint8_t command = frame.data[0];
  const auto seqno = static_cast<std::uint8_t>(command & 0x7FU);
  const bool last = (command & 0x80U) != 0;
  if (seqno == sequence_ + 1 && seqno <= block_size_) {
    const std::size_t in_sub_block = (seqno - 1U) * kSegmentBytes;
    const std::size_t at = offset_ + in_sub_block;
    if (at > 0 && at >= limit_) {
      abort(SdoAbort::LengthTooHigh);
      return;
    }
    // Streaming: the buffer holds this sub-block only (127 × 7 bytes at most).
    std::memcpy(buffer_.data() + (streaming_ ? in_sub_block : at), &frame.data[1], kSegmentBytes);
    sequence_ = seqno;
    if (last) {
      last_segment_ = true;
      acknowledge_sub_block();
    } else if (seqno == block_size_) {
      acknowledge_sub_block();
    }
  } else if (seqno != sequence_ && sequence_ != 0) {
    // A segment is missing: acknowledge up to the last good one; the client resends the rest.
    acknowledge_sub_block();
  }
  // Otherwise a duplicate, or the sub-block did not start yet: ignored.
}

void SdoServer::acknowledge_sub_block() noexcept {
  std::array<std::uint8_t, 8> data{};
  data[0] = 0xA2;
  data[1] = sequence_;
  const std::size_t confirmed = std::size_t{sequence_} * kSegmentBytes;
  // Streaming: the sub-block's bytes are final now, except the last segment's padding, which
  // only the end frame tells: the last sub-block waits in the buffer for end_block_download().
  if (streaming_ && !last_segment_ && confirmed > 0 && !stream({buffer_.data(), confirmed})) {
    return;
  }
  pending_ = last_segment_ ? confirmed : 0;
  offset_ += confirmed;
  sequence_ = 0;
  block_size_ = next_block_size();
  data[2] = block_size_;
  respond(data);
  if (last_segment_) {
    state_ = State::BlockDownloadEnd;
  }
}

void SdoServer::end_block_download(const CanFrame& frame) noexcept {
  const std::size_t unused = (frame.data[0] >> 2U) & 0x07U;
  if (unused > offset_ || (unused == kSegmentBytes && offset_ != kSegmentBytes)) {
    abort(SdoAbort::CommandSpecifier);
    return;
  }
  const std::size_t size = offset_ - unused;
  if (size > limit_) {
    abort(SdoAbort::LengthTooHigh);
    return;
  }
  if (size_indicated_ && size != size_) {
    abort(size < size_ ? SdoAbort::LengthTooLow : SdoAbort::LengthTooHigh);
    return;
  }
  std::array<std::uint8_t, 8> data{};
  data[0] = 0xA1;
  if (streaming_) {
    // The last sub-block, less the padding; unused <= 7 <= pending_ by the checks above unless
    // the last sub-block was empty (a zero-length value: nothing pending, unused 0).
    const std::size_t tail = pending_ - std::min(unused, pending_);
    if (tail > 0 && !stream({buffer_.data(), tail})) {
      return;
    }
    if (crc_ && stream_crc_ != get_u16(&frame.data[1])) {
      abort(SdoAbort::CrcError);
      return;
    }
    finish_stream(size, data);
    return;
  }
  if (crc_ && crc16({buffer_.data(), size}) != get_u16(&frame.data[1])) {
    abort(SdoAbort::CrcError);
    return;
  }
  finish_write(size, data);
}

void SdoServer::block_upload_ack(const CanFrame& frame) noexcept {
  const std::uint8_t acknowledged = frame.data[1];
  const std::uint8_t requested = frame.data[2];
  if (requested < 1 || requested > kMaxBlockSize) {
    abort(SdoAbort::InvalidBlockSize);
    return;
  }
  if (acknowledged > sequence_) {
    abort(SdoAbort::InvalidSequenceNumber);
    return;
  }
  counters_.retransmitted_segments += sequence_ - acknowledged;
  if (last_segment_ && acknowledged == sequence_) {
    // Every segment, the last included, arrived: end with the CRC of the whole value.
    const std::size_t in_last = size_ == 0 ? 0 : ((size_ - 1) % kSegmentBytes) + 1;
    std::array<std::uint8_t, 8> data{};
    data[0] = static_cast<std::uint8_t>(0xC1U | ((kSegmentBytes - in_last) << 2U));
    put_u16(&data[1], crc_ ? crc16({buffer_.data(), size_}) : 0);
    respond(data);
    state_ = State::BlockUploadEnd;
    return;
  }
  offset_ = std::min(size_, offset_ + std::size_t{acknowledged} * kSegmentBytes);
  last_segment_ = false;
  block_size_ = requested;
  sequence_ = 0;
  state_ = State::BlockUploadSubBlock;
}

void SdoServer::send_block_segments(std::span<CanFrame> out, std::size_t& written,
                                    std::size_t limit) noexcept {
  while (state_ == State::BlockUploadSubBlock && written < limit) {
    const std::size_t at = offset_ + std::size_t{sequence_} * kSegmentBytes;
    const std::size_t count = at < size_ ? std::min(kSegmentBytes, size_ - at) : 0;
    const bool last = at + count >= size_;
    const auto seqno = static_cast<std::uint8_t>(sequence_ + 1U);
    CanFrame& frame = out[written++];
    frame = CanFrame{};
    frame.id = kSdoResponseBaseId + config_.node_id;
    frame.dlc = kSdoDlc;
    frame.data[0] = static_cast<std::uint8_t>(seqno | (last ? 0x80U : 0U));
    if (count > 0) {
      std::memcpy(&frame.data[1], buffer_.data() + at, count);
    }
    sequence_ = seqno;
    if (last) {
      last_segment_ = true;
    }
    if (last || seqno == block_size_) {
      state_ = State::BlockUploadAwaitAck;
    }
  }
}

std::size_t SdoServer::poll(std::int64_t now_ns, std::span<CanFrame> out) noexcept {
  if (state_ != State::Idle && enabled_) {
    const std::int64_t silent_ns = now_ns - last_activity_ns_;
    if (state_ == State::BlockDownloadSubBlock && !silence_acknowledged_ &&
        silent_ns >= config_.sub_block_timeout_ns && silent_ns < config_.timeout_ns) {
      acknowledge_sub_block();  // segments were lost: the client resends from the last good one
      silence_acknowledged_ = true;
    }
    if (state_ == State::AwaitApplication && silent_ns >= config_.timeout_ns) {
      ++counters_.timeouts;
      abort(SdoAbort::CannotStore);  // the application gave no verdict in time
    } else if (state_ != State::BlockUploadSubBlock && silent_ns >= config_.timeout_ns) {
      ++counters_.timeouts;
      abort(SdoAbort::Timeout);
    }
  }
  const std::size_t limit = std::min(out.size(), config_.max_frames_per_poll);
  std::size_t written = 0;
  while (tx_count_ > 0 && written < limit) {
    out[written++] = tx_[tx_head_];
    tx_head_ = (tx_head_ + 1) % tx_.size();
    --tx_count_;
  }
  if (state_ == State::BlockUploadSubBlock) {
    send_block_segments(out, written, limit);
    last_activity_ns_ = now_ns;  // waiting for the client starts after the last segment
  }
  return written;
}

}  // namespace exc::canopen
