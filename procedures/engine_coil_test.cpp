// The engine and the Helmholtz coil: the coil step, the coil's current read at both ends of a
// segment, the safe state, and a source that refuses or does not answer — against the real
// emulator (sim::CoilEmulator) over TCP through the real driver (rig::ScpiCoilSupply), on the
// clock-only IMU of procedures/testing/engine_rig.hpp.
#include <gtest/gtest.h>

#include <filesystem>
#include <thread>

#include "procedures/engine.hpp"
#include "procedures/testing/engine_rig.hpp"

namespace fogrig::procedures {
namespace {

using nlohmann::json;
using storage::RunStatus;
using namespace std::chrono_literals;
using test::Rig;

class EngineCoilTest : public ::testing::Test {
 protected:
  void SetUp() override {
    dir_ = std::filesystem::temp_directory_path() /
           ("fogrig_engine_coil_" + std::to_string(::getpid()) + "_" +
            ::testing::UnitTest::GetInstance()->current_test_info()->name());
    std::filesystem::remove_all(dir_);
    std::filesystem::create_directories(dir_);
    db_ = (dir_ / "runs.db").string();
  }
  void TearDown() override { std::filesystem::remove_all(dir_); }

  EngineOptions options(Rig& rig, bool with_coil = true) {
    EngineOptions o;
    o.db_path = db_;
    o.stream_timeout = 500ms;
    o.turntable = rig.turntable.get();
    o.coil = with_coil ? rig.coil.get() : nullptr;
    o.zero_azimuth_deg = 30.0;
    o.suspenders.check_interval_s = 1e9;
    return o;
  }
  static Plan plan(const json& steps) { return Plan::from_json({{"procedure", "custom"}, {"steps", steps}}); }
  std::vector<storage::EventRecord> events(std::int64_t run) { return storage::RunStore(db_).events(run); }
  bool has_event(std::int64_t run, const std::string& part) {
    for (const auto& e : events(run))
      if (e.message.find(part) != std::string::npos) return true;
    return false;
  }
  bool wait_event(std::int64_t run, const std::string& part, std::chrono::milliseconds limit = 10s) {
    const auto end = std::chrono::steady_clock::now() + limit;
    while (std::chrono::steady_clock::now() < end) {
      if (has_event(run, part)) return true;
      std::this_thread::sleep_for(10ms);
    }
    return false;
  }

