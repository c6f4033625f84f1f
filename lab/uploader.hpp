// The daemon's background uploader to the lab store (docs/lab.md "The daemon's uploader").
//
// LabUploader owns one thread, and in it one LabPusher (its own SQLite connection to the rig
// database, busy timeout 5 s, and its own lab connection). The thread calls push_batch() while
// a batch says `more`, then sleeps `interval` (woken early by stop). On any error it records
// the error, drops the pusher (a new one reconnects), and waits backoff_delay(failures): 1 s
// doubling to 60 s. It never touches the daemon's writer or engine: it reads the rig database
// through its own connection (WAL: readers never block the sample writer) and writes only its
// lab_uploads rows, in one short transaction per batch.
//
// stop() (and the destructor) returns within the wake-up of the thread: a batch in flight is
// interrupted by shutting its lab socket down, and every wait on the lab store (a connection
// attempt included) polls the stop flag every 100 ms. A server that hangs (it accepts but never
// answers) fails the attempt after push.timeouts: connect_timeout_s while connecting,
// io_timeout_ms once connected (lab/pg.hpp); the error is shown and retried with backoff.
//
// status() is thread-safe: a snapshot copied under a mutex.
#pragma once

#include <atomic>
#include <chrono>
#include <condition_variable>
#include <cstdint>
#include <memory>
#include <mutex>
#include <nlohmann/json.hpp>
#include <optional>
#include <string>
#include <thread>

#include "lab/push.hpp"

namespace fogrig::lab {

struct UploaderOptions {
  std::string db_path;
  std::string conninfo;  // libpq connection string or URL
  PushOptions push;      // rig_id, max_chunk_bytes; statement_timeout_ms (0: the uploader's 120 s),
                         // timeouts (its cancel is the uploader's own stop flag)
  std::chrono::milliseconds interval{5000};  // between rounds once nothing is left
  std::chrono::milliseconds backoff_min{1000};
  std::chrono::milliseconds backoff_max{60000};
};

// The wait after the n-th consecutive failure (n ≥ 1): min·2^(n−1), at most max. Pure.
std::chrono::milliseconds backoff_delay(int failures, std::chrono::milliseconds min,
                                        std::chrono::milliseconds max);

// What GET /api/v1/rig shows under "lab" (docs/api.md) and /metrics exports.
struct UploaderStatus {
  bool enabled = false;
  std::string rig_id;
  std::string lab_id;  // the lab store's id, once connected
  bool connected = false;
  std::optional<std::chrono::system_clock::time_point> last_upload;  // last batch committed
  std::string last_error;                                            // empty: none yet
  std::optional<std::chrono::system_clock::time_point> last_error_at;
  std::optional<Backlog> backlog;  // nullopt until first read
  std::int64_t rows_sent = 0, rows_written = 0, chunk_bytes_sent = 0, batches = 0;
  int consecutive_failures = 0;
  std::int64_t errors_total = 0;
  std::optional<std::chrono::system_clock::time_point> next_attempt;  // while backing off

  nlohmann::json to_json() const;
};

class LabUploader {
 public:
  // Starts the thread (it connects there: the constructor never waits on the lab store).
  // Throws std::invalid_argument for a bad rig id.
  explicit LabUploader(UploaderOptions options);
  ~LabUploader();  // stop()
  LabUploader(const LabUploader&) = delete;
  LabUploader& operator=(const LabUploader&) = delete;

  void stop();
  UploaderStatus status() const;
  // Wakes the thread for a round now and waits until a round that began after this call has
  // sent everything (a clean `more == false`): true, or false at the timeout or stop. What
  // `fogrig demo --exit` waits for, so the run's final state is in the lab when it exits.
  bool flush(std::chrono::milliseconds timeout);

 private:
  void run();
  bool wait(std::chrono::milliseconds d);  // false: stopping
  void record_success(const PushStats& s);
  void record_failure(const std::string& message);
  void refresh_backlog(LabPusher* p);

  UploaderOptions opt_;
  mutable std::mutex mu_;  // status_, stopping_, poked_, rounds, pusher_ (the pointer, for interrupt)
  std::condition_variable cv_;
  UploaderStatus status_;
  bool stopping_ = false;
  std::atomic<bool> cancel_{false};    // stopping_, for the lab connection's waits (PgTimeouts::cancel)
  bool poked_ = false;                 // flush(): start a round now
  std::int64_t rounds_started_ = 0;    // rounds of batches begun
  std::int64_t last_clean_round_ = 0;  // the last round that ended with nothing left
  LabPusher* pusher_ = nullptr;        // the thread's pusher while it exists
  std::thread thread_;
};

}  // namespace fogrig::lab
