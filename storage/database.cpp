#include "storage/database.hpp"

#include <fmt/format.h>
#include <sqlite3.h>

#include <chrono>
#include <ctime>
#include <stdexcept>

namespace fogrig::storage {
namespace {

std::string_view shorten(std::string_view sql) {
  constexpr std::size_t kMax = 80;
  return sql.size() <= kMax ? sql : sql.substr(0, kMax);
}

// The kind of a failure from its (extended) SQLite result code.
StorageErrorKind kind_of(int rc) {
  switch (rc & 0xff) {
    case SQLITE_FULL:
      return StorageErrorKind::disk_full;
    case SQLITE_BUSY:
      return StorageErrorKind::busy;
    case SQLITE_CORRUPT:
    case SQLITE_NOTADB:
      return StorageErrorKind::corrupt;
    case SQLITE_IOERR:
    case SQLITE_CANTOPEN:
    case SQLITE_READONLY:
    case SQLITE_PERM:
      return StorageErrorKind::io;
    case SQLITE_CONSTRAINT:
      return StorageErrorKind::constraint;
    default:
      return StorageErrorKind::other;
  }
}

}  // namespace

Database::Database(const std::string& path, DatabaseOptions options) : path_(path) {
  const int flags = SQLITE_OPEN_READWRITE | (options.create ? SQLITE_OPEN_CREATE : 0) | SQLITE_OPEN_NOMUTEX;
  const int rc = sqlite3_open_v2(path.c_str(), &db_, flags, nullptr);
  if (rc != SQLITE_OK) {
    std::string msg = db_ ? sqlite3_errmsg(db_) : sqlite3_errstr(rc);
    sqlite3_close(db_);
    db_ = nullptr;
    throw StorageError(fmt::format("sqlite open '{}': {}", path, msg), kind_of(rc));
  }
  sqlite3_extended_result_codes(db_, 1);
  try {
    sqlite3_busy_timeout(db_, options.busy_timeout_ms);
    // Takes effect only on a new, empty file. 16 KiB pages hold ~7 one-second sample chunks
    // (≈ 2 KiB each) instead of one per 4 KiB page with half of it wasted.
    exec("PRAGMA page_size=16384");
    const std::string mode = query_text("PRAGMA journal_mode=WAL");
    if (mode != "wal") {
      throw StorageError(fmt::format("sqlite open '{}': journal_mode is '{}', WAL required", path, mode));
    }
    exec("PRAGMA synchronous=NORMAL; PRAGMA foreign_keys=ON;");
  } catch (...) {
    sqlite3_close(db_);
    db_ = nullptr;
    throw;
  }
}

struct Database::Cached {
  Statement statement;
  bool in_use = false;
};

Database::~Database() {
  cache_.clear();  // finalize the kept statements first
  if (db_) sqlite3_close_v2(db_);
}

CachedStatement Database::cached(std::string_view sql) {
  auto it = cache_.find(std::string(sql));
  if (it == cache_.end())
    it = cache_.emplace(std::string(sql), std::make_unique<Cached>(Cached{Statement(*this, sql)})).first;
  Cached& c = *it->second;
  if (c.in_use) throw std::logic_error("storage: cached statement already in use: " + it->first);
  c.in_use = true;
  return CachedStatement(c.statement, c.in_use);
}

CachedStatement::~CachedStatement() {
  st_->reset();
  *in_use_ = false;
}

void Database::fail(std::string_view what, std::string_view sql, int rc) const {
  const char* msg = db_ ? sqlite3_errmsg(db_) : sqlite3_errstr(rc);
  // SQLITE_FULL ("database or disk is full"): say it first, it is what the operator must fix.
  // SQLITE_BUSY past the busy timeout: another connection holds the lock.
  const StorageErrorKind kind = kind_of(rc);
  const char* prefix = kind == StorageErrorKind::disk_full ? "disk full: "
                       : kind == StorageErrorKind::busy    ? "database locked by another connection: "
                                                           : "";
  throw StorageError(
      fmt::format("{}sqlite {} '{}' on {}: {} (code {})", prefix, what, shorten(sql), path_, msg, rc), kind);
}

void Database::exec(std::string_view sql) {
  const std::string s(sql);
  const int rc = sqlite3_exec(db_, s.c_str(), nullptr, nullptr, nullptr);
  if (rc != SQLITE_OK) fail("exec", sql, rc);
}

Statement Database::prepare(std::string_view sql) { return Statement(*this, sql); }

std::string Database::query_text(std::string_view sql) {
  Statement st(*this, sql);
  if (!st.step()) throw StorageError(fmt::format("sqlite query '{}' on {}: no row", shorten(sql), path_));
  return st.column_text(0);
}

std::int64_t Database::query_int(std::string_view sql) {
  Statement st(*this, sql);
  if (!st.step()) throw StorageError(fmt::format("sqlite query '{}' on {}: no row", shorten(sql), path_));
  return st.column_int64(0);
}

std::int64_t Database::last_insert_rowid() const { return sqlite3_last_insert_rowid(db_); }
int Database::changes() const { return sqlite3_changes(db_); }

Statement::Statement(Database& db, std::string_view sql) : db_(&db), sql_(sql) {
  const int rc = sqlite3_prepare_v3(db.handle(), sql_.data(), static_cast<int>(sql_.size()),
                                    SQLITE_PREPARE_PERSISTENT, &stmt_, nullptr);
  if (rc != SQLITE_OK) db.fail("prepare", sql_, rc);
}

Statement::~Statement() {
  if (stmt_) sqlite3_finalize(stmt_);
}

Statement::Statement(Statement&& other) noexcept
    : db_(other.db_), stmt_(other.stmt_), sql_(std::move(other.sql_)) {
  other.stmt_ = nullptr;
}

Statement& Statement::operator=(Statement&& other) noexcept {
  if (this != &other) {
    if (stmt_) sqlite3_finalize(stmt_);
    db_ = other.db_;
    stmt_ = other.stmt_;
    sql_ = std::move(other.sql_);
    other.stmt_ = nullptr;
  }
  return *this;
}

Statement& Statement::bind(int i, std::int64_t v) {
  const int rc = sqlite3_bind_int64(stmt_, i, v);
  if (rc != SQLITE_OK) db_->fail("bind", sql_, rc);
  return *this;
}

Statement& Statement::bind(int i, double v) {
  const int rc = sqlite3_bind_double(stmt_, i, v);
  if (rc != SQLITE_OK) db_->fail("bind", sql_, rc);
  return *this;
}

Statement& Statement::bind(int i, std::string_view v) {
  const int rc = sqlite3_bind_text64(stmt_, i, v.data(), v.size(), SQLITE_TRANSIENT, SQLITE_UTF8);
  if (rc != SQLITE_OK) db_->fail("bind", sql_, rc);
  return *this;
}

Statement& Statement::bind_blob(int i, std::span<const std::uint8_t> v) {
  static const std::uint8_t kEmpty = 0;
  const int rc = sqlite3_bind_blob64(stmt_, i, v.empty() ? &kEmpty : v.data(), v.size(), SQLITE_TRANSIENT);
  if (rc != SQLITE_OK) db_->fail("bind", sql_, rc);
  return *this;
}

Statement& Statement::bind_null(int i) {
  const int rc = sqlite3_bind_null(stmt_, i);
  if (rc != SQLITE_OK) db_->fail("bind", sql_, rc);
  return *this;
}

bool Statement::step() {
  const int rc = sqlite3_step(stmt_);
  if (rc == SQLITE_ROW) return true;
  if (rc == SQLITE_DONE) return false;
  sqlite3_reset(stmt_);
  db_->fail("step", sql_, rc);
}

void Statement::run() {
  step();
  reset();
}

void Statement::reset() {
  sqlite3_reset(stmt_);
  sqlite3_clear_bindings(stmt_);
}

bool Statement::is_null(int col) const { return sqlite3_column_type(stmt_, col) == SQLITE_NULL; }
std::int64_t Statement::column_int64(int col) const { return sqlite3_column_int64(stmt_, col); }
double Statement::column_double(int col) const { return sqlite3_column_double(stmt_, col); }

std::string Statement::column_text(int col) const {
  const auto* p = sqlite3_column_text(stmt_, col);
  if (!p) return {};
  return std::string(reinterpret_cast<const char*>(p),
                     static_cast<std::size_t>(sqlite3_column_bytes(stmt_, col)));
}

std::span<const std::uint8_t> Statement::column_blob(int col) const {
  const auto* p = static_cast<const std::uint8_t*>(sqlite3_column_blob(stmt_, col));
  const int n = sqlite3_column_bytes(stmt_, col);
  if (!p || n <= 0) return {};
  return {p, static_cast<std::size_t>(n)};
}

Transaction::Transaction(Database& db) : db_(db) { db_.exec("BEGIN IMMEDIATE"); }

Transaction::~Transaction() {
  if (open_) sqlite3_exec(db_.handle(), "ROLLBACK", nullptr, nullptr, nullptr);
}

void Transaction::commit() {
  db_.exec("COMMIT");
  open_ = false;
}

std::string utc_now_iso() {
  using namespace std::chrono;
  const auto now = system_clock::now();
  const auto ms = duration_cast<milliseconds>(now.time_since_epoch()).count();
  const std::time_t secs = static_cast<std::time_t>(ms / 1000);
  std::tm tm{};
  gmtime_r(&secs, &tm);
  return fmt::format("{:04}-{:02}-{:02}T{:02}:{:02}:{:02}.{:03}Z", tm.tm_year + 1900, tm.tm_mon + 1,
                     tm.tm_mday, tm.tm_hour, tm.tm_min, tm.tm_sec, static_cast<int>(ms % 1000));
}

}  // namespace fogrig::storage
