// SampleReader::read_columns against SampleReader::read (the reference): every range kind (inside
// one chunk, across chunks and a gap, at the stream's ends, empty), channel selections, one and
// several decoding threads, and its errors.
#include <gtest/gtest.h>

#include <random>

#include "storage/run_store.hpp"
#include "storage/sample_store.hpp"
#include "storage/testing/support.hpp"

namespace fogrig::storage {
namespace {

using core::RawSample;

class SampleColumnsTest : public ::testing::Test {
 protected:
  testing::TempDir dir;
  std::string path = dir.file("columns.db");
  RunStore runs{path};
  std::int64_t run = runs.create_run("noise", {}, {}, {}, nullptr, "test");
  StreamLayout layout;  // the space unit: 4 rates, 4 temperatures, default LSBs
  std::vector<RawSample> all;

  void SetUp() override {
    layout.channel_lsb = {1e-7, 2e-7, 3e-7, 4e-7};
    testing::RealisticStream gen(7);
    for (int i = 0; i < 30000; ++i) {
      auto s = gen.next();
      if (i >= 10000) s.index += 555;  // a gap of 555 lost samples
      all.push_back(s);
    }
    SampleWriterOptions o;
    o.chunk_samples = 200;
    SampleWriter w(path, o);
    w.open_stream(run, 0, layout);
    for (const auto& s : all) w.push(run, 0, s);
    w.flush();
  }

  // read() of [from, to] as the columns read_columns must give.
  void expect_same(const SampleReader& r, std::int64_t from, std::int64_t to, const ChannelSelection& sel,
                   unsigned threads) {
    const auto ref = r.read(run, 0, from, to);
    const auto got = r.read_columns(run, 0, from, to, sel, threads);
    ASSERT_EQ(got.size(), ref.size()) << from << ".." << to;
    ASSERT_EQ(got.rate.size(), 4u);
    ASSERT_EQ(got.temp.size(), 4u);
    for (int c = 0; c < 4; ++c) {
      const bool want_rate = std::find(sel.rate.begin(), sel.rate.end(), c) != sel.rate.end();
      const bool want_temp = std::find(sel.temp.begin(), sel.temp.end(), c) != sel.temp.end();
      ASSERT_EQ(got.rate[c].size(), want_rate && !sel.rate_counts ? ref.size() : 0u);
      if (sel.rate_counts) {
        ASSERT_EQ(got.rate_counts.at(c).size(), want_rate ? ref.size() : 0u);
      }
      ASSERT_EQ(got.temp[c].size(), want_temp ? ref.size() : 0u);
    }
    for (std::size_t i = 0; i < ref.size(); ++i) {
      ASSERT_EQ(got.index[i], ref[i].index);
      for (const int c : sel.rate) {
        if (sel.rate_counts) {
          ASSERT_EQ(got.rate_counts[c][i], ref[i].rate[c]) << "rate counts " << c << " at " << i;
        } else {
          ASSERT_EQ(got.rate[c][i], ref[i].rate[c] * layout.rate_lsb(c)) << "rate " << c << " at " << i;
        }
      }
      for (const int c : sel.temp) ASSERT_EQ(got.temp[c][i], ref[i].temp[c] * layout.temp_lsb_c);
    }
  }
};

TEST_F(SampleColumnsTest, EveryRangeMatchesTheSampleReadOnAnyThreadCount) {
  SampleReader r(path);
  const auto everything = ChannelSelection::all(layout);
  const std::int64_t last = all.back().index;
  const std::vector<std::pair<std::int64_t, std::int64_t>> ranges{
      {0, last},             // whole stream
      {-100, last + 100},    // beyond both ends
      {250, 330},            // inside one chunk
      {199, 200},            // across one chunk boundary
      {150, 25000},          // many chunks, the gap, edges inside chunks
      {10000, 10554},        // inside the gap only
      {last - 3, last + 5},  // the end
      {5, 4},                // empty (from > to)
  };
  for (const unsigned threads : {1u, 2u, 4u})
    for (const auto& [from, to] : ranges) expect_same(r, from, to, everything, threads);
  // The rates as counts (the noise pipeline's load): the same samples, no SI column.
  auto counts = everything;
  counts.rate_counts = true;
  counts.rate = {0, 2, 3};
  for (const unsigned threads : {1u, 2u})
    for (const auto& [from, to] : ranges) expect_same(r, from, to, counts, threads);
  // A random sample of ranges.
  std::mt19937_64 rng(3);
  std::uniform_int_distribution<std::int64_t> pick(-10, last + 10);
  for (int k = 0; k < 40; ++k) {
    auto a = pick(rng), b = pick(rng);
    if (a > b) std::swap(a, b);
    expect_same(r, a, b, everything, 2);
  }
}

TEST_F(SampleColumnsTest, OnlyTheSelectedChannelsAreDecoded) {
  SampleReader r(path);
  expect_same(r, 0, all.back().index, ChannelSelection{{1, 3}, {}}, 2);
  expect_same(r, 100, 20000, ChannelSelection{{}, {2}}, 1);
  expect_same(r, 100, 20000, ChannelSelection{}, 2);  // indices only
}

TEST_F(SampleColumnsTest, ErrorsNameTheStreamOrTheChannel) {
  SampleReader r(path);
  try {
    r.read_columns(run, 3, 0, 10, ChannelSelection{});
    FAIL();
  } catch (const std::invalid_argument& e) {
    EXPECT_NE(std::string(e.what()).find("no stream 3"), std::string::npos) << e.what();
  }
  try {
    r.read_columns(run, 0, 0, 10, ChannelSelection{{4}, {}});
    FAIL();
  } catch (const std::invalid_argument& e) {
    EXPECT_NE(std::string(e.what()).find("rate channel 4"), std::string::npos) << e.what();
  }
  EXPECT_THROW(r.read_columns(run, 0, 0, 10, ChannelSelection{{}, {-1}}), std::invalid_argument);
  EXPECT_EQ(r.read_columns(run, 0, 1'000'000, 2'000'000, ChannelSelection::all(layout)).size(), 0u);
}

}  // namespace
}  // namespace fogrig::storage
