// The storage library's error: a message naming the operation and the file, and a kind the
// caller branches on (never the message: its words are for people).
//
// The kind is set where the cause is known: from the SQLite result code (Database), by the
// sample codec on a corrupt blob, by the sample writer when it gives up on a lock, by the
// stores on an unknown row. Everything else is `other`.
#pragma once

#include <stdexcept>
#include <string>
#include <string_view>

namespace fogrig::storage {

enum class StorageErrorKind {
  other,
  disk_full,   // SQLITE_FULL: the disk (or the database's size limit) is full
  busy,        // the database is locked by another connection or held by another process
  corrupt,     // a corrupt database file, sample chunk, summary or stored JSON
  io,          // an I/O error, a file that cannot be opened or created, a read-only database
  constraint,  // a constraint failed (a foreign key: e.g. an unknown run)
  not_found,   // the run or segment named does not exist
};

std::string_view to_string(StorageErrorKind k);

class StorageError : public std::runtime_error {
 public:
  explicit StorageError(const std::string& what, StorageErrorKind kind = StorageErrorKind::other)
      : std::runtime_error(what), kind_(kind) {}
  StorageErrorKind kind() const { return kind_; }

 private:
  StorageErrorKind kind_;
};

}  // namespace fogrig::storage
