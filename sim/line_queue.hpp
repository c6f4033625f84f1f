// The bytes the emulated IMU (sim/imu_emulator.hpp) has queued for the host on its serial line:
// whole items (sample frames, BIT and identity replies) go in through the line noise
// (LineNoiseConfig: each bit flipped with probability ber, each byte dropped with probability
// drop_byte_rate, drawn from the generator seeded at construction, so a seed corrupts the same
// bytes), and come out to the pty master as far as it takes them, every byte written also
// appended to the record file. An item counts as written once its last byte is out.
// Not thread-safe: the unit's streaming thread alone uses it. No errors: a full pty just waits.
#pragma once

#include <cstddef>
#include <cstdint>
#include <cstdio>
#include <deque>
#include <random>
#include <span>
#include <vector>

#include "sim/pty.hpp"
#include "sim/sim_config.hpp"

namespace fogrig::sim {

// What the line noise did to one item.
struct LineHits {
  std::uint64_t bits_flipped = 0;
  std::uint64_t bytes_dropped = 0;
  bool any() const { return bits_flipped + bytes_dropped > 0; }
};

// What one write_to() put into the pty.
struct LineWritten {
  std::uint64_t bytes = 0;
  std::uint64_t frames = 0;  // sample frames whose last byte went out (replies do not count)
};

class LineQueue {
 public:
  explicit LineQueue(std::uint64_t noise_seed) : rng_(noise_seed) {}

  // The noise for the items pushed from now on (0/0: a clean line).
  void set_noise(const LineNoiseConfig& noise);
  // Appends one item, through the noise; frame: a sample frame (else a reply).
  LineHits push(std::span<const std::uint8_t> bytes, bool frame);
  // Writes what the pty takes now (the same bytes to record unless it is nullptr).
  LineWritten write_to(Pty& pty, std::FILE* record);
  // Throws away everything queued (the reader left, the unit restarted); returns the bytes.
  std::uint64_t discard();

  std::size_t queued_bytes() const { return bytes_.size() - pos_; }
  bool empty() const { return pos_ == bytes_.size(); }

 private:
  std::vector<std::uint8_t> bytes_;
  std::size_t pos_ = 0;          // bytes_ before this are written
  std::size_t item_offset_ = 0;  // bytes of the front item already written
  struct Item {
    std::uint16_t size;  // bytes in bytes_ (after the noise dropped some)
    bool frame;          // a sample frame; false: a BIT or identity reply
  };
  std::deque<Item> items_;  // the items in bytes_, in order
  LineNoiseConfig noise_;
  std::mt19937_64 rng_;
  std::int64_t bits_to_flip_ = -1;   // bits until the next flipped one (−1: none)
  std::int64_t bytes_to_drop_ = -1;  // bytes until the next dropped one (−1: none)
};

}  // namespace fogrig::sim
