// Pushes a rig's SQLite database into the lab store (PostgreSQL), exactly once (docs/lab.md).
//
// LabPusher opens the rig database (migrating it: the upload position lives in its lab_uploads
// table) and one lab-store connection (migrating the lab schema). push_batch() sends the next
// batch — every new or changed row of the small tables and up to max_chunk_bytes of sample
// chunks / max_rows events — read from one SQLite snapshot, written in one PostgreSQL
// transaction (COPY into staging tables, then INSERT ... ON CONFLICT on the natural keys), and
// only then moves the position in SQLite. A failure at any point throws (LabError or
// storage::StorageError) with the position unchanged; the next push re-sends what the lab may
// already hold and the upserts absorb it. The daemon's uploader can call push_batch() in a loop.
//
// Not thread-safe: one LabPusher per thread. The caller holds the database's DatabaseLock when
// another process might write the position (fogrig lab push takes it).
#pragma once

#include <cstdint>
#include <map>
#include <memory>
#include <string>

#include "lab/pg.hpp"

namespace fogrig::lab {

struct PushOptions {
  std::string rig_id;                                     // [A-Za-z0-9._-]{1,64}
  std::int64_t max_chunk_bytes = std::int64_t{64} << 20;  // per batch (soft: one chunk more)
  std::int64_t max_rows = 50'000;                         // events per batch
  int statement_timeout_ms = 0;  // > 0: the session's statement_timeout (a stuck statement fails)
  PgTimeouts timeouts;           // the lab connection's client-side limits (lab/pg.hpp)
};

struct TableCounts {
  std::int64_t sent = 0;     // rows read from the rig and sent
  std::int64_t written = 0;  // rows the lab inserted or changed (0 when it held them already)
};

struct PushStats {
  std::map<std::string, TableCounts> tables;  // by table name
  std::int64_t chunk_bytes_sent = 0;          // summary + data bytes of the chunks sent
  int batches = 0;
  bool more = false;  // push_batch: the batch was limited, call again
  void add(const PushStats& other);
};

struct Backlog {
  std::int64_t rows = 0;         // rows past the position, all tables (chunks included)
  std::int64_t chunk_bytes = 0;  // of those chunks
};

// Throws std::invalid_argument unless id is 1..64 of A-Z a-z 0-9 . _ - (a rig id).
void check_rig_id(const std::string& id);

// The backlog of `rig_id` towards the lab store `lab_id`, read from the rig database alone (no
// lab connection: what an uploader shows while the lab is unreachable). An empty lab_id takes
// the lab this rig id last uploaded to (none: everything is backlog). Throws StorageError.
Backlog rig_backlog(const std::string& db_path, const std::string& lab_id, const std::string& rig_id);

class LabPusher {
 public:
  // Throws std::invalid_argument for a bad rig id, LabError when the lab store cannot be reached
  // or its schema is newer, StorageError when the database cannot be opened.
  LabPusher(const std::string& db_path, const std::string& conninfo, PushOptions options);
  ~LabPusher();
  LabPusher(const LabPusher&) = delete;
  LabPusher& operator=(const LabPusher&) = delete;

  PushStats push_batch();
  // Batches until nothing is left.
  PushStats push_all();
  Backlog backlog();
  const std::string& lab_id() const;
  // Thread-safe (the only call another thread may make, while this object exists): breaks the
  // lab connection, so a push_batch() in flight throws LabError(connection) at once. The object
  // is useless after it: destroy it and make a new one.
  void interrupt();

 private:
  struct Impl;
  std::unique_ptr<Impl> impl_;
};

}  // namespace fogrig::lab
