#include "storage/sample_store.hpp"

#include <gtest/gtest.h>

#include <algorithm>
#include <atomic>
#include <cmath>
#include <thread>

#include "storage/database.hpp"
#include "storage/testing/support.hpp"

namespace fogrig::storage {
namespace {

using core::RawSample;
using namespace std::chrono_literals;

class SampleStoreTest : public ::testing::Test {
 protected:
  testing::TempDir dir;
  std::string path = dir.file("samples.db");
  RunStore runs{path};
  std::int64_t run = runs.create_run("bias-static", {}, {}, {}, nullptr, "test");

  static std::vector<RawSample> make(std::size_t n, std::uint64_t seed = 1) {
    testing::RealisticStream gen(seed);
    std::vector<RawSample> v(n);
    for (auto& s : v) s = gen.next();
    return v;
  }

  std::int64_t chunk_rows(int stream) {
    Database db(path);
    auto st = db.prepare("SELECT count(*) FROM sample_chunks WHERE run_id = ? AND stream = ?");
    st.bind(1, run).bind(2, stream);
    st.step();
    return st.column_int64(0);
  }
};

// Brute-force reference of SampleReader::decimate's contract.
std::vector<DecimatedPoint> reference_decimate(const std::vector<RawSample>& all, bool temp, int ch,
                                               double scale, std::int64_t from, std::int64_t to,
                                               int max_points) {
  from = std::max(from, all.front().index);
  to = std::min(to, all.back().index);
  const std::int64_t width = (to - from + 1 + max_points - 1) / max_points;
  std::vector<DecimatedPoint> out;
  std::int64_t sum = 0;
  for (const auto& s : all) {
    if (s.index < from || s.index > to) continue;
    const std::int64_t b_from = from + (s.index - from) / width * width;
    const double v = static_cast<double>(temp ? s.temp[static_cast<std::size_t>(ch)]
                                              : s.rate[static_cast<std::size_t>(ch)]);
    if (out.empty() || out.back().from != b_from) {
      if (!out.empty())
        out.back().mean = static_cast<double>(sum) / static_cast<double>(out.back().count) * scale;
      out.push_back({b_from, std::min(to, b_from + width - 1), v * scale, v * scale, 0.0, 0});
      sum = 0;
    }
    auto& p = out.back();
    p.min = std::min(p.min, v * scale);
    p.max = std::max(p.max, v * scale);
    sum += static_cast<std::int64_t>(v);
    ++p.count;
  }
  if (!out.empty())
    out.back().mean = static_cast<double>(sum) / static_cast<double>(out.back().count) * scale;
  return out;
}

TEST_F(SampleStoreTest, HundredThousandSamplesRoundTripWithGaps) {
  auto a = make(100000, 1);
  for (std::size_t i = 30000; i < a.size(); ++i) a[i].index += 777;  // a gap in index
  StreamLayout lv;
  lv.unit_type = "lv6";
  lv.rate_channels = 6;
  lv.temp_channels = 2;
  lv.channel_names = {"g1", "g2", "g3", "a1", "a2", "a3"};
  lv.channel_lsb = {1e-6, 1e-6, 1e-6, 1e-3, 1e-3, 1e-3};
  lv.unit_name = "lv";  // the daemon's unit name (config units[].name)
  auto b = make(20000, 2);
  for (auto& s : b) s.rate[5] = static_cast<std::int32_t>(s.index * 3), s.temp[2] = s.temp[3] = 0;
  {
    SampleWriter w(path);
    w.open_stream(run, 0, StreamLayout{});
    w.open_stream(run, 1, lv);
    for (std::size_t i = 0; i < a.size(); ++i) {
      w.push(run, 0, a[i]);
      if (i < b.size()) w.push(run, 1, b[i]);
    }
    w.flush();
    const auto st = w.stats();
    EXPECT_EQ(st.samples_pushed, 120000u);
    EXPECT_EQ(st.samples_committed, 120000u);
    EXPECT_EQ(st.chunks_committed, 500u + 100u);
    EXPECT_GT(st.bytes_stored, 0u);
  }
  SampleReader r(path);
  const auto streams = r.streams(run);
  ASSERT_EQ(streams.size(), 2u);
  EXPECT_EQ(streams[0].samples, 100000);
  EXPECT_EQ(streams[0].first_index, 0);
  EXPECT_EQ(streams[0].last_index, a.back().index);
  EXPECT_EQ(streams[1].layout.unit_type, "lv6");
  EXPECT_EQ(streams[1].layout.channel_names[4], "a2");
  EXPECT_EQ(streams[1].layout.unit_name, "lv");
  EXPECT_EQ(streams[0].layout.unit_name, "") << "an unnamed stream stays unnamed";
  EXPECT_FALSE(streams[0].layout.to_json().contains("unit_name"));
  EXPECT_EQ(r.read(run, 0, 0, a.back().index), a);
  // Channels by layout name or position: lv6 "a3" = "g6" is rate[5] in m/s² (LSB 1e-3).
  for (const char* name : {"a3", "g6"}) {
    const auto acc = r.decimate(run, 1, name, 0, 1 << 30, 1);
    ASSERT_EQ(acc.size(), 1u);
    EXPECT_DOUBLE_EQ(acc[0].min, 0.0);
    EXPECT_DOUBLE_EQ(acc[0].max, 3.0 * 19999 * 1e-3);
  }
  EXPECT_THROW(r.decimate(run, 1, "g7", 0, 100, 1), std::invalid_argument);
  EXPECT_THROW(r.decimate(run, 1, "a4", 0, 100, 1), std::invalid_argument);
  EXPECT_EQ(r.decimate(run, 1, "t2", 0, 100, 1).size(), 1u);
  EXPECT_THROW(r.decimate(run, 1, "t3", 0, 100, 1), std::invalid_argument);
  // A sub-range that starts and ends inside chunks.
  const auto part = r.read(run, 0, 12345, 40123);
  ASSERT_FALSE(part.empty());
  EXPECT_EQ(part.front().index, 12345);
  EXPECT_EQ(part.back().index, 40123);
  EXPECT_EQ(part.size(), static_cast<std::size_t>(40123 - 12345 + 1 - 777));
  const auto b_back = r.read(run, 1, 0, 1 << 30);
  ASSERT_EQ(b_back.size(), b.size());
  for (std::size_t i = 0; i < b.size(); ++i) {
    ASSERT_EQ(b_back[i].rate, b[i].rate);
    ASSERT_EQ(b_back[i].temp[1], b[i].temp[1]);
  }
  EXPECT_TRUE(r.read(run, 0, 500000, 600000).empty());
}

TEST_F(SampleStoreTest, DecimateMatchesBruteForce) {
  auto a = make(50000, 4);
  for (std::size_t i = 20000; i < a.size(); ++i) a[i].index += 5000;  // a gap spanning buckets
  {
    SampleWriterOptions o;
    o.chunk_samples = 173;  // chunk edges fall anywhere in buckets
    SampleWriter w(path, o);
    w.open_stream(run, 0, StreamLayout{});
    w.push(run, 0, a);
  }
  // The same contract read through SQLite and through a summary cache (cold, then warm).
  auto cache = std::make_shared<SummaryCache>();
  for (int pass = 0; pass < 3; ++pass) {
    SampleReader r(path, pass == 0 ? nullptr : cache);
    const double lsb = default_rate_lsb_rads();
    EXPECT_NEAR(lsb, 4.76837158203125e-7 * M_PI / 180.0, 1e-22);
    struct Case {
      std::string channel;
      bool temp;
      int ch;
      double scale;
      std::int64_t from, to;
      int points;
    };
    for (const Case& c : std::vector<Case>{{"g1", false, 0, lsb, 0, 1 << 30, 1000},
                                           {"g3", false, 2, lsb, 1234, 40000, 77},
                                           {"t2", true, 1, 1.0 / 256.0, -100, 54999, 1},
                                           {"g4", false, 3, lsb, 30000, 30005, 1000},
                                           {"t4", true, 3, 1.0 / 256.0, 19990, 25010, 3}}) {
      const auto got = r.decimate(run, 0, c.channel, c.from, c.to, c.points);
      const auto want = reference_decimate(a, c.temp, c.ch, c.scale, c.from, c.to, c.points);
      ASSERT_EQ(got.size(), want.size()) << c.channel;
      ASSERT_LE(got.size(), static_cast<std::size_t>(c.points));
      for (std::size_t i = 0; i < got.size(); ++i) {
        EXPECT_EQ(got[i].from, want[i].from) << c.channel << " " << i;
        EXPECT_EQ(got[i].to, want[i].to);
        EXPECT_EQ(got[i].count, want[i].count);
        EXPECT_DOUBLE_EQ(got[i].min, want[i].min);
        EXPECT_DOUBLE_EQ(got[i].max, want[i].max);
        EXPECT_NEAR(got[i].mean, want[i].mean, 1e-12 * std::abs(want[i].mean) + 1e-15);
      }
    }
    // Earth rate + bias of gyro 1 (7177 LSB) is recovered as the overall mean, in rad/s.
    const auto one = r.decimate(run, 0, "g1", 0, 1 << 30, 1);
    ASSERT_EQ(one.size(), 1u);
    EXPECT_EQ(one[0].count, 50000);
    EXPECT_NEAR(one[0].mean / lsb, 7177.0, 3 * 2471.0 / std::sqrt(50000.0));
    EXPECT_THROW(r.decimate(run, 0, "g5", 0, 10, 10), std::invalid_argument);
    EXPECT_THROW(r.decimate(run, 0, "x", 0, 10, 10), std::invalid_argument);
    EXPECT_THROW(r.decimate(run, 3, "g1", 0, 10, 10), std::invalid_argument);
    EXPECT_THROW(r.decimate(run, 0, "g1", 0, 10, 0), std::invalid_argument);
    EXPECT_TRUE(r.decimate(run, 0, "g1", 10, 5, 10).empty());
    const auto info = r.stream(run, 0);
    ASSERT_TRUE(info.has_value());
    EXPECT_EQ(info->samples, 50000);
    EXPECT_EQ(info->first_index, a.front().index);
    EXPECT_EQ(info->last_index, a.back().index);
    EXPECT_FALSE(r.stream(run, 3).has_value());
  }
  EXPECT_EQ(cache->chunks(), static_cast<std::size_t>(chunk_rows(0)));
}

TEST_F(SampleStoreTest, CachedSummariesFollowAGrowingStreamAndStayBounded) {
  const auto a = make(30000, 7);
  const std::vector<RawSample> head(a.begin(), a.begin() + 12000);
  const std::vector<RawSample> tail(a.begin() + 12000, a.end());
  SampleWriterOptions o;
  o.chunk_samples = 200;
  {
    SampleWriter w(path, o);
    w.open_stream(run, 0, StreamLayout{});
    w.push(run, 0, head);
  }
  auto cache = std::make_shared<SummaryCache>(200);  // 150 chunks per stream below
  SampleReader r(path, cache);
  const double lsb = default_rate_lsb_rads();
  auto check = [&](const std::vector<RawSample>& stored) {
    const auto got = r.decimate(run, 0, "g2", 0, 1 << 30, 97);
    const auto want = reference_decimate(stored, false, 1, lsb, 0, 1 << 30, 97);
    ASSERT_EQ(got.size(), want.size());
    for (std::size_t i = 0; i < got.size(); ++i) {
      EXPECT_EQ(got[i].from, want[i].from);
      EXPECT_EQ(got[i].count, want[i].count);
      EXPECT_DOUBLE_EQ(got[i].min, want[i].min);
      EXPECT_DOUBLE_EQ(got[i].max, want[i].max);
    }
    EXPECT_EQ(r.stream(run, 0)->samples, static_cast<std::int64_t>(stored.size()));
    EXPECT_EQ(r.stream(run, 0)->last_index, stored.back().index);
  };
  check(head);
  EXPECT_EQ(cache->chunks(), 60u);
  {
    SampleWriter w(path, o);  // the stream grows after the cache has read it (as on a resume)
    w.open_stream(run, 0, StreamLayout{});
    w.push(run, 0, tail);
  }
  check(a);
  EXPECT_EQ(cache->chunks(), 150u);
  // A second stream pushes the cache past its bound: the first stream is dropped, and read
  // again (correctly) when asked for.
  const auto run2 = runs.create_run("bias-static", {}, {}, {}, nullptr, "test");
  {
    SampleWriter w(path, o);
    w.open_stream(run2, 0, StreamLayout{});
    w.push(run2, 0, a);
  }
  EXPECT_EQ(r.stream(run2, 0)->samples, 30000);
  EXPECT_EQ(cache->chunks(), 150u);
  check(a);
  EXPECT_EQ(cache->chunks(), 150u);
}

TEST_F(SampleStoreTest, BackPressureBlocksAndDropsNothing) {
  SampleWriterOptions o;
  o.queue_capacity = 4;
  o.chunk_samples = 16;
  const auto a = make(3000, 5);
  {
    SampleWriter w(path, o);
    w.open_stream(run, 0, StreamLayout{});
    for (const auto& s : a) w.push(run, 0, s);
    w.flush();
    const auto st = w.stats();
    EXPECT_EQ(st.samples_committed, a.size());
    EXPECT_LE(st.queue_high_water, 4u);
    EXPECT_EQ(st.queue_high_water, 4u);  // the producer outran the writer and was held back
  }
  SampleReader r(path);
  EXPECT_EQ(r.read(run, 0, 0, 1 << 30), a);
}

TEST_F(SampleStoreTest, PartialChunkIsCommittedWithinIntervalAndGrowsInPlace) {
  const auto a = make(90, 6);
  SampleWriter w(path);  // commit_interval 250 ms, chunk 200
  w.open_stream(run, 0, StreamLayout{});
  SampleReader r(path);
  w.push(run, 0, std::span<const RawSample>(a.data(), 40));
  std::this_thread::sleep_for(400ms);  // no flush: the writer's deadline must commit them
  EXPECT_EQ(r.read(run, 0, 0, 1000).size(), 40u);
  w.push(run, 0, std::span<const RawSample>(a.data() + 40, 50));
  std::this_thread::sleep_for(400ms);
  EXPECT_EQ(r.read(run, 0, 0, 1000), a);
  EXPECT_EQ(chunk_rows(0), 1);  // the open chunk was rewritten, not split
  EXPECT_GE(w.stats().commits, 2u);
}

TEST_F(SampleStoreTest, ReopenedStreamContinuesWithNewChunks) {
  const auto a = make(1000, 7);
  {
    SampleWriter w(path);
    w.open_stream(run, 0, StreamLayout{});
    w.push(run, 0, std::span<const RawSample>(a.data(), 450));
  }
  {
    SampleWriter w(path);
    w.open_stream(run, 0, StreamLayout{});
    EXPECT_THROW(w.push(run, 0, a[449]), std::invalid_argument);  // must follow the stored samples
    w.push(run, 0, std::span<const RawSample>(a.data() + 450, 550));
  }
  EXPECT_EQ(chunk_rows(0), 3 + 3);  // 200+200+50, then 200+200+150
  SampleReader r(path);
  EXPECT_EQ(r.read(run, 0, 0, 5000), a);
}

TEST_F(SampleStoreTest, ContractErrors) {
  SampleWriter w(path);
  EXPECT_THROW(w.push(run, 0, RawSample{}), std::logic_error);
  EXPECT_THROW(w.open_stream(run + 99, 0, StreamLayout{}), StorageError);  // no such run
  StreamLayout bad;
  bad.rate_channels = 9;
  EXPECT_THROW(w.open_stream(run, 0, bad), std::invalid_argument);
  w.open_stream(run, 0, StreamLayout{});  // the writer still works
  StreamLayout other;
  other.rate_channels = 3;
  EXPECT_THROW(w.open_stream(run, 0, other), std::invalid_argument);
  RawSample s;
  s.index = 5;
  w.push(run, 0, s);
  EXPECT_THROW(w.push(run, 0, s), std::invalid_argument);
  w.flush();
  EXPECT_EQ(SampleReader(path).read(run, 0, 0, 10).size(), 1u);
}

TEST_F(SampleStoreTest, WriteErrorIsStoredAndRethrown) {
  SampleWriter w(path);
  w.open_stream(run, 0, StreamLayout{});
  RawSample s;
  w.push(run, 0, s);
  w.flush();
  {
    Database db(path);
    db.exec("DROP TABLE sample_chunks");  // sabotage: the next chunk write must fail
  }
  s.index = 1;
  w.push(run, 0, s);
  try {
    w.flush();
    FAIL() << "flush did not rethrow the write error";
  } catch (const StorageError& e) {
    EXPECT_NE(std::string(e.what()).find("sample_chunks"), std::string::npos) << e.what();
  }
  s.index = 2;
  EXPECT_THROW(w.push(run, 0, s), StorageError);  // sticky
}

TEST(StreamLayout, JsonRoundTripAndErrorsNameTheKey) {
  StreamLayout l;
  l.unit_type = "lv6";
  l.rate_hz = 800;
  l.rate_channels = 6;
  l.temp_channels = 1;
  l.channel_names = {"g1", "g2", "g3", "a1", "a2", "a3"};
  l.channel_lsb = {1, 2, 3, 4, 5, 6};
  const auto back = StreamLayout::from_json(l.to_json());
  EXPECT_EQ(back.to_json(), l.to_json());
  EXPECT_DOUBLE_EQ(back.rate_lsb(4), 5.0);
  EXPECT_DOUBLE_EQ(StreamLayout{}.rate_lsb(2), default_rate_lsb_rads());
  try {
    StreamLayout::from_json({{"rate_chanels", 3}});
    FAIL();
  } catch (const std::invalid_argument& e) {
    EXPECT_NE(std::string(e.what()).find("rate_chanels"), std::string::npos);
  }
  EXPECT_THROW(StreamLayout::from_json({{"rate_hz", "fast"}}), std::invalid_argument);
  EXPECT_THROW(StreamLayout::from_json({{"channel_lsb", {1.0}}}), std::invalid_argument);
}

}  // namespace
}  // namespace fogrig::storage

