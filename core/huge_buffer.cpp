#include "core/huge_buffer.hpp"

#include <cstdint>

#if defined(__linux__)
#include <sys/mman.h>
#endif

namespace fogrig::core {

HugeBuffer::HugeBuffer(std::size_t count) : count_(count) {
#if defined(__linux__)
  constexpr std::size_t kHuge = 2u << 20;
  const std::size_t bytes = count * sizeof(double);
  if (bytes >= 4 * kHuge) {
    map_bytes_ = bytes + kHuge;
    void* m = ::mmap(nullptr, map_bytes_, PROT_READ | PROT_WRITE, MAP_PRIVATE | MAP_ANONYMOUS, -1, 0);
    if (m != MAP_FAILED) {
      map_ = m;
      const auto a =
          (reinterpret_cast<std::uintptr_t>(m) + kHuge - 1) & ~static_cast<std::uintptr_t>(kHuge - 1);
      ::madvise(reinterpret_cast<void*>(a), (bytes / kHuge) * kHuge, MADV_HUGEPAGE);
      data_ = reinterpret_cast<double*>(a);
      return;
    }
  }
#endif
  owned_.reset(new double[count]);  // uninitialised: the owner fills it
  data_ = owned_.get();
}

HugeBuffer::~HugeBuffer() {
#if defined(__linux__)
  if (map_ != nullptr) ::munmap(map_, map_bytes_);
#endif
}

}  // namespace fogrig::core
