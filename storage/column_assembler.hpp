// Internal to storage/: assembles SampleReader::read_columns' result from a stream's chunks,
// given in index order (SampleReader steps SQLite and feeds them here).
//
// A chunk wholly inside [from, to] gets its slot of the output at once (its count is known from
// the chunk row) and is decoded later, in a batch, on up to `threads` threads straight into
// that slot; the (at most two) edge chunks are decoded at once into scratch and only their
// samples in range copied. The columns are allocated once, from the total count of the chunks.
// One owner thread; not copyable. Errors: StorageError (a corrupt chunk, or one whose decoded
// count differs from its row's).
#pragma once

#include <cstdint>
#include <span>
#include <vector>

#include "storage/sample_codec.hpp"
#include "storage/sample_store.hpp"

namespace fogrig::storage::detail {

class ColumnAssembler {
 public:
  // `capacity`: the sum of the counts of the chunks that will be added (an upper bound of the
  // output's size). Throws std::invalid_argument naming a selected channel the layout lacks.
  ColumnAssembler(const StreamLayout& layout, const ChannelSelection& channels, std::int64_t from,
                  std::int64_t to, std::size_t capacity, unsigned threads);
  ColumnAssembler(const ColumnAssembler&) = delete;
  ColumnAssembler& operator=(const ColumnAssembler&) = delete;

  // A chunk of `count` samples with indices first..last; the blob is copied when its decoding
  // is deferred (it need not outlive the call).
  void add(std::int64_t first, std::int64_t last, std::size_t count, std::span<const std::uint8_t> blob);
  SampleColumns finish();

 private:
  struct Pending {
    std::size_t offset;  // in the output
    std::size_t count;
    std::size_t blob_begin, blob_size;  // in batch_bytes_
  };
  ColumnTargets targets_at(std::size_t offset, std::size_t count);
  void decode_edge(std::size_t count, std::span<const std::uint8_t> blob);
  void flush();

  std::int64_t from_, to_;
  unsigned threads_;
  SampleColumns out_;
  std::array<double, core::kMaxRateChannels> rate_scale_{};
  double temp_scale_ = 1.0;
  std::size_t capacity_ = 0;
  bool keep_index_ = true;
  bool counts_ = false;  // rates as counts (out_.rate_counts)
  std::size_t pos_ = 0;  // samples placed so far
  std::vector<Pending> batch_;
  std::vector<std::uint8_t> batch_bytes_;
};

}  // namespace fogrig::storage::detail
