#include "storage/decimation.hpp"

#include <fmt/format.h>

#include <algorithm>
#include <stdexcept>

#include "storage/sample_codec.hpp"

namespace fogrig::storage {

DecimationChannel decimation_channel(const StreamLayout& l, const std::string& name) {
  for (int i = 0; i < l.rate_channels; ++i) {
    if (name == l.rate_channel_name(i) || name == fmt::format("g{}", i + 1)) return {false, i, l.rate_lsb(i)};
  }
  for (int i = 0; i < l.temp_channels; ++i) {
    if (name == fmt::format("t{}", i + 1)) return {true, i, l.temp_lsb_c};
  }
  throw std::invalid_argument(
      fmt::format("channel '{}' does not exist (stream has {} rate and {} temperature channels)", name,
                  l.rate_channels, l.temp_channels));
}

Decimator::Decimator(DecimationChannel channel, std::int64_t from, std::int64_t to, int max_points)
    : ch_(channel), from_(from), to_(to) {
  if (max_points < 1) throw std::invalid_argument(fmt::format("max_points {} must be >= 1", max_points));
  if (from > to) throw std::invalid_argument(fmt::format("from {} is after to {}", from, to));
  const auto span = static_cast<std::uint64_t>(to - from) + 1;
  const auto points = static_cast<std::uint64_t>(max_points);
  width_ = static_cast<std::int64_t>((span + points - 1) / points);
  const auto w = static_cast<std::uint64_t>(width_);
  buckets_.resize(static_cast<std::size_t>((span + w - 1) / w));
}

bool Decimator::add_summary(std::int64_t first, std::int64_t last, std::int64_t count,
                            std::span<const std::uint8_t> summary) {
  if (first < from_ || last > to_ || bucket_of(first) != bucket_of(last)) return false;
  const ChannelSummary s = decode_summary_channel(summary, ch_.temp, ch_.index);
  Bucket& b = buckets_[bucket_of(first)];
  b.min = std::min(b.min, s.min);
  b.max = std::max(b.max, s.max);
  b.sum += s.sum;
  b.count += count;
  return true;
}

void Decimator::add_data(std::span<const std::uint8_t> chunk) {
  idx_.clear();
  val_.clear();
  decode_chunk_channel(chunk, ch_.temp, ch_.index, idx_, val_);
  for (std::size_t i = 0; i < idx_.size(); ++i) {
    if (idx_[i] < from_ || idx_[i] > to_) continue;
    Bucket& b = buckets_[bucket_of(idx_[i])];
    b.min = std::min(b.min, val_[i]);
    b.max = std::max(b.max, val_[i]);
    b.sum += val_[i];
    ++b.count;
  }
}

std::vector<DecimatedPoint> Decimator::finish() const {
  std::vector<DecimatedPoint> out;
  out.reserve(buckets_.size());
  for (std::size_t k = 0; k < buckets_.size(); ++k) {
    const Bucket& b = buckets_[k];
    if (b.count == 0) continue;
    DecimatedPoint p;
    p.from = from_ + static_cast<std::int64_t>(k) * width_;
    p.to = std::min(to_, p.from + width_ - 1);
    const double lo = static_cast<double>(b.min) * ch_.scale;
    const double hi = static_cast<double>(b.max) * ch_.scale;
    p.min = std::min(lo, hi);
    p.max = std::max(lo, hi);
    p.mean = static_cast<double>(b.sum) / static_cast<double>(b.count) * ch_.scale;
    p.count = b.count;
    out.push_back(p);
  }
  return out;
}

}  // namespace fogrig::storage
