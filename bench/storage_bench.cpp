// Storage benchmark: ingest rate through SampleWriter against a bare loop that inserts the same
// raw 44-byte frames as ~1 s blobs, stored bytes per frame, and decimation latency over a long
// run. Prints each figure with its ratio to the stated limit or peer.
//
//   storage_bench [--hours H] [--dir DIR] [--zstd-level L]
//   (default 10 h of 200 Hz samples = 7.2 M frames, zstd level 3)
#include <time.h>

#include <algorithm>
#include <chrono>
#include <cstdio>
#include <cstring>
#include <filesystem>
#include <string>
#include <vector>

#include "storage/database.hpp"
#include "storage/sample_store.hpp"
#include "storage/schema.hpp"
#include "storage/testing/support.hpp"

namespace fs = std::filesystem;
using namespace fogrig;
using Clock = std::chrono::steady_clock;

namespace {

constexpr double kStatedRawLimitFps = 4.2e6;  // the lead's figure for the bare raw-blob loop
constexpr double kBytesPerFrameLimit = 24.0;
constexpr double kDecimateLimitMs = 50.0;
constexpr std::size_t kFrameSize = 44;
constexpr int kBlobFrames = 200;  // ~1 s at 200 Hz

double seconds_since(Clock::time_point t0) {
  return std::chrono::duration<double>(Clock::now() - t0).count();
}

// CPU seconds of this process (all threads) or of the calling thread: figures that hold when
// other work shares the machine's cores.
double cpu_seconds(clockid_t clock) {
  timespec ts{};
  clock_gettime(clock, &ts);
  return static_cast<double>(ts.tv_sec) + 1e-9 * static_cast<double>(ts.tv_nsec);
}

struct Rate {
  double wall_fps = 0;
  double cpu_fps = 0;  // frames per CPU second of the process
};

void put_be(std::uint8_t* p, std::uint64_t v, int n) {
  for (int i = n - 1; i >= 0; --i, v >>= 8) p[i] = static_cast<std::uint8_t>(v);
}

// The wire frame of a sample (sync, counter, time, 4 rates, 4 temps, 4 status, unit status;
// the CRC field is left zero: it does not change what a raw insert costs).
void pack_frame(const core::RawSample& s, std::uint8_t* p) {
  const std::uint8_t sync[4] = {0xFE, 0x81, 0xFF, 0x5A};
  std::memcpy(p, sync, 4);
  put_be(p + 4, s.counter, 2);
  put_be(p + 6, s.time_us, 4);
  for (int i = 0; i < 4; ++i)
    put_be(p + 10 + 4 * i, static_cast<std::uint32_t>(s.rate[static_cast<std::size_t>(i)]), 4);
  for (int i = 0; i < 4; ++i)
    put_be(p + 26 + 2 * i, static_cast<std::uint16_t>(s.temp[static_cast<std::size_t>(i)]), 2);
  for (int i = 0; i < 4; ++i) p[34 + i] = s.status[static_cast<std::size_t>(i)];
  put_be(p + 38, s.unit_status, 2);
  put_be(p + 40, 0, 4);
}

Rate raw_blob_loop(const std::string& path, const std::vector<std::uint8_t>& frames, std::size_t n) {
  storage::Database db(path);
  db.exec(
      "CREATE TABLE raw_chunks (id INTEGER PRIMARY KEY, first_index INTEGER NOT NULL, data BLOB NOT NULL)");
  auto ins = db.prepare("INSERT INTO raw_chunks(first_index, data) VALUES (?, ?)");
  const auto t0 = Clock::now();
  const double c0 = cpu_seconds(CLOCK_PROCESS_CPUTIME_ID);
  auto tx_start = Clock::now();
  db.exec("BEGIN IMMEDIATE");
  for (std::size_t i = 0; i < n; i += kBlobFrames) {
    const std::size_t k = std::min<std::size_t>(kBlobFrames, n - i);
    ins.bind(1, static_cast<std::int64_t>(i))
        .bind_blob(2, {frames.data() + i * kFrameSize, k * kFrameSize})
        .run();
    if (Clock::now() - tx_start >= std::chrono::milliseconds(200)) {  // same commit cadence as the writer
      db.exec("COMMIT");
      db.exec("BEGIN IMMEDIATE");
      tx_start = Clock::now();
    }
  }
  db.exec("COMMIT");
  const auto frames_n = static_cast<double>(n);
  return {frames_n / seconds_since(t0), frames_n / (cpu_seconds(CLOCK_PROCESS_CPUTIME_ID) - c0)};
}

struct Latency {
  double first_ms = 0, median_ms = 0, max_ms = 0, cpu_median_ms = 0;
  std::size_t points = 0;
};

Latency time_decimate(const storage::SampleReader& r, std::int64_t run, std::int64_t from, std::int64_t to) {
  std::vector<double> ms, cpu_ms;
  Latency l;
  for (int rep = 0; rep < 21; ++rep) {
    const auto t0 = Clock::now();
    const double c0 = cpu_seconds(CLOCK_THREAD_CPUTIME_ID);
    const auto pts = r.decimate(run, 0, "g1", from, to, 1000);
    cpu_ms.push_back((cpu_seconds(CLOCK_THREAD_CPUTIME_ID) - c0) * 1e3);
    ms.push_back(seconds_since(t0) * 1e3);
    l.points = pts.size();
  }
  std::sort(cpu_ms.begin(), cpu_ms.end());
  l.cpu_median_ms = cpu_ms[cpu_ms.size() / 2];
  l.first_ms = ms.front();
  std::sort(ms.begin(), ms.end());
  l.median_ms = ms[ms.size() / 2];
  l.max_ms = ms.back();
  return l;
}

}  // namespace

