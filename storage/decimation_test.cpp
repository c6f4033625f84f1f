#include "storage/decimation.hpp"

#include <gtest/gtest.h>

#include <algorithm>
#include <random>

#include "storage/sample_codec.hpp"
#include "storage/testing/support.hpp"

namespace fogrig::storage {
namespace {

// Chunks of 50 samples of a realistic stream, with a gap after the third chunk.
std::vector<std::vector<core::RawSample>> chunks_of_stream() {
  testing::RealisticStream s(7);
  std::vector<std::vector<core::RawSample>> out;
  for (int c = 0; c < 12; ++c) {
    std::vector<core::RawSample> chunk;
    for (int i = 0; i < 50; ++i) {
      auto x = s.next();
      if (c >= 3) x.index += 1000;
      chunk.push_back(x);
    }
    out.push_back(std::move(chunk));
  }
  return out;
}

// The buckets by brute force over every sample (the definition in decimation.hpp).
std::vector<DecimatedPoint> brute(const std::vector<std::vector<core::RawSample>>& chunks, int channel,
                                  double scale, std::int64_t from, std::int64_t to, int max_points) {
  const std::int64_t width = (to - from + 1 + max_points - 1) / max_points;
  std::vector<DecimatedPoint> out;
  for (std::int64_t b = from; b <= to; b += width) {
    DecimatedPoint p{b, std::min(to, b + width - 1), 1e300, -1e300, 0.0, 0};
    double sum = 0;
    for (const auto& c : chunks)
      for (const auto& s : c)
        if (s.index >= p.from && s.index <= p.to) {
          const double v = static_cast<double>(s.rate[static_cast<std::size_t>(channel)]);
          p.min = std::min(p.min, v * scale);
          p.max = std::max(p.max, v * scale);
          sum += v;
          ++p.count;
        }
    if (p.count == 0) continue;
    p.mean = sum / static_cast<double>(p.count) * scale;
    out.push_back(p);
  }
  return out;
}

TEST(Decimation, SummariesAndDecodedEdgesEqualTheBruteForceBuckets) {
  const auto chunks = chunks_of_stream();
  StreamLayout layout;
  const auto ch = decimation_channel(layout, "g2");
  EXPECT_FALSE(ch.temp);
  EXPECT_EQ(ch.index, 1);
  for (const int max_points : {1, 3, 7, 40, 10000}) {
    const std::int64_t from = chunks.front()[10].index, to = chunks.back()[30].index;
    Decimator d(ch, from, to, max_points);
    int from_summary = 0;
    for (const auto& c : chunks) {
      if (c.back().index < from || c.front().index > to) continue;
      const auto summary = encode_summary(summarize_chunk(c, 4, 4));
      if (d.add_summary(c.front().index, c.back().index, static_cast<std::int64_t>(c.size()), summary)) {
        ++from_summary;
      } else {
        d.add_data(encode_chunk(c, 4, 4));
      }
    }
    const auto got = d.finish();
    const auto want = brute(chunks, 1, ch.scale, from, to, max_points);
    ASSERT_EQ(got.size(), want.size()) << max_points;
    for (std::size_t i = 0; i < got.size(); ++i) {
      EXPECT_EQ(got[i].from, want[i].from);
      EXPECT_EQ(got[i].to, want[i].to);
      EXPECT_EQ(got[i].count, want[i].count);
      EXPECT_DOUBLE_EQ(got[i].min, want[i].min);
      EXPECT_DOUBLE_EQ(got[i].max, want[i].max);
      EXPECT_NEAR(got[i].mean, want[i].mean, 1e-12 * std::max(1.0, std::abs(want[i].mean)));
    }
    if (max_points == 1) {
      EXPECT_GT(from_summary, 0);  // whole chunks inside the one bucket
    }
  }
}

TEST(Decimation, NamesTheMissingChannelAndRejectsBadRanges) {
  StreamLayout layout;
  EXPECT_TRUE(decimation_channel(layout, "t3").temp);
  try {
    decimation_channel(layout, "g9");
    FAIL();
  } catch (const std::invalid_argument& e) {
    EXPECT_NE(std::string(e.what()).find("'g9'"), std::string::npos);
  }
  EXPECT_THROW(Decimator(decimation_channel(layout, "g1"), 0, 10, 0), std::invalid_argument);
  EXPECT_THROW(Decimator(decimation_channel(layout, "g1"), 10, 0, 5), std::invalid_argument);
}

}  // namespace
}  // namespace fogrig::storage
