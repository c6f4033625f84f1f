// Lossless chunked sample storage (architecture.md "Storage": sample_chunks).
//
// Samples of a run's stream are stored as chunks of ≈ 1 s (chunk_samples) of raw counts,
// delta-coded per column and compressed with zstd; each chunk also stores per-channel
// min/max/sum so that decimated reads of long runs need not decode every chunk.
//
// SampleWriter: one writer thread with its own connection, fed by a bounded queue. push()
// blocks when the queue is full (back-pressure, nothing dropped). The writer commits at least
// every commit_interval, so a crash loses at most that much. A write error is kept and
// rethrown (as StorageError) from the next push()/flush(); it is never swallowed.
//
// A database locked by another connection (a long reader-writer, `sqlite3 DB "BEGIN
// IMMEDIATE"`) is waited for as long as the samples fit in the queue: the writer retries the
// lock every few ms while the producers keep queueing, so a lock shorter than the buffer
// (queue_capacity samples: 82 s of one 200 Hz unit) loses nothing. When the queue is full the
// writer gives up with a StorageError naming the lock and the buffer, rather than block the
// acquisition; it also gives up after max_lock_wait (120 s), so a flush() with no producer
// pushing never waits forever. A full disk is a StorageError beginning "disk full".
//
// Partial chunks: when samples arrive slower than a chunk fills (a real 200 Hz stream), the
// writer stores the open chunk as it stands before each commit and rewrites that same row as it
// grows, so a crash loses at most commit_interval of samples while chunks stay ≈ chunk_samples
// long. A chunk may be shorter (at a flush, a reopen or the end of a stream).
#pragma once

#include <chrono>
#include <cstdint>
#include <memory>
#include <nlohmann/json.hpp>
#include <optional>
#include <span>
#include <string>
#include <vector>

#include "core/default_init.hpp"
#include "core/raw_sample.hpp"
#include "storage/run_store.hpp"

namespace fogrig::storage {

// What a stream's counts mean; stored with the stream.
struct StreamLayout {
  std::string unit_type = "space4";  // space4 | lv6
  double rate_hz = 200.0;
  int rate_channels = 4;  // channels used in RawSample::rate
  int temp_channels = 4;
  std::vector<std::string> channel_names{"g1", "g2", "g3", "g4"};
  std::vector<double> channel_lsb{};  // SI per count of each rate channel (rad/s, or m/s²)
  double temp_lsb_c = 1.0 / 256.0;
  // The daemon's name of the unit that recorded the stream (config units[].name, e.g. "imu",
  // "lv"); empty when not named (streams written before several units per daemon). JSON key
  // "unit_name", written only when not empty.
  std::string unit_name;

  // SI per count of rate channel i: channel_lsb[i], or default_rate_lsb_rads() when empty.
  double rate_lsb(int channel) const;
  // channel_names[i], or "g<i+1>" when absent.
  std::string rate_channel_name(int channel) const;
  // Throws std::invalid_argument naming the field (channel counts, rate_hz, channel_lsb size).
  void validate() const;
  nlohmann::json to_json() const;
  // Missing keys take the defaults above; unknown keys and wrong types throw std::invalid_argument
  // naming the key.
  static StreamLayout from_json(const nlohmann::json& j);
};

// 2^-21 °/s in rad/s: the space unit's rate LSB.
double default_rate_lsb_rads();

struct SampleWriterOptions {
  std::size_t queue_capacity = 16384;  // samples
  std::chrono::milliseconds commit_interval{250};
  int chunk_samples = 200;
  int zstd_level = 3;  // 1 is ~15 % cheaper for ~1 % more bytes on gyro noise (see storage_bench)
  // The longest the writer waits for a write lock held by another connection, even while the
  // queue has room: a flush() with no producer pushing would otherwise wait as long as the lock
  // is held (a forgotten `sqlite3 DB "BEGIN IMMEDIATE"`), and the run with it.
  std::chrono::milliseconds max_lock_wait{120000};
};

struct SampleWriterStats {
  std::uint64_t samples_pushed = 0;
  std::uint64_t samples_committed = 0;
  std::uint64_t chunks_committed = 0;
  std::uint64_t bytes_stored = 0;  // compressed blob bytes
  std::uint64_t commits = 0;
  std::size_t queue_depth = 0;
  std::size_t queue_high_water = 0;
  // The database locked by another connection: transactions that had to wait for the write
  // lock, and the longest wait (ms) — the samples were buffered meanwhile.
  std::uint64_t lock_waits = 0;
  std::uint64_t lock_wait_max_ms = 0;
  std::uint64_t errors = 0;      // write errors (each failed the writer until the next open_stream)
  std::uint64_t recoveries = 0;  // restarts after an error (open_stream on a failed writer)
};

class SampleWriter {
 public:
  SampleWriter(const std::string& db_path, SampleWriterOptions options = {});
  ~SampleWriter();  // flushes and joins
  SampleWriter(const SampleWriter&) = delete;
  SampleWriter& operator=(const SampleWriter&) = delete;

  // Declares a stream of a run before its samples are pushed (idempotent; the layout is stored,
  // replacing an earlier one). Waits until the stream row is committed; throws StorageError
  // (e.g. the run does not exist) or std::invalid_argument (bad layout). When the stream already
  // has stored samples (a resumed run), new indices must follow the stored ones.
  // On a writer failed by an error (a full disk, a lock held past the buffer) it first starts
  // over: the transaction in flight is rolled back (what was committed stays), the connection
  // is reopened and every stream is forgotten (each must be opened again); the samples that
  // were not committed when the error struck are lost with it (the error reported them).
  void open_stream(std::int64_t run, int stream, const StreamLayout& layout);
  // Queues one sample; blocks while the queue is full. Indices of a stream must increase
  // (std::invalid_argument otherwise); the stream must have been opened (std::logic_error).
  // Thread-safe. Rethrows a stored writer error as StorageError.
  void push(std::int64_t run, int stream, const core::RawSample& sample);
  // Queues several samples of one stream (same contract; cheaper per sample).
  void push(std::int64_t run, int stream, std::span<const core::RawSample> samples);
  // Writes any partial chunk and waits until everything pushed so far is committed.
  void flush();
  SampleWriterStats stats() const;

