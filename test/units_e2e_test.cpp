// End to end: one fogrigd with several units (config "units"), each on its own real pty from
// its own `fogrig sim` process, and a daemon on the launch-vehicle unit (lv6). A run records
// every unit's samples (a stream per unit, named by the unit; the primary or the plan's
// params.unit is stream 0); each unit has its own link, strand and counters; GET /api/v1/rig
// lists them and GET /metrics labels them. The lv6 stream keeps its layout (3 gyros + 3
// accelerometers at 800 Hz) through the noise pipeline, the samples endpoint and the export.
#include <gtest/gtest.h>
#include <signal.h>
#include <unistd.h>

#include <filesystem>
#include <fstream>
#include <thread>

#include "storage/sample_store.hpp"
#include "test/child_process.hpp"
#include "web/client.hpp"

namespace fogrig {
namespace {

using nlohmann::json;
using namespace std::chrono_literals;

class UnitsE2E : public ::testing::Test {
 protected:
  void SetUp() override {
    dir_ = std::filesystem::temp_directory_path() /
           ("fogrig_units_" + std::to_string(::getpid()) + "_" +
            ::testing::UnitTest::GetInstance()->current_test_info()->name());
    std::filesystem::remove_all(dir_);
    std::filesystem::create_directories(dir_);
    db_ = (dir_ / "units.db").string();
  }
  void TearDown() override {
    if (daemon_) {
      daemon_->signal(SIGTERM);
      daemon_->wait(20s);
    }
    daemon_.reset();
    sims_.clear();
    std::filesystem::remove_all(dir_);
  }

  // Starts a `fogrig sim` in real time (optionally with a sim config) and returns its endpoints.
  json start_sim(const json& sim_config = nullptr) {
    std::vector<std::string> args{"sim", "--free-ports", "--speed", "1"};
    if (!sim_config.is_null()) {
      const auto path = (dir_ / ("sim" + std::to_string(sims_.size()) + ".json")).string();
      std::ofstream(path) << sim_config.dump();
      args.insert(args.end(), {"--sim-config", path});
    }
    sims_.push_back(std::make_unique<test::ChildProcess>(FOGRIG_CLI, args));
    auto line = sims_.back()->read_line(30s);
    if (!line) throw std::runtime_error("fogrig sim printed no endpoints line");
    return json::parse(*line);
  }

  std::string write_config(const json& config) {
    const auto path = (dir_ / "fogrigd.json").string();
    std::ofstream(path) << config.dump(2);
    return path;
  }

  std::string start_daemon(const json& config) {
    const std::string url = test::start_daemon(FOGRIGD, write_config(config), daemon_);
    if (url.empty()) throw std::runtime_error("fogrigd did not start");
    return url;
  }

  // Starts a noise run of `duration_s` and waits until it is final; returns the run record.
  static json run_noise(web::HttpClient& c, const json& params) {
    auto r = c.post("/api/v1/runs", {{"procedure", "noise"}, {"params", params}});
    EXPECT_EQ(r.status, 201) << r.body;
    if (r.status != 201) return nullptr;
    const auto id = r.json().at("id").get<std::int64_t>();
    json run;
    test::eventually(
        [&] {
          run = c.get("/api/v1/runs/" + std::to_string(id)).json();
          const std::string st = run.value("status", "");
          return st != "running" && st != "planned" && st != "paused";
        },
        60s, 50ms);
    // The pipelines run after the status turns final: wait for the result too.
    test::eventually(
        [&] { return !c.get("/api/v1/runs/" + std::to_string(id) + "/results").json()["results"].empty(); },
        30s, 50ms);
    return run;
  }

