#include "sim/unit_clock.hpp"

#include <algorithm>
#include <stdexcept>

namespace fogrig::sim {

UnitClock::UnitClock(std::size_t followers)
    : ring_(static_cast<std::size_t>(kHistory)),
      holds_(new std::atomic<std::int64_t>[followers]),
      followers_(followers) {
  for (std::size_t k = 0; k < followers_; ++k) holds_[k].store(kNoHold);
}

void UnitClock::publish(std::int64_t n, const WorldState& s) {
  std::lock_guard lock(mutex_);
  ring_[static_cast<std::size_t>(n % kHistory)] = s;
  published_.store(n + 1, std::memory_order_release);
}

std::int64_t UnitClock::oldest() const { return std::max<std::int64_t>(0, published() - kHistory); }

WorldState UnitClock::state(std::int64_t n) const {
  std::lock_guard lock(mutex_);
  const std::int64_t have = published_.load(std::memory_order_relaxed);
  if (n >= have) throw std::logic_error("UnitClock::state: sample not yet published");
  n = std::max(n, std::max<std::int64_t>(0, have - kHistory));
  return ring_[static_cast<std::size_t>(n % kHistory)];
}

void UnitClock::hold(std::size_t follower, std::int64_t samples) {
  holds_[follower].store(samples, std::memory_order_release);
}

std::int64_t UnitClock::limit() const {
  std::int64_t low = kNoHold;
  for (std::size_t k = 0; k < followers_; ++k) low = std::min(low, holds_[k].load(std::memory_order_acquire));
  return low == kNoHold ? kNoHold : low + kWindow;
}

}  // namespace fogrig::sim
