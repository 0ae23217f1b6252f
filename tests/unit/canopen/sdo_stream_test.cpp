// Streamed DOMAIN downloads (SdoServer::set_domain_sink, the program data of CiA 302-3 1F50h):
// values far larger than the server's buffer arrive at the sink exactly once and in order,
// through every download protocol, lost and corrupted frames, and every way a transfer can end.
#include <gtest/gtest.h>

#include <vector>

#include "test_dictionary.hpp"

namespace exc::canopen::test {
namespace {

using exc::hal::FrameFate;

std::vector<std::uint8_t> pattern(std::size_t size) {
  std::vector<std::uint8_t> out(size);
  for (std::size_t i = 0; i < size; ++i) {
    out[i] = static_cast<std::uint8_t>(i * 131U + (i >> 9U));
  }
  return out;
}

struct RecordingSink final : SdoDomainSink {
  SdoAbort begin(std::size_t size, bool size_indicated) noexcept override {
    ++begins;
    begun_size = size;
    begun_indicated = size_indicated;
    bytes.clear();
    return refuse_begin;
  }
  SdoAbort write(std::span<const std::uint8_t> piece) noexcept override {
    ++writes;
    if (refuse_after != 0 && bytes.size() + piece.size() > refuse_after) {
      return SdoAbort::CannotStore;
    }
    bytes.insert(bytes.end(), piece.begin(), piece.end());
    return SdoAbort::None;
  }
  SdoAbort finish(std::size_t size) noexcept override {
    ++finishes;
    finished_size = size;
    return refuse_finish;
  }
  void cancel() noexcept override { ++cancels; }

