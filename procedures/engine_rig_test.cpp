// The engine on the rig: turntable and chamber steps, the safe state, device errors and the
// suspenders, against the real emulators (sim::TurntableEmulator, sim::ChamberEmulator) over
// TCP through the real drivers (rig::AcutrolTurntable, rig::WatlowChamber). The IMU is a
// clock-only recorder whose sample counter is also the emulators' sim clock (the rig clock),
// advancing `per_ms` samples per wall millisecond; its temperature is the chamber model's IMU
// temperature at that instant.
#include "procedures/testing/engine_rig.hpp"

#include <gtest/gtest.h>

#include <atomic>
#include <condition_variable>
#include <filesystem>
#include <mutex>
#include <thread>

#include "procedures/engine.hpp"
#include "rig/rig_error.hpp"

namespace fogrig::procedures {
namespace {

using nlohmann::json;
using storage::RunStatus;
using namespace std::chrono_literals;
using test::Rig;

class EngineRigTest : public ::testing::Test {
 protected:
  void SetUp() override {
    dir_ = std::filesystem::temp_directory_path() /
           ("fogrig_engine_rig_" + std::to_string(::getpid()) + "_" +
            ::testing::UnitTest::GetInstance()->current_test_info()->name());
    std::filesystem::remove_all(dir_);
    std::filesystem::create_directories(dir_);
    db_ = (dir_ / "runs.db").string();
  }
  void TearDown() override { std::filesystem::remove_all(dir_); }

  EngineOptions options(Rig& rig) {
    EngineOptions o;
    o.db_path = db_;
    o.stream_timeout = 500ms;
    o.turntable = rig.turntable.get();
    o.chamber = rig.chamber.get();
    o.ambient_c = 22.0;
    o.zero_azimuth_deg = 30.0;
    o.suspenders.settle_s = 1.0;
    return o;
  }
  // The suspenders' device checks off (the periodic ones and the chamber band, whose first check
  // comes with the acquisition's first samples): a test that breaks the chamber's link just before
  // a stop must not have its run fail on a check that happened to fall in between.
  static EngineOptions no_device_checks(EngineOptions o) {
    o.suspenders.check_interval_s = 1e9;
    o.suspenders.chamber_band_c = 0.0;
    return o;
  }
  static Plan plan(const json& steps) { return Plan::from_json({{"procedure", "custom"}, {"steps", steps}}); }

