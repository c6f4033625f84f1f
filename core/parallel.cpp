#include "core/parallel.hpp"

#include <algorithm>
#include <atomic>
#include <exception>
#include <mutex>
#include <thread>
#include <vector>

namespace fogrig::core {

int hardware_threads(int at_most) {
  const auto hw = static_cast<int>(std::thread::hardware_concurrency());
  return std::clamp(hw, 1, std::max(1, at_most));
}

ThreadExecutor::ThreadExecutor(int threads) : threads_(threads > 0 ? threads : hardware_threads()) {}

void ThreadExecutor::for_each(std::size_t count, const std::function<void(std::size_t)>& task) {
  const std::size_t nt = std::min<std::size_t>(count, static_cast<std::size_t>(threads_));
  if (nt <= 1) {
    for (std::size_t i = 0; i < count; ++i) task(i);
    return;
  }
  std::atomic<std::size_t> next{0};
  std::exception_ptr error;
  std::mutex error_mutex;
  auto loop = [&] {
    try {
      for (std::size_t i; (i = next.fetch_add(1)) < count;) task(i);
    } catch (...) {
      const std::lock_guard lock(error_mutex);
      if (!error) error = std::current_exception();
    }
  };
  std::vector<std::thread> pool;
  pool.reserve(nt - 1);
  for (std::size_t t = 1; t < nt; ++t) pool.emplace_back(loop);
  loop();
  for (auto& t : pool) t.join();
  if (error) std::rethrow_exception(error);
}

void for_each_task(Executor* executor, std::size_t count, bool parallel,
                   const std::function<void(std::size_t)>& task) {
  if (executor == nullptr || !parallel || count <= 1 || executor->concurrency() <= 1) {
    for (std::size_t i = 0; i < count; ++i) task(i);
    return;
  }
  executor->for_each(count, task);
}

}  // namespace fogrig::core