int main(int argc, char** argv) {
  double hours = 10.0;
  int zstd_level = 3;
  std::string dir_arg;
  for (int i = 1; i < argc; ++i) {
    const std::string a = argv[i];
    if (a == "--hours" && i + 1 < argc)
      hours = std::stod(argv[++i]);
    else if (a == "--dir" && i + 1 < argc)
      dir_arg = argv[++i];
    else if (a == "--zstd-level" && i + 1 < argc)
      zstd_level = std::stoi(argv[++i]);
    else {
      std::fprintf(stderr, "usage: storage_bench [--hours H] [--dir DIR] [--zstd-level L]\n");
      return 2;
    }
  }
  storage::testing::TempDir tmp;
  const auto file = [&](const char* name) {
    return dir_arg.empty() ? tmp.file(name) : (fs::path(dir_arg) / name).string();
  };
  for (const char* f : {"raw.db", "samples.db"}) {
    for (const char* suffix : {"", "-wal", "-shm"}) fs::remove(file(f) + suffix);
  }

  const auto n = static_cast<std::size_t>(hours * 3600.0 * 200.0);
  std::printf("generating %zu samples (%.1f h at 200 Hz, ARW 0.005 deg/rt-h, LSB 2^-21 deg/s)\n", n, hours);
  std::vector<core::RawSample> samples(n);
  storage::testing::RealisticStream gen(42);
  for (auto& s : samples) s = gen.next();
  std::vector<std::uint8_t> frames(n * kFrameSize);
  for (std::size_t i = 0; i < n; ++i) pack_frame(samples[i], frames.data() + i * kFrameSize);

  const Rate raw = raw_blob_loop(file("raw.db"), frames, n);
  frames.clear();
  frames.shrink_to_fit();

  std::int64_t run = 0;
  {
    storage::Database db(file("samples.db"));
    storage::migrate(db);
    db.exec("INSERT INTO runs(procedure, status, created_at) VALUES ('bench', 'running', '')");
    run = db.last_insert_rowid();
  }
  storage::SampleWriterStats stats;
  Rate writer;
  double producer_cpu = 0, total_cpu = 0;
  {
    storage::SampleWriterOptions options;
    options.zstd_level = zstd_level;
    storage::SampleWriter w(file("samples.db"), options);
    w.open_stream(run, 0, storage::StreamLayout{});
    const auto t0 = Clock::now();
    const double c0 = cpu_seconds(CLOCK_PROCESS_CPUTIME_ID);
    const double p0 = cpu_seconds(CLOCK_THREAD_CPUTIME_ID);
    for (const auto& s : samples) w.push(run, 0, s);
    producer_cpu = cpu_seconds(CLOCK_THREAD_CPUTIME_ID) - p0;
    w.flush();
    writer.wall_fps = static_cast<double>(n) / seconds_since(t0);
    total_cpu = cpu_seconds(CLOCK_PROCESS_CPUTIME_ID) - c0;
    writer.cpu_fps = static_cast<double>(n) / total_cpu;
    stats = w.stats();
  }
  {
    storage::Database db(file("samples.db"));
    db.exec("PRAGMA wal_checkpoint(TRUNCATE)");
  }
  const double blob_bpf = static_cast<double>(stats.bytes_stored) / static_cast<double>(n);
  const double file_bpf = static_cast<double>(fs::file_size(file("samples.db"))) / static_cast<double>(n);

  std::printf(
      "\ningest, SampleWriter::push per sample (zstd level %d): %.3g frames/s wall, %.3g frames per CPU-s "
      "(%llu chunks, %llu commits, queue high water %zu)\n",
      zstd_level, writer.wall_fps, writer.cpu_fps, static_cast<unsigned long long>(stats.chunks_committed),
      static_cast<unsigned long long>(stats.commits), stats.queue_high_water);
  const double prod_ns = producer_cpu / static_cast<double>(n) * 1e9;
  const double writer_ns = (total_cpu - producer_cpu) / static_cast<double>(n) * 1e9;
  std::printf(
      "  CPU per frame: producer (push) %.0f ns, writer thread (encode, summary, zstd, SQLite) %.0f ns; "
      "on two free cores the slower of the two bounds ingest at %.3g frames/s\n",
      prod_ns, writer_ns, 1e9 / std::max(prod_ns, writer_ns));
  std::printf(
      "ingest, bare loop of raw 44-byte frames as %d-frame blobs (WAL): %.3g frames/s wall, %.3g per CPU-s\n",
      kBlobFrames, raw.wall_fps, raw.cpu_fps);
  std::printf(
      "  ratio writer / bare loop = %.2f wall, %.2f per CPU-s, %.2f two-free-cores bound vs loop CPU rate "
      "(aim >= 0.50); writer wall / stated limit %.2g = %.2f\n",
      writer.wall_fps / raw.wall_fps, writer.cpu_fps / raw.cpu_fps,
      1e9 / std::max(prod_ns, writer_ns) / raw.cpu_fps, kStatedRawLimitFps,
      writer.wall_fps / kStatedRawLimitFps);
  std::printf("\nstored bytes per 44-byte frame: %.2f in chunk blobs, %.2f in the database file\n", blob_bpf,
              file_bpf);
  std::printf("  ratio blob bytes / limit %.0f = %.2f (aim <= 1); compression vs raw frames %.1fx\n",
              kBytesPerFrameLimit, blob_bpf / kBytesPerFrameLimit, 44.0 / blob_bpf);

  samples.clear();
  samples.shrink_to_fit();
  storage::SampleReader reader(file("samples.db"));
  const auto info = reader.streams(run).at(0);
  const Latency aligned = time_decimate(reader, run, info.first_index, info.last_index);
  const Latency unaligned = time_decimate(reader, run, info.first_index + 137, info.last_index - 59);
  std::printf("\ndecimate g1 to 1000 points over %lld samples (%llu chunks):\n",
              static_cast<long long>(info.samples), static_cast<unsigned long long>(stats.chunks_committed));
  for (const auto& [name, l] :
       {std::pair{"buckets on chunk edges", aligned}, std::pair{"buckets across chunks", unaligned}}) {
    std::printf(
        "  %-22s first %.1f ms, median %.1f ms (CPU %.1f ms), max %.1f ms (%zu points); "
        "ratio median / limit %.0f ms = %.2f\n",
        name, l.first_ms, l.median_ms, l.cpu_median_ms, l.max_ms, l.points, kDecimateLimitMs,
        l.median_ms / kDecimateLimitMs);
  }
  return 0;
}
