#include "sim/line_queue.hpp"

namespace fogrig::sim {

namespace {
// Trials until the next success of a Bernoulli(p) sequence (0 = the next trial), −1 for p = 0.
std::int64_t next_event(std::mt19937_64& rng, double p) {
  if (p <= 0.0) return -1;
  return std::geometric_distribution<std::int64_t>(p)(rng);
}
}  // namespace

void LineQueue::set_noise(const LineNoiseConfig& noise) {
  noise_ = noise;
  bits_to_flip_ = next_event(rng_, noise_.ber);
  bytes_to_drop_ = next_event(rng_, noise_.drop_byte_rate);
}

LineHits LineQueue::push(std::span<const std::uint8_t> bytes, bool frame) {
  const std::size_t before = bytes_.size();
  LineHits hits;
  if (!noise_.active()) {
    bytes_.insert(bytes_.end(), bytes.begin(), bytes.end());
    items_.push_back({static_cast<std::uint16_t>(bytes.size()), frame});
    return hits;
  }
  for (std::uint8_t b : bytes) {
    while (bits_to_flip_ >= 0 && bits_to_flip_ < 8) {  // a flip inside this byte
      b = static_cast<std::uint8_t>(b ^ (1u << bits_to_flip_));
      ++hits.bits_flipped;
      const std::int64_t gap = next_event(rng_, noise_.ber);
      bits_to_flip_ += gap + 1;
    }
    if (bits_to_flip_ >= 0) bits_to_flip_ -= 8;
    if (bytes_to_drop_ == 0) {
      ++hits.bytes_dropped;
      bytes_to_drop_ = next_event(rng_, noise_.drop_byte_rate);
      continue;
    }
    if (bytes_to_drop_ > 0) --bytes_to_drop_;
    bytes_.push_back(b);
  }
  items_.push_back({static_cast<std::uint16_t>(bytes_.size() - before), frame});
  return hits;
}

LineWritten LineQueue::write_to(Pty& pty, std::FILE* record) {
  LineWritten out;
  while (pos_ < bytes_.size()) {
    const auto n = pty.write_some(std::span<const std::uint8_t>(bytes_.data() + pos_, bytes_.size() - pos_));
    if (n <= 0) break;  // full (or the reader just left: noticed on the next turn)
    if (record != nullptr) std::fwrite(bytes_.data() + pos_, 1, static_cast<std::size_t>(n), record);
    pos_ += static_cast<std::size_t>(n);
    out.bytes += static_cast<std::uint64_t>(n);
  }
  if (pos_ == bytes_.size()) {
    bytes_.clear();
    pos_ = 0;
  } else if (pos_ > (1u << 16)) {
    bytes_.erase(bytes_.begin(), bytes_.begin() + static_cast<std::ptrdiff_t>(pos_));
    pos_ = 0;
  }
  if (out.bytes == 0) return out;
  item_offset_ += out.bytes;
  while (!items_.empty() && item_offset_ >= items_.front().size) {
    item_offset_ -= items_.front().size;
    if (items_.front().frame) ++out.frames;
    items_.pop_front();
  }
  return out;
}

std::uint64_t LineQueue::discard() {
  const std::uint64_t dropped = queued_bytes();
  bytes_.clear();
  pos_ = 0;
  item_offset_ = 0;
  items_.clear();
  return dropped;
}

}  // namespace fogrig::sim