 private:
  struct Impl;
  std::unique_ptr<Impl> impl_;
};

struct StreamInfo {
  int stream = 0;
  StreamLayout layout;
  std::int64_t samples = 0;  // stored samples
  std::int64_t first_index = 0;
  std::int64_t last_index = -1;
};

// Min/max/mean of one channel over a bucket of sample indices [from, to].
struct DecimatedPoint {
  std::int64_t from = 0;
  std::int64_t to = 0;
  double min = 0.0;
  double max = 0.0;
  double mean = 0.0;
  std::int64_t count = 0;
};

// Chunk summaries (index range, count, summary bytes) of streams kept in memory, shared by the
// readers of one database (e.g. an HTTP server's pool of connections): a decimated read of a
// 10 h stream then walks its 36 000 summaries in memory instead of through SQLite (~60 ms each
// time before), and a growing stream's new chunks are fetched incrementally (chunks are never
// rewritten). At most `max_chunks` summaries are kept; the least recently used streams go
// first. Thread-safe.
class SummaryCache {
 public:
  explicit SummaryCache(std::size_t max_chunks = 4'000'000);
  ~SummaryCache();
  SummaryCache(const SummaryCache&) = delete;
  SummaryCache& operator=(const SummaryCache&) = delete;
  std::size_t chunks() const;  // summaries held now

 private:
  friend class SampleReader;
  struct Impl;
  std::unique_ptr<Impl> impl_;
};

// Which channels SampleReader::read_columns decodes (layout channel numbers, 0-based).
struct ChannelSelection {
  std::vector<int> rate;
  std::vector<int> temp;
  bool index = true;  // keep the sample indices (without: SampleColumns::index stays empty)
  // The rate channels as the stored counts (SampleColumns::rate_counts, 4 bytes a sample)
  // instead of SI doubles (SampleColumns::rate stays empty).
  bool rate_counts = false;
  static ChannelSelection all(const StreamLayout& layout);
};

// Stored samples as columns in SI: counts × the stream layout's LSB (rad/s, or m/s² for an
// accelerometer, for rates; °C for temperatures). rate/temp have one entry per channel of the
// layout; a channel not selected is empty. With ChannelSelection::rate_counts the rates are the
// stored counts instead (rate_counts, one entry per rate channel; SI = count × rate_lsb(c)),
// in columns that are not zero-filled before the decoder writes them.
struct SampleColumns {
  std::size_t count = 0;            // samples read
  std::vector<std::int64_t> index;  // their indices (when selected)
  std::vector<std::vector<double>> rate;
  std::vector<core::CountColumn> rate_counts;
  // °C as float (7 significant digits; exact for the units' int16 counts × 1/256 °C): half
  // the memory of a long run's temperatures.
  std::vector<std::vector<float>> temp;
  std::size_t size() const { return count; }
};

// Channel selectors for decimated reads: rate channel i by its layout name (channel_names[i])
// or by the positional alias "g<i+1>" (so lv6 "g4" is its first accelerometer; SI: counts ×
// rate_lsb), "t1".."t<n>" (temperature °C). Buckets are
// [from + k·w, from + (k+1)·w − 1] with w = ceil((to − from + 1) / max_points) after clamping [from, to] to
// the stored indices; empty buckets (gaps) are left out. Chunks lying inside one bucket are reduced from
// their stored summaries; only chunks that straddle a bucket edge are decoded. A SampleReader owns one
// connection; its methods are serialised internally (thread-safe).
class SampleReader {
 public:
  // With a cache, decimate() and stream() read chunk summaries through it.
  explicit SampleReader(const std::string& db_path, std::shared_ptr<SummaryCache> cache = nullptr);
  ~SampleReader();
  SampleReader(const SampleReader&) = delete;
  SampleReader& operator=(const SampleReader&) = delete;

  std::vector<StreamInfo> streams(std::int64_t run) const;
  // One stream's info (the same as its streams() entry), or nullopt when the run has no such stream.
  std::optional<StreamInfo> stream(std::int64_t run, int stream) const;
  // Stored samples of a stream with from <= index <= to, in index order.
  std::vector<core::RawSample> read(std::int64_t run, int stream, std::int64_t from, std::int64_t to) const;
  // The same samples as columns of the selected channels only, decoded chunk by chunk straight
  // into arrays sized once from the chunks' counts (no array of whole samples); the chunks are
  // decoded on up to `threads` threads (0 = one per core). Throws std::invalid_argument naming
  // the stream when the run has no such stream, or the channel when the layout lacks it.
  SampleColumns read_columns(std::int64_t run, int stream, std::int64_t from, std::int64_t to,
                             const ChannelSelection& channels, unsigned threads = 0) const;
  // At most max_points buckets over [from, to] of one channel; throws std::invalid_argument
  // naming the channel when it does not exist, the stream when it does not exist, or a
  // max_points < 1.
  std::vector<DecimatedPoint> decimate(std::int64_t run, int stream, const std::string& channel,
                                       std::int64_t from, std::int64_t to, int max_points) const;

 private:
  struct Impl;
  std::unique_ptr<Impl> impl_;
};

}  // namespace fogrig::storage
