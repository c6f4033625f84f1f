#include <fmt/format.h>
#include <spdlog/spdlog.h>
#include <sqlite3.h>

#include <condition_variable>
#include <deque>
#include <exception>
#include <limits>
#include <map>
#include <mutex>
#include <thread>

#include "storage/database.hpp"
#include "storage/sample_codec.hpp"
#include "storage/sample_store.hpp"
#include "storage/schema.hpp"

namespace fogrig::storage {
namespace {

using Clock = std::chrono::steady_clock;
using Key = std::pair<std::int64_t, int>;

struct Item {
  std::int64_t run;
  int stream;
  core::RawSample sample;
};

struct OpenCommand {
  std::int64_t run;
  int stream;
  StreamLayout layout;
  std::uint64_t ticket;
};

// Producer-side view of an opened stream.
struct StreamEntry {
  std::int64_t last_index;  // last pushed (or stored) index
  int rate_channels;
  int temp_channels;
};

std::exception_ptr as_storage_error(std::exception_ptr e) {
  try {
    std::rethrow_exception(e);
  } catch (const StorageError&) {
    return e;
  } catch (const std::exception& x) {
    return std::make_exception_ptr(StorageError(fmt::format("sample writer: {}", x.what())));
  } catch (...) {
    return std::make_exception_ptr(StorageError("sample writer: unknown error"));
  }
}

// The message of a StorageError (as_storage_error made every error one).
std::string what_of(const std::exception_ptr& e) {
  try {
    std::rethrow_exception(e);
  } catch (const std::exception& x) {
    return x.what();
  } catch (...) {
    return "unknown error";
  }
}

// The writer thread's view of a stream: the chunk being filled and where it is stored.
struct OpenChunk {
  int rate_channels = 0;
  int temp_channels = 0;
  std::vector<core::RawSample> samples;
  std::int64_t row_id = 0;  // 0: not stored yet
  std::size_t stored_bytes = 0;
  bool dirty = false;  // samples appended since the row was last written
};

}  // namespace

struct SampleWriter::Impl {
  SampleWriterOptions opt;
  std::string path;
  std::chrono::nanoseconds budget{};  // commit a sample within this time of its push
  std::size_t wake_threshold;

  // Shared state, guarded by mu.
  mutable std::mutex mu;
  std::condition_variable work_cv, space_cv, done_cv;
  std::vector<Item> queue;
  Clock::time_point queue_since{};
  bool writer_waiting = false;
  bool stop = false;
  bool ready = false;
  std::uint64_t flush_requested = 0, flush_done = 0;
  std::deque<OpenCommand> commands;
  std::uint64_t commands_queued = 0, commands_done = 0;
  std::exception_ptr error;                                    // sticky: the writer is broken
  bool recover = false;                                        // open_stream asks for a restart
  std::uint64_t restarts = 0;                                  // restart attempts done
  std::map<std::uint64_t, std::exception_ptr> command_errors;  // per open_stream ticket
  std::map<Key, StreamEntry> opened;
  SampleWriterStats stats;

  std::thread thread;

  // Writer thread only.
  std::unique_ptr<Database> db;
  std::optional<Statement> insert_chunk, update_chunk;
  std::map<Key, OpenChunk> chunks;
  bool in_tx = false;
  std::uint64_t tx_samples = 0, tx_chunks = 0;
  std::int64_t tx_bytes = 0;
  // The busy handler: when the current wait for the write lock began, and why it gave up.
  std::optional<Clock::time_point> lock_wait_since;
  std::string lock_gave_up;

  Impl(std::string p, SampleWriterOptions o) : opt(o), path(std::move(p)) {
    if (opt.queue_capacity < 1)
      throw std::invalid_argument("SampleWriterOptions.queue_capacity must be >= 1");
    if (opt.chunk_samples < 1) throw std::invalid_argument("SampleWriterOptions.chunk_samples must be >= 1");
    if (opt.commit_interval.count() < 1)
      throw std::invalid_argument("SampleWriterOptions.commit_interval must be >= 1 ms");
    // Aim at 80 % of the interval: the commit itself and thread scheduling need the rest.
    budget = std::chrono::duration_cast<std::chrono::nanoseconds>(opt.commit_interval) * 8 / 10;
    wake_threshold = std::max<std::size_t>(1, opt.queue_capacity / 2);
    queue.reserve(opt.queue_capacity);
  }

  void rethrow_locked() const {
    if (error) std::rethrow_exception(error);
  }