  std::filesystem::path dir_;
  std::string db_;
};

// The step waits on the rig clock until the read-back has settled; the segment stores the current
// read at both ends (their mean), not the commanded one; the cleanup and safe state switch it off.
TEST_F(EngineCoilTest, TheSegmentCarriesTheMeasuredCurrent) {
  Rig rig(20);
  Engine engine(options(rig), rig.imu);
  const auto run = engine.start_plan(plan(json::array({
      {{"id", "c"}, {"type", "coil"}, {"current_a", 2.5}},
      {{"id", "a"},
       {"type", "acquire"},
       {"label", "coil+"},
       {"samples", 400},
       {"conditions", {{"setup", "Z"}, {"shield", false}}},
       {"measure", {"coil_current_a"}}},
      {{"id", "off"}, {"group", "cleanup"}, {"type", "coil"}, {"current_a", 0.0}},
  })));
  EXPECT_EQ(engine.wait(run), RunStatus::completed);
  const auto segs = storage::RunStore(db_).segments(run);
  ASSERT_EQ(segs.size(), 1U);
  const json& c = segs[0].conditions;
  ASSERT_TRUE(c.contains("coil_current_a")) << c.dump();
  EXPECT_NEAR(c["coil_current_a"].get<double>(), 2.5, 0.003);  // the start is read once within tolerance
  EXPECT_NEAR(c["coil_current_start_a"].get<double>(), 2.5, 0.005);
  EXPECT_NEAR(c["coil_current_end_a"].get<double>(), 2.5, 2e-4);
  EXPECT_TRUE(has_event(run, "coil current set"));
  // The cleanup's 0 A: the output is off, the current decayed.
  EXPECT_FALSE(rig.coil->output());
  EXPECT_NEAR(rig.coil_emu->truth().current_a, 0.0, 0.005);
}

TEST_F(EngineCoilTest, AbortSwitchesTheCoilOff) {
  Rig rig(20);
  Engine engine(options(rig), rig.imu);
  const auto run = engine.start_plan(plan(json::array({
      {{"id", "c"}, {"type", "coil"}, {"current_a", -3.0}},
      {{"id", "a"}, {"type", "acquire"}, {"label", "long"}, {"samples", 10000000}},
  })));
  ASSERT_TRUE(wait_event(run, "step a started"));
  EXPECT_TRUE(rig.coil->output());
  EXPECT_NEAR(rig.coil->measured_current_a(), -3.0, 0.005);
  engine.control(run, Control::abort);
  EXPECT_EQ(engine.wait(run), RunStatus::aborted);
  bool safe = false;
  for (const auto& e : events(run))
    if (e.message == "safe state") safe = e.data.value("coil", "") == "current 0 A, output off";
  EXPECT_TRUE(safe);
  EXPECT_FALSE(rig.coil->output());
  EXPECT_DOUBLE_EQ(rig.coil->set_point_a(), 0.0);
}

// Beyond the source's limit: the SCPI error −222 fails the step, naming the value and the limit;
// the run fails safely and nothing is recorded as a segment.
TEST_F(EngineCoilTest, ARefusedCurrentFailsTheStepNamingTheLimit) {
  Rig rig(20);
  Engine engine(options(rig), rig.imu);
  const auto run = engine.start_plan(plan(json::array({
      {{"id", "c"}, {"type", "coil"}, {"current_a", 9.0}},
      {{"id", "a"}, {"type", "acquire"}, {"label", "x"}, {"samples", 100}, {"measure", {"coil_current_a"}}},
  })));
  EXPECT_EQ(engine.wait(run), RunStatus::failed);
  const auto rec = storage::RunStore(db_).get_run(run);
  EXPECT_NE(rec->reason.find("step c failed"), std::string::npos) << rec->reason;
  EXPECT_NE(rec->reason.find("-222"), std::string::npos) << rec->reason;
  EXPECT_NE(rec->reason.find("limit 5 A"), std::string::npos) << rec->reason;
  bool coil_error = false;
  for (const auto& e : events(run)) coil_error |= e.source == "coil" && e.level == "error";
  EXPECT_TRUE(coil_error);
  EXPECT_TRUE(storage::RunStore(db_).segments(run).empty());
}

// A source that does not answer (its replies delayed beyond the driver's timeout): the step fails
// with the timeout, the run fails, the safe state's attempt is an error event, never a hang.
TEST_F(EngineCoilTest, ASourceThatDoesNotAnswerFailsTheStepSafely) {
  Rig rig(20);
  rig.coil_emu->set_reply_delay(2.0);
  Engine engine(options(rig), rig.imu);
  const auto t0 = std::chrono::steady_clock::now();
  const auto run = engine.start_plan(plan(json::array({
      {{"id", "c"}, {"type", "coil"}, {"current_a", 1.0}},
  })));
  EXPECT_EQ(engine.wait(run), RunStatus::failed);
  EXPECT_LT(std::chrono::steady_clock::now() - t0, 20s);
  const auto rec = storage::RunStore(db_).get_run(run);
  EXPECT_NE(rec->reason.find("coil"), std::string::npos) << rec->reason;
  EXPECT_NE(rec->reason.find("no reply within"), std::string::npos) << rec->reason;
  EXPECT_TRUE(has_event(run, "safe state"));
}

TEST_F(EngineCoilTest, APlanWithACoilStepNeedsACoil) {
  Rig rig(20);
  Engine engine(options(rig, false), rig.imu);
  try {
    engine.start_plan(plan(json::array({{{"id", "c"}, {"type", "coil"}, {"current_a", 1.0}}})));
    FAIL() << "a coil step without a coil started";
  } catch (const PlanError& e) {
    EXPECT_EQ(e.field(), "steps[0]");
    EXPECT_NE(std::string(e.what()).find("Helmholtz coil"), std::string::npos) << e.what();
  }
  try {
    engine.start_plan(plan(json::array({{{"id", "a"},
                                         {"type", "acquire"},
                                         {"label", "x"},
                                         {"samples", 10},
                                         {"measure", {"coil_current_a"}}}})));
    FAIL() << "a coil reading without a coil started";
  } catch (const PlanError& e) {
    EXPECT_EQ(e.field(), "steps[0]");
  }
}

TEST(CoilPlan, TheStepRoundTripsAndBadFieldsAreNamed) {
  const Plan p = Plan::from_json(
      {{"steps",
        json::array({{{"id", "c"}, {"type", "coil"}, {"current_a", -1.5}, {"tolerance_a", 0.01}}})}});
  ASSERT_EQ(p.steps.size(), 1U);
  EXPECT_EQ(p.steps[0].type(), StepType::coil);
  EXPECT_DOUBLE_EQ(p.steps[0].as<CoilStep>().current_a, -1.5);
  EXPECT_TRUE(p.needs_coil());
  EXPECT_FALSE(p.needs_turntable());
  const Plan back = Plan::from_json(p.to_json());
  EXPECT_EQ(back.to_json(), p.to_json());
  auto field_of = [](const json& step) {
    try {
      Plan::from_json({{"steps", json::array({step})}});
    } catch (const PlanError& e) {
      return e.field();
    }
    return std::string("(accepted)");
  };
  EXPECT_EQ(field_of({{"id", "c"}, {"type", "coil"}}), "steps[0].current_a");
  EXPECT_EQ(field_of({{"id", "c"}, {"type", "coil"}, {"current_a", 1}, {"tolerance_a", 0}}),
            "steps[0].tolerance_a");
  EXPECT_EQ(field_of({{"id", "c"}, {"type", "coil"}, {"current_a", 1}, {"amps", 1}}), "steps[0].amps");
  EXPECT_EQ(field_of({{"id", "a"},
                      {"type", "acquire"},
                      {"label", "t"},
                      {"samples", 10},
                      {"motion", {{"axis", 1}, {"move_by_deg", 10}, {"rate_dps", 5}}},
                      {"measure", {"coil_current_a"}}}),
            "steps[0].measure");
}

}  // namespace
}  // namespace fogrig::procedures
