// Parallelism owned by the caller and passed in. A pure library (procedures/pipelines/) never
// starts threads of its own: a function that can split its work takes a `core::Executor*`
// (nullptr = the calling thread only), sizes its tasks independently of the executor, and adds
// their results in a fixed order, so its output does not depend on how many threads ran it.
// Whoever owns the machine's cores decides: the CLI passes a ThreadExecutor with one thread
// per core, the engine (which already runs pipelines on its worker pool) passes none.
//
// Threads: for_each blocks the calling thread until every task has finished; ThreadExecutor
// keeps no state between calls, so several threads may call it at once (each call its own).
// Errors: the first exception a task throws is rethrown by for_each once every running task has
// finished (a thread whose task threw takes no more tasks; tasks not started then may be skipped).
#pragma once

#include <cstddef>
#include <functional>

namespace fogrig::core {

class Executor {
 public:
  virtual ~Executor() = default;
  // How many tasks may run at once (≥ 1).
  virtual int concurrency() const = 0;
  // Calls task(0) … task(count − 1), each exactly once, in no particular order.
  virtual void for_each(std::size_t count, const std::function<void(std::size_t)>& task) = 0;
};

// Up to `threads` threads per for_each (the caller's among them), started for the call and
// joined before it returns; threads ≤ 0 means hardware_threads().
class ThreadExecutor final : public Executor {
 public:
  explicit ThreadExecutor(int threads = 0);
  int concurrency() const override { return threads_; }
  void for_each(std::size_t count, const std::function<void(std::size_t)>& task) override;

 private:
  int threads_;
};

// The machine's cores (std::thread::hardware_concurrency), clamped to [1, at_most].
int hardware_threads(int at_most = 8);

// task(0) … task(count − 1) on `executor` when given and the work is worth splitting
// (`parallel`), else on the calling thread in index order.
void for_each_task(Executor* executor, std::size_t count, bool parallel,
                   const std::function<void(std::size_t)>& task);

}  // namespace fogrig::core
