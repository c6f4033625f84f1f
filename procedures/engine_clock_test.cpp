// The engine's wall-time timeouts on an injected clock (EngineOptions::clock): with a manual
// clock (procedures/testing/manual_clock.hpp) a prompt's timeout_s, the stream timeout and the
// maximum suspension happen when the test advances the clock — whatever real time has passed —
// and a prompt waiting on it still wakes at once on its answer or a stop. The IMU is the
// clock-only recorder of procedures/testing/engine_rig.hpp (no devices).
#include <gtest/gtest.h>

#include <atomic>
#include <chrono>
#include <filesystem>
#include <functional>
#include <string>
#include <thread>

#include "procedures/engine.hpp"
#include "procedures/testing/engine_rig.hpp"
#include "procedures/testing/manual_clock.hpp"

namespace fogrig::procedures {
namespace {

using nlohmann::json;
using storage::RunStatus;
using namespace std::chrono_literals;
using test::ManualClock;
using test::SimClockImu;

// True once `f` holds, polling for up to 10 s of real time.
bool eventually(const std::function<bool()>& f) {
  for (int i = 0; i < 2000; ++i) {
    if (f()) return true;
    std::this_thread::sleep_for(5ms);
  }
  return f();
}

class EngineClockTest : public ::testing::Test {
 protected:
  void SetUp() override {
    dir_ = std::filesystem::temp_directory_path() /
           ("fogrig_engine_clock_" + std::to_string(::getpid()) + "_" +
            ::testing::UnitTest::GetInstance()->current_test_info()->name());
    std::filesystem::remove_all(dir_);
    std::filesystem::create_directories(dir_);
    db_ = (dir_ / "runs.db").string();
  }
  void TearDown() override { std::filesystem::remove_all(dir_); }

  EngineOptions options() {
    EngineOptions o;
    o.db_path = db_;
    o.clock = &clock_;
    return o;
  }
  static Plan plan(const json& steps) { return Plan::from_json({{"procedure", "custom"}, {"steps", steps}}); }
  RunStatus status(std::int64_t run) const { return storage::RunStore(db_).get_run(run)->status; }
  std::string reason(std::int64_t run) const { return storage::RunStore(db_).get_run(run)->reason; }
  // Stalls the IMU and waits until the run thread has seen its last sample (the progress shows
  // it): the stream's silence is then timed from a clock reading before the test's next advance.
  static void stall_seen(const Engine& engine, SimClockImu& imu) {
    imu.stall(true);
    const std::int64_t last = imu.last_index();
    ASSERT_TRUE(eventually([&] { return engine.progress().value("sample", std::int64_t{-1}) == last; }));
  }
  bool has_event(std::int64_t run, const std::string& part) const {
    for (const auto& e : storage::RunStore(db_).events(run))
      if (e.message.find(part) != std::string::npos) return true;
    return false;
  }

