#include "procedures/resume_plan.hpp"

#include <gtest/gtest.h>

namespace fogrig::procedures {
namespace {

using nlohmann::json;

json done(const std::string& step, std::size_t index) {
  return {{"step", step}, {"outcome", "completed"}, {"index", index}};
}

// a: mount prompt, b: table axis 1, c: set point, d: wait_temp, e: acquire, f: table axis 1 again,
// g: ramp, h: table axis 2, i: acquire with a turn, j: shield prompt, k: acquire, z: cleanup stop.
Plan rig_plan() {
  return Plan::from_json(
      {{"steps",
        json::array({
            {{"id", "a"},
             {"group", "setup"},
             {"type", "prompt"},
             {"text", "mount"},
             {"action", {{"op", "mount"}, {"setup", "Z"}}}},
            {{"id", "b"}, {"type", "turntable"}, {"axis", 1}, {"mode", "position"}, {"position_deg", 0}},
            {{"id", "c"}, {"type", "chamber"}, {"action", "set_point"}, {"set_point_c", 40}},
            {{"id", "d"}, {"type", "chamber"}, {"action", "wait_temp"}, {"target_c", 40}},
            {{"id", "e"}, {"type", "acquire"}, {"label", "e"}, {"samples", 10}},
            {{"id", "f"}, {"type", "turntable"}, {"axis", 1}, {"mode", "rate"}, {"rate_dps", 5}},
            {{"id", "g"}, {"type", "chamber"}, {"action", "ramp"}, {"target_c", 20}, {"rate_c_per_min", 1}},
            {{"id", "h"}, {"type", "turntable"}, {"axis", 2}, {"mode", "stop"}},
            {{"id", "i"},
             {"type", "acquire"},
             {"label", "i"},
             {"samples", 10},
             {"motion", {{"axis", 1}, {"move_by_deg", 90}, {"rate_dps", 10}}}},
            {{"id", "j"}, {"type", "prompt"}, {"text", "shield"}, {"action", {{"op", "shield"}}}},
            {{"id", "k"}, {"type", "acquire"}, {"label", "k"}, {"samples", 10}},
            {{"id", "z"}, {"group", "cleanup"}, {"type", "turntable"}, {"axis", 1}, {"mode", "stop"}},
        })}});
}

TEST(ResumePlan, ARunWithNoCompletedStepRestartsAtTheFirstWithNothingToReplay) {
  const Plan plan = rig_plan();
  const ResumePoint p = plan_resume({}, plan);
  EXPECT_EQ(p.from, 0u);
  EXPECT_TRUE(p.replays.empty());
  EXPECT_TRUE(p.turn_start_deg.empty());
  // Events that are not step ends (a run-started event, a step start) change nothing.
  const ResumePoint q =
      plan_resume({json{{"procedure", "custom"}}, json{{"step", "a"}, {"index", 0}}, json(nullptr)}, plan);
  EXPECT_EQ(q.from, 0u);
}

TEST(ResumePlan, RestartsAfterTheLastCompletedStepAndReplaysTheStateSettingOnes) {
  const Plan plan = rig_plan();
  std::vector<json> evs;
  for (std::size_t i = 0; i <= 4; ++i) evs.push_back(done(plan.steps[i].id, i));  // a..e
  ResumePoint p = plan_resume(evs, plan);
  EXPECT_EQ(p.from, 5u);
  // The mount prompt, the axis-1 step, the set point and the wait_temp after it.
  EXPECT_EQ(p.replays, (std::vector<std::size_t>{0, 1, 2, 3}));

  for (std::size_t i = 5; i <= 7; ++i) evs.push_back(done(plan.steps[i].id, i));  // f, g, h
  p = plan_resume(evs, plan);
  EXPECT_EQ(p.from, 8u);
  // The last axis-1 step (f, not b), the ramp (which voids the wait_temp before it), axis 2.
  EXPECT_EQ(p.replays, (std::vector<std::size_t>{0, 5, 6, 7}));

  for (std::size_t i = 8; i <= 10; ++i) evs.push_back(done(plan.steps[i].id, i));  // i, j, k
  p = plan_resume(evs, plan);
  EXPECT_EQ(p.from, 11u);                                           // the cleanup step: only cleanup is left
  EXPECT_EQ(p.replays, (std::vector<std::size_t>{0, 5, 6, 7, 9}));  // and the shield prompt
}

TEST(ResumePlan, ReplaysOfAnEarlierResumeDoNotMoveTheRestartPoint) {
  const Plan plan = rig_plan();
  json replayed = done("b", 1);
  replayed["replay"] = true;
  const ResumePoint p = plan_resume({done("a", 0), replayed}, plan);
  EXPECT_EQ(p.from, 1u);
  EXPECT_EQ(p.replays, (std::vector<std::size_t>{0}));
}

TEST(ResumePlan, ATurnCaughtMidWayRestartsFromItsRecordedStart) {
  const Plan plan = rig_plan();
  std::vector<json> evs;
  for (std::size_t i = 0; i <= 7; ++i) evs.push_back(done(plan.steps[i].id, i));
  evs.push_back({{"step", "i"}, {"outcome", "suspended"}, {"index", 8}, {"turn_start_deg", 12.5}});
  ResumePoint p = plan_resume(evs, plan);
  EXPECT_EQ(p.from, 8u);
  ASSERT_EQ(p.turn_start_deg.count("i"), 1u);
  EXPECT_DOUBLE_EQ(p.turn_start_deg.at("i"), 12.5);
  // A later attempt that completed the turn: nothing to rewind.
  json completed = done("i", 8);
  completed["turn_start_deg"] = 12.5;
  evs.push_back(completed);
  p = plan_resume(evs, plan);
  EXPECT_EQ(p.from, 9u);
  EXPECT_TRUE(p.turn_start_deg.empty());
}

TEST(ResumePlan, ARunWhoseMainSequenceHadEndedIsRefused) {
  const Plan plan = rig_plan();
  try {
    plan_resume({done("a", 0), json{{"ending", "stopped by operator"}}}, plan);
    FAIL() << "no ResumeRefused";
  } catch (const ResumeRefused& e) {
    EXPECT_EQ(e.ending, "stopped by operator");
  }
}

}  // namespace
}  // namespace fogrig::procedures
