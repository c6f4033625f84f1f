// Fault campaign (issue 9; docs/reliability.md): fogrigd recording from `fogrig sim` through the
// real pty and sockets, a run started over HTTP, one fault injected through the sim's control
// endpoint (or the file system, or a second SQLite connection), and then: the run ends in the
// documented state within a bounded wait, the run's events record the fault, the decoder
// counters (GET /api/v1/rig) match what the simulator did to the line, PRAGMA integrity_check
// is ok and the samples committed before the fault are all still stored.
//
// Each TEST prints one line `fault campaign: <fault>: <state>, lost <n> samples, <events>` for
// the lead's reliability table (docs/reliability.md). FOGRIG_LONG=1 repeats the cable pull three
// times at random moments.
#include <gtest/gtest.h>
#include <signal.h>
#include <sys/mount.h>
#include <unistd.h>

#include <cmath>
#include <cstdlib>
#include <filesystem>
#include <fstream>
#include <random>
#include <thread>

#include "sim/control_client.hpp"
#include "storage/database.hpp"
#include "storage/run_store.hpp"
#include "storage/sample_store.hpp"
#include "test/child_process.hpp"
#include "web/client.hpp"

namespace fogrig {
namespace {

using nlohmann::json;
using namespace std::chrono_literals;
using Clock = std::chrono::steady_clock;

bool long_mode() {
  const char* e = std::getenv("FOGRIG_LONG");
  return e != nullptr && std::string(e) == "1";
}

// What a stream holds: count, index span, and the gaps in it (indices the unit's counter skipped).
struct Stored {
  std::int64_t samples = 0, first = 0, last = -1, gaps = 0;
};

class FaultCampaign : public ::testing::Test {
 protected:
  void SetUp() override {
    dir_ = std::filesystem::temp_directory_path() /
           ("fogrig_fault_" + std::to_string(::getpid()) + "_" +
            ::testing::UnitTest::GetInstance()->current_test_info()->name());
    std::filesystem::remove_all(dir_);
    std::filesystem::create_directories(dir_);
    db_ = (dir_ / "fault.db").string();
  }
  void TearDown() override {
    if (daemon_) {
      daemon_->signal(SIGTERM);
      daemon_->wait(20s);
    }
    daemon_.reset();
    control_.reset();
    sim_.reset();
    if (mounted_) ::umount2(mount_dir_.c_str(), MNT_DETACH);
    std::filesystem::remove_all(dir_);
  }

  // `fogrig sim` at `speed` with a sim config; its control endpoint.
  void start_sim(const std::string& speed, const json& sim_config = json::object()) {
    const auto path = (dir_ / "sim.json").string();
    std::ofstream(path) << sim_config.dump();
    sim_ = std::make_unique<test::ChildProcess>(
        FOGRIG_CLI, std::vector<std::string>{"sim", "--free-ports", "--speed", speed, "--sim-config", path});
    auto line = sim_->read_line(30s);
    ASSERT_TRUE(line) << "fogrig sim printed no endpoints line";
    ep_ = json::parse(*line);
    control_ = std::make_unique<sim::ControlClient>(ep_["control"]["host"].get<std::string>(),
                                                    ep_["control"]["port"].get<unsigned short>());
  }

  // fogrigd on the sim's IMU, table and chamber, its database at `db` (default db_).
  web::HttpClient start_daemon(std::string db = "") {
    if (db.empty()) db = db_;
    db_ = db;
    const json config = {{"db", db},
                         {"imu", {{"device", ep_["imu"]["device"]}}},
                         {"http", {{"port", 0}}},
                         {"turntable",
                          {{"host", ep_["turntable"]["host"]},
                           {"port", ep_["turntable"]["port"]},
                           {"zero_azimuth_deg", ep_["survey"]["zero_azimuth_deg"]}}},
                         {"chamber", {{"host", ep_["chamber"]["host"]}, {"port", ep_["chamber"]["port"]}}},
                         {"poll_interval_ms", 250}};
    const auto path = (dir_ / "fogrigd.json").string();
    std::ofstream(path) << config.dump(2);
    url_ = test::start_daemon(FOGRIGD, path, daemon_);
    if (url_.empty()) throw std::runtime_error("fogrigd did not start");
    return web::HttpClient::from_url(url_, 30s);
  }

  json sim_state() { return control_->call({{"op", "state"}}); }
  json fault(json request) {
    request["op"] = "fault";
    return control_->call(request);
  }

