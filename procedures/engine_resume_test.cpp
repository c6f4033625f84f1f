// Crash + resume: a child process runs a plan through the real StreamRecorder and SampleWriter
// (samples fed at 20 per ms), is killed with SIGKILL mid-run, and the parent resumes the run
// from the same SQLite file, as a restarted daemon would.
#include <gtest/gtest.h>
#include <signal.h>
#include <sys/wait.h>
#include <unistd.h>

#include <atomic>
#include <filesystem>
#include <thread>

#include "procedures/engine.hpp"
#include "procedures/stream_recorder.hpp"
#include "procedures/testing/engine_rig.hpp"
#include "storage/sample_store.hpp"

namespace fogrig::procedures {
namespace {

using nlohmann::json;
using storage::RunStatus;
using namespace std::chrono_literals;

// Feeds synthetic samples of a unit (index, a temperature) into a recorder, like daq does.
class Feeder {
 public:
  Feeder(StreamRecorder& rec, int per_ms) : rec_(rec), per_ms_(per_ms) {
    thread_ = std::thread([this] {
      std::int64_t i = 0;
      while (!quit_) {
        std::this_thread::sleep_for(1ms);
        for (int k = 0; k < per_ms_; ++k, ++i) {
          core::RawSample s;
          s.index = i;
          s.counter = static_cast<std::uint16_t>(i);
          s.rate[0] = static_cast<std::int32_t>(i % 1000);
          s.temp = {25 * 256, 25 * 256, 25 * 256, 25 * 256};
          rec_.on_sample(s);
        }
      }
    });
  }
  ~Feeder() {
    quit_ = true;
    thread_.join();
  }

 private:
  StreamRecorder& rec_;
  int per_ms_;
  std::atomic<bool> quit_{false};
  std::thread thread_;
};

Plan three_steps() {
  return Plan::from_json(
      {{"procedure", "custom"},
       {"steps", json::array({
                     {{"id", "a"}, {"type", "acquire"}, {"label", "first"}, {"samples", 400}},
                     {{"id", "b"}, {"type", "acquire"}, {"label", "second"}, {"samples", 30000}},
                     {{"id", "c"}, {"type", "acquire"}, {"label", "third"}, {"samples", 400}},
                 })}});
}

class EngineResume : public ::testing::Test {
 protected:
  void SetUp() override {
    dir_ = std::filesystem::temp_directory_path() / ("fogrig_resume_" + std::to_string(::getpid()));
    std::filesystem::remove_all(dir_);
    std::filesystem::create_directories(dir_);
    db_ = (dir_ / "runs.db").string();
  }
  void TearDown() override { std::filesystem::remove_all(dir_); }
  std::filesystem::path dir_;
  std::string db_;
};

TEST_F(EngineResume, KilledRunIsInterruptedAndResumesFromTheLastCompletedStep) {
  { storage::RunStore init(db_); }  // schema before the fork
  const pid_t child = ::fork();
  ASSERT_GE(child, 0);
  if (child == 0) {
    // The "daemon": records and runs until it is killed.
    storage::SampleWriter writer(db_);
    StreamRecorder rec(writer, storage::StreamLayout{});
    Feeder feed(rec, 20);
    EngineOptions o;
    o.db_path = db_;
    Engine engine(o, rec);
    engine.start_plan(three_steps());
    std::this_thread::sleep_for(60s);
    ::_exit(3);
  }
  // Kill it in step b, once step a is complete.
  std::int64_t run = 0;
  bool in_b = false;
  for (int i = 0; i < 1000 && !in_b; ++i) {
    std::this_thread::sleep_for(10ms);
    try {
      storage::RunStore store(db_);
      const auto runs = store.list_runs({});
      if (runs.empty()) continue;
      run = runs.front().id;
      for (const auto& e : store.events(run)) in_b |= e.message == "step b started: acquire";
    } catch (const storage::StorageError&) {
    }
  }
  ASSERT_TRUE(in_b);
  std::this_thread::sleep_for(600ms);  // past the writer's 250 ms commit interval, inside b (1.5 s)
  ::kill(child, SIGKILL);
  int status = 0;
  ::waitpid(child, &status, 0);
  ASSERT_TRUE(WIFSIGNALED(status));

  // The restarted daemon.
  storage::RunStore store(db_);
  ASSERT_EQ(store.get_run(run)->status, RunStatus::running);
  EXPECT_EQ(store.mark_interrupted("the daemon was killed"), std::vector<std::int64_t>{run});
  std::int64_t stored_before = -1;
  {
    storage::SampleReader reader(db_);
    for (const auto& s : reader.streams(run)) stored_before = s.last_index;
  }
  EXPECT_GE(stored_before, 399);

  storage::SampleWriter writer(db_);
  StreamRecorder rec(writer, storage::StreamLayout{});
  Feeder feed(rec, 20);
  EngineOptions o;
  o.db_path = db_;
  Engine engine(o, rec);
  EXPECT_THROW(engine.resume(run + 100), StateError);
  EXPECT_EQ(engine.resume(run), run);
  EXPECT_EQ(engine.wait(run), RunStatus::completed);
  EXPECT_THROW(engine.resume(run), StateError);  // completed: nothing to resume

  const auto rec_run = store.get_run(run);
  EXPECT_EQ(rec_run->status, RunStatus::completed);
  bool resumed = false, interrupted = false;
  for (const auto& e : store.events(run)) {
    if (e.message == "run resumed after interruption: continuing from step b") {
      resumed = true;
      EXPECT_EQ(e.data["interruption"], "the daemon was killed");
    }
    interrupted |= e.message == "run interrupted: the daemon was killed";
  }
  EXPECT_TRUE(resumed);
  EXPECT_TRUE(interrupted);
  const auto segs = store.segments(run);
  ASSERT_EQ(segs.size(), 4u);  // a, the discarded b, b again, c
  EXPECT_EQ(segs[0].label, "first");
  EXPECT_EQ(segs[0].last_sample - segs[0].first_sample + 1, 400);
  EXPECT_EQ(segs[1].label, "second");
  EXPECT_LT(segs[1].last_sample, segs[1].first_sample);  // closed empty
  EXPECT_EQ(segs[2].label, "second");
  EXPECT_EQ(segs[2].last_sample - segs[2].first_sample + 1, 30000);
  EXPECT_GT(segs[2].first_sample, stored_before);  // the stream continues after the stored samples
  EXPECT_EQ(segs[3].label, "third");
  // Every index of the resumed part is stored, and the database is sound.
  storage::SampleReader reader(db_);
  const auto samples = reader.read(run, 0, segs[2].first_sample, segs[3].last_sample);
  EXPECT_EQ(static_cast<std::int64_t>(samples.size()), segs[3].last_sample - segs[2].first_sample + 1);
  EXPECT_TRUE(store.integrity_ok());
}

// Answers every open prompt of `engine` with its first choice until destroyed.
class Operator {
 public:
  explicit Operator(Engine& e) : e_(e) {
    thread_ = std::thread([this] {
      while (!quit_) {
        const json p = e_.open_prompt();
        if (!p.is_null()) {
          try {
            e_.answer_prompt(p["run"].get<std::int64_t>(), p["choices"][0].get<std::string>());
          } catch (const std::exception&) {
          }
        }
        std::this_thread::sleep_for(2ms);
      }
    });
  }
  ~Operator() {
    quit_ = true;
    thread_.join();
  }