  void set_error(std::exception_ptr e) {
    {
      std::lock_guard lk(mu);
      if (!error) error = as_storage_error(std::move(e));
    }
    space_cv.notify_all();
    done_cv.notify_all();
  }

  void begin_tx() {
    if (in_tx) return;
    db->exec("BEGIN IMMEDIATE");
    in_tx = true;
    end_lock_wait();
  }

  // SQLite's busy handler of the writer's connection (another connection holds the write lock):
  // keep retrying while the producers' samples still fit in the queue; give up when it is full
  // (or the writer is closing), so the acquisition is never blocked by someone else's lock.
  static int on_busy(void* self, int attempt) {
    auto& m = *static_cast<Impl*>(self);
    const auto now = Clock::now();
    if (attempt == 0 || !m.lock_wait_since) m.lock_wait_since = now;
    std::size_t queued = 0;
    bool stopping = false;
    {
      std::lock_guard lk(m.mu);
      queued = m.queue.size();
      stopping = m.stop;
    }
    const double waited_s = std::chrono::duration<double>(now - *m.lock_wait_since).count();
    if (attempt > 0 && attempt % 200 == 0)  // ≈ every second
      spdlog::warn("sample writer: {} locked by another connection for {:.1f} s; {} of {} samples buffered",
                   m.path, waited_s, queued, m.opt.queue_capacity);
    if (queued >= m.opt.queue_capacity || stopping) {
      m.lock_gave_up = fmt::format(
          "the database was locked by another connection for {:.1f} s, longer than the writer's buffer "
          "holds ({} samples queued, the capacity): samples not yet committed are lost",
          waited_s, queued);
      return 0;
    }
    if (now - *m.lock_wait_since >= m.opt.max_lock_wait) {
      m.lock_gave_up = fmt::format(
          "the database was locked by another connection for {:.1f} s, longer than the writer waits "
          "(max_lock_wait {} s; {} samples queued): samples not yet committed are lost",
          waited_s, std::chrono::duration<double>(m.opt.max_lock_wait).count(), queued);
      return 0;
    }
    sqlite3_sleep(5);
    return 1;
  }

  void end_lock_wait() {
    if (!lock_wait_since) return;
    const auto ms = std::chrono::duration_cast<std::chrono::milliseconds>(Clock::now() - *lock_wait_since);
    lock_wait_since.reset();
    std::lock_guard lk(mu);
    ++stats.lock_waits;
    stats.lock_wait_max_ms =
        std::max<std::uint64_t>(stats.lock_wait_max_ms, static_cast<std::uint64_t>(ms.count()));
    if (ms.count() >= 1000)
      spdlog::warn("sample writer: got the write lock of {} after {} ms; nothing lost", path, ms.count());
  }

  // A chunk encoded and waiting for the commit: the writer holds the database's write lock only
  // while it stores what is ready (commit()), never while it encodes or waits for samples — else
  // at --speed max it held the lock most of the time, and the engine's connection, retrying on
  // SQLite's busy handler, could starve past its busy timeout ("database is locked").
  struct ReadyChunk {
    Key key;
    std::int64_t row_id;  // 0: a new row
    std::int64_t first_index, last_index, count;
    std::vector<std::uint8_t> summary, blob;
    std::size_t stored_bytes;  // of the row's previous version
  };
  std::vector<ReadyChunk> sealed;

  ReadyChunk encode(const OpenChunk& c, const Key& key) const {
    return {key,
            c.row_id,
            c.samples.front().index,
            c.samples.back().index,
            static_cast<std::int64_t>(c.samples.size()),
            encode_summary(summarize_chunk(c.samples, c.rate_channels, c.temp_channels)),
            encode_chunk(c.samples, c.rate_channels, c.temp_channels, opt.zstd_level),
            c.stored_bytes};
  }

  // A full chunk: encoded now, stored (from `sealed`) at the next commit; the stream starts a new one.
  void seal_chunk(OpenChunk& c, const Key& key) {
    sealed.push_back(encode(c, key));
    c.samples.clear();
    c.row_id = 0;
    c.stored_bytes = 0;
    c.dirty = false;
  }

  // Inside the transaction: stores one chunk; returns its row id.
  std::int64_t store(const ReadyChunk& r) {
    Statement& st = r.row_id == 0 ? *insert_chunk : *update_chunk;
    if (r.row_id == 0) {
      st.bind(1, r.key.first).bind(2, r.key.second);
    } else {
      st.bind(2, r.row_id);
    }
    st.bind(3, r.first_index).bind(4, r.last_index);
    st.bind(5, r.count).bind(6, int{kChunkFormat});
    st.bind_blob(7, r.summary).bind_blob(8, r.blob);
    st.run();
    std::int64_t row = r.row_id;
    if (row == 0) {
      row = db->last_insert_rowid();
      ++tx_chunks;
    }
    tx_bytes += static_cast<std::int64_t>(r.blob.size()) - static_cast<std::int64_t>(r.stored_bytes);
    return row;
  }

