#include "storage/column_assembler.hpp"

#include <fmt/format.h>

#include <algorithm>
#include <exception>
#include <stdexcept>
#include <thread>

#include "storage/run_store.hpp"  // StorageError

namespace fogrig::storage {

ChannelSelection ChannelSelection::all(const StreamLayout& layout) {
  ChannelSelection c;
  for (int i = 0; i < layout.rate_channels; ++i) c.rate.push_back(i);
  for (int i = 0; i < layout.temp_channels; ++i) c.temp.push_back(i);
  return c;
}

namespace detail {
namespace {

// A batch is decoded when it holds this many chunks or bytes: large enough to keep the threads
// busy, small enough that the copied blobs stay a few MB.
constexpr std::size_t kBatchChunks = 512;
constexpr std::size_t kBatchBytes = 8u << 20;

void check_count(std::size_t decoded, std::size_t stated, std::int64_t first) {
  if (decoded != stated)
    throw StorageError(fmt::format("corrupt sample chunk at index {}: {} samples decoded, its row says {}",
                                   first, decoded, stated),
                       StorageErrorKind::corrupt);
}

}  // namespace

ColumnAssembler::ColumnAssembler(const StreamLayout& layout, const ChannelSelection& channels,
                                 std::int64_t from, std::int64_t to, std::size_t capacity, unsigned threads)
    : from_(from),
      to_(to),
      threads_(threads == 0 ? std::max(1u, std::thread::hardware_concurrency()) : threads) {
  out_.rate.resize(static_cast<std::size_t>(layout.rate_channels));
  counts_ = channels.rate_counts;
  if (counts_) out_.rate_counts.resize(static_cast<std::size_t>(layout.rate_channels));
  out_.temp.resize(static_cast<std::size_t>(layout.temp_channels));
  capacity_ = capacity;
  keep_index_ = channels.index;
  if (keep_index_) out_.index.resize(capacity);
  for (const int c : channels.rate) {
    if (c < 0 || c >= layout.rate_channels)
      throw std::invalid_argument(fmt::format("rate channel {}: the stream has {} (0..{})", c,
                                              layout.rate_channels, layout.rate_channels - 1));
    if (counts_)
      out_.rate_counts[static_cast<std::size_t>(c)].resize(capacity);  // not zero-filled
    else
      out_.rate[static_cast<std::size_t>(c)].resize(capacity);
    rate_scale_[static_cast<std::size_t>(c)] = layout.rate_lsb(c);
  }
  for (const int c : channels.temp) {
    if (c < 0 || c >= layout.temp_channels)
      throw std::invalid_argument(fmt::format("temperature channel {}: the stream has {} (0..{})", c,
                                              layout.temp_channels, layout.temp_channels - 1));
    out_.temp[static_cast<std::size_t>(c)].resize(capacity);
  }
  temp_scale_ = layout.temp_lsb_c;
}

ColumnTargets ColumnAssembler::targets_at(std::size_t offset, std::size_t count) {
  ColumnTargets t;
  if (keep_index_) {
    t.index = out_.index.data() + offset;
  } else {  // decoded all the same (a chunk's indices come first), into per-thread scratch
    thread_local std::vector<std::int64_t> scratch;
    if (scratch.size() < count) scratch.resize(count);
    t.index = scratch.data();
  }
  for (std::size_t c = 0; c < out_.rate.size(); ++c)
    if (!out_.rate[c].empty()) {
      t.rate[c] = out_.rate[c].data() + offset;
      t.rate_scale[c] = rate_scale_[c];
    }
  for (std::size_t c = 0; c < out_.rate_counts.size(); ++c)
    if (!out_.rate_counts[c].empty()) t.rate_counts[c] = out_.rate_counts[c].data() + offset;
  for (std::size_t c = 0; c < out_.temp.size(); ++c)
    if (!out_.temp[c].empty()) t.temp[c] = out_.temp[c].data() + offset;
  t.temp_scale = temp_scale_;
  return t;
}

void ColumnAssembler::decode_edge(std::size_t count, std::span<const std::uint8_t> blob) {
  // Decode into the output's free tail (capacity counts this chunk whole), then move the
  // samples in range to pos_.
  if (pos_ + count > capacity_)
    throw StorageError("sample chunks: more samples than their rows' counts announced",
                       StorageErrorKind::corrupt);
  const ColumnTargets t = targets_at(pos_, count);
  const std::size_t n = decode_chunk_columns(blob, t);
  check_count(n, count, n > 0 ? t.index[0] : 0);
  std::size_t lo = 0, hi = n;
  while (lo < n && t.index[lo] < from_) ++lo;
  while (hi > lo && t.index[hi - 1] > to_) --hi;
  auto keep = [&](auto* p) { std::copy(p + lo, p + hi, p); };
  if (keep_index_) keep(t.index);
  for (std::size_t c = 0; c < t.rate.size(); ++c)
    if (t.rate[c] != nullptr) keep(t.rate[c]);
  for (std::size_t c = 0; c < t.rate_counts.size(); ++c)
    if (t.rate_counts[c] != nullptr) keep(t.rate_counts[c]);
  for (std::size_t c = 0; c < t.temp.size(); ++c)
    if (t.temp[c] != nullptr) keep(t.temp[c]);
  pos_ += hi - lo;
}

void ColumnAssembler::add(std::int64_t first, std::int64_t last, std::size_t count,
                          std::span<const std::uint8_t> blob) {
  if (first < from_ || last > to_) {
    flush();  // the chunks before it keep their slots
    decode_edge(count, blob);
    return;
  }
  if (pos_ + count > capacity_)
    throw StorageError("sample chunks: more samples than their rows' counts announced",
                       StorageErrorKind::corrupt);
  batch_.push_back({pos_, count, batch_bytes_.size(), blob.size()});
  batch_bytes_.insert(batch_bytes_.end(), blob.begin(), blob.end());
  pos_ += count;
  if (batch_.size() >= kBatchChunks || batch_bytes_.size() >= kBatchBytes) flush();
}

void ColumnAssembler::flush() {
  if (batch_.empty()) return;
  auto decode_range = [this](std::size_t begin, std::size_t end) {
    for (std::size_t k = begin; k < end; ++k) {
      const auto& p = batch_[k];
      const std::span<const std::uint8_t> blob(batch_bytes_.data() + p.blob_begin, p.blob_size);
      const ColumnTargets t = targets_at(p.offset, p.count);
      check_count(decode_chunk_columns(blob, t), p.count, t.index[0]);
    }
  };
  const std::size_t n = batch_.size();
  const std::size_t workers = std::min<std::size_t>(threads_, (n + 15) / 16);  // ≥ 16 chunks a thread
  if (workers <= 1) {
    decode_range(0, n);
  } else {
    std::vector<std::exception_ptr> errors(workers);
    {
      std::vector<std::jthread> pool;
      for (std::size_t w = 1; w < workers; ++w)
        pool.emplace_back([&, w] {
          try {
            decode_range(n * w / workers, n * (w + 1) / workers);
          } catch (...) {
            errors[w] = std::current_exception();
          }
        });
      try {
        decode_range(0, n / workers);
      } catch (...) {
        errors[0] = std::current_exception();
      }
    }
    for (const auto& e : errors)
      if (e) std::rethrow_exception(e);
  }
  batch_.clear();
  batch_bytes_.clear();
}

SampleColumns ColumnAssembler::finish() {
  flush();
  out_.count = pos_;
  if (keep_index_) out_.index.resize(pos_);
  for (auto& c : out_.rate)
    if (!c.empty()) c.resize(pos_);
  for (auto& c : out_.rate_counts)
    if (!c.empty()) c.resize(pos_);
  for (auto& c : out_.temp)
    if (!c.empty()) c.resize(pos_);
  return std::move(out_);
}

}  // namespace detail
}  // namespace fogrig::storage
