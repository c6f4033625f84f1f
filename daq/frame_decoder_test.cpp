#include "daq/frame_decoder.hpp"

#include <gtest/gtest.h>

#include <vector>

#include "daq/testing/synthetic_stream.hpp"

namespace fogrig::daq {
namespace {

using testing::make_healthy_frame;
using testing::make_synthetic_stream;
using testing::SyntheticStreamOptions;

using Bytes = std::vector<std::uint8_t>;

void append_frame(Bytes& b, const FogFrame& f) {
  const auto w = encode_fog_frame(f);
  b.insert(b.end(), w.begin(), w.end());
}

Bytes frames_bytes(std::uint16_t first, int n) {
  Bytes b;
  for (int i = 0; i < n; ++i)
    append_frame(
        b, make_healthy_frame(static_cast<std::uint16_t>(first + i), 5000u * static_cast<unsigned>(i), i));
  return b;
}

struct Decoded {
  std::vector<FogFrame> frames;
  DecoderStats stats;
};

Decoded decode_all(const Bytes& b) {
  FrameDecoder d;
  Decoded r;
  d.feed(b, r.frames);
  r.stats = d.stats();
  EXPECT_EQ(r.stats.bytes, r.stats.frames * kFogFrameSize + r.stats.garbage_bytes + d.buffered());
  return r;
}

TEST(FrameDecoder, RoundTripsEveryField) {
  FogFrame f;
  f.counter = 0xBEEF;
  f.time_us = 0xFFFFFFF0u;
  f.rate = {-2147483647 - 1, 2147483647, -1, 123456};
  f.temp = {-32768, 32767, 0, 6400};
  f.gyro_status = {0x80, 0x81, 0xC0, 0x00};
  f.unit_status = 0xE001;
  Bytes b;
  append_frame(b, f);
  const auto r = decode_all(b);
  ASSERT_EQ(r.frames.size(), 1u);
  EXPECT_EQ(r.frames[0], f);
  EXPECT_EQ(r.stats.status_faults, 1u);
}

TEST(FrameDecoder, CleanStreamHasNoErrors) {
  const auto r = decode_all(frames_bytes(100, 50));
  ASSERT_EQ(r.frames.size(), 50u);
  EXPECT_EQ(r.frames[49].counter, 149);
  EXPECT_EQ(r.stats, (DecoderStats{.bytes = 50 * 44, .frames = 50, .frame_bytes = 50 * 44}));
}

TEST(FrameDecoder, LeadingGarbageIsNotASyncLoss) {
  Bytes b{0x00, 0xFE, 0x81, 0x13, 0xFE, 0xFE};
  const auto frames = frames_bytes(0, 3);
  b.insert(b.end(), frames.begin(), frames.end());
  const auto r = decode_all(b);
  EXPECT_EQ(r.frames.size(), 3u);
  EXPECT_EQ(r.stats.garbage_bytes, 6u);
  EXPECT_EQ(r.stats.sync_losses, 0u);
  EXPECT_EQ(r.stats.crc_errors, 0u);
}

TEST(FrameDecoder, GarbageBetweenFramesIsOneSyncLoss) {
  Bytes b = frames_bytes(0, 2);
  const Bytes junk{0x01, 0xFE, 0x81, 0xFF, 0x00, 0x42, 0xFE};
  b.insert(b.end(), junk.begin(), junk.end());
  const auto more = frames_bytes(2, 2);
  b.insert(b.end(), more.begin(), more.end());
  const auto r = decode_all(b);
  EXPECT_EQ(r.frames.size(), 4u);
  EXPECT_EQ(r.stats.sync_losses, 1u);
  EXPECT_EQ(r.stats.garbage_bytes, junk.size());
  EXPECT_EQ(r.stats.lost_samples, 0u);
}

TEST(FrameDecoder, CorruptedPayloadIsCrcErrorAndLostSample) {
  Bytes b = frames_bytes(0, 5);
  b[2 * 44 + 20] ^= 0x01;  // frame with counter 2
  const auto r = decode_all(b);
  ASSERT_EQ(r.frames.size(), 4u);
  EXPECT_EQ(r.frames[2].counter, 3);
  EXPECT_EQ(r.stats.crc_errors, 1u);
  EXPECT_EQ(r.stats.sync_losses, 1u);
  EXPECT_EQ(r.stats.lost_samples, 1u);
  EXPECT_EQ(r.stats.garbage_bytes, 44u);
}

TEST(FrameDecoder, CorruptedCrcFieldIsCrcError) {
  Bytes b = frames_bytes(0, 3);
  b[44 + 43] ^= 0x80;
  const auto r = decode_all(b);
  EXPECT_EQ(r.frames.size(), 2u);
  EXPECT_EQ(r.stats.crc_errors, 1u);
}

TEST(FrameDecoder, CorruptedSyncIsSyncLossNotCrcError) {
  for (int k = 0; k < 4; ++k) {
    Bytes b = frames_bytes(0, 4);
    b[44 + k] ^= 0x20;
    const auto r = decode_all(b);
    EXPECT_EQ(r.frames.size(), 3u) << k;
    EXPECT_EQ(r.stats.sync_losses, 1u) << k;
    EXPECT_EQ(r.stats.crc_errors, 0u) << k;
    EXPECT_EQ(r.stats.lost_samples, 1u) << k;
  }
}

TEST(FrameDecoder, FakeSyncInsideGoodFrameIsIgnoredWhileLocked) {
  Bytes b = frames_bytes(0, 1);
  FogFrame f = make_healthy_frame(1, 0);
  f.rate[1] = static_cast<std::int32_t>(0xFE81FF5Au);
  append_frame(b, f);
  const auto tail = frames_bytes(2, 1);
  b.insert(b.end(), tail.begin(), tail.end());
  const auto r = decode_all(b);
  ASSERT_EQ(r.frames.size(), 3u);
  EXPECT_EQ(r.frames[1], f);
  EXPECT_EQ(r.stats.crc_errors, 0u);
  EXPECT_EQ(r.stats.sync_losses, 0u);
}

TEST(FrameDecoder, FakeSyncInsideCorruptedFrameIsCheckedAndRejected) {
  Bytes b = frames_bytes(0, 1);
  FogFrame f = make_healthy_frame(1, 0);
  f.rate[2] = static_cast<std::int32_t>(0xFE81FF5Au);
  append_frame(b, f);
  b[44 + 30] ^= 0xFF;  // damage frame 1 after the fake sync
  const auto tail = frames_bytes(2, 2);
  b.insert(b.end(), tail.begin(), tail.end());
  const auto r = decode_all(b);
  ASSERT_EQ(r.frames.size(), 3u);
  EXPECT_EQ(r.frames[1].counter, 2);
  EXPECT_EQ(r.stats.crc_errors, 2u);  // the real candidate, then the fake one
  EXPECT_EQ(r.stats.sync_losses, 1u);
}

TEST(FrameDecoder, FrameStartingInsideRejectedCandidateIsFound) {
  // A frame cut after 20 bytes: the candidate at its sync spans into the next frame, fails
  // the CRC, and the rescan from the byte after the sync finds the next frame.
  Bytes b = frames_bytes(0, 1);
  const auto cut = encode_fog_frame(make_healthy_frame(1, 0));
  b.insert(b.end(), cut.begin(), cut.begin() + 20);
  const auto tail = frames_bytes(2, 2);
  b.insert(b.end(), tail.begin(), tail.end());
  const auto r = decode_all(b);
  ASSERT_EQ(r.frames.size(), 3u);
  EXPECT_EQ(r.frames[1].counter, 2);
  EXPECT_EQ(r.stats.crc_errors, 1u);
  EXPECT_EQ(r.stats.garbage_bytes, 20u);
  EXPECT_EQ(r.stats.lost_samples, 1u);
}

TEST(FrameDecoder, GapsCountLostSamples) {
  Bytes b;
  for (std::uint16_t c : {10, 11, 15, 16, 20}) append_frame(b, make_healthy_frame(c, 0));
  const auto r = decode_all(b);
  EXPECT_EQ(r.stats.lost_samples, 3u + 3u);
  EXPECT_EQ(r.stats.sync_losses, 0u);
}

TEST(FrameDecoder, CounterWrapsAt65535) {
  Bytes b;
  for (std::uint16_t c : {65533, 65534, 65535, 0, 1}) append_frame(b, make_healthy_frame(c, 0));
  EXPECT_EQ(decode_all(b).stats.lost_samples, 0u);
  Bytes gap;
  for (std::uint16_t c : {65534, 1}) append_frame(gap, make_healthy_frame(c, 0));
  EXPECT_EQ(decode_all(gap).stats.lost_samples, 2u);  // 65535 and 0
  Bytes repeat;
  for (std::uint16_t c : {7, 7}) append_frame(repeat, make_healthy_frame(c, 0));
  EXPECT_EQ(decode_all(repeat).stats.lost_samples, 65535u);
}

TEST(FrameDecoder, StatusFaultsCounted) {
  Bytes b;
  FogFrame ok = make_healthy_frame(0, 0);
  FogFrame invalid = make_healthy_frame(1, 0);
  invalid.gyro_status[3] = 0x00;
  FogFrame low_power = make_healthy_frame(2, 0);
  low_power.gyro_status[0] |= kGyroLowOpticalPower;
  FogFrame boot = make_healthy_frame(3, 0);
  boot.unit_status |= kUnitBoot;
  for (const auto& f : {ok, invalid, low_power, boot}) append_frame(b, f);
  const auto r = decode_all(b);
  EXPECT_EQ(r.frames.size(), 4u);
  EXPECT_EQ(r.stats.status_faults, 3u);
}

TEST(FrameDecoder, OneByteFeedsMatchOneFeed) {
  SyntheticStreamOptions o;
  o.seed = 7;
  o.frames = 400;
  o.garbage_prob = 0.05;
  o.corrupt_payload_prob = 0.05;
  o.truncate_prob = 0.05;
  o.fake_sync_prob = 0.1;
  const auto s = make_synthetic_stream(o);
  FrameDecoder d;
  std::vector<FogFrame> got;
  for (std::uint8_t byte : s.bytes) d.feed(std::span<const std::uint8_t>(&byte, 1), got);
  EXPECT_EQ(got, s.frames);
  EXPECT_EQ(d.stats(), s.expected);
}

TEST(FrameDecoder, PartialFrameWaitsAcrossFeeds) {
  const Bytes b = frames_bytes(0, 2);
  FrameDecoder d;
  std::vector<FogFrame> got;
  d.feed(std::span(b).first(3), got);
  EXPECT_EQ(d.buffered(), 3u);
  d.feed(std::span(b).subspan(3, 40), got);
  EXPECT_TRUE(got.empty());
  d.feed(std::span(b).subspan(43, 2), got);
  ASSERT_EQ(got.size(), 1u);
  EXPECT_EQ(d.buffered(), 1u);
  int calls = 0;
  d.feed(std::span(b).subspan(45), [&](const FogFrame& f) {
    ++calls;
    EXPECT_EQ(f.counter, 1);
  });
  EXPECT_EQ(calls, 1);
  EXPECT_EQ(d.stats(), (DecoderStats{.bytes = 88, .frames = 2, .frame_bytes = 88}));
}

TEST(FrameDecoder, ResetBaselineForgetsCounterAndPartialFrame) {
  FrameDecoder d;
  std::vector<FogFrame> got;
  const Bytes a = frames_bytes(100, 2);
  d.feed(a, got);
  d.feed(std::span(a).first(10), got);  // the link dies mid-frame
  d.reset_baseline();
  EXPECT_EQ(d.buffered(), 0u);
  const Bytes b = frames_bytes(5000, 2);  // the unit restarted elsewhere
  d.feed(b, got);
  EXPECT_EQ(got.size(), 4u);
  EXPECT_EQ(d.stats().lost_samples, 0u);
  EXPECT_EQ(d.stats().sync_losses, 0u);
  EXPECT_EQ(d.stats().garbage_bytes, 10u);
}

// Exact counts on generated torture streams (the expectations are derived from the bytes by
// definition, see synthetic_stream.hpp), fed in irregular chunks.
TEST(FrameDecoder, TortureStreamsExactCounts) {
  for (std::uint64_t seed = 1; seed <= 20; ++seed) {
    SyntheticStreamOptions o;
    o.seed = seed;
    o.frames = 2000;
    o.first_counter = static_cast<std::uint16_t>(65000 + seed);  // wraps inside the stream
    o.garbage_prob = 0.03;
    o.drop_prob = 0.03;
    o.corrupt_payload_prob = 0.03;
    o.corrupt_sync_prob = 0.02;
    o.truncate_prob = 0.02;
    o.fake_sync_prob = 0.2;
    o.fault_prob = 0.02;
    const auto s = make_synthetic_stream(o);
    ASSERT_GT(s.expected.crc_errors, 0u);
    ASSERT_GT(s.expected.sync_losses, 0u);
    FrameDecoder d;
    std::vector<FogFrame> got;
    std::size_t p = 0;
    std::size_t chunk = 1;
    while (p < s.bytes.size()) {
      const std::size_t n = std::min(chunk, s.bytes.size() - p);
      d.feed(std::span(s.bytes).subspan(p, n), got);
      p += n;
      chunk = chunk * 7 % 97 + 1;
    }
    EXPECT_EQ(got, s.frames) << "seed " << seed;
    EXPECT_EQ(d.stats(), s.expected) << "seed " << seed;
    EXPECT_EQ(d.buffered(), 0u);
  }
}

}  // namespace
}  // namespace fogrig::daq
