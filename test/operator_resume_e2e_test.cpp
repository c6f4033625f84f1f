// End to end: manual steps answered by `fogrig demo`'s virtual operator (through the sim's
// control endpoint and the daemon's HTTP API), and runs that survive a kill -9 of the process
// that ran them — resumed with `fogrig demo --resume ID` and with POST /api/v1/runs/{id}/resume.
#include <gtest/gtest.h>
#include <signal.h>
#include <unistd.h>

#include <filesystem>
#include <fstream>
#include <map>
#include <thread>

#include "core/sha256.hpp"
#include "storage/run_store.hpp"
#include "storage/sample_store.hpp"
#include "test/child_process.hpp"
#include "web/auth.hpp"
#include "web/client.hpp"

namespace fogrig {
namespace {

using nlohmann::json;
using namespace std::chrono_literals;
using Clock = std::chrono::steady_clock;

class OperatorResumeTest : public ::testing::Test {
 protected:
  void SetUp() override {
    dir_ = std::filesystem::temp_directory_path() /
           ("fogrig_op_resume_" + std::to_string(::getpid()) + "_" +
            ::testing::UnitTest::GetInstance()->current_test_info()->name());
    std::filesystem::remove_all(dir_);
    std::filesystem::create_directories(dir_);
  }
  void TearDown() override { std::filesystem::remove_all(dir_); }
  std::string path(const std::string& name) const { return (dir_ / name).string(); }
  std::string write(const std::string& name, const json& j) const {
    std::ofstream(path(name)) << j.dump(2);
    return path(name);
  }
  static std::pair<int, std::string> fogrig(const std::vector<std::string>& args,
                                            std::chrono::seconds limit = 120s) {
    test::ChildProcess p(FOGRIG_CLI, args);
    std::string out = p.read_all(limit);
    return {p.wait(10s).value_or(-1), out};
  }
  std::filesystem::path dir_;
};

// Events the virtual operator recorded (the engine records the answers it received too).
std::vector<storage::EventRecord> operator_events(const storage::RunStore& store, std::int64_t run) {
  std::vector<storage::EventRecord> v;
  for (auto& e : store.events(run))
    if (e.source == "operator" && e.data.value("virtual_operator", false)) v.push_back(e);
  return v;
}

TEST_F(OperatorResumeTest, PromptWithAnActionRunsUnattendedThroughTheVirtualOperator) {
  const json plan = {{"procedure", "remount-check"},
                     {"steps",
                      {{{"id", "s1"},
                        {"type", "prompt"},
                        {"text", "Remount the IMU with X up"},
                        {"choices", {"done", "give up"}},
                        {"action", {{"op", "mount"}, {"setup", "X"}}}},
                       {{"id", "s2"},
                        {"type", "acquire"},
                        {"samples", 400},
                        {"label", "x_up"},
                        {"conditions", {{"setup", "X"}}}},
                       {{"id", "s3"},
                        {"type", "prompt"},
                        {"text", "Fit the magnetic shield"},
                        {"choices", {"fitted"}},
                        {"action", {{"op", "shield"}, {"fitted", true}}}},
                       {{"id", "s4"},
                        {"type", "acquire"},
                        {"samples", 400},
                        {"label", "shielded"},
                        {"conditions", {{"setup", "X"}, {"shield", true}}}}}},
                     {"pipelines", json::array()}};
  const std::string db = path("op.db");
  auto [code, out] =
      fogrig({"demo", "--plan", write("plan.json", plan), "--exit", "--port", "0", "--db", db, "--quiet"});
  ASSERT_EQ(code, 0) << out;
  EXPECT_NE(out.find("virtual operator: 2 prompts answered, 2 actions performed"), std::string::npos) << out;

  storage::RunStore store(db);
  ASSERT_EQ(store.get_run(1)->status, storage::RunStatus::completed);
  const auto ev = operator_events(store, 1);
  // Per prompt: the action performed (with the control endpoint's reply), then the answer.
  ASSERT_EQ(ev.size(), 4u);
  EXPECT_EQ(ev[0].data["action"]["op"], "mount");
  EXPECT_EQ(ev[0].data["reply"]["setup"], "X") << ev[0].data.dump();
  EXPECT_EQ(ev[1].data["answer"], "done");
  EXPECT_EQ(ev[1].data["step"], "s1");
  EXPECT_EQ(ev[2].data["reply"]["shield"], true) << ev[2].data.dump();
  EXPECT_EQ(ev[3].data["answer"], "fitted");
  for (const auto& e : ev) EXPECT_TRUE(e.data["virtual_operator"].get<bool>());
  // The answers went through the engine: both acquisitions ran after them, whole.
  const auto segs = store.segments(1);
  ASSERT_EQ(segs.size(), 2u);
  EXPECT_EQ(segs[1].label, "shielded");
  EXPECT_EQ(segs[1].last_sample - segs[1].first_sample + 1, 400);
  // The engine's record of the answer it received through the API. Its sample is −1 when the
  // answer came before the stream's first sample (the prompt is the first step).
  std::optional<std::int64_t> answered_at;
  for (const auto& e : store.events(1))
    if (e.source == "operator" && !e.data.contains("virtual_operator") && e.data.value("step", "") == "s1")
      answered_at = e.sample;
  ASSERT_TRUE(answered_at.has_value()) << "the engine recorded the answer";
  EXPECT_GE(segs[0].first_sample, *answered_at) << "the acquisition starts after the prompt was answered";
}

TEST_F(OperatorResumeTest, AnActionTheRigRefusesAbortsTheRunInsteadOfWaiting) {
  const json plan = {{"procedure", "bad-mount"},
                     {"steps",
                      {{{"id", "s1"},
                        {"type", "prompt"},
                        {"text", "Remount on face W"},
                        {"choices", {"done"}},
                        {"action", {{"op", "mount"}, {"setup", "W"}}}},
                       {{"id", "s2"}, {"type", "acquire"}, {"samples", 200}, {"label", "never"}}}},
                     {"pipelines", json::array()}};
  const std::string db = path("bad.db");
  auto [code, out] =
      fogrig({"demo", "--plan", write("plan.json", plan), "--exit", "--port", "0", "--db", db, "--quiet"});
  EXPECT_EQ(code, 1) << out;
  storage::RunStore store(db);
  EXPECT_EQ(store.get_run(1)->status, storage::RunStatus::aborted) << out;
  const auto ev = operator_events(store, 1);
  ASSERT_FALSE(ev.empty());
  EXPECT_EQ(ev[0].level, "error");
  EXPECT_NE(ev[0].message.find("W"), std::string::npos) << ev[0].message;
  EXPECT_TRUE(store.segments(1).empty());
}

// Six acquisitions of 10 s; killed (SIGKILL) during the third, resumed with `fogrig demo --resume`.
TEST_F(OperatorResumeTest, DemoResumesARunAfterKill9FromItsLastCompletedStep) {
  json steps = json::array();
  for (int i = 1; i <= 6; ++i)
    steps.push_back({{"id", "a" + std::to_string(i)},
                     {"type", "acquire"},
                     {"samples", 2000},
                     {"label", "seg" + std::to_string(i)}});
  const std::string plan =
      write("plan.json", {{"procedure", "six"}, {"steps", steps}, {"pipelines", json::array()}});
  const std::string db = path("resume.db");
  {
    test::ChildProcess demo(FOGRIG_CLI,
                            {"demo", "--plan", plan, "--speed", "10", "--port", "0", "--db", db, "--quiet"});
    ASSERT_TRUE(test::eventually(
        [&] {
          if (!std::filesystem::exists(db)) return false;
          try {
            storage::RunStore s(db);
            return s.segments(1).size() >= 3;
          } catch (const std::exception&) {
            return false;
          }
        },
        60s))
        << demo.read_all(1s);
    std::this_thread::sleep_for(300ms);  // into the third segment
    demo.signal(SIGKILL);
    EXPECT_EQ(demo.wait(10s), std::optional<int>(128 + SIGKILL));
  }
  std::int64_t stored_before = 0;
  {
    storage::RunStore store(db);
    EXPECT_TRUE(store.integrity_ok());
    EXPECT_EQ(store.get_run(1)->status, storage::RunStatus::running) << "nobody has looked at it yet";
    storage::SampleReader reader(db);
    stored_before = reader.streams(1).at(0).samples;
    EXPECT_GT(stored_before, 4000);
  }

  auto [code, out] =
      fogrig({"demo", "--resume", "1", "--speed", "max", "--exit", "--port", "0", "--db", db, "--quiet"});
  ASSERT_EQ(code, 0) << out;
  EXPECT_NE(out.find("run 1: six resumed"), std::string::npos) << out;
  EXPECT_NE(out.find("run 1 (six) completed"), std::string::npos) << out;

  storage::RunStore store(db);
  EXPECT_TRUE(store.integrity_ok());
  EXPECT_EQ(store.get_run(1)->status, storage::RunStatus::completed);
  bool interruption_recorded = false;
  for (const auto& e : store.events(1))
    interruption_recorded = interruption_recorded || e.message.find("interrupted") != std::string::npos;
  EXPECT_TRUE(interruption_recorded);
  // Every label has one whole segment; the one the kill cut is left closed (short or empty) beside it.
  std::map<std::string, int> whole;
  for (const auto& s : store.segments(1)) {
    ASSERT_GE(s.last_sample, s.first_sample - 1) << s.label << " is closed";
    if (s.last_sample - s.first_sample + 1 == 2000) ++whole[s.label];
  }
  for (int i = 1; i <= 6; ++i) EXPECT_EQ(whole["seg" + std::to_string(i)], 1) << "seg" << i;
  // The stream continued after the samples stored before the kill; those are still there.
  storage::SampleReader reader(db);
  const auto info = reader.streams(1).at(0);
  EXPECT_GT(info.samples, stored_before);
  const auto all = reader.read(1, 0, 0, info.last_index);
  for (std::size_t i = 1; i < all.size(); ++i) ASSERT_GT(all[i].index, all[i - 1].index);
  for (const auto& s : store.segments(1)) {
    if (s.last_sample - s.first_sample + 1 != 2000) continue;
    EXPECT_EQ(reader.read(1, 0, s.first_sample, s.last_sample).size(), 2000u)
        << s.label << " is stored whole";
  }
  // A completed run cannot be resumed: a clear error before anything starts.
  auto [c2, o2] = fogrig({"demo", "--resume", "1", "--exit", "--port", "0", "--db", db});
  EXPECT_EQ(c2, 2);
  EXPECT_NE(o2.find("--resume 1: the run is completed"), std::string::npos) << o2;
}

// fogrigd on `fogrig sim`: killed during a noise run, started again, and the run resumed over HTTP.
TEST_F(OperatorResumeTest, DaemonResumesAnInterruptedRunOverHttp) {
  const std::string kToken = web::random_token();
  test::ChildProcess sim(FOGRIG_CLI, {"sim", "--free-ports", "--speed", "5"});
  auto line = sim.read_line(30s);
  ASSERT_TRUE(line);
  const json ep = json::parse(*line);
  const std::string config = write(
      "fogrigd.json",
      {{"db", path("d.db")},
       {"imu", {{"device", ep["imu"]["device"]}}},
       {"http", {{"port", 0}}},
       {"auth",
        {{"tokens",
          json::array({{{"name", "test"}, {"role", "operator"}, {"sha256", core::sha256_hex(kToken)}}})}}}});
  std::unique_ptr<test::ChildProcess> daemon;
  std::string url = test::start_daemon(FOGRIGD, config, daemon);
  ASSERT_FALSE(url.empty());
  {
    auto c = web::HttpClient::from_url(url);
    c.set_bearer_token(kToken);
    auto r = c.post("/api/v1/runs", {{"procedure", "noise"}, {"params", {{"duration_s", 40}}}});
    ASSERT_EQ(r.status, 201) << r.body;
    ASSERT_TRUE(test::eventually(
        [&] {
          auto g = c.get("/api/v1/runs/1/streams");  // a quarter stored (stored progress is per step)
          return g.status == 200 && !g.json()["streams"].empty() &&
                 g.json()["streams"][0].value("samples", 0) > 2000;
        },
        60s));
  }
  daemon->signal(SIGKILL);
  EXPECT_EQ(daemon->wait(10s), std::optional<int>(128 + SIGKILL));

  url = test::start_daemon(FOGRIGD, config, daemon);
  ASSERT_FALSE(url.empty());
  auto c = web::HttpClient::from_url(url);
  EXPECT_EQ(c.post("/api/v1/runs/1/resume", json::object()).status, 401) << "control needs the token";
  c.set_bearer_token(kToken);
  EXPECT_EQ(c.get("/api/v1/runs/1").json()["status"], "interrupted");
  EXPECT_EQ(c.post("/api/v1/runs/1/pause", json::object()).status, 409) << "not the active run";
  auto r = c.post("/api/v1/runs/1/resume", json::object());
  ASSERT_EQ(r.status, 202) << r.body;
  EXPECT_EQ(r.json()["resumed"], true);
  EXPECT_EQ(c.post("/api/v1/runs/1/resume", json::object()).status, 409) << "it is running now";
  ASSERT_TRUE(test::eventually([&] { return c.get("/api/v1/runs/1").json()["status"] == "completed"; }, 120s))
      << c.get("/api/v1/runs/1").body;
  // The pipeline runs after the run completed, on the resumed run's data.
  EXPECT_TRUE(test::eventually(
      [&] { return c.get("/api/v1/runs/1/results").body.find("N_g1") != std::string::npos; }, 60s))
      << c.get("/api/v1/runs/1/results").body;
  EXPECT_EQ(c.post("/api/v1/runs/1/resume", json::object()).status, 409) << "a completed run";
  daemon->signal(SIGTERM);
  EXPECT_EQ(daemon->wait(20s), std::optional<int>(0));
}

}  // namespace
}  // namespace fogrig