  // Runs in its own transaction so that a bad command (e.g. an unknown run) fails alone.
  void open_stream_row(const OpenCommand& cmd) {
    const Key key{cmd.run, cmd.stream};
    std::int64_t stored_last = std::numeric_limits<std::int64_t>::min();
    try {
      begin_tx();
      auto st = db->prepare(
          "INSERT INTO streams(run_id, stream, layout) VALUES (?, ?, ?) "
          "ON CONFLICT(run_id, stream) DO UPDATE SET layout = excluded.layout");
      st.bind(1, cmd.run).bind(2, cmd.stream).bind(3, cmd.layout.to_json().dump()).run();
      auto last = db->prepare(
          "SELECT last_index FROM sample_chunks WHERE run_id = ? AND stream = ? ORDER BY first_index DESC "
          "LIMIT 1");
      last.bind(1, cmd.run).bind(2, cmd.stream);
      if (last.step()) stored_last = last.column_int64(0);
      db->exec("COMMIT");
      in_tx = false;
    } catch (const StorageError&) {
      if (in_tx) {
        db->exec("ROLLBACK");
        in_tx = false;
      }
      std::lock_guard lk(mu);
      command_errors[cmd.ticket] = std::current_exception();
      return;
    }
    auto& c = chunks[key];
    c.rate_channels = cmd.layout.rate_channels;
    c.temp_channels = cmd.layout.temp_channels;
    std::lock_guard lk(mu);
    auto [it, inserted] = opened.try_emplace(key, StreamEntry{stored_last, c.rate_channels, c.temp_channels});
    if (!inserted) it->second.last_index = std::max(it->second.last_index, stored_last);
  }

  void commit() {
    // The open chunks' new samples are encoded before the transaction begins, too.
    std::vector<std::pair<OpenChunk*, ReadyChunk>> partial;
    for (auto& [key, c] : chunks) {
      if (c.dirty && !c.samples.empty()) partial.emplace_back(&c, encode(c, key));
    }
    if (!sealed.empty() || !partial.empty()) {
      begin_tx();
      for (const auto& r : sealed) store(r);
      for (auto& [c, r] : partial) {
        c->row_id = store(r);
        c->stored_bytes = r.blob.size();
        c->dirty = false;
      }
    }
    sealed.clear();
    if (in_tx) {
      db->exec("COMMIT");
      in_tx = false;
    }
    std::lock_guard lk(mu);
    stats.samples_committed += tx_samples;
    stats.chunks_committed += tx_chunks;
    stats.bytes_stored = static_cast<std::uint64_t>(static_cast<std::int64_t>(stats.bytes_stored) + tx_bytes);
    ++stats.commits;
    tx_samples = tx_chunks = 0;
    tx_bytes = 0;
  }

  void open_db() {
    db = std::make_unique<Database>(path);
    migrate(*db);
    sqlite3_busy_handler(db->handle(), &Impl::on_busy, this);
    insert_chunk.emplace(
        *db,
        "INSERT INTO sample_chunks(run_id, stream, first_index, last_index, count, encoding, "
        "summary, data) VALUES (?1, ?2, ?3, ?4, ?5, ?6, ?7, ?8)");
    update_chunk.emplace(
        *db,
        "UPDATE sample_chunks SET first_index = ?3, last_index = ?4, count = ?5, encoding = ?6, "
        "summary = ?7, data = ?8 WHERE id = ?2");
  }

