// One clock for several units on one fixture (VirtualRig with sim config `units`).
//
// The first unit leads: its World steps the fixture (its pre-sample hook advances the table and
// chamber) and publishes the state of each sample n here. The other units follow: each has its
// own World (its errors, noise, seed) whose pre-sample hook takes the published state of the
// same n, so every unit emits sample n of the same motion, temperature and field.
//
// Back-pressure at --speed max: a follower whose reader keeps its line busy holds the leader
// (hold()): the leader makes no sample beyond limit() = min(held) + kWindow, so the world runs at
// the pace of the slowest reader. A follower with no reader, streaming off, or a reader that has
// taken nothing for kStallS of wall time holds nothing: it keeps up with the leader and drops
// the frames its line cannot take (counted, as on a real line). A follower that fell behind the
// history (kHistory samples) skips to it (ImuEmulator counts the frames it never made).
//
// Threads: publish() from the leader's streaming thread (inside World::step), the rest from any
// thread; a mutex guards the history.
#pragma once

#include <atomic>
#include <cstdint>
#include <limits>
#include <memory>
#include <mutex>
#include <vector>

#include "sim/world.hpp"

namespace fogrig::sim {

class UnitClock {
 public:
  static constexpr std::int64_t kWindow = 128;    // samples a held follower may lag the leader
  static constexpr std::int64_t kHistory = 4096;  // samples of state kept for the followers
  static constexpr double kStallS = 1.0;          // a reader idle this long no longer holds the world
  static constexpr std::int64_t kNoHold = std::numeric_limits<std::int64_t>::max();

  explicit UnitClock(std::size_t followers);

  // Leader: the state of sample n (n = 0, 1, … in order).
  void publish(std::int64_t n, const WorldState& s);
  // Samples published so far (the leader's World::samples() once its step returns).
  std::int64_t published() const { return published_.load(std::memory_order_acquire); }
  // The oldest sample whose state is still kept.
  std::int64_t oldest() const;
  // The state of sample n; n below oldest() gives the oldest kept (a follower that fell behind),
  // n not yet published throws std::logic_error.
  WorldState state(std::int64_t n) const;

  // Follower k (0-based): it has made `samples` and holds the leader to them (kNoHold = not).
  void hold(std::size_t follower, std::int64_t samples);
  // Leader, at max speed: make no sample at or beyond this count.
  std::int64_t limit() const;

 private:
  mutable std::mutex mutex_;
  std::vector<WorldState> ring_;
  std::atomic<std::int64_t> published_{0};
  std::unique_ptr<std::atomic<std::int64_t>[]> holds_;
  std::size_t followers_;
};

}  // namespace fogrig::sim
