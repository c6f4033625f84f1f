// The disk-full reserve (EngineOptions::storage_reserve_path): a file of `bytes` kept beside the
// database, made at each run's start when missing (a full disk makes it later), deleted so that
// a disk-full failure can still be recorded. An empty path = no reserve. Errors are logged.
#pragma once

#include <cstddef>
#include <string>

namespace fogrig::procedures::detail {

class StorageReserve {
 public:
  StorageReserve(std::string path, std::size_t bytes) : path_(std::move(path)), bytes_(bytes) {}
  // Makes the file when it is missing or short; on a full disk, warns and leaves none.
  void ensure() const;
  // Deletes it; true when there was one to delete.
  bool release() const;
  const std::string& path() const { return path_; }

 private:
  std::string path_;
  std::size_t bytes_;
};

}  // namespace fogrig::procedures::detail