  void run() {
    try {
      open_db();
    } catch (...) {
      set_error(std::current_exception());
    }
    {
      std::lock_guard lk(mu);
      ready = true;
    }
    done_cv.notify_all();

    std::vector<Item> batch;
    batch.reserve(opt.queue_capacity);
    std::deque<OpenCommand> cmds;
    std::optional<Clock::time_point> oldest;  // push time of the oldest uncommitted sample
    for (;;) {
      std::uint64_t flush_target = 0, cmd_target = 0;
      bool stopping = false, broken = false;
      Clock::time_point batch_since;
      {
        std::unique_lock lk(mu);
        auto has_work = [&] {
          return stop || flush_requested > flush_done || !commands.empty() ||
                 queue.size() >= wake_threshold || (recover && error);
        };
        while (!has_work()) {
          std::optional<Clock::time_point> deadline = oldest;
          if (!queue.empty()) deadline = deadline ? std::min(*deadline, queue_since) : queue_since;
          writer_waiting = true;
          if (deadline) {
            if (work_cv.wait_until(lk, *deadline + budget) == std::cv_status::timeout) {
              writer_waiting = false;
              break;
            }
          } else {
            work_cv.wait(lk);
          }
          writer_waiting = false;
        }
        if (error && recover && !stop) {
          recover = false;
          lk.unlock();
          restart();
          continue;
        }
        batch.swap(queue);
        batch_since = queue_since;
        cmds.swap(commands);
        cmd_target = commands_queued;
        flush_target = flush_requested;
        stopping = stop;
        broken = static_cast<bool>(error);
      }
      space_cv.notify_all();
      if (!broken) {
        try {
          process(batch, cmds, batch_since, oldest, flush_target, stopping);
        } catch (...) {
          if (in_tx) {
            try {
              db->exec("ROLLBACK");
            } catch (...) {
            }
            in_tx = false;
          }
          auto e = as_storage_error(std::current_exception());
          if (!lock_gave_up.empty()) {  // SQLITE_BUSY from our busy handler: say why
            e = std::make_exception_ptr(
                StorageError(lock_gave_up + " (" + what_of(e) + ")", StorageErrorKind::busy));
            lock_gave_up.clear();
          }
          lock_wait_since.reset();
          spdlog::error("sample writer on {}: {}", path, what_of(e));
          {
            std::lock_guard lk(mu);
            ++stats.errors;
          }
          set_error(e);
        }
      }
      batch.clear();
      cmds.clear();
      {
        std::lock_guard lk(mu);
        flush_done = flush_target;
        commands_done = cmd_target;
      }
      done_cv.notify_all();
      if (stopping) break;
    }
    insert_chunk.reset();
    update_chunk.reset();
    db.reset();
  }

  // After an error, on open_stream's request: a fresh connection and no open streams; what was
  // queued when the error struck is dropped (it was never committed). The producers waiting in
  // open_stream see the error cleared, or the new error of a reopen that failed.
  void restart() {
    std::exception_ptr reopen_error;
    try {
      if (in_tx) {
        try {
          db->exec("ROLLBACK");
        } catch (...) {
        }
        in_tx = false;
      }
      insert_chunk.reset();
      update_chunk.reset();
      db.reset();
      chunks.clear();
      sealed.clear();
      tx_samples = tx_chunks = 0;
      tx_bytes = 0;
      open_db();
    } catch (...) {
      reopen_error = as_storage_error(std::current_exception());
    }
    {
      std::lock_guard lk(mu);
      queue.clear();
      opened.clear();
      recover = false;
      ++restarts;
      if (reopen_error) {
        error = reopen_error;
      } else {
        error = nullptr;
        ++stats.recoveries;
      }
    }
    space_cv.notify_all();
    done_cv.notify_all();
  }