  // Every stored sample of a stream: no index gap, and the unit's own frame counter advancing by
  // exactly one from each sample to the next (nothing lost between the unit and the database).
  void expect_lossless(std::int64_t run, int stream, std::int64_t* count = nullptr) {
    storage::SampleReader reader(db_);
    std::optional<storage::StreamInfo> info;
    for (auto& s : reader.streams(run))
      if (s.stream == stream) info = s;
    ASSERT_TRUE(info) << "run " << run << " has no stream " << stream;
    const auto samples = reader.read(run, stream, info->first_index, info->last_index);
    ASSERT_GT(samples.size(), 100u) << "stream " << stream;
    EXPECT_EQ(static_cast<std::int64_t>(samples.size()), info->last_index - info->first_index + 1)
        << "stream " << stream << ": index gaps";
    EXPECT_EQ(static_cast<std::int64_t>(samples.size()), info->samples);
    int counter_gaps = 0;
    for (std::size_t i = 1; i < samples.size(); ++i)
      if (static_cast<std::uint16_t>(samples[i].counter - samples[i - 1].counter) != 1) ++counter_gaps;
    EXPECT_EQ(counter_gaps, 0) << "stream " << stream << ": the unit's counter skipped";
    // The unit's counter span = the stored count (mod 2¹⁶: the runs here are far shorter).
    const auto span = static_cast<std::uint16_t>(samples.back().counter - samples.front().counter + 1);
    EXPECT_EQ(static_cast<std::size_t>(span), samples.size() % 65536) << "stream " << stream;
    if (count) *count = static_cast<std::int64_t>(samples.size());
  }