 private:
  Engine& e_;
  std::atomic<bool> quit_{false};
  std::thread thread_;
};

TEST_F(EngineResume, ResumeReplaysTheRigStateOnAFreshRig) {
  const Plan plan = Plan::from_json(
      {{"procedure", "custom"},
       {"steps", json::array({
                     {{"id", "m"},
                      {"type", "prompt"},
                      {"text", "Mount X up"},
                      {"action", {{"op", "mount"}, {"setup", "X"}}}},
                     {{"id", "p"}, {"type", "turntable"}, {"mode", "position"}, {"position_deg", 45}},
                     {{"id", "a"}, {"type", "acquire"}, {"label", "first"}, {"samples", 400}},
                     {{"id", "b"}, {"type", "acquire"}, {"label", "second"}, {"samples", 100000}},
                     {{"id", "c"},
                      {"type", "acquire"},
                      {"label", "third"},
                      {"samples", 200},
                      {"measure", {"azimuth_deg"}}},
                 })}});
  { storage::RunStore init(db_); }
  const pid_t child = ::fork();
  ASSERT_GE(child, 0);
  if (child == 0) {
    test::Rig rig(20);
    EngineOptions o;
    o.db_path = db_;
    o.turntable = rig.turntable.get();
    o.zero_azimuth_deg = 30;
    Engine engine(o, rig.imu);
    Operator op(engine);
    engine.start_plan(plan);
    std::this_thread::sleep_for(60s);
    ::_exit(3);
  }
  std::int64_t run = 0;
  bool in_b = false;
  for (int i = 0; i < 1000 && !in_b; ++i) {
    std::this_thread::sleep_for(10ms);
    try {
      storage::RunStore store(db_);
      const auto runs = store.list_runs({});
      if (runs.empty()) continue;
      run = runs.front().id;
      for (const auto& e : store.events(run)) in_b |= e.message == "step b started: acquire";
    } catch (const storage::StorageError&) {
    }
  }
  ASSERT_TRUE(in_b);
  ::kill(child, SIGKILL);
  int status = 0;
  ::waitpid(child, &status, 0);
  storage::RunStore store(db_);
  ASSERT_EQ(store.mark_interrupted("killed"), std::vector<std::int64_t>{run});

  test::Rig rig(20);  // a fresh rig: the table at 0
  EngineOptions o;
  o.db_path = db_;
  o.turntable = rig.turntable.get();
  o.zero_azimuth_deg = 30;
  Engine engine(o, rig.imu);
  Operator op(engine);
  engine.resume(run);
  // Step b (100000 samples) is long: stop it once it runs again, then check the replays.
  bool replayed = false;  // b started again after the replays
  for (int i = 0; i < 1000 && !replayed; ++i) {
    std::this_thread::sleep_for(10ms);
    int starts_b = 0;
    for (const auto& e : store.events(run)) starts_b += e.message == "step b started: acquire";
    replayed = starts_b == 2;
  }
  ASSERT_TRUE(replayed);
  engine.control(run, Control::stop);
  EXPECT_EQ(engine.wait(run), RunStatus::stopped);
  std::vector<std::string> replays;
  for (const auto& e : store.events(run))
    if (e.message.rfind("replaying step ", 0) == 0) replays.push_back(e.data["step"]);
  EXPECT_EQ(replays, (std::vector<std::string>{"m", "p"}));
  EXPECT_NEAR(rig.turntable->position_deg(1), 45.0, 0.01);  // the replayed position step
}

}  // namespace
}  // namespace fogrig::procedures