  std::vector<storage::EventRecord> events(std::int64_t run) {
    storage::RunStore store(db_);
    return store.events(run);
  }
  bool has_event(std::int64_t run, const std::string& part) {
    for (const auto& e : events(run))
      if (e.message.find(part) != std::string::npos) return true;
    return false;
  }
  // Waits until the run's events contain `part` (wall time limit).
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

TEST_F(EngineRigTest, TurnIsRecordedWholeWithMeasuredConditions) {
  Rig rig(20);
  Engine engine(options(rig), rig.imu);
  const auto run = engine.start_plan(plan(json::array({
      {{"id", "p0"},
       {"type", "turntable"},
       {"axis", 1},
       {"mode", "position"},
       {"position_deg", 0},
       {"rate_dps", 30}},
      {{"id", "t"},
       {"type", "acquire"},
       {"label", "turn"},
       {"kind", "turn"},
       {"motion", {{"axis", 1}, {"move_by_deg", 90}, {"rate_dps", 10}}},
       {"measure", {"azimuth_deg", "turn_deg", "rate_dps"}},
       {"conditions", {{"setup", "Z"}}}},
      {{"id", "s"}, {"type", "acquire"}, {"label", "static"}, {"samples", 200}, {"measure", {"azimuth_deg"}}},
      {{"id", "r"}, {"type", "turntable"}, {"mode", "rate"}, {"rate_dps", -5}},
      {{"id", "a"},
       {"type", "acquire"},
       {"label", "rate"},
       {"kind", "rate"},
       {"samples", 400},
       {"measure", {"rate_dps"}}},
      {{"id", "x"}, {"type", "turntable"}, {"mode", "stop"}},
  })));
  ASSERT_EQ(engine.wait(run), RunStatus::completed) << storage::RunStore(db_).get_run(run)->reason;
  storage::RunStore store(db_);
  const auto segs = store.segments(run);
  ASSERT_EQ(segs.size(), 3u);
  const auto& turn = segs[0];
  EXPECT_EQ(turn.kind, "turn");
  EXPECT_NEAR(turn.conditions["turn_deg"].get<double>(), 90.0, 0.01);
  EXPECT_NEAR(turn.conditions["azimuth_deg"].get<double>(), 30.0, 0.01);  // ψ0 − 0°
  EXPECT_DOUBLE_EQ(turn.conditions["rate_dps"].get<double>(), 10.0);
  EXPECT_EQ(turn.conditions["setup"], "Z");
  // 9 s at 10 °/s plus acceleration, the 0.5 s settling dwell and the settle margin (samples
  // of the motion still in flight): the whole turn, not much more.
  const auto n = turn.last_sample - turn.first_sample + 1;
  const double margin = EngineOptions{}.settle_margin_s;
  EXPECT_GE(n, (9 + margin) * 200);
  EXPECT_LE(n, (12 + margin) * 200);
  EXPECT_NEAR(segs[1].conditions["azimuth_deg"].get<double>(), 300.0, 0.01);  // 30 − 90 → 300
  EXPECT_NEAR(segs[2].conditions["rate_dps"].get<double>(), -5.0, 0.01);
  // The rate segment's encoder angle: two tagged readings on the run's sample clock that bracket
  // its samples, and the angle between them the table's (-5 °/s × the interval, to the table's
  // rate instability and the readings' noise: a few arcseconds).
  const auto& rate = segs[2].conditions;
  ASSERT_TRUE(rate.contains("table_angle_deg")) << rate.dump();
  const double t0 = rate["table_angle_start_s"], t1 = rate["table_angle_end_s"];
  // The segment runs from the first sample after the start reading to the last before the end
  // reading (sample k spans [k, k + 1)/200 s), at least the 400 samples planned.
  EXPECT_NEAR(t0, static_cast<double>(segs[2].first_sample) / 200.0, 0.0051) << rate.dump();
  EXPECT_NEAR(t1, static_cast<double>(segs[2].last_sample + 1) / 200.0, 0.0051) << rate.dump();
  EXPECT_GE(segs[2].last_sample - segs[2].first_sample + 1, 400) << rate.dump();
  EXPECT_NEAR(rate["table_angle_deg"].get<double>(), -5.0 * (t1 - t0), 10.0 / 3600) << rate.dump();
  EXPECT_FALSE(segs[0].conditions.contains("table_angle_deg")) << "a turn is measured by its readings";
  EXPECT_EQ(rig.turntable->mode(1), rig::TableMode::position);
}

// A controller without tagged position readings (an older firmware: `ERR 1 unknown command`): the
// real driver, with that one answer refused. The rate segment keeps its commanded rate as its
// reference, with a warning event naming the refusal, and the run completes.
class NoTaggedReadings : public rig::Turntable {
 public:
  explicit NoTaggedReadings(rig::Turntable& t) : t_(t) {}
  std::string identify() override { return t_.identify(); }
  void set_mode(int axis, rig::TableMode m) override { t_.set_mode(axis, m); }
  rig::TableMode mode(int axis) override { return t_.mode(axis); }
  void set_rate_limit(rig::TableMode m, int axis, double r) override { t_.set_rate_limit(m, axis, r); }
  void set_acc_limit(rig::TableMode m, int axis, double a) override { t_.set_acc_limit(m, axis, a); }
  void move_to(int axis, double p) override { t_.move_to(axis, p); }
  void set_rate(int axis, double r) override { t_.set_rate(axis, r); }
  double position_deg(int axis) override { return t_.position_deg(axis); }
  rig::TaggedPosition position_tagged(int) override {
    throw rig::DeviceError("turntable", 1, "unknown command", "ERR 1 unknown command ':read:pos:tag?'");
  }
  double rate_dps(int axis) override { return t_.rate_dps(axis); }
  rig::TableAxisStatus status(int axis) override { return t_.status(axis); }
  rig::TableInterlock interlock(int axis) override { return t_.interlock(axis); }
  void open_interlock(int axis) override { t_.open_interlock(axis); }
  void close_interlock(int axis) override { t_.close_interlock(axis); }
  void reset_interlock(int axis) override { t_.reset_interlock(axis); }
  int status_byte() override { return t_.status_byte(); }
  nlohmann::json status_json() const override { return t_.status_json(); }

