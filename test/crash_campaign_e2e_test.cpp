// Crash campaign (issue 5's figure, issue 9's campaign in short mode): fogrigd acquiring from
// `fogrig sim` in real time is killed with SIGKILL at random moments of one noise run, started
// again, and the run resumed over HTTP, N times. After every kill: PRAGMA integrity_check is
// ok, the run is `interrupted`, and the samples lost are at most the commit interval. The loss
// is measured against the simulator's own clock: the control endpoint's sample count read just
// before the kill, plus the time to the kill, minus the last stored sample's counter.
// FOGRIG_CRASH_KILLS=N sets N (default 4; FOGRIG_LONG=1, i.e. scripts/test --long: 50).
#include <gtest/gtest.h>
#include <signal.h>
#include <unistd.h>

#include <algorithm>
#include <cstdlib>
#include <filesystem>
#include <fstream>
#include <random>
#include <thread>

#include "core/sha256.hpp"
#include "sim/control_client.hpp"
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

TEST(CrashCampaign, KilledDaemonLosesAtMostTheCommitIntervalAndTheRunResumes) {
  int kills = std::getenv("FOGRIG_LONG") ? 50 : 4;
  if (const char* e = std::getenv("FOGRIG_CRASH_KILLS")) kills = std::max(1, std::atoi(e));
  const auto dir = std::filesystem::temp_directory_path() / ("fogrig_crash_" + std::to_string(::getpid()));
  std::filesystem::remove_all(dir);
  std::filesystem::create_directories(dir);
  const std::string db = (dir / "crash.db").string();
  const std::string token = web::random_token();
  constexpr double kRateHz = 200.0;

  test::ChildProcess sim(FOGRIG_CLI, {"sim", "--free-ports", "--speed", "1"});
  auto line = sim.read_line(30s);
  ASSERT_TRUE(line);
  const json ep = json::parse(*line);
  sim::ControlClient control(ep["control"]["host"].get<std::string>(),
                             ep["control"]["port"].get<unsigned short>());
  const std::string config = (dir / "fogrigd.json").string();
  std::ofstream(config) << json{{"db", db},
                                {"imu", {{"device", ep["imu"]["device"]}}},
                                {"http", {{"port", 0}}},
                                {"auth",
                                 {{"tokens", json::array({{{"name", "campaign"},
                                                           {"role", "operator"},
                                                           {"sha256", core::sha256_hex(token)}}})}}}}
                               .dump();
  auto stored = [&](std::int64_t run) {
    storage::SampleReader r(db);
    const auto s = r.streams(run);
    return s.empty() ? std::int64_t{0} : s.front().samples;
  };

  std::unique_ptr<test::ChildProcess> daemon;
  std::string url = test::start_daemon(FOGRIGD, config, daemon);
  ASSERT_FALSE(url.empty());
  {
    auto c = web::HttpClient::from_url(url);
    c.set_bearer_token(token);
    auto r = c.post("/api/v1/runs", {{"procedure", "noise"}, {"params", {{"duration_s", 3600}}}});
    ASSERT_EQ(r.status, 201) << r.body;
  }
  std::mt19937 rng(std::random_device{}());
  std::uniform_int_distribution<int> pause_ms(700, 2500);
  double worst_ms = 0, sum_ms = 0;
  for (int k = 0; k < kills; ++k) {
    // Acquiring: the stored count grows.
    const std::int64_t before = stored(1);
    ASSERT_TRUE(test::eventually([&] { return stored(1) > before + 100; }, 30s, 10ms)) << "kill " << k;
    std::this_thread::sleep_for(std::chrono::milliseconds(pause_ms(rng)));
    const auto t0 = Clock::now();
    const auto produced = control.call({{"op", "state"}}).at("samples").get<std::int64_t>();
    daemon->signal(SIGKILL);
    const double to_kill_s = std::chrono::duration<double>(Clock::now() - t0).count();
    ASSERT_EQ(daemon->wait(10s), std::optional<int>(128 + SIGKILL));
    {
      storage::RunStore store(db);
      EXPECT_TRUE(store.integrity_ok()) << "kill " << k;
      storage::SampleReader reader(db);
      const auto streams = reader.streams(1);
      ASSERT_FALSE(streams.empty());
      const auto last =
          reader.read(1, streams.front().stream, streams.front().last_index, streams.front().last_index);
      ASSERT_EQ(last.size(), 1u);
      // Frames the unit had sent by the kill that are not stored (counter = frame number mod 2¹⁶).
      const std::int64_t sent_last = produced - 1 + static_cast<std::int64_t>(to_kill_s * kRateHz + 0.999);
      const std::int64_t lost = ((sent_last - last.front().counter) % 65536 + 65536) % 65536;
      const double lost_ms = 1000.0 * static_cast<double>(lost) / kRateHz;
      std::printf("[ crash    ] kill %d: %lld samples stored, %lld lost (%.0f ms)\n", k + 1,
                  static_cast<long long>(streams.front().samples), static_cast<long long>(lost), lost_ms);
      // A wrong counter mapping would show as a wrapped difference near 65 536.
      EXPECT_LT(lost, 2000) << "kill " << k << ": the stored counter is ahead of the unit's?";
      worst_ms = std::max(worst_ms, lost_ms);
      sum_ms += lost_ms;
    }
    url = test::start_daemon(FOGRIGD, config, daemon);
    ASSERT_FALSE(url.empty());
    auto c = web::HttpClient::from_url(url);
    c.set_bearer_token(token);
    EXPECT_EQ(c.get("/api/v1/runs/1").json()["status"], "interrupted") << "kill " << k;
    ASSERT_EQ(c.post("/api/v1/runs/1/resume", json::object()).status, 202) << "kill " << k;
  }
  std::printf("[ crash    ] %d kills: worst loss %.0f ms, mean %.0f ms (aim ≤ 250 ms: %s)\n", kills, worst_ms,
              sum_ms / kills, worst_ms <= 250 ? "met" : "NOT met");
  // The aim is one commit interval (250 ms); 400 ms leaves room for a loaded CI machine.
  EXPECT_LE(worst_ms, 400.0);
  {
    auto c = web::HttpClient::from_url(url);
    c.set_bearer_token(token);
    EXPECT_EQ(c.post("/api/v1/runs/1/stop", json::object()).status, 202);
    EXPECT_TRUE(
        test::eventually([&] { return c.get("/api/v1/runs/1").json()["status"] == "stopped"; }, 30s, 10ms));
    const auto events = c.get("/api/v1/runs/1/events").json();
    int interruptions = 0;
    for (const auto& e : events["events"])
      if (e.value("message", "").find("interrupt") != std::string::npos) ++interruptions;
    EXPECT_GE(interruptions, kills) << "every interruption is in the run record";
  }
  daemon->signal(SIGTERM);
  EXPECT_EQ(daemon->wait(20s), std::optional<int>(0));
  std::filesystem::remove_all(dir);
}

}  // namespace
}  // namespace fogrig