  ManualClock clock_;
  std::filesystem::path dir_;
  std::string db_;
};

TEST(ManualClock, SleepAdvancesAtOnceAndAWaitEndsWhenTheClockPassesItsDeadline) {
  ManualClock clock;
  const auto t0 = clock.now();
  const auto real0 = std::chrono::steady_clock::now();
  clock.sleep_for(60s);
  EXPECT_EQ(clock.now() - t0, 60s);
  EXPECT_LT(std::chrono::steady_clock::now() - real0, 1s);
  EXPECT_EQ(clock.sleeps(), 1);

  std::mutex mu;
  std::condition_variable cv;
  bool flag = false;
  std::atomic<int> waits_done{0};
  std::thread waiter([&] {
    std::unique_lock lk(mu);
    EXPECT_FALSE(clock.wait_for(cv, lk, 30s, [&] { return flag; }));  // the deadline passed
    ++waits_done;
    EXPECT_TRUE(clock.wait_for(cv, lk, 30s, [&] { return flag; }));  // notified
    ++waits_done;
  });
  ASSERT_TRUE(eventually([&] { return clock.waiting() == 1; }));
  clock.advance(29s);
  std::this_thread::sleep_for(20ms);
  EXPECT_EQ(waits_done, 0) << "29 s of the 30 s: still waiting";
  clock.advance(2s);
  ASSERT_TRUE(eventually([&] { return waits_done == 1; }));
  ASSERT_TRUE(eventually([&] { return clock.waiting() == 1; }));  // the second wait
  {
    std::lock_guard lk(mu);
    flag = true;
  }
  cv.notify_all();
  waiter.join();
  EXPECT_EQ(waits_done, 2);
}

TEST_F(EngineClockTest, APromptTimesOutWhenTheClockPassesItsTimeout) {
  SimClockImu imu(20);
  Engine engine(options(), imu);
  const auto run = engine.start_plan(plan(json::array({
      {{"id", "p"}, {"type", "prompt"}, {"text", "Remount"}, {"timeout_s", 30}},
      {{"id", "w"}, {"type", "wait"}, {"duration_s", 0.1}},
  })));
  ASSERT_TRUE(eventually([&] { return clock_.waiting() == 1; })) << "the prompt waits on the clock";
  EXPECT_EQ(engine.open_prompt()["timeout_s"], 30.0);
  clock_.advance(29s);
  std::this_thread::sleep_for(50ms);  // the prompt looks at the clock every millisecond
  EXPECT_EQ(engine.active_run(), run);
  EXPECT_FALSE(engine.open_prompt().is_null()) << "29 s of its 30 s: still open";
  const auto real0 = std::chrono::steady_clock::now();
  clock_.advance(2s);
  EXPECT_EQ(engine.wait(run), RunStatus::failed);
  EXPECT_LT(std::chrono::steady_clock::now() - real0, 5s);
  EXPECT_NE(reason(run).find("operator prompt timed out after 30.0 s"), std::string::npos) << reason(run);
  EXPECT_TRUE(engine.open_prompt().is_null());
}

TEST_F(EngineClockTest, APromptWithATimeoutStillEndsOnItsAnswerAndOnAStop) {
  SimClockImu imu(20);
  Engine engine(options(), imu);
  const json steps = json::array({
      {{"id", "p"}, {"type", "prompt"}, {"text", "Fit the shield"}, {"timeout_s", 3600}},
      {{"id", "w"}, {"type", "wait"}, {"duration_s", 0.1}},
  });
  auto run = engine.start_plan(plan(steps));
  ASSERT_TRUE(eventually([&] { return clock_.waiting() == 1; }));
  engine.answer_prompt(run, "done");
  EXPECT_EQ(engine.wait(run), RunStatus::completed);  // the clock never moved
  EXPECT_TRUE(has_event(run, "operator answered: done"));

  run = engine.start_plan(plan(steps));
  ASSERT_TRUE(eventually([&] { return clock_.waiting() == 1; }));
  engine.control(run, Control::stop);
  EXPECT_EQ(engine.wait(run), RunStatus::stopped);
  EXPECT_EQ(clock_.waiting(), 0);
}

TEST_F(EngineClockTest, TheStreamIsLostWhenTheClockPassesTheStreamTimeout) {
  SimClockImu imu(20);
  EngineOptions o = options();
  o.stream_timeout = 200ms;
  Engine engine(o, imu);
  const auto run = engine.start_plan(plan(json::array({
      {{"id", "a"}, {"type", "acquire"}, {"label", "x"}, {"samples", 10000000}},
  })));
  ASSERT_TRUE(eventually([&] { return imu.last_index() > 400; }));
  stall_seen(engine, imu);
  // Three stream timeouts of real time without a sample: on the steady clock the stream would
  // be lost by now; on this one no wall time has passed.
  std::this_thread::sleep_for(600ms);
  EXPECT_EQ(engine.active_run(), run);
  EXPECT_EQ(status(run), RunStatus::running);
  EXPECT_FALSE(has_event(run, "IMU stream lost"));
  clock_.advance(250ms);
  // The stream-lost suspender's default policy is abort.
  EXPECT_EQ(engine.wait(run), RunStatus::aborted);
  EXPECT_NE(reason(run).find("IMU stream lost: no sample for 200 ms"), std::string::npos) << reason(run);
}

TEST_F(EngineClockTest, ASuspensionIsAbortedWhenTheClockPassesItsMaximum) {
  SimClockImu imu(20);
  EngineOptions o = options();
  o.stream_timeout = 200ms;
  o.suspenders.stream_lost = SuspendPolicy::pause;
  o.suspenders.max_suspension = 10s;
  Engine engine(o, imu);
  const auto run = engine.start_plan(plan(json::array({
      {{"id", "a"}, {"type", "acquire"}, {"label", "x"}, {"samples", 10000000}},
  })));
  ASSERT_TRUE(eventually([&] { return imu.last_index() > 400; }));
  stall_seen(engine, imu);
  clock_.advance(250ms);
  ASSERT_TRUE(eventually([&] { return status(run) == RunStatus::paused; })) << "suspended: the stream";
  std::this_thread::sleep_for(300ms);
  clock_.advance(9s);  // 9 s of its 10 s
  std::this_thread::sleep_for(300ms);
  EXPECT_EQ(status(run), RunStatus::paused);
  EXPECT_EQ(engine.active_run(), run);
  clock_.advance(2s);
  EXPECT_EQ(engine.wait(run), RunStatus::aborted);
  EXPECT_TRUE(has_event(run, "suspension did not clear within 10000 ms: aborting"));
}

}  // namespace
}  // namespace fogrig::procedures