  void process(const std::vector<Item>& batch, const std::deque<OpenCommand>& cmds,
               Clock::time_point batch_since, std::optional<Clock::time_point>& oldest,
               std::uint64_t flush_target, bool stopping) {
    if (!cmds.empty()) {
      commit();  // commands run in their own transactions
      oldest.reset();
      for (const auto& cmd : cmds) open_stream_row(cmd);
    }
    if (!batch.empty()) {
      oldest = oldest ? std::min(*oldest, batch_since) : batch_since;
      const Key* last_key = nullptr;
      OpenChunk* c = nullptr;
      for (const auto& item : batch) {
        const Key key{item.run, item.stream};
        if (!last_key || *last_key != key) {
          auto it = chunks.find(key);
          if (it == chunks.end()) throw std::logic_error("sample of a stream that was not opened");
          last_key = &it->first;
          c = &it->second;
        }
        c->samples.push_back(item.sample);
        c->dirty = true;
        ++tx_samples;
        if (c->samples.size() >= static_cast<std::size_t>(opt.chunk_samples)) seal_chunk(*c, key);
      }
    }
    bool flushing;
    {
      std::lock_guard lk(mu);
      flushing = flush_target > flush_done;
    }
    const bool due = oldest && Clock::now() >= *oldest + budget;
    if (flushing || stopping || due) {
      commit();
      oldest.reset();
    }
  }
};

SampleWriter::SampleWriter(const std::string& db_path, SampleWriterOptions options)
    : impl_(std::make_unique<Impl>(db_path, options)) {
  impl_->thread = std::thread([this] { impl_->run(); });
  std::unique_lock lk(impl_->mu);
  impl_->done_cv.wait(lk, [&] { return impl_->ready; });
  if (impl_->error) {
    auto e = impl_->error;
    impl_->stop = true;
    lk.unlock();
    impl_->work_cv.notify_one();
    impl_->thread.join();
    std::rethrow_exception(e);
  }
}

SampleWriter::~SampleWriter() {
  {
    std::lock_guard lk(impl_->mu);
    impl_->stop = true;
  }
  impl_->work_cv.notify_one();
  impl_->space_cv.notify_all();
  impl_->thread.join();
  if (impl_->error) {
    try {
      std::rethrow_exception(impl_->error);
    } catch (const std::exception& e) {
      spdlog::error("sample writer on {} closed with an error: {}", impl_->path, e.what());
    }
  }
}

void SampleWriter::open_stream(std::int64_t run, int stream, const StreamLayout& layout) {
  layout.validate();
  auto& m = *impl_;
  std::unique_lock lk(m.mu);
  if (m.error && !m.stop) {  // start over (see the header): a new run after a failed one
    const std::uint64_t restarts = m.restarts;
    m.recover = true;
    m.work_cv.notify_one();
    m.done_cv.wait(lk, [&] { return m.restarts > restarts || !m.error; });
  }
  m.rethrow_locked();
  if (const auto it = m.opened.find(Key{run, stream}); it != m.opened.end()) {
    if (it->second.rate_channels != layout.rate_channels ||
        it->second.temp_channels != layout.temp_channels) {
      throw std::invalid_argument(
          fmt::format("stream {} of run {} is open with {} rate / {} temperature channels", stream, run,
                      it->second.rate_channels, it->second.temp_channels));
    }
  }
  const std::uint64_t ticket = ++m.commands_queued;
  m.commands.push_back({run, stream, layout, ticket});
  m.work_cv.notify_one();
  m.done_cv.wait(lk, [&] { return m.commands_done >= ticket || m.error; });
  m.rethrow_locked();
  if (const auto e = m.command_errors.find(ticket); e != m.command_errors.end()) {
    const auto err = e->second;
    m.command_errors.erase(e);
    std::rethrow_exception(err);
  }
}

void SampleWriter::push(std::int64_t run, int stream, const core::RawSample& sample) {
  push(run, stream, std::span<const core::RawSample>(&sample, 1));
}

void SampleWriter::push(std::int64_t run, int stream, std::span<const core::RawSample> samples) {
  auto& m = *impl_;
  std::unique_lock lk(m.mu);
  m.rethrow_locked();
  const auto it = m.opened.find(Key{run, stream});
  if (it == m.opened.end()) {
    throw std::logic_error(fmt::format("push to stream {} of run {} before open_stream", stream, run));
  }
  for (const auto& s : samples) {
    if (s.index <= it->second.last_index) {
      throw std::invalid_argument(fmt::format("stream {} of run {}: sample index {} does not follow {}",
                                              stream, run, s.index, it->second.last_index));
    }
    if (m.queue.size() >= m.opt.queue_capacity) {
      if (m.writer_waiting) m.work_cv.notify_one();
      m.space_cv.wait(lk, [&] { return m.queue.size() < m.opt.queue_capacity || m.error || m.stop; });
      m.rethrow_locked();
      if (m.stop) throw StorageError("sample writer is closing");
    }
    if (m.queue.empty()) m.queue_since = Clock::now();
    m.queue.push_back({run, stream, s});
    it->second.last_index = s.index;
    ++m.stats.samples_pushed;
    m.stats.queue_high_water = std::max(m.stats.queue_high_water, m.queue.size());
    if (m.writer_waiting && (m.queue.size() == 1 || m.queue.size() == m.wake_threshold))
      m.work_cv.notify_one();
  }
}

void SampleWriter::flush() {
  auto& m = *impl_;
  std::unique_lock lk(m.mu);
  m.rethrow_locked();
  const std::uint64_t ticket = ++m.flush_requested;
  m.work_cv.notify_one();
  m.done_cv.wait(lk, [&] { return m.flush_done >= ticket || m.error; });
  m.rethrow_locked();
}

SampleWriterStats SampleWriter::stats() const {
  std::lock_guard lk(impl_->mu);
  SampleWriterStats s = impl_->stats;
  s.queue_depth = impl_->queue.size();
  return s;
}

}  // namespace fogrig::storage