  std::filesystem::path dir_;
  std::string db_;
  std::vector<std::unique_ptr<test::ChildProcess>> sims_;
  std::unique_ptr<test::ChildProcess> daemon_;
};

TEST_F(UnitsE2E, TwoUnitsFromTwoSimulatorsRecordAStreamEachWithoutLoss) {
  const json a = start_sim();
  const json b = start_sim();
  const json config = {{"db", db_},
                       {"units",
                        {{{"name", "left"}, {"device", a["imu"]["device"]}, {"baud", a["imu"]["baud"]}},
                         {{"name", "right"}, {"device", b["imu"]["device"]}, {"type", "space4"}}}},
                       {"http", {{"port", 0}}}};
  auto c = web::HttpClient::from_url(start_daemon(config));

  // GET /api/v1/rig: both units, each with its own link state and counters.
  json rig;
  ASSERT_TRUE(test::eventually(
      [&] {
        rig = c.get("/api/v1/rig").json();
        return rig["units"].size() == 2 && rig["units"][0].value("samples", 0) > 0 &&
               rig["units"][1].value("samples", 0) > 0;
      },
      20s, 50ms))
      << rig.dump(1);
  EXPECT_EQ(rig["units"][0]["name"], "left");
  EXPECT_EQ(rig["units"][1]["name"], "right");
  EXPECT_TRUE(rig["units"][0]["primary"].get<bool>());
  EXPECT_FALSE(rig["units"][1]["primary"].get<bool>());
  EXPECT_EQ(rig["units"][0]["device"], a["imu"]["device"]);
  EXPECT_EQ(rig["units"][1]["device"], b["imu"]["device"]);
  EXPECT_EQ(rig["units"][0]["type"], "auto");
  EXPECT_EQ(rig["units"][0]["unit_type"], "space4") << "auto: the type its frames carry";
  EXPECT_EQ(rig["units"][1]["type"], "space4");
  for (const auto& u : rig["units"]) EXPECT_TRUE(u["connected"].get<bool>()) << u.dump();
  EXPECT_EQ(rig["imu"]["name"], "left") << "imu is the primary unit";
  // =DR / ?BIT per unit at start-up: each answered its own BIT.
  ASSERT_TRUE(test::eventually(
      [&] {
        rig = c.get("/api/v1/rig").json();
        return rig["units"][0].value("bit_replies", 0) >= 1 && rig["units"][1].value("bit_replies", 0) >= 1;
      },
      10s, 50ms))
      << rig.dump(1);

  // One short noise run on both at once.
  const json run = run_noise(c, {{"duration_s", 3}});
  ASSERT_EQ(run.value("status", ""), "completed") << run.dump(1);
  const auto id = run["id"].get<std::int64_t>();
  const auto streams = c.get("/api/v1/runs/" + std::to_string(id) + "/streams").json();
  ASSERT_EQ(streams["streams"].size(), 2u) << streams.dump(1);
  EXPECT_EQ(streams["streams"][0]["stream"], 0);
  EXPECT_EQ(streams["streams"][0]["layout"]["unit_name"], "left") << "stream 0: the primary";
  EXPECT_EQ(streams["streams"][1]["stream"], 1);
  EXPECT_EQ(streams["streams"][1]["layout"]["unit_name"], "right");
  std::int64_t n0 = 0, n1 = 0;
  expect_lossless(id, 0, &n0);
  expect_lossless(id, 1, &n1);
  // Both recorded over the same wall interval at 200 Hz.
  EXPECT_GE(n0, 3 * 200);
  EXPECT_NEAR(static_cast<double>(n1), static_cast<double>(n0), 0.1 * static_cast<double>(n0));

  // Each unit's own counters: no loss, no CRC error; frames decoded = samples delivered.
  rig = c.get("/api/v1/rig").json();
  for (const auto& u : rig["units"]) {
    EXPECT_EQ(u["lost_samples"], 0) << u.dump();
    EXPECT_EQ(u["crc_errors"], 0) << u.dump();
    EXPECT_EQ(u["index_gaps"], 0) << u.dump();
    EXPECT_EQ(u["reconnects"], 0) << u.dump();
    EXPECT_EQ(u["frames"], u["samples"]) << u.dump();
  }
  // Both streams decode through the samples endpoint.
  for (int s = 0; s < 2; ++s) {
    auto r = c.get("/api/v1/runs/" + std::to_string(id) + "/samples?stream=" + std::to_string(s) +
                   "&channel=g1&max_points=10");
    ASSERT_EQ(r.status, 200) << r.body;
    const json j = r.json();
    ASSERT_FALSE(j["mean"].empty()) << j.dump();
    EXPECT_EQ(j["stream"], s);
  }
  // The run record names the units and which one ran the plan.
  const json rec = c.get("/api/v1/runs/" + std::to_string(id)).json();
  EXPECT_EQ(rec["rig_config"]["imu"]["name"], "left");
  ASSERT_EQ(rec["rig_config"]["units"].size(), 2u);
  // /metrics: a sample per unit.
  const std::string metrics = c.get("/metrics").body;
  EXPECT_NE(metrics.find("fogrig_imu_frames_total{unit=\"left\""), std::string::npos) << metrics;
  EXPECT_NE(metrics.find("fogrig_imu_frames_total{unit=\"right\""), std::string::npos) << metrics;

  // params.unit: the plan runs on "right" — it becomes stream 0 (what the pipelines read).
  const json run2 = run_noise(c, {{"duration_s", 2}, {"unit", "right"}});
  ASSERT_EQ(run2.value("status", ""), "completed") << run2.dump(1);
  EXPECT_EQ(run2["params"]["unit"], "right");
  const auto id2 = run2["id"].get<std::int64_t>();
  const auto streams2 = c.get("/api/v1/runs/" + std::to_string(id2) + "/streams").json();
  ASSERT_EQ(streams2["streams"].size(), 2u);
  EXPECT_EQ(streams2["streams"][0]["layout"]["unit_name"], "right");
  EXPECT_EQ(streams2["streams"][1]["layout"]["unit_name"], "left");
  expect_lossless(id2, 0);
  expect_lossless(id2, 1);
  // An unknown unit is refused, naming the parameter and the units.
  auto bad =
      c.post("/api/v1/runs", {{"procedure", "noise"}, {"params", {{"duration_s", 2}, {"unit", "middle"}}}});
  EXPECT_EQ(bad.status, 400) << bad.body;
  EXPECT_NE(bad.body.find("params.unit"), std::string::npos) << bad.body;
  EXPECT_NE(bad.body.find("left, right"), std::string::npos) << bad.body;
}

// kill -9 during a two-unit run on the second unit (params.unit), restart, resume over HTTP:
// both streams keep their numbers and names and continue after their last stored sample.
TEST_F(UnitsE2E, AResumedRunKeepsEveryUnitsStream) {
  const json a = start_sim();
  const json b = start_sim();
  const json config = {
      {"db", db_},
      {"units",
       {{{"name", "a"}, {"device", a["imu"]["device"]}}, {{"name", "b"}, {"device", b["imu"]["device"]}}}},
      {"http", {{"port", 0}}}};
  auto c = web::HttpClient::from_url(start_daemon(config));
  auto r =
      c.post("/api/v1/runs", {{"procedure", "noise"}, {"params", {{"duration_s", 3600}, {"unit", "b"}}}});
  ASSERT_EQ(r.status, 201) << r.body;
  const auto id = r.json().at("id").get<std::int64_t>();
  auto stored = [&](int stream) {
    storage::SampleReader reader(db_);
    for (const auto& s : reader.streams(id))
      if (s.stream == stream) return s.samples;
    return std::int64_t{0};
  };
  ASSERT_TRUE(test::eventually([&] { return stored(0) > 200 && stored(1) > 200; }, 20s, 20ms));
  daemon_->signal(SIGKILL);
  ASSERT_EQ(daemon_->wait(10s), std::optional<int>(128 + SIGKILL));
  const std::int64_t before0 = stored(0), before1 = stored(1);

  c = web::HttpClient::from_url(start_daemon(config));
  EXPECT_EQ(c.get("/api/v1/runs/" + std::to_string(id)).json()["status"], "interrupted");
  ASSERT_EQ(c.post("/api/v1/runs/" + std::to_string(id) + "/resume", json::object()).status, 202);
  ASSERT_TRUE(
      test::eventually([&] { return stored(0) > before0 + 200 && stored(1) > before1 + 200; }, 20s, 20ms))
      << stored(0) << " " << stored(1);
  EXPECT_EQ(c.post("/api/v1/runs/" + std::to_string(id) + "/stop", json::object()).status, 202);
  ASSERT_TRUE(test::eventually(
      [&] { return c.get("/api/v1/runs/" + std::to_string(id)).json()["status"] == "stopped"; }, 30s, 20ms));
  storage::SampleReader reader(db_);
  const auto streams = reader.streams(id);
  ASSERT_EQ(streams.size(), 2u);
  EXPECT_EQ(streams[0].layout.unit_name, "b") << "the plan's unit stays stream 0";
  EXPECT_EQ(streams[1].layout.unit_name, "a");
  for (const auto& s : streams) {
    const auto samples = reader.read(id, s.stream, s.first_index, s.last_index);
    EXPECT_EQ(static_cast<std::int64_t>(samples.size()), s.samples);
    for (std::size_t i = 1; i < samples.size(); ++i)
      ASSERT_LT(samples[i - 1].index, samples[i].index) << "stream " << s.stream;
    EXPECT_GT(s.samples, (s.stream == 0 ? before0 : before1) + 200) << "stream " << s.stream << " continued";
  }
}

TEST_F(UnitsE2E, LaunchVehicleUnitIsRecordedWithItsLayoutAndAnalysed) {
  const json ep = start_sim({{"imu", {{"unit", "launch-vehicle"}}}});
  // The single-unit config (type auto): the layout follows the frames on the line.
  const json config = {{"db", db_}, {"imu", {{"device", ep["imu"]["device"]}}}, {"http", {{"port", 0}}}};
  auto c = web::HttpClient::from_url(start_daemon(config));
  const json run = run_noise(c, {{"duration_s", 3}});
  ASSERT_EQ(run.value("status", ""), "completed") << run.dump(1);
  const auto id = run["id"].get<std::int64_t>();
  const std::string base = "/api/v1/runs/" + std::to_string(id);

  const auto streams = c.get(base + "/streams").json();
  ASSERT_EQ(streams["streams"].size(), 1u) << streams.dump(1);
  const json layout = streams["streams"][0]["layout"];
  EXPECT_EQ(layout["unit_type"], "lv6");
  EXPECT_DOUBLE_EQ(layout["rate_hz"].get<double>(), 800.0);
  EXPECT_EQ(layout["rate_channels"], 6);
  EXPECT_EQ(layout["temp_channels"], 1);
  EXPECT_EQ(layout["channel_names"], json({"g1", "g2", "g3", "a1", "a2", "a3"}));
  EXPECT_EQ(layout["unit_name"], "imu");
  std::int64_t n = 0;
  expect_lossless(id, 0, &n);
  EXPECT_GE(n, 3 * 800) << "800 Hz";
  EXPECT_LT(n, 3 * 800 * 3);

  // The noise pipeline: Allan coefficients for the 3 gyros only; the accelerometers in their
  // own units (noise density µg/√Hz, bias instability µg), beside the injected truth.
  const json results = c.get(base + "/results").json()["results"];
  ASSERT_EQ(results.size(), 1u) << results.dump();
  EXPECT_EQ(results[0]["pipeline"], "noise");
  const json noise = results[0]["result"];
  std::map<std::string, json> params;
  for (const auto& p : noise["parameters"]) params[p["name"].get<std::string>()] = p;
  for (const char* g : {"g1", "g2", "g3"}) {
    EXPECT_TRUE(params.count(std::string("N_") + g)) << noise.dump();
    EXPECT_EQ(params[std::string("N_") + g]["unit"], "deg/rth");
  }
  EXPECT_FALSE(params.count("N_g4")) << "the lv6 unit has 3 gyros";
  for (const char* a : {"a1", "a2", "a3"}) {
    ASSERT_TRUE(params.count(std::string("N_") + a)) << noise.dump();
    EXPECT_EQ(params[std::string("N_") + a]["unit"], "ug/rtHz");
    EXPECT_FALSE(params.count(std::string("Q_") + a)) << "no gyro coefficients for an accelerometer";
    // The simulator's accelerometer white noise: 25 µg/√Hz by default (fogrigd has no sim
    // config, so no truth in the result: the figure is checked here).
    const double density = params[std::string("N_") + a]["estimate"].get<double>();
    EXPECT_NEAR(density, 25.0, 5.0) << a;
  }
  EXPECT_TRUE(noise["diagnostics"]["accelerometers"].contains("a1"))
      << noise["diagnostics"].dump().substr(0, 500);

  // The samples endpoint: gyro channels in °/h, accelerometers in m/s² (level: a3 ≈ −g or +g).
  auto g = c.get(base + "/samples?channel=g1&max_points=4");
  ASSERT_EQ(g.status, 200) << g.body;
  EXPECT_EQ(g.json()["unit"], "deg/h");
  auto acc = c.get(base + "/samples?channel=a3&max_points=1");
  ASSERT_EQ(acc.status, 200) << acc.body;
  const json aj = acc.json();
  EXPECT_EQ(aj["unit"], "m/s^2");
  ASSERT_EQ(aj["mean"].size(), 1u) << aj.dump();
  EXPECT_NEAR(std::abs(aj["mean"][0].get<double>()), 9.8, 0.1) << aj.dump();
  EXPECT_EQ(c.get(base + "/samples?channel=g4").status, 200) << "positional alias g4 = a1";
  EXPECT_EQ(c.get(base + "/samples?channel=t2").status, 400) << "one temperature channel";

  // The export: the lv6 CSV columns.
  const auto [rc, out] = test::run_command(
      FOGRIG_CLI, {"export", "--run", std::to_string(id), "--db", db_, "--format", "csv", "--out", "-"}, 30s);
  ASSERT_EQ(rc, 0) << out;
  const std::string header = out.substr(0, out.find('\n'));
  EXPECT_NE(header.find("a1_mps2"), std::string::npos) << header;
  EXPECT_EQ(header.find("g4_dps"), std::string::npos) << header;
}

TEST_F(UnitsE2E, BadUnitsConfigNamesTheKey) {
  const std::vector<std::pair<json, std::string>> cases = {
      {{{"units", json::array()}}, "units: must be a non-empty array"},
      {{{"units", {{{"name", "a"}, {"device", "/dev/null"}, {"bauds", 9600}}}}},
       "units[0].bauds: unknown key"},
      {{{"units", {{{"device", "/dev/null"}}}}}, "units[0].name: is required"},
      {{{"units", {{{"name", "a"}}}}}, "units[0].device: is required"},
      {{{"units", {{{"name", "a b"}, {"device", "/dev/null"}}}}}, "units[0].name: must be 1..64 of"},
      {{{"units", {{{"name", "a"}, {"device", "/dev/null"}, {"type", "space"}}}}},
       "units[0].type: must be space4, lv6 or auto"},
      {{{"units", {{{"name", "a"}, {"device", "/dev/null"}}, {{"name", "a"}, {"device", "/dev/zero"}}}}},
       "units[1].name: duplicate unit name 'a'"},
      {{{"units", {{{"name", "a"}, {"device", "/dev/null"}}, {{"name", "b"}, {"device", "/dev/null"}}}}},
       "units[1].device: duplicate device /dev/null"},
      {{{"units", {{{"name", "a"}, {"device", "/dev/null"}}}}, {"imu", {{"device", "/dev/zero"}}}},
       "imu: give either"},
      {{{"units", {{{"name", "a"}, {"device", "/dev/null"}, {"rate_hz", 0}}}}},
       "units[0].rate_hz: must be > 0"},
  };
  for (const auto& [config, message] : cases) {
    test::ChildProcess d(FOGRIGD, {"--config", write_config(config)});
    const std::string out = d.read_all(20s);
    EXPECT_EQ(d.wait(10s), std::optional<int>(2)) << config.dump() << "\n" << out;
    EXPECT_NE(out.find("daemon config: " + message), std::string::npos) << config.dump() << "\n" << out;
  }
}

}  // namespace
}  // namespace fogrig
