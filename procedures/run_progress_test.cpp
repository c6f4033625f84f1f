// The progress maths (pure): fractions on the rig clock, speed and ETA from the wall time.
#include "procedures/run_progress.hpp"

#include <gtest/gtest.h>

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

}  // namespace
}  // namespace fogrig::procedures::detail