  std::vector<std::uint8_t> bytes;
  int begins = 0;
  int writes = 0;
  int finishes = 0;
  int cancels = 0;
  std::size_t begun_size = 0;
  bool begun_indicated = false;
  std::size_t finished_size = 0;
  SdoAbort refuse_begin = SdoAbort::None;
  SdoAbort refuse_finish = SdoAbort::None;
  std::size_t refuse_after = 0;  // 0: never
};

constexpr Multiplexer kBlob{0x2006, 0};

struct StreamRig : SdoRig {
  explicit StreamRig(SdoClientConfig client_config = {}, SdoServerConfig server_config = {})
      : SdoRig(client_config, server_config) {
    server.set_domain_sink(kBlob, &sink);
  }
  RecordingSink sink;
};

void expect_streamed(const StreamRig& rig, const std::vector<std::uint8_t>& data) {
  EXPECT_EQ(rig.client.result().status, SdoClientStatus::Done);
  EXPECT_EQ(rig.sink.begins, 1);
  EXPECT_EQ(rig.sink.finishes, 1);
  EXPECT_EQ(rig.sink.cancels, 0);
  EXPECT_EQ(rig.sink.finished_size, data.size());
  EXPECT_TRUE(rig.sink.bytes == data)
      << "streamed " << rig.sink.bytes.size() << " of " << data.size() << " bytes, or other bytes";
}

TEST(SdoStream, BlockDownloadFarBeyondTheServerBufferArrivesExactly) {
  StreamRig rig;
  const auto data = pattern(60'003);  // ~59 × the buffer; 8572 segments, the last one partial
  ASSERT_GT(data.size(), 50 * kSdoServerBufferBytes);
  ASSERT_TRUE(rig.client.download(kBlob, data, SdoTransferMode::Block, 0));
  rig.run(20'000);
  expect_streamed(rig, data);
  EXPECT_TRUE(rig.sink.begun_indicated);
  EXPECT_EQ(rig.sink.begun_size, data.size());
  // The dictionary's own 1000-byte DOMAIN was not touched.
  EXPECT_EQ(rig.device.storage.blob.length, 0);
}

TEST(SdoStream, BlockDownloadWithoutCrcAndOfEveryTailLength) {
  SdoClientConfig no_crc;
  no_crc.block_crc = false;
  for (std::size_t size : {1U, 6U, 7U, 8U, 889U, 890U, 2000U}) {
    StreamRig rig(no_crc);
    const auto data = pattern(size);
    ASSERT_TRUE(rig.client.download(kBlob, data, SdoTransferMode::Block, 0));
    rig.run();
    SCOPED_TRACE(size);
    expect_streamed(rig, data);
  }
}

TEST(SdoStream, SegmentedAndExpeditedDownloadsStreamToo) {
  StreamRig rig;
  const auto data = pattern(5'000);
  ASSERT_TRUE(rig.client.download(kBlob, data, SdoTransferMode::Segmented, 0));
  rig.run(20'000);
  expect_streamed(rig, data);

  StreamRig small;
  const auto three = pattern(3);
  ASSERT_TRUE(small.client.download(kBlob, three, SdoTransferMode::Expedited, 0));
  small.run();
  expect_streamed(small, three);
}

TEST(SdoStream, LostSegmentsAreRetransmittedAndStreamedOnce) {
  StreamRig rig;
  const auto data = pattern(20'000);
  int seen = 0;
  int dropped = 0;
  rig.bus.set_hook([&](CanFrame& /*frame*/, std::size_t sender, std::size_t) {
    // Drop every 500th client frame (segments of later sub-blocks among them).
    if (sender == 0 && ++seen % 500 == 0) {
      ++dropped;
      return FrameFate{true, 0};
    }
    return FrameFate{};
  });
  ASSERT_TRUE(rig.client.download(kBlob, data, SdoTransferMode::Block, 0));
  rig.run(40'000);
  EXPECT_GE(dropped, 4);
  EXPECT_GT(rig.client.counters().retransmitted_segments, 0U);
  expect_streamed(rig, data);
}

TEST(SdoStream, ACorruptedSegmentFailsTheCrcAndCancels) {
  StreamRig rig;
  const auto data = pattern(3'000);
  bool corrupted = false;
  rig.bus.set_hook([&](CanFrame& frame, std::size_t sender, std::size_t) {
    if (sender == 0 && !corrupted && frame.data[0] == 0x10) {  // segment 16 of a sub-block
      frame.data[4] ^= 0x40U;
      corrupted = true;
    }
    return FrameFate{};
  });
  ASSERT_TRUE(rig.client.download(kBlob, data, SdoTransferMode::Block, 0));
  rig.run();
  ASSERT_TRUE(corrupted);
  EXPECT_EQ(rig.client.result().status, SdoClientStatus::Aborted);
  EXPECT_EQ(rig.client.result().abort, SdoAbort::CrcError);
  EXPECT_EQ(rig.sink.finishes, 0);
  EXPECT_EQ(rig.sink.cancels, 1);
}

TEST(SdoStream, TheSinksRefusalsAbortWithTheirCode) {
  StreamRig begin_refused;
  begin_refused.sink.refuse_begin = SdoAbort::DeviceState;
  const auto data = pattern(4'000);
  ASSERT_TRUE(begin_refused.client.download(kBlob, data, SdoTransferMode::Block, 0));
  begin_refused.run();
  EXPECT_EQ(begin_refused.client.result().abort, SdoAbort::DeviceState);
  EXPECT_EQ(begin_refused.sink.writes, 0);
  EXPECT_EQ(begin_refused.sink.cancels, 0);  // it never began

  StreamRig write_refused;
  write_refused.sink.refuse_after = 1'500;
  ASSERT_TRUE(write_refused.client.download(kBlob, data, SdoTransferMode::Block, 0));
  write_refused.run();
  EXPECT_EQ(write_refused.client.result().abort, SdoAbort::CannotStore);
  EXPECT_EQ(write_refused.sink.finishes, 0);
  EXPECT_EQ(write_refused.sink.cancels, 1);
  EXPECT_LE(write_refused.sink.bytes.size(), 1'500U);

  StreamRig finish_refused;
  finish_refused.sink.refuse_finish = SdoAbort::InvalidValue;
  ASSERT_TRUE(finish_refused.client.download(kBlob, data, SdoTransferMode::Segmented, 0));
  finish_refused.run(10'000);
  EXPECT_EQ(finish_refused.client.result().abort, SdoAbort::InvalidValue);
  EXPECT_EQ(finish_refused.sink.finishes, 1);
  EXPECT_EQ(finish_refused.sink.cancels, 0);  // finish() ended it
}

TEST(SdoStream, AClientAbortOrSilenceCancelsTheStream) {
  StreamRig aborted;
  const auto data = pattern(10'000);
  ASSERT_TRUE(aborted.client.download(kBlob, data, SdoTransferMode::Block, 0));
  for (int i = 0; i < 100; ++i) {
    aborted.cycle();
  }
  aborted.client.abort(SdoAbort::GeneralError);
  aborted.run();
  EXPECT_EQ(aborted.sink.cancels, 1);
  EXPECT_EQ(aborted.sink.finishes, 0);
  EXPECT_GT(aborted.sink.bytes.size(), 0U);
  EXPECT_LT(aborted.sink.bytes.size(), data.size());

  // The client vanishes mid-transfer (bus lost): the server times out and cancels.
  StreamRig silent;
  ASSERT_TRUE(silent.client.download(kBlob, data, SdoTransferMode::Block, 0));
  for (int i = 0; i < 50; ++i) {
    silent.cycle();
  }
  silent.bus.set_hook([](CanFrame&, std::size_t sender, std::size_t) {
    return FrameFate{sender == 0, 0};  // nothing of the client's arrives any more
  });
  for (int i = 0; i < 1'500; ++i) {  // past the server's 1 s timeout
    silent.cycle();
  }
  EXPECT_EQ(silent.server.counters().timeouts, 1U);
  EXPECT_EQ(silent.sink.cancels, 1);
  EXPECT_EQ(silent.sink.finishes, 0);

  // Disabling the server (NMT) mid-transfer cancels too.
  StreamRig disabled;
  ASSERT_TRUE(disabled.client.download(kBlob, data, SdoTransferMode::Segmented, 0));
  for (int i = 0; i < 20; ++i) {
    disabled.cycle();
  }
  disabled.server.set_enabled(false);
  EXPECT_EQ(disabled.sink.cancels, 1);
}

}  // namespace
}  // namespace exc::canopen::test
