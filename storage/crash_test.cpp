// A writer process killed with SIGKILL mid-stream loses at most one commit interval of samples
// and leaves an intact database whose samples are an exact prefix of what was pushed.
#include <gtest/gtest.h>
#include <signal.h>
#include <sys/mman.h>
#include <sys/wait.h>
#include <unistd.h>

#include <atomic>
#include <thread>

#include "storage/sample_store.hpp"
#include "storage/testing/support.hpp"

namespace fogrig::storage {
namespace {

using namespace std::chrono_literals;

struct Shared {
  std::atomic<std::int64_t> pushed{0};  // samples whose push() has returned
};

constexpr double kRateHz = 200.0;
constexpr auto kPeriod = 5ms;
constexpr std::uint64_t kSeed = 11;

[[noreturn]] void child(const std::string& path, std::int64_t run, Shared* shared) {
  try {
    SampleWriter w(path);  // commit_interval 250 ms
    w.open_stream(run, 0, StreamLayout{});
    testing::RealisticStream gen(kSeed);
    const auto start = std::chrono::steady_clock::now();
    for (std::int64_t i = 0; i < 60 * 200; ++i) {  // at most 60 s; the parent kills us long before
      std::this_thread::sleep_until(start + i * kPeriod);
      w.push(run, 0, gen.next());
      shared->pushed.store(i + 1, std::memory_order_release);
    }
  } catch (...) {
    _exit(2);
  }
  _exit(3);
}

TEST(SampleWriterCrash, SigkillLosesAtMostOneCommitIntervalAndKeepsAnExactPrefix) {
  auto* shared = static_cast<Shared*>(
      mmap(nullptr, sizeof(Shared), PROT_READ | PROT_WRITE, MAP_SHARED | MAP_ANONYMOUS, -1, 0));
  ASSERT_NE(shared, MAP_FAILED);
  // 250 ms at 200 Hz, plus one sample for the push that may have returned before the counter
  // was updated.
  const std::int64_t tolerance = static_cast<std::int64_t>(0.250 * kRateHz) + 1;
  // Kill times step ~40 ms through the ~205 ms commit cycle, so some land just before a commit.
  for (const auto kill_after : {600ms, 845ms, 1090ms, 1335ms, 1580ms}) {
    new (shared) Shared{};
    testing::TempDir dir;
    const auto path = dir.file("crash.db");
    std::int64_t run = 0;
    {
      RunStore store(path);  // closed before fork: no SQLite connection crosses it
      run = store.create_run("crash", {}, {}, {}, nullptr, "test");
      store.set_status(run, RunStatus::running);
    }
    const pid_t pid = fork();
    ASSERT_GE(pid, 0);
    if (pid == 0) child(path, run, shared);
    const auto wait_start = std::chrono::steady_clock::now();
    while (shared->pushed.load() == 0 && std::chrono::steady_clock::now() - wait_start < 10s) {
      std::this_thread::sleep_for(1ms);
    }
    std::this_thread::sleep_for(kill_after);
    ASSERT_EQ(kill(pid, SIGKILL), 0);
    int status = 0;
    ASSERT_EQ(waitpid(pid, &status, 0), pid);
    ASSERT_TRUE(WIFSIGNALED(status)) << "child exited by itself with " << WEXITSTATUS(status);
    const std::int64_t pushed = shared->pushed.load();
    ASSERT_GT(pushed, 100);

    RunStore store(path);
    EXPECT_TRUE(store.integrity_ok());
    EXPECT_EQ(store.mark_interrupted("killed"), std::vector<std::int64_t>{run});
    SampleReader reader(path);
    const auto stored = reader.read(run, 0, 0, 1 << 30);
    testing::RealisticStream gen(kSeed);
    ASSERT_LE(static_cast<std::int64_t>(stored.size()), pushed + 1);
    for (std::size_t i = 0; i < stored.size(); ++i) ASSERT_EQ(stored[i], gen.next()) << "sample " << i;
    const std::int64_t lost = pushed - static_cast<std::int64_t>(stored.size());
    std::printf("killed after %lld ms: pushed %lld, stored %zu, lost %lld samples (%.0f ms; limit %lld)\n",
                static_cast<long long>(kill_after.count()), static_cast<long long>(pushed), stored.size(),
                static_cast<long long>(lost), static_cast<double>(lost) * 1000.0 / kRateHz,
                static_cast<long long>(tolerance));
    EXPECT_LE(lost, tolerance);
  }
  munmap(shared, sizeof(Shared));
}

}  // namespace
}  // namespace fogrig::storage
