// End to end through the CLI: `fogrig demo` runs the noise procedure on the virtual rig (a
// real pty, the real daemon, SQLite, the pipeline, the HTTP server), and the results are
// checked against the truth the virtual rig injected.
#include <gtest/gtest.h>
#include <signal.h>
#include <unistd.h>

#include <cmath>
#include <filesystem>
#include <fstream>
#include <regex>

#include "storage/run_store.hpp"
#include "storage/sample_store.hpp"
#include "test/child_process.hpp"
#include "web/client.hpp"

namespace fogrig {
namespace {

using nlohmann::json;
using namespace std::chrono_literals;

class DemoTest : public ::testing::Test {
 protected:
  static void SetUpTestSuite() {
    dir_ = std::filesystem::temp_directory_path() / ("fogrig_demo_e2e_" + std::to_string(::getpid()));
    std::filesystem::remove_all(dir_);
    std::filesystem::create_directories(dir_);
  }
  static void TearDownTestSuite() { std::filesystem::remove_all(dir_); }
  static std::string db(const std::string& name) { return (dir_ / name).string(); }
  static std::filesystem::path dir_;
};
std::filesystem::path DemoTest::dir_;

const json* param(const json& result, const std::string& name) {
  for (const auto& p : result["parameters"])
    if (p["name"] == name) return &p;
  return nullptr;
}

TEST_F(DemoTest, NoiseRunRecordsEverySampleAndRecoversTheInjectedArw) {
  const std::string path = db("noise.db");
  // 900 s of rig time: the ADEV near τ = 1 s rests on ~180 000 terms, so N is good to a few %.
  auto [code, out] = test::run_command(
      FOGRIG_CLI, {"demo", "--param", "duration_s=900", "--exit", "--port", "0", "--db", path, "--quiet"},
      300s);
  ASSERT_EQ(code, 0) << out;
  EXPECT_NE(out.find("run 1 (noise) completed"), std::string::npos) << out;

  storage::RunStore store(path);
  const auto run = store.get_run(1);
  ASSERT_TRUE(run);
  EXPECT_EQ(run->status, storage::RunStatus::completed);
  ASSERT_TRUE(run->sim_config.is_object()) << "a simulated run stores its truth";
  const auto segs = store.segments(1);
  ASSERT_EQ(segs.size(), 1u);
  EXPECT_EQ(segs[0].label, "static");
  EXPECT_EQ(segs[0].last_sample - segs[0].first_sample + 1, 180000);
  // Lossless and complete: every sample of the segment is stored, with consecutive indices.
  storage::SampleReader reader(path);
  const auto samples = reader.read(1, 0, segs[0].first_sample, segs[0].last_sample);
  ASSERT_EQ(samples.size(), 180000u);
  for (std::size_t i = 1; i < samples.size(); ++i) ASSERT_EQ(samples[i].index, samples[i - 1].index + 1);

  const auto results = store.results(1);
  ASSERT_EQ(results.size(), 1u);
  EXPECT_EQ(results[0].pipeline, "noise");
  const json& r = results[0].result;
  for (int g = 1; g <= 4; ++g) {
    const json* n = param(r, "N_g" + std::to_string(g));
    ASSERT_NE(n, nullptr);
    ASSERT_TRUE(n->contains("truth"));
    const double truth = (*n)["truth"].get<double>(), est = (*n)["estimate"].get<double>();
    EXPECT_NEAR(est / truth, 1.0, 0.10) << "gyro " << g << ": N " << est << " vs injected " << truth;
  }

  // The same through `fogrig analyze noise --run` (the contract on stdout) and `fogrig runs`.
  auto [acode, aout] = test::run_command(
      FOGRIG_CLI, {"analyze", "noise", "--run", "1", "--db", path, "--json", "--no-store"}, 120s);
  ASSERT_EQ(acode, 0) << aout;
  const json a = json::parse(aout);
  EXPECT_EQ(a["pipeline"], "noise");
  EXPECT_EQ(a["run"], 1);
  ASSERT_NE(param(a, "K_g4"), nullptr);
  EXPECT_TRUE(param(a, "B_g2")->contains("truth"));
  auto [rcode, rout] = test::run_command(FOGRIG_CLI, {"runs", "--db", path, "--json"}, 30s);
  ASSERT_EQ(rcode, 0) << rout;
  EXPECT_EQ(json::parse(rout).at(0)["status"], "completed");

  // A second demo on the same database adds run 2.
  auto [code2, out2] = test::run_command(
      FOGRIG_CLI, {"demo", "--param", "duration_s=20", "--exit", "--port", "0", "--db", path, "--quiet"},
      120s);
  ASSERT_EQ(code2, 0) << out2;
  EXPECT_NE(out2.find("run 2 (noise) completed"), std::string::npos) << out2;
}

TEST_F(DemoTest, ServesTheApiUntilInterrupted) {
  const std::string token_file = db("tokens.json");
  test::ChildProcess demo(FOGRIG_CLI, {"demo", "--param", "duration_s=30", "--port", "0", "--db",
                                       db("serve.db"), "--quiet", "--token-file", token_file});
  std::string url;
  const std::regex api_line(R"(^API: (http://[0-9.]+:[0-9]+)/)");
  for (int i = 0; i < 100 && url.empty(); ++i) {
    auto line = demo.read_line(60s);
    ASSERT_TRUE(line) << "demo ended before printing its API URL";
    std::smatch m;
    if (std::regex_search(*line, m, api_line)) url = m[1];
  }
  ASSERT_FALSE(url.empty());
  auto client = web::HttpClient::from_url(url);
  auto health = client.get("/api/v1/health");
  EXPECT_EQ(health.status, 200);
  EXPECT_EQ(health.json()["status"], "ok");
  // The demo's API needs its tokens: fresh ones in a file only the user can read.
  EXPECT_EQ(client.get("/api/v1/runs").status, 401);
  EXPECT_EQ(std::filesystem::status(token_file).permissions() & std::filesystem::perms::all,
            std::filesystem::perms::owner_read | std::filesystem::perms::owner_write);
  std::ifstream tf(token_file);
  const json tokens = json::parse(tf);
  ASSERT_EQ(tokens["viewer"].get<std::string>().size(), 64u);
  ASSERT_NE(tokens["viewer"], tokens["operator"]);
  client.set_bearer_token(tokens["viewer"].get<std::string>());
  EXPECT_EQ(client.post("/api/v1/runs/1/stop", json::object()).status, 403) << "a viewer cannot control";
  auto runs = client.get("/api/v1/runs");
  ASSERT_EQ(runs.status, 200) << runs.body;
  auto results = client.get("/api/v1/runs/1/results");
  ASSERT_EQ(results.status, 200) << results.body;
  EXPECT_NE(results.body.find("N_g1"), std::string::npos);
  auto samples = client.get("/api/v1/runs/1/samples?channel=g3&max_points=100");
  ASSERT_EQ(samples.status, 200) << samples.body;
  auto missing = client.get("/api/v1/runs/99");
  EXPECT_EQ(missing.status, 404);
  // The demo serves the shipped sheets by name (the operator page's "start an acceptance"): an
  // unknown name lists them; the turn-on sheet loads and is judged against the unit's runs, of
  // which there is only the noise run (so nothing is stored).
  client.set_bearer_token(tokens["operator"].get<std::string>());
  auto unknown = client.post("/api/v1/acceptances", {{"unit_serial", "SIM-0001"}, {"spec", "no-such-sheet"}});
  ASSERT_EQ(unknown.status, 400) << unknown.body;
  EXPECT_EQ(unknown.json()["error"]["field"], "spec") << unknown.body;
  EXPECT_NE(unknown.body.find("space-4fog-turn-on"), std::string::npos) << unknown.body;
  auto judged =
      client.post("/api/v1/acceptances", {{"unit_serial", "SIM-0001"}, {"spec", "space-4fog-turn-on"}});
  ASSERT_EQ(judged.status, 400) << judged.body;
  EXPECT_EQ(judged.json()["error"]["field"], "unit_serial") << judged.body;
  EXPECT_NE(judged.body.find("needs a completed multiposition run of this unit"), std::string::npos)
      << judged.body;
  demo.signal(SIGINT);
  EXPECT_EQ(demo.wait(20s), std::optional<int>(0));
}

TEST_F(DemoTest, BadInputIsAClearErrorNamingTheProblem) {
  auto [code, out] = test::run_command(
      FOGRIG_CLI, {"demo", "--param", "duration_s=-1", "--exit", "--db", db("bad.db")}, 30s);
  EXPECT_EQ(code, 2);
  EXPECT_NE(out.find("params.duration_s"), std::string::npos) << out;
  std::tie(code, out) =
      test::run_command(FOGRIG_CLI, {"demo", "--procedure", "levitate", "--exit", "--db", db("bad.db")}, 30s);
  EXPECT_EQ(code, 2);
  EXPECT_NE(out.find("unknown procedure 'levitate'"), std::string::npos) << out;
  const std::string cfg = (dir_ / "bad_sim.json").string();
  {
    std::ofstream f(cfg);
    f << R"({"site": {"lat_deg": 50.0, "lat_dgr": 50.0}})";
  }
  std::tie(code, out) =
      test::run_command(FOGRIG_CLI, {"demo", "--sim-config", cfg, "--exit", "--db", db("bad.db")}, 30s);
  EXPECT_EQ(code, 2);
  EXPECT_NE(out.find("site.lat_dgr"), std::string::npos) << out;
  EXPECT_FALSE(std::filesystem::exists(db("bad.db"))) << "nothing is created for a rejected demo";
}

// The daemon knows ψ0 from the rig's survey only: the demo hands it the truth plus an error
// drawn with turntable.survey_error_arcsec from the seed, and the run's rig config (what the
// pipelines use, beside the site) records that surveyed value; the sim config keeps the truth.
TEST_F(DemoTest, TheDaemonGetsTheSurveyedZeroAzimuthNotTheTruth) {
  const std::string cfg = (dir_ / "survey_sim.json").string();
  {
    std::ofstream f(cfg);
    f << R"({"seed": 7, "site": {"lat_deg": 45.5}, "turntable": {"zero_azimuth_deg": 25, "survey_error_arcsec": 30}})";
  }
  const std::string path = db("survey.db");
  auto [code, out] =
      test::run_command(FOGRIG_CLI,
                        {"demo", "--procedure", "multiposition", "--param", "positions=2", "--param",
                         "dwell_s=2", "--sim-config", cfg, "--exit", "--port", "0", "--db", path, "--quiet"},
                        300s);
  ASSERT_EQ(code, 0) << out;
  std::smatch m;
  ASSERT_TRUE(std::regex_search(
      out, m,
      std::regex(
          R"(surveyed ψ0 (-?[0-9.]+)° handed to the daemon \(true 25\.000000°, survey error ([-+][0-9.]+)″, σ 30″\))")))
      << out;
  const double surveyed = std::stod(m[1]), error_arcsec = std::stod(m[2]);
  EXPECT_NE(error_arcsec, 0.0);
  EXPECT_LT(std::abs(error_arcsec), 6 * 30.0);
  EXPECT_NEAR((surveyed - 25.0) * 3600.0, error_arcsec, 0.01);
  storage::RunStore store(path);
  const auto run = store.get_run(1);
  ASSERT_TRUE(run);
  EXPECT_NEAR(run->rig_config["turntable"]["zero_azimuth_deg"].get<double>(), surveyed, 1e-6);
  EXPECT_EQ(run->rig_config["site"]["lat_deg"], 45.5) << "the site is the rig's config too";
  EXPECT_EQ(run->rig_config["turntable"]["wobble_arcsec"], 1.0) << "the virtual table's specification";
  EXPECT_EQ(run->sim_config["turntable"]["zero_azimuth_deg"], 25.0) << "the truth stays the sim's";
  // The same seed gives the same survey.
  auto [code2, out2] = test::run_command(
      FOGRIG_CLI,
      {"demo", "--procedure", "multiposition", "--param", "positions=2", "--param", "dwell_s=2",
       "--sim-config", cfg, "--exit", "--port", "0", "--db", db("survey2.db"), "--quiet"},
      300s);
  ASSERT_EQ(code2, 0) << out2;
  EXPECT_NE(out2.find(m[0].str()), std::string::npos) << out2;
}

}  // namespace
}  // namespace fogrig
