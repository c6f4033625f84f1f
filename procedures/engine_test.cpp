// The engine's state machine against a clock-only IMU: a recorder whose sample counter
// advances in a thread (the samples themselves are not needed to test run states).
#include "procedures/engine.hpp"

#include <gtest/gtest.h>

#include <atomic>
#include <condition_variable>
#include <filesystem>
#include <mutex>
#include <thread>

namespace fogrig::procedures {
namespace {

using nlohmann::json;
using storage::RunStatus;

class TickingImu : public ImuRecorder {
 public:
  explicit TickingImu(double samples_per_ms) : per_ms_(samples_per_ms) {
    thread_ = std::thread([this] {
      while (!quit_) {
        std::this_thread::sleep_for(std::chrono::milliseconds(1));
        std::lock_guard lk(mu_);
        if (recording_ && !stalled_) index_ += static_cast<std::int64_t>(per_ms_);
        cv_.notify_all();
      }
    });
  }
  ~TickingImu() override {
    quit_ = true;
    thread_.join();
  }
  void start_recording(std::int64_t run, std::int64_t first_index) override {
    std::lock_guard lk(mu_);
    recording_ = true;
    run_ = run;
    index_ = first_index - 1;
  }
  void stop_recording() override {
    std::lock_guard lk(mu_);
    recording_ = false;
  }
  std::int64_t last_index() const override {
    std::lock_guard lk(mu_);
    return index_;
  }
  bool wait_for_index(std::int64_t index, std::chrono::milliseconds timeout) override {
    std::unique_lock lk(mu_);
    return cv_.wait_for(lk, timeout, [&] { return index_ >= index; });
  }
  double rate_hz() const override { return 200.0; }
  void stall(bool s) {
    std::lock_guard lk(mu_);
    stalled_ = s;
  }

 private:
  double per_ms_;
  mutable std::mutex mu_;
  std::condition_variable cv_;
  std::int64_t index_ = -1;
  bool recording_ = false;
  bool stalled_ = false;
  std::int64_t run_ = 0;
  std::atomic<bool> quit_{false};
  std::thread thread_;
};

class EngineTest : public ::testing::Test {
 protected:
  void SetUp() override {
    dir_ = std::filesystem::temp_directory_path() /
           ("fogrig_engine_" + std::to_string(::getpid()) + "_" +
            ::testing::UnitTest::GetInstance()->current_test_info()->name());
    std::filesystem::remove_all(dir_);
    std::filesystem::create_directories(dir_);
    db_ = (dir_ / "runs.db").string();
  }
  void TearDown() override { std::filesystem::remove_all(dir_); }

  EngineOptions options() {
    EngineOptions o;
    o.db_path = db_;
    o.stream_timeout = std::chrono::milliseconds(300);
    return o;
  }

  static Plan plan(const json& steps) { return Plan::from_json({{"procedure", "custom"}, {"steps", steps}}); }

  std::vector<std::string> event_messages(std::int64_t run) {
    storage::RunStore store(db_);
    std::vector<std::string> m;
    for (const auto& e : store.events(run)) m.push_back(e.message);
    return m;
  }