namespace fogrig::storage {
namespace {

// Another connection holds the write lock longer than SQLite's 5 s busy timeout: the writer
// keeps the samples queued and retries, and commits every one once the lock is released.
// The writer takes the write lock only to store what is ready, not while samples arrive: another
// connection (the engine's run store) gets the lock within milliseconds while a producer pushes
// at full speed. The writer used to keep its transaction open from the first full chunk until
// the commit was due (80 % of the commit interval), so at --speed max the lock was nearly always
// held and the engine's writes could starve past their busy timeout ("database is locked").
TEST_F(SampleStoreTest, AnotherConnectionGetsTheWriteLockWhileSamplesStream) {
  SampleWriterOptions o;
  o.commit_interval = 1000ms;  // the old code: the lock held ≈ 800 ms of every second
  const auto a = make(200'000, 11);
  SampleWriter w(path, o);
  w.open_stream(run, 0, StreamLayout{});
  std::atomic<bool> done{false};
  std::thread producer([&] {
    for (std::size_t i = 0; i < a.size(); i += 200) {
      w.push(run, 0, std::span<const RawSample>(a.data() + i, 200));
      std::this_thread::sleep_for(2ms);  // ≈ 100 000 samples/s, a --speed max stream
    }
    done = true;
  });
  Database other(path, DatabaseOptions{.busy_timeout_ms = 3000});
  std::vector<double> waits_ms;
  std::this_thread::sleep_for(300ms);
  while (!done && waits_ms.size() < 40) {
    const auto t0 = std::chrono::steady_clock::now();
    other.exec("BEGIN IMMEDIATE");
    waits_ms.push_back(
        std::chrono::duration<double, std::milli>(std::chrono::steady_clock::now() - t0).count());
    other.exec("COMMIT");
    std::this_thread::sleep_for(37ms);
  }
  producer.join();
  w.flush();
  ASSERT_GE(waits_ms.size(), 10u);
  std::sort(waits_ms.begin(), waits_ms.end());
  const double median = waits_ms[waits_ms.size() / 2];
  EXPECT_LT(median, 50.0) << "median wait for the write lock, ms (worst " << waits_ms.back() << ")";
  EXPECT_EQ(w.stats().samples_committed, a.size());
  EXPECT_EQ(SampleReader(path).read(run, 0, 0, 1 << 30), a);
}

TEST_F(SampleStoreTest, ALockShorterThanTheBufferLosesNothing) {
  const auto a = make(3000, 8);
  SampleWriter w(path);
  w.open_stream(run, 0, StreamLayout{});
  w.push(run, 0, std::span<const RawSample>(a.data(), 500));
  w.flush();
  {
    Database other(path);
    other.exec("BEGIN IMMEDIATE");
    const auto t0 = std::chrono::steady_clock::now();
    for (std::size_t i = 500; i < a.size(); i += 100) {  // 2500 samples over ≈ 5.5 s
      w.push(run, 0, std::span<const RawSample>(a.data() + i, 100));
      std::this_thread::sleep_until(t0 + std::chrono::milliseconds(220 * ((i - 500) / 100 + 1)));
    }
    EXPECT_LT(w.stats().samples_committed, a.size()) << "the lock held the writer back";
    other.exec("COMMIT");
  }
  w.flush();
  const auto st = w.stats();
  EXPECT_EQ(st.samples_committed, a.size());
  EXPECT_EQ(st.errors, 0u);
  EXPECT_GE(st.lock_waits, 1u);
  EXPECT_GE(st.lock_wait_max_ms, 5000u) << "longer than the connection's busy timeout";
  EXPECT_EQ(SampleReader(path).read(run, 0, 0, 1 << 30), a);
}

// A lock longer than the queue holds: the writer gives up with an error naming the lock (the
// producer is not blocked forever), what was committed stays, and the next open_stream starts
// the writer over.
TEST_F(SampleStoreTest, ALockLongerThanTheBufferFailsLoudlyAndTheWriterStartsOver) {
  SampleWriterOptions o;
  o.queue_capacity = 200;
  const auto a = make(20000, 9);
  SampleWriter w(path, o);
  w.open_stream(run, 0, StreamLayout{});
  w.push(run, 0, std::span<const RawSample>(a.data(), 500));
  w.flush();
  {
    Database other(path);
    other.exec("BEGIN IMMEDIATE");
    try {
      // The acquisition keeps pushing (≈ 10 000 samples/s) while the lock is held: the queue fills
      // once the writer waits for the lock at its commit. (The writer keeps the samples it took
      // from the queue in memory until then: a producer that stopped pushing would leave the
      // writer waiting for the lock as long as the other connection holds it.)
      for (std::size_t i = 500; i < a.size(); ++i) {
        w.push(run, 0, a[i]);
        if (i % 10 == 0) std::this_thread::sleep_for(1ms);
      }
      w.flush();
      FAIL() << "the writer waited for the lock beyond its buffer";
    } catch (const StorageError& e) {
      EXPECT_NE(std::string(e.what()).find("locked by another connection"), std::string::npos) << e.what();
    }
    other.exec("ROLLBACK");
  }
  EXPECT_EQ(w.stats().errors, 1u);
  EXPECT_EQ(SampleReader(path).read(run, 0, 0, 1 << 30), std::vector<RawSample>(a.begin(), a.begin() + 500))
      << "the committed samples are intact";
  // Start over: the stream continues after its last stored sample.
  w.open_stream(run, 0, StreamLayout{});
  EXPECT_EQ(w.stats().recoveries, 1u);
  EXPECT_THROW(w.push(run, 0, a[499]), std::invalid_argument);
  w.push(run, 0, std::span<const RawSample>(a.data() + 19000, 1000));
  w.flush();
  const auto stored = SampleReader(path).read(run, 0, 0, 1 << 30);
  ASSERT_EQ(stored.size(), 1500u);
  EXPECT_EQ(stored.back(), a.back());
}

// A lock held with no producer pushing: the queue never fills, so without a bound a flush() would
// wait as long as the other connection holds the lock. It gives up after max_lock_wait, naming
// the lock; what was committed stays.
TEST_F(SampleStoreTest, AFlushUnderAForeignLockWithNoProducerGivesUpAfterTheMaxLockWait) {
  SampleWriterOptions o;
  o.max_lock_wait = 800ms;
  const auto a = make(1000, 10);
  SampleWriter w(path, o);
  w.open_stream(run, 0, StreamLayout{});
  w.push(run, 0, std::span<const RawSample>(a.data(), 500));
  w.flush();
  Database other(path);
  other.exec("BEGIN IMMEDIATE");
  w.push(run, 0, std::span<const RawSample>(a.data() + 500, 300));
  const auto t0 = std::chrono::steady_clock::now();
  try {
    w.flush();
    FAIL() << "the flush waited for the lock and then committed while it was held";
  } catch (const StorageError& e) {
    const std::string what = e.what();
    EXPECT_NE(what.find("locked by another connection"), std::string::npos) << what;
    EXPECT_NE(what.find("max_lock_wait"), std::string::npos) << what;
  }
  const double waited_s = std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
  EXPECT_GE(waited_s, 0.7);
  EXPECT_LT(waited_s, 10.0);
  other.exec("ROLLBACK");
  EXPECT_EQ(SampleReader(path).read(run, 0, 0, 1 << 30), std::vector<RawSample>(a.begin(), a.begin() + 500));
}

}  // namespace
}  // namespace fogrig::storage
