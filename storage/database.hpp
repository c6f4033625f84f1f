// A small RAII wrapper over one SQLite connection (storage-internal; other folders use
// RunStore / SampleWriter / SampleReader).
//
// Database opens (creating if needed) a file with journal_mode=WAL, synchronous=NORMAL,
// a busy timeout and foreign keys on. One Database per thread: a connection is not shared
// between threads. Statement is a prepared statement bound to its Database (which must outlive
// it). Transaction is BEGIN IMMEDIATE ... COMMIT, rolled back by its destructor when not
// committed. Every SQLite failure throws StorageError naming the operation, the SQL and
// SQLite's message.
#pragma once

#include <cstdint>
#include <memory>
#include <span>
#include <string>
#include <string_view>
#include <unordered_map>

#include "storage/run_store.hpp"  // StorageError

struct sqlite3;
struct sqlite3_stmt;

namespace fogrig::storage {

struct DatabaseOptions {
  int busy_timeout_ms = 5000;
  bool create = true;  // false: the file must exist
};

class Statement;
class CachedStatement;

class Database {
 public:
  explicit Database(const std::string& path, DatabaseOptions options = {});
  ~Database();
  Database(const Database&) = delete;
  Database& operator=(const Database&) = delete;

  // Runs one or more statements that return no rows of interest.
  void exec(std::string_view sql);
  Statement prepare(std::string_view sql);
  // The connection's own prepared statement for this SQL, prepared on first use and kept (a
  // small query costs less than preparing it: GET /api/v1/runs spent 40 % of its time in the
  // SQL parser). The guard resets it and clears its bindings; one guard per SQL at a time
  // (std::logic_error otherwise).
  CachedStatement cached(std::string_view sql);
  // The single value of a one-row, one-column query (e.g. a PRAGMA) as text.
  std::string query_text(std::string_view sql);
  std::int64_t query_int(std::string_view sql);

  std::int64_t last_insert_rowid() const;
  int changes() const;
  const std::string& path() const { return path_; }
  sqlite3* handle() const { return db_; }

  // Throws StorageError "<what> '<sql>' on <path>: <sqlite message>".
  [[noreturn]] void fail(std::string_view what, std::string_view sql, int rc) const;

 private:
  struct Cached;
  sqlite3* db_ = nullptr;
  std::string path_;
  std::unordered_map<std::string, std::unique_ptr<Cached>> cache_;  // finalized before the close
};

class Statement {
 public:
  Statement(Database& db, std::string_view sql);
  ~Statement();
  Statement(Statement&& other) noexcept;
  Statement& operator=(Statement&& other) noexcept;
  Statement(const Statement&) = delete;
  Statement& operator=(const Statement&) = delete;

  // Parameters are 1-based, as in SQLite. Text and blobs are copied (SQLITE_TRANSIENT).
  Statement& bind(int i, std::int64_t v);
  Statement& bind(int i, int v) { return bind(i, static_cast<std::int64_t>(v)); }
  Statement& bind(int i, double v);
  Statement& bind(int i, std::string_view v);
  Statement& bind(int i, const char* v) { return bind(i, std::string_view(v)); }
  Statement& bind(int i, const std::string& v) { return bind(i, std::string_view(v)); }
  Statement& bind_blob(int i, std::span<const std::uint8_t> v);
  Statement& bind_null(int i);

  // Advances: true when a row is available, false when done. Throws on error.
  bool step();
  // step() for a statement that returns no rows, then reset() for reuse.
  void run();
  // Resets for re-execution and clears bindings.
  void reset();

  bool is_null(int col) const;
  std::int64_t column_int64(int col) const;
  int column_int(int col) const { return static_cast<int>(column_int64(col)); }
  double column_double(int col) const;
  std::string column_text(int col) const;
  // Valid until the next step/reset.
  std::span<const std::uint8_t> column_blob(int col) const;

 private:
  Database* db_ = nullptr;
  sqlite3_stmt* stmt_ = nullptr;
  std::string sql_;
};

class CachedStatement {
 public:
  CachedStatement(Statement& st, bool& in_use) noexcept : st_(&st), in_use_(&in_use) {}
  ~CachedStatement();
  CachedStatement(const CachedStatement&) = delete;
  CachedStatement& operator=(const CachedStatement&) = delete;
  Statement& operator*() const { return *st_; }
  Statement* operator->() const { return st_; }

 private:
  Statement* st_;
  bool* in_use_;
};

class Transaction {
 public:
  explicit Transaction(Database& db);  // BEGIN IMMEDIATE
  ~Transaction();                      // ROLLBACK unless committed
  Transaction(const Transaction&) = delete;
  Transaction& operator=(const Transaction&) = delete;
  void commit();

 private:
  Database& db_;
  bool open_ = true;
};

// Current UTC wall time as ISO 8601 with milliseconds, e.g. 2026-12-12T17:03:00.123Z.
std::string utc_now_iso();

}  // namespace fogrig::storage
