#include "storage/sample_digest.hpp"

#include <gtest/gtest.h>

#include "storage/testing/support.hpp"

namespace fogrig::storage {
namespace {

using core::RawSample;

std::vector<RawSample> make(std::size_t n, std::uint64_t seed) {
  testing::RealisticStream gen(seed);
  std::vector<RawSample> v(n);
  for (auto& s : v) s = gen.next();
  return v;
}

// A database with one run holding `streams` (stream number → samples), written with `options`.
std::string write_db(const testing::TempDir& dir, const std::string& name,
                     const std::vector<std::pair<int, std::vector<RawSample>>>& streams,
                     SampleWriterOptions options = {}) {
  const std::string path = dir.file(name);
  RunStore runs(path);
  const auto run = runs.create_run("bias-static", {}, {}, {}, nullptr, "test");
  EXPECT_EQ(run, 1);
  SampleWriter w(path, options);
  for (const auto& [stream, samples] : streams) {
    w.open_stream(run, stream, StreamLayout{});
    w.push(run, stream, samples);
  }
  w.flush();
  return path;
}

TEST(SampleDigest, CanonicalSampleIsFiftyFourLittleEndianBytes) {
  RawSample s;
  s.index = 0x0102030405060708;
  s.counter = 0xA1B2;
  s.time_us = 0xC1C2C3C4;
  s.rate = {-1, 2, 0, 0, 0, 0x7F000001};
  s.temp = {-2, 0, 0, 0x1234};
  s.status = {0x80, 0, 0, 0, 0, 7};
  s.unit_status = 0x8001;
  std::string out;
  append_canonical_sample(out, s);
  ASSERT_EQ(out.size(), 54u);
  auto byte = [&](std::size_t i) { return static_cast<unsigned char>(out[i]); };
  EXPECT_EQ(byte(0), 0x08);  // index, LSB first
  EXPECT_EQ(byte(7), 0x01);
  EXPECT_EQ(byte(8), 0xB2);   // counter
  EXPECT_EQ(byte(10), 0xC4);  // time_us
  EXPECT_EQ(byte(14), 0xFF);  // rate[0] = -1
  EXPECT_EQ(byte(17), 0xFF);
  EXPECT_EQ(byte(18), 0x02);  // rate[1]
  EXPECT_EQ(byte(34), 0x01);  // rate[5] LSB
  EXPECT_EQ(byte(37), 0x7F);
  EXPECT_EQ(byte(38), 0xFE);  // temp[0] = -2
  EXPECT_EQ(byte(44), 0x34);  // temp[3]
  EXPECT_EQ(byte(46), 0x80);  // status[0]
  EXPECT_EQ(byte(51), 0x07);  // status[5]
  EXPECT_EQ(byte(52), 0x01);  // unit_status
  EXPECT_EQ(byte(53), 0x80);
}

TEST(SampleDigest, ReencodedChunksKeepTheDigestAndOneChangedCountChangesIt) {
  testing::TempDir dir;
  const auto a = make(2500, 1), b = make(700, 2);
  const auto digest = [](const std::string& path) {
    SampleReader reader(path);
    return run_samples_digest(reader, 1);
  };
  const auto base = digest(write_db(dir, "base.db", {{0, a}, {1, b}}));
  EXPECT_EQ(base.sha256.size(), 64u);
  EXPECT_EQ(base.samples, 3200);
  ASSERT_EQ(base.streams.size(), 2u);
  EXPECT_EQ(base.streams[0].samples, 2500);
  ASSERT_TRUE(base.streams[0].temp_min_c && base.streams[0].temp_max_c);
  EXPECT_NEAR(*base.streams[0].temp_min_c, 25.0, 0.1);
  EXPECT_NEAR(*base.streams[0].temp_max_c, 25.9, 0.1);

  // Other chunk lengths and another zstd level: other blobs, the same samples.
  SampleWriterOptions other;
  other.chunk_samples = 37;
  other.zstd_level = 9;
  const auto reencoded = digest(write_db(dir, "reencoded.db", {{0, a}, {1, b}}, other));
  EXPECT_EQ(reencoded.sha256, base.sha256);

  // One count of one sample: a different digest (a rate, a temperature, a status bit).
  for (int field = 0; field < 3; ++field) {
    auto changed = a;
    if (field == 0) changed[1234].rate[2] += 1;
    if (field == 1) changed[17].temp[0] -= 1;
    if (field == 2) changed[2499].status[3] ^= 1;
    const auto d = digest(write_db(dir, "changed" + std::to_string(field) + ".db", {{0, changed}, {1, b}}));
    EXPECT_NE(d.sha256, base.sha256) << "field " << field;
  }
  // The same samples in another stream number, or the streams' samples swapped: different.
  EXPECT_NE(digest(write_db(dir, "renumbered.db", {{0, a}, {2, b}})).sha256, base.sha256);
  // A missing sample at the end of a stream: different.
  auto shorter = b;
  shorter.pop_back();
  EXPECT_NE(digest(write_db(dir, "shorter.db", {{0, a}, {1, shorter}})).sha256, base.sha256);
}

TEST(SampleDigest, ARunWithoutSamplesIsAnError) {
  testing::TempDir dir;
  const std::string path = dir.file("empty.db");
  RunStore runs(path);
  const auto run = runs.create_run("bias-static", {}, {}, {}, nullptr, "test");
  SampleReader reader(path);
  try {
    run_samples_digest(reader, run);
    FAIL() << "no error";
  } catch (const std::invalid_argument& e) {
    EXPECT_NE(std::string(e.what()).find("no stored samples"), std::string::npos) << e.what();
  }
}

}  // namespace
}  // namespace fogrig::storage
