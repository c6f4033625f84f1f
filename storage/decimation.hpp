// Min/max/mean decimation of one channel of a stream from its stored chunks (pure: no I/O).
//
// Shared by storage::SampleReader (chunks from SQLite) and the lab's reader (the same chunk bytes
// from PostgreSQL), so a decimated read gives the same buckets wherever the chunks live.
// Buckets are [from + k·w, from + (k+1)·w − 1] with w = ceil((to − from + 1) / max_points); the
// caller clamps [from, to] to the stored indices first. Feed every chunk overlapping [from, to]
// in any order: add_summary() takes a chunk lying inside one bucket from its summary alone and
// returns true; otherwise it returns false and the caller passes the chunk's data to add_data().
// Empty buckets (gaps) are left out of finish(). Not thread-safe (one per read).
#pragma once

#include <cstdint>
#include <span>
#include <string>
#include <vector>

#include "storage/sample_store.hpp"

namespace fogrig::storage {

struct DecimationChannel {
  bool temp = false;   // a temperature channel (else a rate channel)
  int index = 0;       // within its kind, 0-based
  double scale = 1.0;  // SI (or °C) per count
};

// A rate channel by its layout name or "g<i+1>", a temperature channel by "t<i+1>". Throws
// std::invalid_argument naming the channel when the layout lacks it.
DecimationChannel decimation_channel(const StreamLayout& layout, const std::string& name);

class Decimator {
 public:
  // Throws std::invalid_argument for max_points < 1 or from > to.
  Decimator(DecimationChannel channel, std::int64_t from, std::int64_t to, int max_points);

  // True when the chunk [first, last] of `count` samples was reduced from its summary.
  bool add_summary(std::int64_t first, std::int64_t last, std::int64_t count,
                   std::span<const std::uint8_t> summary);
  // The chunk's samples of the channel with from <= index <= to. Throws StorageError when corrupt.
  void add_data(std::span<const std::uint8_t> chunk);
  std::vector<DecimatedPoint> finish() const;

 private:
  struct Bucket {
    std::int64_t min = INT64_MAX;
    std::int64_t max = INT64_MIN;
    std::int64_t sum = 0;
    std::int64_t count = 0;
  };
  std::size_t bucket_of(std::int64_t i) const { return static_cast<std::size_t>((i - from_) / width_); }

  DecimationChannel ch_;
  std::int64_t from_, to_, width_ = 1;
  std::vector<Bucket> buckets_;
  std::vector<std::int64_t> idx_, val_;
};

}  // namespace fogrig::storage