 private:
  rig::Turntable& t_;
};

TEST_F(EngineRigTest, AControllerWithoutTaggedReadingsLeavesTheCommandedRate) {
  Rig rig(20);
  NoTaggedReadings table(*rig.turntable);
  EngineOptions o = options(rig);
  o.turntable = &table;
  Engine engine(o, rig.imu);
  const auto run = engine.start_plan(plan(json::array({
      {{"id", "r"}, {"type", "turntable"}, {"mode", "rate"}, {"rate_dps", 5}},
      {{"id", "a"},
       {"type", "acquire"},
       {"label", "rate"},
       {"kind", "rate"},
       {"samples", 400},
       {"measure", {"rate_dps"}},
       {"conditions", {{"rate_cmd_dps", 5}}}},
      {{"id", "x"}, {"type", "turntable"}, {"mode", "stop"}},
  })));
  ASSERT_EQ(engine.wait(run), RunStatus::completed) << storage::RunStore(db_).get_run(run)->reason;
  const auto segs = storage::RunStore(db_).segments(run);
  ASSERT_EQ(segs.size(), 1u);
  EXPECT_FALSE(segs[0].conditions.contains("table_angle_deg")) << segs[0].conditions.dump();
  EXPECT_DOUBLE_EQ(segs[0].conditions["rate_dps"].get<double>(), 5.0);
  EXPECT_EQ(segs[0].last_sample - segs[0].first_sample + 1, 400);
  EXPECT_TRUE(has_event(run, "segment rate: the table refused the tagged position reading"));
}

TEST_F(EngineRigTest, ChamberStepsWaitOnTheRigClock) {
  Rig rig(200);
  Engine engine(options(rig), rig.imu);
  const auto run = engine.start_plan(plan(json::array({
      {{"id", "sp"}, {"type", "chamber"}, {"action", "set_point"}, {"set_point_c", 30}},
      {{"id", "w"},
       {"type", "chamber"},
       {"action", "wait_temp"},
       {"source", "air"},
       {"target_c", 30},
       {"band_c", 0.3},
       {"stable_s", 60}},
      {{"id", "r"}, {"type", "chamber"}, {"action", "ramp"}, {"target_c", 31}, {"rate_c_per_min", 0.25}},
      {{"id", "wi"}, {"type", "chamber"}, {"action", "wait_temp"}, {"target_c", 30}, {"band_c", 3.5}},
      {{"id", "t"}, {"type", "chamber"}, {"action", "terminate"}},
  })));
  ASSERT_EQ(engine.wait(run), RunStatus::completed) << storage::RunStore(db_).get_run(run)->reason;
  EXPECT_EQ(rig.chamber->profile_state(), rig::ChamberProfileState::idle);
  // The air reached 30 °C only after ~τ·ln(8/0.3) ≈ 1000 s of rig time: the wait used the rig clock.
  double waited = 0;
  for (const auto& e : events(run))
    if (e.message == "temperature reached" && e.data["step"] == "w")
      waited = e.data["waited_s"].get<double>();
  EXPECT_GT(waited, 600.0);
  EXPECT_LT(waited, 3000.0);
}

TEST_F(EngineRigTest, SafeStateAfterAbortStopsTheTableAndSetsTheChamberToAmbient) {
  Rig rig(20);
  Engine engine(options(rig), rig.imu);
  const auto run = engine.start_plan(plan(json::array({
      {{"id", "c"}, {"type", "chamber"}, {"action", "ramp"}, {"target_c", 45}, {"rate_c_per_min", 1.0}},
      {{"id", "r"}, {"type", "turntable"}, {"mode", "rate"}, {"rate_dps", 20}},
      {{"id", "a"}, {"type", "acquire"}, {"label", "long"}, {"kind", "rate"}, {"samples", 10000000}},
  })));
  ASSERT_TRUE(wait_event(run, "step a started"));
  EXPECT_EQ(rig.chamber->profile_state(), rig::ChamberProfileState::running);
  EXPECT_NEAR(rig.table->truth().rate_dps[0], 20.0, 0.1);
  engine.control(run, Control::abort);
  EXPECT_EQ(engine.wait(run), RunStatus::aborted);
  EXPECT_TRUE(has_event(run, "safe state"));
  EXPECT_EQ(rig.turntable->mode(1), rig::TableMode::position);
  EXPECT_EQ(rig.chamber->profile_state(), rig::ChamberProfileState::idle);
  EXPECT_DOUBLE_EQ(rig.chamber->set_point_c(), 22.0);
  // The table brakes in position mode: at rest within a few seconds of rig time.
  auto rate_now = [&] { return rig.table->advance_to(rig.imu.sim_time_s()).rate_dps[0]; };
  for (int i = 0; i < 200 && std::abs(rate_now()) > 1e-6; ++i) std::this_thread::sleep_for(10ms);
  EXPECT_NEAR(rate_now(), 0.0, 1e-6);
}

TEST_F(EngineRigTest, DeviceErrorFailsTheStepThenSafeState) {
  Rig rig(20);
  rig.table->trip_interlock(1);
  Engine engine(options(rig), rig.imu);
  const auto run = engine.start_plan(plan(json::array({
      {{"id", "c"}, {"type", "chamber"}, {"action", "set_point"}, {"set_point_c", 35}},
      {{"id", "p"}, {"type", "turntable"}, {"mode", "position"}, {"position_deg", 10}},
      {{"id", "k"}, {"group", "cleanup"}, {"type", "wait"}, {"duration_s", 0.5}},
  })));
  EXPECT_EQ(engine.wait(run), RunStatus::failed);
  const auto rec = storage::RunStore(db_).get_run(run);
  EXPECT_NE(rec->reason.find("step p failed"), std::string::npos) << rec->reason;
  EXPECT_NE(rec->reason.find("interlock"), std::string::npos) << rec->reason;
  bool device_event = false;
  for (const auto& e : events(run)) device_event |= e.source == "turntable" && e.level == "error";
  EXPECT_TRUE(device_event);
  EXPECT_TRUE(has_event(run, "step k completed"));  // cleanup ran
  EXPECT_DOUBLE_EQ(rig.chamber->set_point_c(), 22.0);
}

// The chamber's link is down when a run ends: its safe state fails (an error event) and is
// retried — not while another run is active — until the chamber answers; the success is an
// event of the run whose safe state it completes.
TEST_F(EngineRigTest, AChamberSafeStateThatFailedIsRetriedOnceTheChamberAnswers) {
  Rig rig(20);
  Engine engine(no_device_checks(options(rig)), rig.imu);
  const auto run1 = engine.start_plan(plan(json::array({
      {{"id", "c"}, {"type", "chamber"}, {"action", "set_point"}, {"set_point_c", 35}},
      {{"id", "a"}, {"type", "acquire"}, {"label", "x"}, {"samples", 10000000}},
  })));
  ASSERT_TRUE(wait_event(run1, "step a started"));
  EXPECT_FALSE(engine.retry_chamber_safe_state()) << "nothing pending";
  rig.chamber_emu->set_comm_fault(sim::ChamberCommFault::disconnect);
  engine.control(run1, Control::stop);
  EXPECT_EQ(engine.wait(run1), RunStatus::stopped) << storage::RunStore(db_).get_run(run1)->reason;
  EXPECT_TRUE(has_event(run1, "safe state: chamber failed"));
  EXPECT_EQ(engine.chamber_safe_state_pending(), run1);
  EXPECT_FALSE(engine.retry_chamber_safe_state()) << "the chamber still does not answer";
  EXPECT_EQ(engine.chamber_safe_state_pending(), run1);
  rig.chamber_emu->set_comm_fault(sim::ChamberCommFault::none);
  // Another run (no chamber step) is active: no retry under it.
  const auto run2 = engine.start_plan(plan(json::array({
      {{"id", "a"}, {"type", "acquire"}, {"label", "y"}, {"samples", 10000000}},
  })));
  ASSERT_TRUE(wait_event(run2, "step a started"));
  EXPECT_FALSE(engine.retry_chamber_safe_state());
  engine.control(run2, Control::stop);
  EXPECT_EQ(engine.wait(run2), RunStatus::stopped);
  EXPECT_EQ(engine.chamber_safe_state_pending(), run1) << "run 2 never commanded the chamber";
  // The chamber answers (the driver reconnects on the next requests; a deadline, not a count of
  // tries: under a sanitizer on a loaded machine each try can take its full request timeout).
  bool done = false;
  for (const auto until = std::chrono::steady_clock::now() + 30s;
       !done && std::chrono::steady_clock::now() < until;) {
    done = engine.retry_chamber_safe_state();
    if (!done) std::this_thread::sleep_for(50ms);
  }
  ASSERT_TRUE(done);
  EXPECT_FALSE(engine.chamber_safe_state_pending());
  EXPECT_TRUE(has_event(run1, "safe state (retried): chamber profile terminated, set point 22"));
  EXPECT_FALSE(has_event(run2, "safe state (retried)"));
  EXPECT_DOUBLE_EQ(rig.chamber->set_point_c(), 22.0);
  EXPECT_FALSE(engine.retry_chamber_safe_state()) << "done once";
}

// A run that commands the chamber takes it over: an earlier run's failed chamber safe state is
// not retried over it (nor after it: that run's own safe state covers the chamber).
TEST_F(EngineRigTest, ARunThatCommandsTheChamberTakesOverAPendingSafeState) {
  Rig rig(20);
  Engine engine(no_device_checks(options(rig)), rig.imu);
  const auto run1 = engine.start_plan(plan(json::array({
      {{"id", "c"}, {"type", "chamber"}, {"action", "set_point"}, {"set_point_c", 35}},
      {{"id", "a"}, {"type", "acquire"}, {"label", "x"}, {"samples", 10000000}},
  })));
  ASSERT_TRUE(wait_event(run1, "step a started"));
  rig.chamber_emu->set_comm_fault(sim::ChamberCommFault::disconnect);
  engine.control(run1, Control::stop);
  EXPECT_EQ(engine.wait(run1), RunStatus::stopped) << storage::RunStore(db_).get_run(run1)->reason;
  ASSERT_EQ(engine.chamber_safe_state_pending(), run1);
  rig.chamber_emu->set_comm_fault(sim::ChamberCommFault::none);
  const auto run2 = engine.start_plan(plan(json::array({
      {{"id", "c"}, {"type", "chamber"}, {"action", "set_point"}, {"set_point_c", 30}},
      {{"id", "a"}, {"type", "acquire"}, {"label", "y"}, {"samples", 10000000}},
  })));
  ASSERT_TRUE(wait_event(run2, "step a started"));
  EXPECT_FALSE(engine.chamber_safe_state_pending()) << "run 2 commanded the chamber";
  EXPECT_DOUBLE_EQ(rig.chamber->set_point_c(), 30.0);
  engine.control(run2, Control::stop);
  EXPECT_EQ(engine.wait(run2), RunStatus::stopped);
  EXPECT_FALSE(engine.retry_chamber_safe_state());
  EXPECT_FALSE(has_event(run1, "safe state (retried)"));
  EXPECT_DOUBLE_EQ(rig.chamber->set_point_c(), 22.0) << "run 2's own safe state";
}

// A run the daemon found interrupted left the table turning and the chamber hot: the safe state
// after the interruption stops the plan's axes and sets the chamber to ambient, recorded in the
// run, which stays interrupted (resumable).
TEST_F(EngineRigTest, SafeStateAfterAnInterruptionStopsTheTableAndTheChamber) {
  Rig rig(20);
  const Plan p = plan(json::array({
      {{"id", "c"}, {"type", "chamber"}, {"action", "set_point"}, {"set_point_c", 40}},
      {{"id", "r"}, {"type", "turntable"}, {"mode", "rate"}, {"rate_dps", 10}},
      {{"id", "a"}, {"type", "acquire"}, {"label", "x"}, {"samples", 1000}},
  }));
  std::int64_t run = 0;
  {
    storage::RunStore store(db_);
    run = store.create_run(p.procedure, json::object(), p.to_json(), json::object(), nullptr, "test");
    store.set_status(run, RunStatus::running);
    ASSERT_EQ(store.mark_interrupted("the daemon stopped while the run was active"),
              std::vector<std::int64_t>{run});
  }
  // The rig as the killed run left it.
  rig.turntable->set_mode(1, rig::TableMode::rate);
  rig.turntable->set_rate(1, 10.0);
  rig.chamber->set_set_point_c(40.0);
  Engine engine(options(rig), rig.imu);
  EXPECT_THROW(engine.safe_state_after_interruption(run + 1), StateError);
  engine.safe_state_after_interruption(run);
  EXPECT_EQ(rig.turntable->mode(1), rig::TableMode::position);
  EXPECT_DOUBLE_EQ(rig.chamber->set_point_c(), 22.0);
  EXPECT_TRUE(has_event(run, "safe state after the interruption"));
  EXPECT_TRUE(has_event(run, "safe state"));
  EXPECT_EQ(storage::RunStore(db_).get_run(run)->status, RunStatus::interrupted);
  EXPECT_FALSE(engine.chamber_safe_state_pending());
}

TEST_F(EngineRigTest, TableFaultSuspenderAbortsByDefault) {
  Rig rig(20);
  Engine engine(options(rig), rig.imu);
  const auto run = engine.start_plan(plan(json::array({
      {{"id", "p"}, {"type", "turntable"}, {"mode", "position"}, {"position_deg", 0}},
      {{"id", "a"}, {"type", "acquire"}, {"label", "x"}, {"samples", 10000000}},
  })));
  ASSERT_TRUE(wait_event(run, "step a started"));
  rig.table->fault_axis(1, 9);
  EXPECT_EQ(engine.wait(run), RunStatus::aborted);
  const auto rec = storage::RunStore(db_).get_run(run);
  // The probe reads the axis status, then its interlock: a fault injected between the two reads is
  // seen as the interlock's (the same suspender and policy).
  EXPECT_TRUE(rec->reason.find("table fault on axis 1") != std::string::npos ||
              rec->reason.find("table interlock fault on axis 1") != std::string::npos)
      << rec->reason;
}

// A fault in the middle of a move is the table-fault suspender's (abort by default), as during
// an acquisition — it used to fail the step (`failed`) whatever the policy; the safe state runs.
TEST_F(EngineRigTest, TableFaultMidMoveIsTheTableSuspendersToo) {
  Rig rig(20);
  Engine engine(options(rig), rig.imu);
  rig.table->arm_fault(1, 5, 2.0);  // 2 s of sim time into the next move (9 s long)
  const auto run = engine.start_plan(plan(json::array({
      {{"id", "c"}, {"type", "chamber"}, {"action", "set_point"}, {"set_point_c", 35}},
      {{"id", "p"}, {"type", "turntable"}, {"mode", "position"}, {"position_deg", 90}, {"rate_dps", 10}},
      {{"id", "a"}, {"type", "acquire"}, {"label", "x"}, {"samples", 2000}},
  })));
  EXPECT_EQ(engine.wait(run), RunStatus::aborted);
  const auto rec = storage::RunStore(db_).get_run(run);
  EXPECT_NE(rec->reason.find("aborted by suspender: table fault on axis 1 (code 5) while moving"),
            std::string::npos)
      << rec->reason;
  EXPECT_TRUE(has_event(run, "step p suspended"));
  EXPECT_TRUE(has_event(run, "safe state"));
  EXPECT_DOUBLE_EQ(rig.chamber->set_point_c(), 22.0);
}

TEST_F(EngineRigTest, PausingSuspenderRedoesTheStepAfterSettling) {
  Rig rig(20);
  EngineOptions o = options(rig);
  o.suspenders.table_fault = SuspendPolicy::pause;
  Engine engine(o, rig.imu);
  const auto run = engine.start_plan(plan(json::array({
      {{"id", "p"}, {"type", "turntable"}, {"mode", "position"}, {"position_deg", 0}},
      {{"id", "a"}, {"type", "acquire"}, {"label", "x"}, {"samples", 2000}},
  })));
  ASSERT_TRUE(wait_event(run, "step a started"));
  rig.table->trip_interlock(1);
  ASSERT_TRUE(wait_event(run, "suspended: table interlock open on axis 1"));
  for (int i = 0; i < 100 && storage::RunStore(db_).get_run(run)->status != RunStatus::paused; ++i)
    std::this_thread::sleep_for(10ms);
  EXPECT_EQ(storage::RunStore(db_).get_run(run)->status, RunStatus::paused);
  EXPECT_EQ(engine.progress()["state"], "suspended");
  std::this_thread::sleep_for(100ms);
  EXPECT_FALSE(has_event(run, "suspension cleared"));
  rig.turntable->close_interlock(1);  // the operator closes the door
  EXPECT_EQ(engine.wait(run), RunStatus::completed);
  EXPECT_TRUE(has_event(run, "suspension cleared: redoing step a"));
  const auto segs = storage::RunStore(db_).segments(run);
  ASSERT_EQ(segs.size(), 2u);
  EXPECT_LT(segs[0].last_sample, segs[0].first_sample);  // the interrupted one is discarded
  EXPECT_EQ(segs[1].last_sample - segs[1].first_sample + 1, 2000);
}

TEST_F(EngineRigTest, ChamberOutOfBandPausesAndResumes) {
  Rig rig(100);
  Engine engine(options(rig), rig.imu);
  const auto run = engine.start_plan(plan(json::array({
      {{"id", "sp"}, {"type", "chamber"}, {"action", "set_point"}, {"set_point_c", 25}},
      {{"id", "w"},
       {"type", "chamber"},
       {"action", "wait_temp"},
       {"source", "air"},
       {"target_c", 25},
       {"band_c", 0.5}},
      {{"id", "a"}, {"type", "acquire"}, {"label", "x"}, {"samples", 20000}},
  })));
  ASSERT_TRUE(wait_event(run, "step a started"));
  auto op = rig.operator_chamber();
  op.set_set_point_c(60);  // someone at the controller
  ASSERT_TRUE(wait_event(run, "suspended: chamber out of band"));
  op.set_set_point_c(25);
  EXPECT_EQ(engine.wait(run), RunStatus::completed);
  EXPECT_TRUE(has_event(run, "suspension cleared: redoing step a"));
}

TEST_F(EngineRigTest, LostStreamAndLinkErrorsPauseByPolicy) {
  Rig rig(20);
  EngineOptions o = options(rig);
  o.suspenders.stream_lost = SuspendPolicy::pause;
  o.stream_timeout = 200ms;
  Engine engine(o, rig.imu);
  const auto run = engine.start_plan(plan(json::array({
      {{"id", "a"}, {"type", "acquire"}, {"label", "x"}, {"samples", 3000}},
      {{"id", "b"}, {"type", "acquire"}, {"label", "y"}, {"samples", 3000}},
  })));
  ASSERT_TRUE(wait_event(run, "step a started"));
  rig.imu.stall(true);
  ASSERT_TRUE(wait_event(run, "suspended: IMU stream lost"));
  rig.imu.stall(false);
  ASSERT_TRUE(wait_event(run, "step b started"));
  rig.imu.add_crc_errors(5000);
  ASSERT_TRUE(wait_event(run, "suspended: link error rate"));
  EXPECT_EQ(engine.wait(run), RunStatus::completed);
  EXPECT_TRUE(has_event(run, "suspension cleared: redoing step a"));
  EXPECT_TRUE(has_event(run, "suspension cleared: redoing step b"));
}

// A frame lost on the line is one lost frame (not its CRC error + sync loss + counter gap, three
// errors), judged over link_window_s: a steady 0.5 % loss (a 1e-5 bit error rate loses 0.35 %)
// stays under the 1 % threshold; 2 % pauses, and the run goes on once the line is clean again.
TEST_F(EngineRigTest, LinkSuspenderCountsEachLostFrameOnceOverItsWindow) {
  Rig rig(20);
  Engine engine(options(rig), rig.imu);
  rig.imu.lose_one_frame_in(200);
  const auto run = engine.start_plan(plan(json::array({
      {{"id", "a"}, {"type", "acquire"}, {"label", "x"}, {"samples", 40000}},
  })));
  EXPECT_EQ(engine.wait(run), RunStatus::completed);
  EXPECT_FALSE(has_event(run, "suspended")) << "0.5 % frame loss is under the 1 % threshold";

  rig.imu.lose_one_frame_in(50);
  const auto run2 = engine.start_plan(plan(json::array({
      {{"id", "b"}, {"type", "acquire"}, {"label", "y"}, {"samples", 40000}},
  })));
  ASSERT_TRUE(wait_event(run2, "suspended: link error rate ", 30s)) << [&] {
    std::string all;
    for (const auto& e : events(run2)) all += e.message + "\n";
    return all;
  }();
  // The window holds a whole number of lost frames: 2 % of it is 0.0195..0.0205, not exactly 0.02.
  for (const auto& e : events(run2)) {
    const auto at = e.message.find("link error rate ");
    if (at == std::string::npos) continue;
    const double rate = std::stod(e.message.substr(at + 16));
    EXPECT_NEAR(rate, 0.02, 0.003) << e.message;
    break;
  }
  rig.imu.lose_one_frame_in(0);
  EXPECT_EQ(engine.wait(run2), RunStatus::completed);
  EXPECT_TRUE(has_event(run2, "suspension cleared: redoing step b"));
}

TEST_F(EngineRigTest, PromptCarriesItsActionAndMissingDevicesAreRefused) {
  Rig rig(20);
  Engine engine(options(rig), rig.imu);
  const auto run = engine.start_plan(plan(json::array({
      {{"id", "m"},
       {"type", "prompt"},
       {"text", "Mount X up"},
       {"action", {{"op", "mount"}, {"setup", "X"}}}},
  })));
  for (int i = 0; i < 200 && engine.open_prompt().is_null(); ++i) std::this_thread::sleep_for(5ms);
  const json p = engine.open_prompt();
  ASSERT_FALSE(p.is_null());
  EXPECT_EQ(p["action"], (json{{"op", "mount"}, {"setup", "X"}}));
  engine.answer_prompt(run, "done");
  EXPECT_EQ(engine.wait(run), RunStatus::completed);

  EngineOptions bare;
  bare.db_path = db_;
  Engine no_rig(bare, rig.imu);
  try {
    no_rig.start_plan(plan(json::array({{{"id", "w"}, {"type", "wait"}, {"duration_s", 1}},
                                        {{"id", "c"}, {"type", "chamber"}, {"action", "terminate"}}})));
    FAIL() << "a chamber step on a rig without a chamber must be refused";
  } catch (const PlanError& e) {
    EXPECT_EQ(e.field(), "steps[1]");
    EXPECT_NE(std::string(e.what()).find("chamber"), std::string::npos);
  }
  EXPECT_THROW(no_rig.start("multiposition", json::object()), PlanError);  // needs the turntable
}

}  // namespace
}  // namespace fogrig::procedures