  static std::int64_t start_run(web::HttpClient& c, const std::string& procedure, const json& params) {
    auto r = c.post("/api/v1/runs", {{"procedure", procedure}, {"params", params}});
    EXPECT_EQ(r.status, 201) << r.body;
    if (r.status != 201) throw std::runtime_error("run not started: " + r.body);
    return r.json().at("id").get<std::int64_t>();
  }
  static json run_of(web::HttpClient& c, std::int64_t id) {
    return c.get("/api/v1/runs/" + std::to_string(id)).json();
  }
  static std::string status_of(web::HttpClient& c, std::int64_t id) {
    return run_of(c, id).value("status", "");
  }
  static bool final_status(const std::string& s) {
    return s == "completed" || s == "stopped" || s == "aborted" || s == "halted" || s == "failed";
  }
  // Waits (bounded: no hang) for the run to be final; answers its prompts (the fixture's face
  // is already the one asked for) meanwhile.
  static std::string wait_final(web::HttpClient& c, std::int64_t id, std::chrono::seconds limit) {
    std::string st;
    test::eventually(
        [&] {
          st = status_of(c, id);
          return final_status(st);
        },
        limit, 50ms);
    return st;
  }
  static void answer_prompts_until(web::HttpClient& c, std::int64_t id, const std::function<bool()>& done,
                                   std::chrono::seconds limit) {
    test::eventually(
        [&] {
          c.post("/api/v1/runs/" + std::to_string(id) + "/prompt", {{"answer", "done"}});
          return done();
        },
        limit, 50ms);
  }
  static json events(web::HttpClient& c, std::int64_t id) {
    return c.get("/api/v1/runs/" + std::to_string(id) + "/events?limit=1000").json()["events"];
  }
  static bool has_event(const json& evs, const std::string& part, json* found = nullptr) {
    for (const auto& e : evs)
      if (e.value("message", "").find(part) != std::string::npos) {
        if (found) *found = e;
        return true;
      }
    return false;
  }
  static std::string messages(const json& evs) {
    std::string out;
    for (const auto& e : evs) out += "  " + e.value("level", "") + ": " + e.value("message", "") + "\n";
    return out;
  }
  static bool wait_event(web::HttpClient& c, std::int64_t id, const std::string& part,
                         std::chrono::seconds limit) {
    return test::eventually([&] { return has_event(events(c, id), part); }, limit, 50ms);
  }
  static json imu_counters(web::HttpClient& c) { return c.get("/api/v1/rig").json()["imu"]; }

  // The stored stream 0 of a run, read back sample by sample: count, span, and the index gaps,
  // each checked against the unit's own counter (an index step = the counter's step).
  Stored stored(std::int64_t run, std::int64_t upto = -1) {
    storage::SampleReader reader(db_);
    const auto streams = reader.streams(run);
    Stored s;
    if (streams.empty()) return s;
    const auto& info = streams.front();
    const auto samples = reader.read(run, info.stream, info.first_index, upto >= 0 ? upto : info.last_index);
    s.samples = static_cast<std::int64_t>(samples.size());
    if (samples.empty()) return s;
    s.first = samples.front().index;
    s.last = samples.back().index;
    for (std::size_t i = 1; i < samples.size(); ++i) {
      const std::int64_t step = samples[i].index - samples[i - 1].index;
      EXPECT_EQ(static_cast<std::uint16_t>(step),
                static_cast<std::uint16_t>(samples[i].counter - samples[i - 1].counter))
          << "index " << samples[i].index << ": the index step is not the unit's counter step";
      s.gaps += step - 1;
    }
    return s;
  }
  std::int64_t stored_count(std::int64_t run) {
    storage::SampleReader reader(db_);
    const auto streams = reader.streams(run);
    return streams.empty() ? 0 : streams.front().samples;
  }
  // integrity_check, and the samples stored before the fault (`before`) are all still there.
  void expect_committed_intact(std::int64_t run, const Stored& before) {
    EXPECT_TRUE(storage::RunStore(db_).integrity_ok());
    if (before.samples == 0) return;
    const Stored now = stored(run, before.last);
    EXPECT_EQ(now.samples, before.samples) << "samples committed before the fault went missing";
    EXPECT_EQ(now.first, before.first);
    EXPECT_EQ(now.last, before.last);
  }
  static void summary(const std::string& fault, const std::string& state, std::int64_t lost,
                      const std::string& evs) {
    std::printf("fault campaign: %s: %s, lost %lld samples, %s\n", fault.c_str(), state.c_str(),
                static_cast<long long>(lost), evs.c_str());
    std::fflush(stdout);
  }

