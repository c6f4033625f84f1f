#include "core/parallel.hpp"

#include <gtest/gtest.h>

#include <atomic>
#include <chrono>
#include <mutex>
#include <set>
#include <stdexcept>
#include <thread>
#include <vector>

namespace fogrig::core {
namespace {

TEST(Parallel, EveryTaskRunsOnceOnAnyThreadCount) {
  for (int threads : {1, 2, 3, 8}) {
    ThreadExecutor ex(threads);
    EXPECT_EQ(ex.concurrency(), threads);
    std::vector<std::atomic<int>> hits(1000);
    ex.for_each(hits.size(), [&](std::size_t i) { hits[i].fetch_add(1); });
    for (std::size_t i = 0; i < hits.size(); ++i) ASSERT_EQ(hits[i].load(), 1) << threads << " " << i;
  }
}

TEST(Parallel, UsesSeveralThreadsWhenAsked) {
  ThreadExecutor ex(4);
  std::mutex mu;
  std::set<std::thread::id> seen;
  std::atomic<int> waiting{0};
  // Four tasks that each wait until all four have started: only possible on four threads.
  ex.for_each(4, [&](std::size_t) {
    {
      const std::lock_guard lock(mu);
      seen.insert(std::this_thread::get_id());
    }
    waiting.fetch_add(1);
    while (waiting.load() < 4) std::this_thread::yield();
  });
  EXPECT_EQ(seen.size(), 4u);
}

TEST(Parallel, RethrowsTheFirstErrorOnceTheRunningTasksHaveFinished) {
  for (int threads : {1, 3}) {
    ThreadExecutor ex(threads);
    std::atomic<int> running{0}, after{0};
    try {
      ex.for_each(50, [&](std::size_t i) {
        running.fetch_add(1);
        if (i == 3) {
          running.fetch_sub(1);
          throw std::runtime_error("task 3");
        }
        std::this_thread::sleep_for(std::chrono::microseconds(200));
        running.fetch_sub(1);
      });
      ADD_FAILURE() << "no exception";
    } catch (const std::runtime_error& e) {
      EXPECT_STREQ(e.what(), "task 3");
      after = running.load();
    }
    EXPECT_EQ(after.load(), 0) << threads;  // nothing still running when for_each returned
  }
}

TEST(Parallel, ForEachTaskRunsInOrderWithoutAnExecutor) {
  std::vector<std::size_t> order;
  for_each_task(nullptr, 5, true, [&](std::size_t i) { order.push_back(i); });
  EXPECT_EQ(order, (std::vector<std::size_t>{0, 1, 2, 3, 4}));
  ThreadExecutor ex(4);
  order.clear();
  for_each_task(&ex, 5, false, [&](std::size_t i) { order.push_back(i); });  // not worth splitting
  EXPECT_EQ(order, (std::vector<std::size_t>{0, 1, 2, 3, 4}));
}

TEST(Parallel, HardwareThreadsIsClamped) {
  EXPECT_GE(hardware_threads(), 1);
  EXPECT_LE(hardware_threads(), 8);
  EXPECT_EQ(hardware_threads(1), 1);
}

}  // namespace
}  // namespace fogrig::core
