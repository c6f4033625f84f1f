// One writer process per database: the lock a daemon (fogrigd, `fogrig demo`) or a writing
// command (`fogrig replay --db`, `fogrig analyze` storing its result, `fogrig accept`) holds on a
// database for as long as it runs.
//
// The lock is an OS lock (flock(2), exclusive, non-blocking) on the file `<database>.lock`
// beside the database, held through a close-on-exec descriptor: the kernel drops it when the
// holder exits however it exits (kill -9 included), so there is no stale lock to clean up, and a
// child process the holder starts does not inherit it. The file's content names the holder
// (program, pid, start time) for the error message only; the file may stay behind and means
// nothing by itself. Read-only commands (`fogrig runs`, `export`, `analyze --no-store`) take no
// lock and work beside a holder (SQLite's WAL lets them read while it writes).
//
// Not thread-safe to share; one DatabaseLock per process and database.
#pragma once

#include <string>

#include "storage/run_store.hpp"  // StorageError

namespace fogrig::storage {

// Thrown when another process holds the database; what() names the database and the holder.
// Its kind() is busy.
class DatabaseBusyError : public StorageError {
 public:
  explicit DatabaseBusyError(const std::string& what) : StorageError(what, StorageErrorKind::busy) {}
};

class DatabaseLock {
 public:
  // Takes the lock of `database_path` for `program` (e.g. "fogrigd", "fogrig demo"). Throws
  // DatabaseBusyError naming the database and the holder when another process holds it, and
  // StorageError when the lock file cannot be created (e.g. a read-only folder).
  DatabaseLock(const std::string& database_path, const std::string& program);
  ~DatabaseLock();
  DatabaseLock(const DatabaseLock&) = delete;
  DatabaseLock& operator=(const DatabaseLock&) = delete;

  const std::string& lock_path() const { return lock_path_; }

  // The lock file's path for a database path.
  static std::string lock_path_of(const std::string& database_path);

 private:
  int fd_ = -1;
  std::string lock_path_;
};

}  // namespace fogrig::storage