  std::filesystem::path dir_;
  std::string db_;
  json ep_;
  std::string url_;
  std::unique_ptr<test::ChildProcess> sim_;
  std::unique_ptr<sim::ControlClient> control_;
  std::unique_ptr<test::ChildProcess> daemon_;
  std::string mount_dir_;
  bool mounted_ = false;
};

// Bit errors on the line for the whole run. At 1e-5 a frame (44 bytes) is hit with probability
// 1 − (1 − 1e-5)^352 = 0.35 %: under the link suspender's 1 % the run completes; every hit frame
// is one lost sample on the daemon's decoder, exactly.
TEST_F(FaultCampaign, BitErrorRate1e5RunCompletesAndEveryHitFrameIsCounted) {
  constexpr double kBer = 1e-5;
  start_sim("20");
  auto c = start_daemon();
  const json d0 = imu_counters(c);
  const json s0 = sim_state()["imu"]["line_noise"];
  fault({{"device", "imu"}, {"kind", "line_noise"}, {"ber", kBer}});
  const auto id = start_run(c, "noise", {{"duration_s", 150}});  // 30 000 frames, 7.5 s at ×20
  const std::string st = wait_final(c, id, 90s);
  fault({{"device", "imu"}, {"kind", "clear"}});
  // A clean tail: every hit frame has been followed by a good one.
  const auto frames_after = imu_counters(c)["frames"].get<std::int64_t>();
  ASSERT_TRUE(test::eventually(
      [&] { return imu_counters(c)["frames"].get<std::int64_t>() > frames_after + 400; }, 20s));
  const json d1 = imu_counters(c);
  const json s1 = sim_state()["imu"]["line_noise"];
  const auto hit = s1["frames_hit"].get<std::int64_t>() - s0["frames_hit"].get<std::int64_t>();
  const auto lost = d1["lost_samples"].get<std::int64_t>() - d0["lost_samples"].get<std::int64_t>();
  const auto crc = d1["crc_errors"].get<std::int64_t>() - d0["crc_errors"].get<std::int64_t>();
  const auto frames = d1["frames"].get<std::int64_t>() - d0["frames"].get<std::int64_t>();
  const json evs = events(c, id);
  EXPECT_EQ(st, "completed") << messages(evs);
  EXPECT_FALSE(has_event(evs, "suspended")) << messages(evs);
  EXPECT_EQ(lost, hit) << "every frame the line corrupted is a lost sample, and nothing else is";
  // A hit frame is a CRC error unless the flip is in its 4 sync bytes (then a sync loss): ≈ 40/44.
  EXPECT_GE(crc, hit * 7 / 10) << "most hit frames are CRC errors";
  EXPECT_LE(crc, hit + 3);
  const Stored s = stored(id);
  EXPECT_EQ(s.samples + s.gaps, s.last - s.first + 1);
  EXPECT_GE(s.samples, 29000);
  const double measured = static_cast<double>(lost) / static_cast<double>(frames + lost);
  const double expected = 1.0 - std::pow(1.0 - kBer, 8.0 * 44);
  const double n = static_cast<double>(frames + lost);
  EXPECT_NEAR(measured, expected, 5.0 * std::sqrt(expected / n)) << "frames lost " << lost << " of " << n;
  expect_committed_intact(id, s);
  char buf[200];
  std::snprintf(buf, sizeof buf, "frames lost %.3f %% (expected %.3f %%), %lld crc errors, no suspension",
                100 * measured, 100 * expected, static_cast<long long>(crc));
  summary("ber 1e-5", st, s.gaps, buf);
}

// At 1e-4 a frame is hit with probability 3.46 %: the link suspender (pause above 1 %) pauses the
// run; once the line is clean again for the window (10 s) and the settle time (10 s) the step is
// redone and the run completes.
TEST_F(FaultCampaign, BitErrorRate1e4PausesTheRunUntilTheLineIsCleanAgain) {
  constexpr double kBer = 1e-4;
  start_sim("20");
  auto c = start_daemon();
  const auto id = start_run(c, "noise", {{"duration_s", 60}});
  ASSERT_TRUE(test::eventually([&] { return stored_count(id) > 400; }, 30s));
  const Stored before = stored(id);
  const json d0 = imu_counters(c);
  fault({{"device", "imu"}, {"kind", "line_noise"}, {"ber", kBer}});
  ASSERT_TRUE(test::eventually([&] { return status_of(c, id) == "paused"; }, 30s)) << messages(events(c, id));
  json trip;
  ASSERT_TRUE(has_event(events(c, id), "suspended: link error rate", &trip));
  // Keep the noise for 20 s of rig time more: the run stays paused and the loss is measured.
  const auto f0 = imu_counters(c)["frames"].get<std::int64_t>();
  ASSERT_TRUE(
      test::eventually([&] { return imu_counters(c)["frames"].get<std::int64_t>() > f0 + 4000; }, 30s));
  EXPECT_EQ(status_of(c, id), "paused");
  fault({{"device", "imu"}, {"kind", "clear"}});
  const json d1 = imu_counters(c);
  const std::string st = wait_final(c, id, 90s);
  const json evs = events(c, id);
  EXPECT_EQ(st, "completed") << messages(evs);
  EXPECT_TRUE(has_event(evs, "suspension cleared: redoing step")) << messages(evs);
  const auto lost = d1["lost_samples"].get<std::int64_t>() - d0["lost_samples"].get<std::int64_t>();
  const auto frames = d1["frames"].get<std::int64_t>() - d0["frames"].get<std::int64_t>();
  const double measured = static_cast<double>(lost) / static_cast<double>(frames + lost);
  const double expected = 1.0 - std::pow(1.0 - kBer, 8.0 * 44);
  EXPECT_NEAR(measured, expected, 5.0 * std::sqrt(expected / static_cast<double>(frames + lost)));
  expect_committed_intact(id, before);
  const Stored s = stored(id);
  EXPECT_EQ(s.samples + s.gaps, s.last - s.first + 1);
  char buf[300];
  std::snprintf(buf, sizeof buf, "paused (%s), frames lost %.2f %% (expected %.2f %%), redone after clear",
                trip.value("message", "").c_str(), 100 * measured, 100 * expected);
  summary("ber 1e-4", st, s.gaps, buf);
}

// Dropped bytes mid-run: each costs its frame (short by a byte it fails its CRC or sync); the
// decoder resyncs on the next frame; the samples lost are exactly the gaps in the stored stream.
TEST_F(FaultCampaign, DroppedBytesCostTheirFramesAndTheDecoderResyncs) {
  constexpr double kDrop = 5e-5;  // a frame in 455 (0.22 %): well under the 1 % threshold
  start_sim("20");
  auto c = start_daemon();
  const auto id = start_run(c, "noise", {{"duration_s", 150}});
  ASSERT_TRUE(test::eventually([&] { return stored_count(id) > 1000; }, 30s));
  const Stored before = stored(id);
  const json s0 = sim_state()["imu"]["line_noise"];
  const json d0 = imu_counters(c);
  fault({{"device", "imu"}, {"kind", "line_noise"}, {"drop_byte_rate", kDrop}});
  const auto f0 = d0["frames"].get<std::int64_t>();
  ASSERT_TRUE(
      test::eventually([&] { return imu_counters(c)["frames"].get<std::int64_t>() > f0 + 20000; }, 30s));
  fault({{"device", "imu"}, {"kind", "clear"}});
  const std::string st = wait_final(c, id, 60s);
  const json s1 = sim_state()["imu"]["line_noise"];
  const json d1 = imu_counters(c);
  const json evs = events(c, id);
  EXPECT_EQ(st, "completed") << messages(evs);
  const auto dropped = s1["bytes_dropped"].get<std::int64_t>() - s0["bytes_dropped"].get<std::int64_t>();
  const auto hit = s1["frames_hit"].get<std::int64_t>() - s0["frames_hit"].get<std::int64_t>();
  const auto lost = d1["lost_samples"].get<std::int64_t>() - d0["lost_samples"].get<std::int64_t>();
  EXPECT_GT(dropped, 15);  // ≈ 44 expected
  EXPECT_EQ(lost, hit) << "one frame lost per frame the line cut";
  const Stored s = stored(id);
  EXPECT_EQ(s.gaps, lost) << "the stored stream's gaps are the decoder's lost samples";
  EXPECT_TRUE(d1["in_sync"].get<bool>());
  expect_committed_intact(id, before);
  char buf[200];
  std::snprintf(
      buf, sizeof buf, "%lld bytes dropped, %lld frames lost, resynced each time, %lld sync losses",
      static_cast<long long>(dropped), static_cast<long long>(lost),
      static_cast<long long>(d1["sync_losses"].get<std::int64_t>() - d0["sync_losses"].get<std::int64_t>()));
  summary("dropped bytes 5e-5", st, s.gaps, buf);
}

// The IMU cable pulled mid-run (real time: the stream timeout is wall time): the stream-lost
// suspender aborts the run (its default policy); plugged in again, the daemon acquires again
// and a second run completes.
TEST_F(FaultCampaign, ImuCablePullAbortsTheRunAndTheDaemonAcquiresAgainAfterReplug) {
  start_sim("1");
  auto c = start_daemon();
  const int rounds = long_mode() ? 3 : 1;
  std::mt19937 rng(std::random_device{}());
  std::uniform_int_distribution<int> delay_ms(300, 1500);
  for (int k = 0; k < rounds; ++k) {
    const auto id = start_run(c, "noise", {{"duration_s", 600}});
    ASSERT_TRUE(test::eventually([&] { return stored_count(id) > 200; }, 30s));
    std::this_thread::sleep_for(std::chrono::milliseconds(delay_ms(rng)));
    const Stored before = stored(id);
    control_->call({{"op", "cable"}, {"device", "imu"}, {"connected", false}});
    const auto t0 = Clock::now();
    const std::string st = wait_final(c, id, 30s);
    const double to_end_s = std::chrono::duration<double>(Clock::now() - t0).count();
    const json evs = events(c, id);
    EXPECT_EQ(st, "aborted") << messages(evs);
    EXPECT_TRUE(has_event(evs, "aborted by suspender: IMU stream lost")) << messages(evs);
    EXPECT_LT(to_end_s, 15.0) << "the stream timeout is 5 s";
    expect_committed_intact(id, before);
    const Stored s = stored(id);
    control_->call({{"op", "cable"}, {"device", "imu"}, {"connected", true}});
    const auto f0 = imu_counters(c)["frames"].get<std::int64_t>();
    ASSERT_TRUE(
        test::eventually([&] { return imu_counters(c)["frames"].get<std::int64_t>() > f0 + 200; }, 20s))
        << "the daemon acquires again after the re-plug";
    const auto id2 = start_run(c, "noise", {{"duration_s", 2}});
    const std::string st2 = wait_final(c, id2, 30s);
    EXPECT_EQ(st2, "completed") << messages(events(c, id2));
    const Stored s2 = stored(id2);
    EXPECT_EQ(s2.gaps, 0);
    EXPECT_GE(s2.samples, 400);
    // Lost: from the last stored sample to the abort, the run recorded nothing (the line was dead).
    summary("imu cable pull", st, 0,
            "aborted " + std::to_string(static_cast<int>(to_end_s * 10) / 10.0).substr(0, 4) +
                " s after the pull (stream lost), " + std::to_string(s.samples) +
                " samples kept; after re-plug a run completed (" + st2 + ")");
  }
}

// A table axis faults in the middle of a move (multiposition's second position): the table-fault
// suspender aborts the run (default policy), with the safe state recorded.
TEST_F(FaultCampaign, TableFaultMidMoveAbortsTheRunToTheSafeState) {
  start_sim("5");
  auto c = start_daemon();
  const auto id = start_run(c, "multiposition", {{"positions", 4}, {"dwell_s", 4}, {"setups", "Z"}});
  // Answer the mount prompt, then wait for a move and fault the axis in its middle.
  answer_prompts_until(
      c, id,
      [&] { return stored_count(id) > 200 && sim_state()["turntable"]["axes"][0]["state"] == "moving"; },
      60s);
  const Stored before = stored(id);
  // 0.5 s of sim time into the current move (or the next, had this one just ended).
  fault({{"device", "turntable"}, {"kind", "axis_fault"}, {"axis", 1}, {"code", 42}, {"after_s", 0.5}});
  const std::string st = wait_final(c, id, 60s);
  const json evs = events(c, id);
  json table;
  EXPECT_TRUE(test::eventually(
      [&] {
        table = sim_state()["turntable"]["axes"][0];
        return std::abs(table["rate_dps"].get<double>()) < 1e-6;
      },
      20s))
      << "the faulted axis brakes to rest: " << table.dump();
  EXPECT_EQ(st, "aborted") << messages(evs);
  EXPECT_TRUE(has_event(evs, "aborted by suspender: table fault on axis 1 (code 42)")) << messages(evs);
  EXPECT_TRUE(has_event(evs, "safe state")) << messages(evs);
  EXPECT_EQ(table["state"], "fault") << table.dump();
  expect_committed_intact(id, before);
  const Stored s = stored(id);
  EXPECT_EQ(s.gaps, 0);
  summary("table fault mid-move", st, s.gaps, "suspended: table fault on axis 1 (code 42), safe state event");
}

// A table fault during a thermal run's chamber move: the table-fault suspender aborts the run
// at the next watched step (the hold's wait_temp; a profile step is not watched), and the safe
// state terminates the chamber's profile and sets it to the ambient set point.
TEST_F(FaultCampaign, TableFaultDuringAThermalRunSetsTheChamberToAmbient) {
  start_sim("100");
  auto c = start_daemon();
  const auto id = start_run(c, "thermal", {{"segment_samples", 2000}});
  answer_prompts_until(
      c, id,
      [&] { return sim_state()["chamber"]["set_point_c"].get<double>() != 22.0 && stored_count(id) > 200; },
      60s);
  const Stored before = stored(id);
  fault({{"device", "turntable"}, {"kind", "axis_fault"}, {"axis", 1}, {"code", 7}});
  const std::string st = wait_final(c, id, 60s);
  const json evs = events(c, id);
  const json chamber = sim_state()["chamber"];
  EXPECT_EQ(st, "aborted") << messages(evs);
  EXPECT_TRUE(has_event(evs, "aborted by suspender: table fault on axis 1 (code 7)")) << messages(evs);
  json safe;
  ASSERT_TRUE(has_event(evs, "safe state", &safe)) << messages(evs);
  EXPECT_DOUBLE_EQ(chamber["set_point_c"].get<double>(), 22.0) << chamber.dump();
  EXPECT_EQ(chamber["profile"], "idle") << chamber.dump();
  expect_committed_intact(id, before);
  summary("table fault in a chamber step", st, stored(id).gaps,
          "suspended: table fault, safe state: chamber profile terminated, set point 22 °C");
}

// Chamber communication lost during the thermal profile: the next chamber request fails the step
// (device error: documented step failure), the run ends `failed` after its safe state, whose
// chamber part is an error event (the chamber cannot be reached). Once the link is back the
// daemon's poller reads the chamber again.
TEST_F(FaultCampaign, ChamberCommLossFailsTheStepAndTheRunEndsFailed) {
  start_sim("100");
  auto c = start_daemon();
  const auto id = start_run(c, "thermal", {{"segment_samples", 2000}});
  answer_prompts_until(
      c, id,
      [&] { return sim_state()["chamber"]["set_point_c"].get<double>() != 22.0 && stored_count(id) > 200; },
      60s);
  const Stored before = stored(id);
  fault({{"device", "chamber"}, {"kind", "comm_loss"}});
  const auto t0 = Clock::now();
  const std::string st = wait_final(c, id, 90s);
  const double to_end_s = std::chrono::duration<double>(Clock::now() - t0).count();
  const json evs = events(c, id);
  EXPECT_EQ(st, "failed") << messages(evs);
  json err;
  EXPECT_TRUE(has_event(evs, "failed:", &err)) << messages(evs);
  EXPECT_EQ(err.value("source", ""), "chamber") << err.dump();
  EXPECT_TRUE(has_event(evs, "safe state: chamber failed")) << messages(evs);
  expect_committed_intact(id, before);
  const double run_set_point = sim_state()["chamber"]["set_point_c"].get<double>();
  EXPECT_NE(run_set_point, 22.0) << "the run's set point stayed while the chamber did not answer";
  fault({{"device", "chamber"}, {"kind", "clear"}});
  EXPECT_TRUE(test::eventually(
      [&] {
        const json ch = c.get("/api/v1/rig").json()["chamber"];
        return ch.contains("state_age_s") && ch["state_age_s"].is_number() &&
               ch["state_age_s"].get<double>() < 1.0;
      },
      20s))
      << c.get("/api/v1/rig").json()["chamber"].dump();
  // The chamber answers again: the daemon completes the safe state it could not (the chamber
  // was left at the run's set point), and records it in the failed run's events.
  json retried;
  EXPECT_TRUE(
      test::eventually([&] { return has_event(events(c, id), "safe state (retried)", &retried); }, 20s))
      << messages(events(c, id));
  EXPECT_EQ(retried.value("source", ""), "chamber") << retried.dump();
  EXPECT_EQ(sim_state()["chamber"]["set_point_c"].get<double>(), 22.0) << sim_state()["chamber"].dump();
  char buf[240];
  std::snprintf(
      buf, sizeof buf,
      "failed %.1f s after the loss: %s; safe state chamber part an error event, completed once the "
      "chamber answered (set point %.1f -> 22 °C)",
      to_end_s, err.value("message", "").c_str(), run_set_point);
  summary("chamber comm loss", st, stored(id).gaps, buf);
}

// fogrigd killed (-9) while the table turns at a constant rate: the table keeps turning with no
// daemon. The restarted daemon marks the run interrupted and brings the rig to rest before it
// serves (the table at rate 0 in position mode), recorded in the run; the run stays resumable.
TEST_F(FaultCampaign, DaemonKilledDuringARateStepBringsTheTableToRestOnRestart) {
  start_sim("10");
  auto c = start_daemon();
  const auto id = start_run(c, "rate-ladder", {{"rates_dps", "5"}, {"dwell_s", 600}});
  answer_prompts_until(
      c, id,
      [&] {
        const json ax = sim_state()["turntable"]["axes"][0];
        return ax["mode"] == "rate" && std::abs(ax["rate_dps"].get<double>()) > 4.9;
      },
      60s);
  ASSERT_EQ(sim_state()["turntable"]["axes"][0]["mode"], "rate") << sim_state()["turntable"].dump();
  daemon_->signal(SIGKILL);
  ASSERT_TRUE(daemon_->wait(10s).has_value());
  daemon_.reset();
  std::this_thread::sleep_for(500ms);
  const json turning = sim_state()["turntable"]["axes"][0];
  EXPECT_GT(std::abs(turning["rate_dps"].get<double>()), 4.9) << "no daemon: the table keeps turning";
  const auto t0 = Clock::now();
  auto c2 = start_daemon();
  const double restart_s = std::chrono::duration<double>(Clock::now() - t0).count();
  EXPECT_EQ(status_of(c2, id), "interrupted");
  EXPECT_TRUE(test::eventually(
      [&] {
        const json ax = sim_state()["turntable"]["axes"][0];
        return ax["mode"] == "position" && std::abs(ax["rate_dps"].get<double>()) < 1e-6;
      },
      20s))
      << sim_state()["turntable"].dump();
  const json evs = events(c2, id);
  EXPECT_TRUE(has_event(evs, "safe state after the interruption")) << messages(evs);
  json safe;
  EXPECT_TRUE(has_event(evs, "safe state", &safe)) << messages(evs);
  char buf[200];
  std::snprintf(buf, sizeof buf,
                "table at %.1f °/s with no daemon; stopped by the restarted daemon (up in %.2f s)",
                turning["rate_dps"].get<double>(), restart_s);
  summary("daemon killed during a rate step", "interrupted", stored(id).gaps, buf);
}

// The database on a small tmpfs that fills during a run: the run fails with an event naming the
// full disk, the daemon stays up and serves reads, what was committed is intact, and after
// space is freed a new run completes.
TEST_F(FaultCampaign, DiskFullFailsTheRunLoudlyAndANewRunWorksOnceSpaceIsFreed) {
  mount_dir_ = (dir_ / "tmpfs").string();
  std::filesystem::create_directories(mount_dir_);
  if (::mount("tmpfs", mount_dir_.c_str(), "tmpfs", 0, "size=8m") != 0)
    GTEST_SKIP() << "cannot mount a tmpfs (" << std::strerror(errno) << "): run as root to try a full disk";
  mounted_ = true;
  start_sim("10");
  auto c = start_daemon(mount_dir_ + "/fault.db");
  const auto id = start_run(c, "noise", {{"duration_s", 3600}});
  ASSERT_TRUE(test::eventually([&] { return stored_count(id) > 2000; }, 30s));
  // Fill the disk: a ballast file up to ENOSPC.
  const std::string ballast = mount_dir_ + "/ballast";
  {
    std::FILE* f = std::fopen(ballast.c_str(), "wb");
    ASSERT_NE(f, nullptr);
    std::vector<char> block(64 * 1024, 'x');
    while (std::fwrite(block.data(), 1, block.size(), f) == block.size()) {
    }
    std::fclose(f);
  }
  const Stored before = stored(id);
  const auto t0 = Clock::now();
  const std::string st = wait_final(c, id, 60s);
  const double to_end_s = std::chrono::duration<double>(Clock::now() - t0).count();
  EXPECT_EQ(st, "failed");
  // The daemon is up and serves reads.
  EXPECT_EQ(c.get("/api/v1/health").status, 200);
  EXPECT_EQ(c.get("/api/v1/runs").status, 200);
  const json evs = events(c, id);
  json ev;
  EXPECT_TRUE(has_event(evs, "disk full", &ev)) << messages(evs);
  EXPECT_NE(run_of(c, id).value("reason", "").find("disk full"), std::string::npos) << run_of(c, id).dump();
  expect_committed_intact(id, before);
  const Stored s = stored(id);
  const json storage = c.get("/api/v1/rig").json()["storage"];
  EXPECT_GE(storage.value("errors", 0), 1) << storage.dump();
  // Space freed: a new run records and completes.
  std::filesystem::remove(ballast);
  const auto id2 = start_run(c, "noise", {{"duration_s", 20}});
  const std::string st2 = wait_final(c, id2, 60s);
  EXPECT_EQ(st2, "completed") << messages(events(c, id2));
  const Stored s2 = stored(id2);
  EXPECT_EQ(s2.gaps, 0);
  EXPECT_GE(s2.samples, 3900);
  EXPECT_TRUE(storage::RunStore(db_).integrity_ok());
  char buf[300];
  std::snprintf(buf, sizeof buf, "failed %.1f s after the disk filled, %lld samples kept: '%s'; new run %s",
                to_end_s, static_cast<long long>(s.samples), ev.value("message", "").substr(0, 120).c_str(),
                st2.c_str());
  summary("disk full", st, 0, buf);
}

// Another connection holds the database's write lock. At ×10 (2000 samples/s) the writer's
// queue (16 384 samples) holds 8.2 s: a 6 s lock (longer than SQLite's 5 s busy timeout) loses
// nothing and the run completes; a 20 s lock fails the run loudly when the buffer is full, with
// what was committed intact, and the next run works.
TEST_F(FaultCampaign, SlowSqliteLockShorterThanTheBufferLosesNothingLongerFailsLoudly) {
  start_sim("10");
  auto c = start_daemon();
  auto hold_lock = [&](std::chrono::milliseconds ms) {
    storage::Database other(db_);
    other.exec("BEGIN IMMEDIATE");
    std::this_thread::sleep_for(ms);
    other.exec("ROLLBACK");
  };
  // 1. Shorter than the buffer.
  const auto id = start_run(c, "noise", {{"duration_s", 150}});  // 15 s
  ASSERT_TRUE(test::eventually([&] { return stored_count(id) > 2000; }, 30s));
  const Stored before = stored(id);
  hold_lock(6000ms);
  const std::string st = wait_final(c, id, 60s);
  const json evs = events(c, id);
  EXPECT_EQ(st, "completed") << messages(evs);
  const Stored s = stored(id);
  EXPECT_EQ(s.gaps, 0) << "nothing lost";
  // The stream is recorded from the run's start to its end: the 30 000 samples of the segment
  // and the one or two that arrive before the recording stops.
  EXPECT_GE(s.samples, 30000) << "every sample of the run stored";
  EXPECT_LE(s.samples, 30000 + 400);
  expect_committed_intact(id, before);
  json storage = c.get("/api/v1/rig").json()["storage"];
  EXPECT_GE(storage.value("lock_wait_max_ms", 0), 5500) << storage.dump();
  const auto survived_ms = storage.value("lock_wait_max_ms", 0);

  // 2. Longer than the buffer.
  const auto id2 = start_run(c, "noise", {{"duration_s", 600}});
  ASSERT_TRUE(test::eventually([&] { return stored_count(id2) > 2000; }, 30s));
  const Stored before2 = stored(id2);
  const auto t0 = Clock::now();
  std::thread locker([&] { hold_lock(20000ms); });
  // The run fails when the buffer is full; its failure is recorded once the lock is gone.
  const std::string st2 = wait_final(c, id2, 60s);
  const double to_fail_s = std::chrono::duration<double>(Clock::now() - t0).count();
  locker.join();
  const json evs2 = events(c, id2);
  EXPECT_EQ(st2, "failed") << messages(evs2);
  json ev;
  EXPECT_TRUE(has_event(evs2, "locked by another connection", &ev)) << messages(evs2);
  expect_committed_intact(id2, before2);
  storage = c.get("/api/v1/rig").json()["storage"];
  EXPECT_GE(storage.value("errors", 0), 1) << storage.dump();
  // 3. The writer starts over for the next run.
  const auto id3 = start_run(c, "noise", {{"duration_s", 20}});
  EXPECT_EQ(wait_final(c, id3, 60s), "completed") << messages(events(c, id3));
  EXPECT_EQ(stored(id3).gaps, 0);
  char buf[300];
  std::snprintf(
      buf, sizeof buf,
      "a %.1f s lock lost nothing (run completed); a 20 s lock failed the run (recorded after %.1f s): "
      "'%s'",
      survived_ms / 1000.0, to_fail_s, ev.value("message", "").substr(0, 140).c_str());
  summary("slow sqlite", st + " / " + st2, s.gaps, buf);
}

}  // namespace
}  // namespace fogrig
