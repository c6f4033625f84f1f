#include "procedures/storage_reserve.hpp"

#include <spdlog/spdlog.h>

#include <filesystem>
#include <fstream>
#include <vector>

namespace fogrig::procedures::detail {

void StorageReserve::ensure() const {
  if (path_.empty()) return;
  std::error_code ec;
  if (std::filesystem::file_size(path_, ec) >= bytes_ && !ec) return;
  std::ofstream f(path_, std::ios::binary | std::ios::trunc);
  const std::vector<char> block(64 * 1024, 0);
  for (std::size_t n = 0; f && n < bytes_; n += block.size()) f.write(block.data(), block.size());
  f.close();
  if (!f) {
    std::filesystem::remove(path_, ec);
    spdlog::warn("engine: cannot make the storage reserve {} (disk full?)", path_);
  }
}

bool StorageReserve::release() const {
  std::error_code ec;
  return !path_.empty() && std::filesystem::remove(path_, ec);
}

}  // namespace fogrig::procedures::detail
