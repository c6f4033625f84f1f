// The engine's wall clock (EngineOptions::clock): what its wall-time timeouts read and wait on —
// the stream timeout, a prompt's timeout_s, the maximum suspension, the failure-recording retry,
// the progress speed and the pipelines' timing. Rig time is the IMU's sample index, never this
// clock. The default is the steady clock (WallClock::steady()); a test injects a manual one
// (procedures/testing/manual_clock.hpp) so that a wall-time timeout happens when it says, not
// after a real wait. The short polls of the IMU (ImuRecorder::wait_for_index, 50–100 ms) are
// not timeouts and stay on real time: they only bound how long a loop sleeps between checks.
#pragma once

#include <chrono>
#include <condition_variable>
#include <functional>
#include <mutex>

namespace fogrig::procedures {

class WallClock {
 public:
  using duration = std::chrono::steady_clock::duration;
  using time_point = std::chrono::steady_clock::time_point;

  virtual ~WallClock() = default;
  virtual time_point now() = 0;
  // Blocks the calling thread for d of this clock's time.
  virtual void sleep_for(duration d) = 0;
  // As std::condition_variable::wait_until on this clock: waits on cv (lk locked on entry and
  // on return) until done() or the clock reaches `deadline`; returns done(). Every notification
  // of cv wakes it to test done() (an answer, an ending).
  virtual bool wait_until(std::condition_variable& cv, std::unique_lock<std::mutex>& lk, time_point deadline,
                          const std::function<bool()>& done) = 0;
  // wait_until(now() + d); a duration beyond 1e9 s (~32 years) waits that long (no overflow).
  bool wait_for(std::condition_variable& cv, std::unique_lock<std::mutex>& lk,
                std::chrono::duration<double> d, const std::function<bool()>& done);

  // std::chrono::steady_clock, std::this_thread::sleep_for and the condition variable's own
  // timed wait: one instance for the process (stateless, thread-safe).
  static WallClock& steady();
};

}  // namespace fogrig::procedures
