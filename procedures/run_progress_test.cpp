// The progress maths (pure): fractions on the rig clock, speed and ETA from the wall time; and
// RunProgress's wall time, read from the engine's clock.
#include "procedures/run_progress.hpp"

#include <gtest/gtest.h>

#include "procedures/testing/manual_clock.hpp"

namespace fogrig::procedures::detail {
namespace {

using nlohmann::json;

TEST(RunProgress, CountsTheRunningStepBySamplesAndTheSpeedFromWallTime) {
  ProgressClock c;
  c.rate_hz = 200;
  c.plan_duration_s = 100;
  c.done_before_step_s = 20;
  c.step_first = 4000;
  c.step_samples = 2000;  // 10 s
  c.run_first_index = 0;
  json p = json::object();
  put_progress(p, c, 4999, 2.5);  // half the step: 1000 samples of it
  EXPECT_DOUBLE_EQ(p["fraction"].get<double>(), 0.25);
  EXPECT_DOUBLE_EQ(p["step_fraction"].get<double>(), 0.5);
  EXPECT_DOUBLE_EQ(p["rig_elapsed_s"].get<double>(), 25.0);
  EXPECT_DOUBLE_EQ(p["rig_remaining_s"].get<double>(), 75.0);
  EXPECT_DOUBLE_EQ(p["speed"].get<double>(), 10.0);
  EXPECT_DOUBLE_EQ(p["eta_s"].get<double>(), 7.5);
  EXPECT_EQ(p["sample"].get<std::int64_t>(), 4999);
  // Past the step's planned samples it counts as done, no more.
  put_progress(p, c, 9999, 2.5);
  EXPECT_DOUBLE_EQ(p["fraction"].get<double>(), 0.3);
  EXPECT_DOUBLE_EQ(p["step_fraction"].get<double>(), 1.0);
}

TEST(RunProgress, NoSpeedInTheFirstHalfSecondAndAnUntimedStepCountsNothing) {
  ProgressClock c;
  c.rate_hz = 200;
  c.plan_duration_s = 10;
  c.done_before_step_s = 4;
  c.step_samples = 0;        // a prompt
  c.run_first_index = 1000;  // a resumed run: its rig time counts from its first sample
  json p = json::object();
  put_progress(p, c, 1199, 0.4);
  EXPECT_DOUBLE_EQ(p["fraction"].get<double>(), 0.4);
  EXPECT_DOUBLE_EQ(p["step_fraction"].get<double>(), 0.0);
  EXPECT_DOUBLE_EQ(p["rig_elapsed_s"].get<double>(), 1.0);
  EXPECT_DOUBLE_EQ(p["speed"].get<double>(), 0.0);
  EXPECT_TRUE(p["eta_s"].is_null());
  // A plan of no rig time (prompts only) is at 0.
  c.plan_duration_s = 0;
  c.done_before_step_s = 0;
  put_progress(p, c, 1199, 3.0);
  EXPECT_DOUBLE_EQ(p["fraction"].get<double>(), 0.0);
  EXPECT_DOUBLE_EQ(p["rig_remaining_s"].get<double>(), 0.0);
}

// The speed is rig time over the engine's wall clock (EngineOptions::clock) since start().
TEST(RunProgress, TheSpeedIsOnTheWallClock) {
  using namespace std::chrono_literals;
  RunControl ctl;
  test::ManualClock clock;
  RunProgress progress(ctl, 200.0, clock);
  progress.start(100.0, 0.0, 0);
  clock.advance(2s);
  progress.sample(999);  // 5 s of rig time in 2 s
  json p = ctl.progress_snapshot();
  EXPECT_DOUBLE_EQ(p["speed"].get<double>(), 2.5);
  EXPECT_DOUBLE_EQ(p["eta_s"].get<double>(), 100.0 / 2.5);  // no step timed: the plan's 100 s left
  clock.advance(3s);
  progress.sample(1999);  // 10 s in 5 s
  p = ctl.progress_snapshot();
  EXPECT_DOUBLE_EQ(p["speed"].get<double>(), 2.0);
}

}  // namespace
}  // namespace fogrig::procedures::detail
