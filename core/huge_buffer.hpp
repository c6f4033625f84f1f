// An uninitialised array of doubles for large scratch buffers (the Allan phase: 58 MB for 7.2 M
// samples, fresh each call). With 4 KiB pages its first touch costs ~50 ms of page faults on the
// development VM; from 8 MiB on it is an anonymous mapping with transparent huge pages asked
// for (madvise mode, the Debian default), which cuts that to ~12 ms; smaller ones, or when the
// mapping fails, come from operator new. Memory only: no file is mapped. The owner writes every
// element before reading it. Not copyable; one owner thread at a time.
#pragma once

#include <cstddef>
#include <memory>
#include <span>

namespace fogrig::core {

class HugeBuffer {
 public:
  explicit HugeBuffer(std::size_t count);
  ~HugeBuffer();
  HugeBuffer(const HugeBuffer&) = delete;
  HugeBuffer& operator=(const HugeBuffer&) = delete;
  double* data() { return data_; }
  std::span<const double> span() const { return {data_, count_}; }
  std::size_t size() const { return count_; }

 private:
  std::size_t count_;
  double* data_ = nullptr;
  void* map_ = nullptr;
  std::size_t map_bytes_ = 0;
  std::unique_ptr<double[]> owned_;
};

}  // namespace fogrig::core
