#include "storage/database_lock.hpp"

#include <fcntl.h>
#include <fmt/format.h>
#include <sys/file.h>
#include <unistd.h>

#include <cerrno>
#include <cstring>
#include <string_view>

#include "storage/database.hpp"  // utc_now_iso

namespace fogrig::storage {
namespace {

std::string read_all(int fd) {
  std::string text;
  char buf[512];
  for (off_t at = 0;;) {
    const ssize_t n = ::pread(fd, buf, sizeof buf, at);
    if (n <= 0) break;
    text.append(buf, static_cast<std::size_t>(n));
    at += n;
    if (text.size() > 4096) break;  // a holder line is short; do not read a foreign file whole
  }
  while (!text.empty() && (text.back() == '\n' || text.back() == '\0')) text.pop_back();
  return text;
}

}  // namespace

std::string DatabaseLock::lock_path_of(const std::string& database_path) { return database_path + ".lock"; }

DatabaseLock::DatabaseLock(const std::string& database_path, const std::string& program)
    : lock_path_(lock_path_of(database_path)) {
  fd_ = ::open(lock_path_.c_str(), O_RDWR | O_CREAT | O_CLOEXEC, 0644);
  if (fd_ < 0) {
    throw StorageError(fmt::format("database {}: cannot create its lock file {}: {}", database_path,
                                   lock_path_, std::strerror(errno)),
                       StorageErrorKind::io);
  }
  if (::flock(fd_, LOCK_EX | LOCK_NB) != 0) {
    const int err = errno;
    std::string holder = read_all(fd_);
    ::close(fd_);
    fd_ = -1;
    if (err == EWOULDBLOCK) {
      if (holder.empty()) holder = "another process (it has not written its name yet)";
      throw DatabaseBusyError(fmt::format(
          "database {} is in use by {}; {} refuses to write to it while that process runs (stop it first, or "
          "use another --db; read-only commands such as `fogrig runs` and `fogrig analyze --no-store` work "
          "beside "
          "it)",
          database_path, holder, program));
    }
    throw StorageError(
        fmt::format("database {}: cannot lock {}: {}", database_path, lock_path_, std::strerror(err)),
        StorageErrorKind::io);
  }
  // The holder's name, for the message another process gives; the lock is the flock, not this.
  const std::string line = fmt::format("{} (pid {}, since {})\n", program, ::getpid(), utc_now_iso());
  if (::ftruncate(fd_, 0) != 0 ||
      ::pwrite(fd_, line.data(), line.size(), 0) != static_cast<ssize_t>(line.size())) {
    // The lock is held all the same; only the holder's name is missing from others' messages.
  }
}

DatabaseLock::~DatabaseLock() {
  if (fd_ >= 0) ::close(fd_);  // releases the flock
}

}  // namespace fogrig::storage
