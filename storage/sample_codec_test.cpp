#include "storage/sample_codec.hpp"

#include <gtest/gtest.h>

#include <limits>
#include <random>

#include "storage/run_store.hpp"
#include "storage/testing/support.hpp"

namespace fogrig::storage {
namespace {

using core::RawSample;

// Keeps only the fields a chunk with these channel counts stores.
RawSample masked(RawSample s, int rate_channels, int temp_channels) {
  for (int i = rate_channels; i < core::kMaxRateChannels; ++i) {
    s.rate[static_cast<std::size_t>(i)] = 0;
    s.status[static_cast<std::size_t>(i)] = 0;
  }
  for (int i = temp_channels; i < core::kMaxTempChannels; ++i) s.temp[static_cast<std::size_t>(i)] = 0;
  return s;
}

std::vector<RawSample> random_chunk(std::mt19937_64& rng, std::size_t n) {
  std::vector<RawSample> v(n);
  std::int64_t index = static_cast<std::int64_t>(rng() % 1000000) - 500000;
  for (auto& s : v) {
    const auto mode = rng() % 4;
    index += mode == 0 ? 1 + static_cast<std::int64_t>(rng() % 100000) : 1;  // gaps
    s.index = index;
    s.counter = static_cast<std::uint16_t>(rng());
    s.time_us = static_cast<std::uint32_t>(rng());
    for (auto& r : s.rate) {
      const auto k = rng() % 8;
      r = k == 0   ? std::numeric_limits<std::int32_t>::min()
          : k == 1 ? std::numeric_limits<std::int32_t>::max()
                   : static_cast<std::int32_t>(rng());
    }
    for (auto& t : s.temp) t = static_cast<std::int16_t>(rng());
    for (auto& st : s.status) st = static_cast<std::uint8_t>(rng());
    s.unit_status = static_cast<std::uint16_t>(rng());
  }
  return v;
}

TEST(SampleCodec, RandomDataRoundTripsBitExact) {
  std::mt19937_64 rng(7);
  for (int trial = 0; trial < 300; ++trial) {
    const auto n = 1 + static_cast<std::size_t>(rng() % 400);
    const int rc = static_cast<int>(rng() % 7);
    const int tc = static_cast<int>(rng() % 5);
    const auto in = random_chunk(rng, n);
    const auto out = decode_chunk(encode_chunk(in, rc, tc));
    ASSERT_EQ(out.size(), in.size());
    for (std::size_t i = 0; i < n; ++i)
      ASSERT_EQ(out[i], masked(in[i], rc, tc)) << "trial " << trial << " i " << i;
    // Single-channel decode and summary agree with the full decode.
    const auto blob = encode_chunk(in, rc, tc);
    const auto summary = encode_summary(summarize_chunk(in, rc, tc));
    for (int ch = 0; ch < rc + tc; ++ch) {
      const bool temp = ch >= rc;
      const int c = temp ? ch - rc : ch;
      std::vector<std::int64_t> idx{-1}, val{-2};  // appends
      decode_chunk_channel(blob, temp, c, idx, val);
      ASSERT_EQ(idx.size(), n + 1);
      ASSERT_EQ(val.size(), n + 1);
      std::int64_t lo = std::numeric_limits<std::int64_t>::max(),
                   hi = std::numeric_limits<std::int64_t>::min(), sum = 0;
      for (std::size_t i = 0; i < n; ++i) {
        const std::int64_t want =
            temp ? in[i].temp[static_cast<std::size_t>(c)] : in[i].rate[static_cast<std::size_t>(c)];
        ASSERT_EQ(idx[i + 1], in[i].index);
        ASSERT_EQ(val[i + 1], want) << "trial " << trial << " channel " << ch << " i " << i;
        lo = std::min(lo, want);
        hi = std::max(hi, want);
        sum += want;
      }
      const auto cs = decode_summary_channel(summary, temp, c);
      EXPECT_EQ(cs.min, lo);
      EXPECT_EQ(cs.max, hi);
      EXPECT_EQ(cs.sum, sum);
    }
    std::vector<std::int64_t> idx, val;
    EXPECT_THROW(decode_chunk_channel(blob, false, rc, idx, val), StorageError);
    EXPECT_THROW(decode_summary_channel(summary, true, tc), StorageError);
  }
}

TEST(SampleCodec, WrapsOfCounterAndTimeAndExtremeIndices) {
  std::vector<RawSample> in(10);
  for (std::size_t i = 0; i < in.size(); ++i) {
    in[i].index = std::numeric_limits<std::int64_t>::max() - 20 + static_cast<std::int64_t>(2 * i);
    in[i].counter = static_cast<std::uint16_t>(65530 + i);                         // wraps through 0
    in[i].time_us = static_cast<std::uint32_t>(0xFFFFFFFFu - 12000u + 5000u * i);  // wraps
    in[i].rate = {-1, 1, 0, 7, 0, 0};
  }
  in[0].index = std::numeric_limits<std::int64_t>::min() + 5;  // huge first step
  EXPECT_EQ(decode_chunk(encode_chunk(in, 4, 4)), in);
}

TEST(SampleCodec, RealisticGyroNoiseCodesBelow24BytesPerFrame) {
  testing::RealisticStream gen(3);
  std::vector<RawSample> all(20000);
  for (auto& s : all) s = gen.next();
  for (const std::size_t chunk : {200u, 50u}) {
    std::size_t bytes = 0;
    for (std::size_t i = 0; i < all.size(); i += chunk) {
      const std::span<const RawSample> part(all.data() + i, std::min(chunk, all.size() - i));
      const auto blob = encode_chunk(part, 4, 4);
      bytes += blob.size();
      ASSERT_EQ(decode_chunk(blob), std::vector<RawSample>(part.begin(), part.end()));
    }
    const double per_frame = static_cast<double>(bytes) / static_cast<double>(all.size());
    RecordProperty("bytes_per_frame_chunk_" + std::to_string(chunk), std::to_string(per_frame));
    std::printf("chunk %zu: %.2f stored bytes per 44-byte frame\n", chunk, per_frame);
    EXPECT_LE(per_frame, 24.0);
    EXPECT_GE(per_frame, 6.0);  // white noise of ~2470 LSB cannot code below ~13 bits per gyro
  }
}

TEST(SampleCodec, RejectsBadInputAndCorruptBlobs) {
  std::vector<RawSample> two(2);
  two[1].index = 1;
  EXPECT_THROW(encode_chunk({}, 4, 4), std::invalid_argument);
  EXPECT_THROW(encode_chunk(two, 7, 4), std::invalid_argument);
  EXPECT_THROW(encode_chunk(two, 4, 5), std::invalid_argument);
  two[1].index = 0;
  EXPECT_THROW(encode_chunk(two, 4, 4), std::invalid_argument);
  two[1].index = 1;
  auto blob = encode_chunk(two, 4, 4);
  auto bad = blob;
  bad[0] = 9;
  EXPECT_THROW(decode_chunk(bad), StorageError);
  bad = blob;
  bad.resize(bad.size() - 3);
  EXPECT_THROW(decode_chunk(bad), StorageError);
  EXPECT_THROW(decode_chunk(std::span<const std::uint8_t>{}), StorageError);
}

TEST(SampleCodec, SummaryMatchesDataAndRoundTrips) {
  testing::RealisticStream gen(5);
  std::vector<RawSample> v(200);
  for (auto& s : v) s = gen.next();
  const auto sum = summarize_chunk(v, 4, 3);
  ASSERT_EQ(sum.rate.size(), 4u);
  ASSERT_EQ(sum.temp.size(), 3u);
  std::int64_t lo = v[0].rate[2], hi = lo, total = 0;
  for (const auto& s : v) {
    lo = std::min<std::int64_t>(lo, s.rate[2]);
    hi = std::max<std::int64_t>(hi, s.rate[2]);
    total += s.rate[2];
  }
  EXPECT_EQ(sum.rate[2].min, lo);
  EXPECT_EQ(sum.rate[2].max, hi);
  EXPECT_EQ(sum.rate[2].sum, total);
  const auto back = decode_summary(encode_summary(sum));
  ASSERT_EQ(back.rate.size(), 4u);
  ASSERT_EQ(back.temp.size(), 3u);
  for (std::size_t i = 0; i < 4; ++i) {
    EXPECT_EQ(back.rate[i].min, sum.rate[i].min);
    EXPECT_EQ(back.rate[i].max, sum.rate[i].max);
    EXPECT_EQ(back.rate[i].sum, sum.rate[i].sum);
  }
  EXPECT_EQ(back.temp[2].sum, sum.temp[2].sum);
  auto bad = encode_summary(sum);
  bad.push_back(0);
  EXPECT_THROW(decode_summary(bad), StorageError);
}

}  // namespace
}  // namespace fogrig::storage
