// Test helper (header-only, tests only): the host side of the emulated IMU. A thread keeps
// reading the pty slave (opened like a serial port, raw) through the real daq::FrameDecoder,
// so at --speed max the sim clock runs while it reads. Each frame gets its index: the output
// counter unwrapped from the first frame (the world sample index when streaming from the start
// at full rate, with no loss — --speed max).
#pragma once

#include <fcntl.h>
#include <poll.h>
#include <termios.h>
#include <unistd.h>

#include <atomic>
#include <chrono>
#include <condition_variable>
#include <cstdint>
#include <deque>
#include <mutex>
#include <optional>
#include <span>
#include <stdexcept>
#include <string>
#include <thread>
#include <vector>

#include "daq/fog_frame.hpp"
#include "daq/frame_decoder.hpp"

namespace fogrig::sim::testing {

struct IndexedFrame {
  std::uint64_t seq = 0;  // read order: the seq-th frame read (0-based)
  std::int64_t index = 0;
  daq::FogFrame frame;
};

class ImuReader {
 public:
  // keep: how many of the newest frames are kept for frames_from().
  explicit ImuReader(const std::string& device, std::size_t keep = 200000) : keep_(keep) {
    fd_ = ::open(device.c_str(), O_RDWR | O_NOCTTY | O_NONBLOCK);
    if (fd_ < 0) throw std::runtime_error("open " + device);
    termios t{};
    ::tcgetattr(fd_, &t);
    ::cfmakeraw(&t);
    ::tcsetattr(fd_, TCSANOW, &t);
    thread_ = std::thread([this] { run(); });
  }
  ~ImuReader() {
    stop_ = true;
    thread_.join();
    ::close(fd_);
  }
  ImuReader(const ImuReader&) = delete;
  ImuReader& operator=(const ImuReader&) = delete;

  // The frames with index in [first, first + count), waiting up to `timeout` for them to arrive.
  // Fewer if they do not come in time, or are no longer kept.
  std::vector<IndexedFrame> frames_from(std::int64_t first, std::size_t count,
                                        std::chrono::milliseconds timeout = std::chrono::seconds(20)) {
    std::unique_lock lock(mu_);
    const auto last = first + static_cast<std::int64_t>(count) - 1;
    cv_.wait_for(lock, timeout, [&] { return !frames_.empty() && frames_.back().index >= last; });
    std::vector<IndexedFrame> out;
    for (const auto& f : frames_)
      if (f.index >= first && f.index <= last) out.push_back(f);
    return out;
  }
  // The frames read after the first `seq` frames (those still kept).
  std::vector<IndexedFrame> read_since(std::uint64_t seq) const {
    std::lock_guard lock(mu_);
    std::vector<IndexedFrame> out;
    for (const auto& f : frames_)
      if (f.seq >= seq) out.push_back(f);
    return out;
  }
  // Index of the newest frame read (-1: none yet).
  std::int64_t newest() const {
    std::lock_guard lock(mu_);
    return frames_.empty() ? -1 : frames_.back().index;
  }
  std::uint64_t frames_read() const { return read_.load(); }
  // Restart the index at the next frame's counter (after the unit's power cycle).
  void reset_index() {
    std::lock_guard lock(mu_);
    last_counter_.reset();
  }
  daq::DecoderStats decoder_stats() const {
    std::lock_guard lock(mu_);
    return decoder_.stats();
  }

 private:
  void run() {
    std::vector<daq::FogFrame> batch;
    std::uint8_t buf[16384];
    while (!stop_) {
      pollfd p{fd_, POLLIN, 0};
      if (::poll(&p, 1, 20) <= 0) continue;
      const ssize_t n = ::read(fd_, buf, sizeof buf);
      if (n <= 0) continue;
      batch.clear();
      std::lock_guard lock(mu_);
      decoder_.feed(std::span<const std::uint8_t>(buf, static_cast<std::size_t>(n)), batch);
      for (const auto& f : batch) {
        if (last_counter_)
          index_ += static_cast<std::uint16_t>(f.counter - *last_counter_);
        else
          index_ = f.counter;
        last_counter_ = f.counter;
        frames_.push_back({seq_++, index_, f});
        if (frames_.size() > keep_) frames_.pop_front();
      }
      read_ = seq_;
      if (!batch.empty()) cv_.notify_all();
    }
  }

  std::size_t keep_;
  int fd_ = -1;
  std::atomic<bool> stop_{false};
  std::atomic<std::uint64_t> read_{0};
  mutable std::mutex mu_;
  std::condition_variable cv_;
  daq::FrameDecoder decoder_;
  std::deque<IndexedFrame> frames_;
  std::optional<std::uint16_t> last_counter_;
  std::int64_t index_ = 0;
  std::uint64_t seq_ = 0;
  std::thread thread_;
};

}  // namespace fogrig::sim::testing
