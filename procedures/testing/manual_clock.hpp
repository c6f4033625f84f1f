// Test helper (procedures_tests only): a wall clock that moves only when the test says
// (EngineOptions::clock, procedures/wall_clock.hpp), so a wall-time timeout of the engine — a
// prompt's timeout_s, the stream timeout, the maximum suspension — happens at advance(), not
// after a real wait, and never on a slow machine before the test expects it.
//  * now(): the manual time (starts at an arbitrary epoch; only differences mean anything).
//  * advance(d): moves it on; a wait_until() whose deadline it passes returns within a
//    millisecond of real time.
//  * sleep_for(d): the time passes at once (advances the clock by d without a real wait), so a
//    retry loop runs through its give-up time at full speed.
//  * wait_until(): wakes at once on a notification of the caller's condition variable (an
//    answer, an ending) as the steady clock's does; it also looks at the manual time every
//    millisecond of real time (advance() knows nothing of the caller's variable).
#pragma once

#include <atomic>
#include <chrono>
#include <condition_variable>
#include <functional>
#include <mutex>

#include "procedures/wall_clock.hpp"

namespace fogrig::procedures::test {

class ManualClock : public WallClock {
 public:
  time_point now() override {
    std::lock_guard lk(mu_);
    return now_;
  }
  void advance(duration d) {
    std::lock_guard lk(mu_);
    now_ += d;
  }
  void sleep_for(duration d) override {
    sleeps_.fetch_add(1);
    advance(d);
  }
  bool wait_until(std::condition_variable& cv, std::unique_lock<std::mutex>& lk, time_point deadline,
                  const std::function<bool()>& done) override {
    waiting_.fetch_add(1);
    bool result = true;
    while (!done()) {
      if (now() >= deadline) {
        result = done();
        break;
      }
      cv.wait_for(lk, std::chrono::milliseconds(1));
    }
    waiting_.fetch_sub(1);
    return result;
  }
  // Threads now in wait_until (e.g. a prompt with a timeout, blocked until advance()).
  int waiting() const { return waiting_.load(); }
  // Calls of sleep_for so far.
  int sleeps() const { return sleeps_.load(); }

 private:
  std::mutex mu_;
  time_point now_{std::chrono::hours(1)};
  std::atomic<int> waiting_{0};
  std::atomic<int> sleeps_{0};
};

}  // namespace fogrig::procedures::test
