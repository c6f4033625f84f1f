#include "procedures/wall_clock.hpp"

#include <algorithm>
#include <thread>

namespace fogrig::procedures {

namespace {

class SteadyClock final : public WallClock {
 public:
  time_point now() override { return std::chrono::steady_clock::now(); }
  void sleep_for(duration d) override { std::this_thread::sleep_for(d); }
  bool wait_until(std::condition_variable& cv, std::unique_lock<std::mutex>& lk, time_point deadline,
                  const std::function<bool()>& done) override {
    return cv.wait_until(lk, deadline, done);
  }
};

}  // namespace

bool WallClock::wait_for(std::condition_variable& cv, std::unique_lock<std::mutex>& lk,
                         std::chrono::duration<double> d, const std::function<bool()>& done) {
  const std::chrono::duration<double> capped = std::min(d, std::chrono::duration<double>(1e9));
  return wait_until(cv, lk, now() + std::chrono::ceil<duration>(capped), done);
}

WallClock& WallClock::steady() {
  static SteadyClock clock;
  return clock;
}

}  // namespace fogrig::procedures
