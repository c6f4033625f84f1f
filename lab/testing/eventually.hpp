// Test support (header-only): polls a condition until it holds or a timeout passes.
#pragma once

#include <chrono>
#include <functional>
#include <thread>

namespace fogrig::lab_testing {

// Polls `done` every 10 ms until it holds (true) or `timeout` passes (false).
inline bool eventually(const std::function<bool()>& done,
                       std::chrono::milliseconds timeout = std::chrono::seconds(5)) {
  const auto until = std::chrono::steady_clock::now() + timeout;
  while (!done()) {
    if (std::chrono::steady_clock::now() > until) return false;
    std::this_thread::sleep_for(std::chrono::milliseconds(10));
  }
  return true;
}

}  // namespace fogrig::lab_testing