  std::filesystem::path dir_;
  std::string db_;
};

TEST_F(EngineTest, CompletesAPlanAndRecordsSegments) {
  TickingImu imu(20);  // 20 samples per ms: 4000 rig-seconds in 40 s ... here 2 s of rig in 20 ms
  Engine engine(options(), imu);
  const auto run = engine.start_plan(plan(json::array({
      {{"id", "a"}, {"type", "acquire"}, {"label", "first"}, {"samples", 400}},
      {{"id", "w"}, {"type", "wait"}, {"duration_s", 1.0}},
      {{"id", "b"},
       {"type", "acquire"},
       {"label", "second"},
       {"samples", 200},
       {"conditions", {{"azimuth_deg", 90}}}},
  })));
  EXPECT_EQ(engine.wait(run), RunStatus::completed);
  storage::RunStore store(db_);
  const auto rec = store.get_run(run);
  ASSERT_TRUE(rec);
  EXPECT_EQ(rec->status, RunStatus::completed);
  EXPECT_FALSE(rec->started_at.empty());
  EXPECT_FALSE(rec->ended_at.empty());
  const auto segs = store.segments(run);
  ASSERT_EQ(segs.size(), 2u);
  EXPECT_EQ(segs[0].label, "first");
  EXPECT_EQ(segs[0].last_sample - segs[0].first_sample + 1, 400);
  EXPECT_EQ(segs[1].last_sample - segs[1].first_sample + 1, 200);
  // The wait step lies between them on the rig clock: at least 200 samples.
  EXPECT_GE(segs[1].first_sample - segs[0].last_sample - 1, 200);
  EXPECT_EQ(segs[1].conditions["azimuth_deg"], 90);
  EXPECT_EQ(rec->plan["steps"].size(), 3u);
}

TEST_F(EngineTest, PauseWaitsForCheckpointAndResumeContinues) {
  TickingImu imu(2);
  Engine engine(options(), imu);
  const auto run = engine.start_plan(plan(json::array({
      {{"id", "a"}, {"type", "acquire"}, {"label", "x"}, {"samples", 200}},
      {{"id", "b"}, {"type", "acquire"}, {"label", "y"}, {"samples", 200}},
  })));
  engine.control(run, Control::pause);
  EXPECT_THROW(engine.control(run, Control::pause), StateError);
  // Step a finishes, then the run pauses at the checkpoint before b.
  for (int i = 0; i < 200 && engine.progress().value("state", "") != "paused"; ++i)
    std::this_thread::sleep_for(std::chrono::milliseconds(10));
  EXPECT_EQ(engine.progress()["state"], "paused");
  {
    storage::RunStore store(db_);
    EXPECT_EQ(store.get_run(run)->status, RunStatus::paused);
  }
  engine.control(run, Control::resume);
  EXPECT_EQ(engine.wait(run), RunStatus::completed);
  const auto m = event_messages(run);
  EXPECT_NE(std::find(m.begin(), m.end(), "run paused"), m.end());
  EXPECT_NE(std::find(m.begin(), m.end(), "run resumed"), m.end());
}

TEST_F(EngineTest, StopRunsCleanupHaltSkipsIt) {
  const json steps = json::array({
      {{"id", "a"}, {"type", "acquire"}, {"label", "long"}, {"samples", 10000000}},
      {{"id", "c"}, {"group", "cleanup"}, {"type", "wait"}, {"duration_s", 0.1}},
  });
  TickingImu imu(2);
  Engine engine(options(), imu);
  auto run = engine.start_plan(plan(steps));
  std::this_thread::sleep_for(std::chrono::milliseconds(50));
  engine.control(run, Control::stop);
  EXPECT_EQ(engine.wait(run), RunStatus::stopped);
  auto m = event_messages(run);
  EXPECT_NE(std::find(m.begin(), m.end(), "step c completed"), m.end());
  storage::RunStore store(db_);
  const auto seg = store.segments(run).at(0);
  EXPECT_GE(seg.last_sample, seg.first_sample - 1);  // closed at the stop, not left open
  EXPECT_LT(seg.last_sample, 10000000);

  run = engine.start_plan(plan(steps));
  std::this_thread::sleep_for(std::chrono::milliseconds(50));
  engine.control(run, Control::halt);
  EXPECT_EQ(engine.wait(run), RunStatus::halted);
  m = event_messages(run);
  EXPECT_EQ(std::find(m.begin(), m.end(), "step c started: wait"), m.end());

  run = engine.start_plan(plan(steps));
  std::this_thread::sleep_for(std::chrono::milliseconds(50));
  engine.control(run, Control::abort);
  EXPECT_EQ(engine.wait(run), RunStatus::aborted);
  EXPECT_EQ(store.get_run(run)->reason, "aborted by operator");
}

TEST_F(EngineTest, PromptIsAnsweredOrTimesOut) {
  TickingImu imu(2);
  Engine engine(options(), imu);
  auto run = engine.start_plan(plan(json::array({
      {{"id", "p"}, {"type", "prompt"}, {"text", "Fit the magnetic shield"}, {"choices", {"done", "skip"}}},
      {{"id", "a"}, {"type", "acquire"}, {"label", "x"}, {"samples", 10}},
  })));
  for (int i = 0; i < 200 && engine.open_prompt().is_null(); ++i)
    std::this_thread::sleep_for(std::chrono::milliseconds(5));
  ASSERT_FALSE(engine.open_prompt().is_null());
  EXPECT_EQ(engine.open_prompt()["text"], "Fit the magnetic shield");
  EXPECT_THROW(engine.answer_prompt(run, "maybe"), PlanError);
  engine.answer_prompt(run, "done");
  EXPECT_EQ(engine.wait(run), RunStatus::completed);
  EXPECT_THROW(engine.answer_prompt(run, "done"), StateError);

  run = engine.start_plan(plan(json::array({
      {{"id", "p"}, {"type", "prompt"}, {"text", "Remount"}, {"timeout_s", 0.1}},
  })));
  EXPECT_EQ(engine.wait(run), RunStatus::failed);
  storage::RunStore store(db_);
  EXPECT_NE(store.get_run(run)->reason.find("timed out"), std::string::npos);
}

TEST_F(EngineTest, LostStreamFailsTheStepSafely) {
  TickingImu imu(2);
  Engine engine(options(), imu);
  const auto run = engine.start_plan(plan(json::array({
      {{"id", "a"}, {"type", "acquire"}, {"label", "x"}, {"samples", 100000}},
  })));
  std::this_thread::sleep_for(std::chrono::milliseconds(30));
  imu.stall(true);
  // The stream-lost suspender's default policy is abort.
  EXPECT_EQ(engine.wait(run), RunStatus::aborted);
  storage::RunStore store(db_);
  EXPECT_NE(store.get_run(run)->reason.find("IMU stream lost"), std::string::npos);
}

TEST_F(EngineTest, OneRunAtATimeAndControlNeedsTheActiveRun) {
  TickingImu imu(1);
  Engine engine(options(), imu);
  const auto run = engine.start_plan(
      plan(json::array({{{"id", "a"}, {"type", "acquire"}, {"label", "x"}, {"samples", 100000}}})));
  EXPECT_THROW(engine.start_plan(plan(json::array({{{"id", "a"}, {"type", "wait"}, {"duration_s", 1}}}))),
               StateError);
  EXPECT_THROW(engine.control(run + 1, Control::stop), StateError);
  EXPECT_THROW(engine.control(run, Control::resume), StateError);
  engine.control(run, Control::stop);
  EXPECT_EQ(engine.wait(run), RunStatus::stopped);
}

TEST(PlanValidation, ErrorsNameTheField) {
  auto field_of = [](const json& j) {
    try {
      Plan::from_json(j);
    } catch (const PlanError& e) {
      return e.field();
    }
    return std::string("<no error>");
  };
  EXPECT_EQ(field_of({{"steps", json::array()}}), "steps");
  EXPECT_EQ(field_of({{"steps", {{{"id", "a"}, {"type", "fly"}}}}}), "steps[0].type");
  EXPECT_EQ(field_of({{"steps", {{{"id", "a"}, {"type", "acquire"}, {"label", "x"}}}}}), "steps[0].samples");
  EXPECT_EQ(field_of({{"steps", {{{"id", "a"}, {"type", "acquire"}, {"label", "x"}, {"samples", -3}}}}}),
            "steps[0].samples");
  EXPECT_EQ(field_of({{"steps", {{{"id", "a"}, {"type", "wait"}, {"duration_s", 1}, {"colour", 1}}}}}),
            "steps[0].colour");
  EXPECT_EQ(field_of({{"steps",
                       {{{"id", "a"}, {"type", "wait"}, {"duration_s", 1}},
                        {{"id", "a"}, {"type", "wait"}, {"duration_s", 1}}}}}),
            "steps[1].id");
  EXPECT_EQ(field_of({{"steps",
                       {{{"id", "a"}, {"group", "cleanup"}, {"type", "wait"}, {"duration_s", 1}},
                        {{"id", "b"}, {"type", "wait"}, {"duration_s", 1}}}}}),
            "steps[1].group");
  EXPECT_EQ(field_of({{"steps", {{{"id", "a"}, {"type", "wait"}, {"duration_s", 1}}}}, {"bogus", 1}}),
            "bogus");
  auto profile = [](const json& phases) {
    return json{{"steps", {{{"id", "p"}, {"type", "chamber"}, {"action", "profile"}, {"phases", phases}}}}};
  };
  EXPECT_EQ(field_of(profile(json::array())), "steps[0].phases");
  EXPECT_EQ(field_of(profile({{{"duration_s", 10}}})), "steps[0].phases[0].set_point_c");
  EXPECT_EQ(field_of(profile(
                {{{"set_point_c", 30}, {"duration_s", 10}}, {{"set_point_c", 30}, {"duration_s", -1}}})),
            "steps[0].phases[1].duration_s");
  EXPECT_EQ(field_of(profile({{{"set_point_c", 30}, {"duration_s", 0}, {"ramp_to_c", 40}}})),
            "steps[0].phases[0].rate_c_per_min");
  EXPECT_EQ(
      field_of(profile({{{"set_point_c", 30}, {"duration_s", 0}, {"ramp_to_c", 40}, {"rate_c_per_min", 0}}})),
      "steps[0].phases[0].rate_c_per_min");
  EXPECT_EQ(field_of(profile({{{"set_point_c", 30}, {"duration_s", 0}, {"heat", 1}}})),
            "steps[0].phases[0].heat");
  // A valid profile round-trips through the plan JSON, and its duration is the phases' sum.
  const Plan ok = Plan::from_json(
      profile({{{"set_point_c", 50}, {"duration_s", 300}},
               {{"set_point_c", 20}, {"duration_s", 120.5}, {"ramp_to_c", 5}, {"rate_c_per_min", 0.25}}}));
  EXPECT_DOUBLE_EQ(ok.duration_s(), 420.5);
  EXPECT_EQ(Plan::from_json(ok.to_json()).to_json(), ok.to_json());
}

TEST(Catalog, NoiseExpandsWithDefaultsAndRejectsBadParams) {
  const auto& cat = Catalog::builtin();
  const Plan p = cat.expand("noise", json::object(), RigInfo{});
  ASSERT_EQ(p.steps.size(), 1u);
  EXPECT_EQ(p.steps[0].as<AcquireStep>().samples, 3600 * 200);
  EXPECT_EQ(p.pipelines, std::vector<std::string>{"noise"});
  EXPECT_DOUBLE_EQ(p.duration_s(), 3600.0);
  const Plan q = cat.expand("noise", cat.params_from_strings("noise", {"duration_s=60"}), RigInfo{});
  EXPECT_EQ(q.steps[0].as<AcquireStep>().samples, 12000);
  auto field_of = [&](const json& params) {
    try {
      cat.expand("noise", params, RigInfo{});
    } catch (const PlanError& e) {
      return e.field();
    }
    return std::string("<no error>");
  };
  EXPECT_EQ(field_of({{"duration_s", -5}}), "params.duration_s");
  EXPECT_EQ(field_of({{"duration_s", "long"}}), "params.duration_s");
  EXPECT_EQ(field_of({{"speed", 1}}), "params.speed");
  EXPECT_THROW(cat.expand("levitate", json::object(), RigInfo{}), PlanError);
  EXPECT_THROW(cat.params_from_strings("noise", {"duration_s=abc"}), PlanError);
  EXPECT_THROW(cat.params_from_strings("noise", {"duration_s"}), PlanError);
}

}  // namespace
}  // namespace fogrig::procedures
