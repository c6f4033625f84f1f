// End to end through the CLI: `fogrig demo --procedure acceptance` with a batch of four units on
// one virtual fixture (sim config `units`): the sheet's procedures run once, every run records
// all four serials, each unit gets its own acceptance from its stream of those runs — the unit with a gyro's
// scale factor beyond the sheet's limit fails naming that requirement, the unit with one at the limit gets a
// conditional verdict with a probability of conformance between 0 and 1 (when its estimate lies within U of
// the limit, as in 95 % of runs; else a plain verdict by the same rule), the others pass — certificates in
// three formats, and the API lists the four units. A small sheet (test/data/batch-acceptance-sheet.json) and
// short procedures keep it to seconds.
#include <gtest/gtest.h>
#include <signal.h>
#include <unistd.h>

#include <cmath>
#include <filesystem>
#include <fstream>
#include <regex>
#include <set>

#include "storage/acceptance_store.hpp"
#include "storage/run_store.hpp"
#include "storage/sample_store.hpp"
#include "storage/unit_store.hpp"
#include "test/child_process.hpp"
#include "web/client.hpp"

namespace fogrig {
namespace {

using nlohmann::json;
using namespace std::chrono_literals;

class DemoAcceptanceTest : public ::testing::Test {
 protected:
  void SetUp() override {
    dir_ = std::filesystem::temp_directory_path() /
           ("fogrig_demo_acceptance_e2e_" + std::to_string(::getpid()) + "_" +
            ::testing::UnitTest::GetInstance()->current_test_info()->name());
    std::filesystem::remove_all(dir_);
    std::filesystem::create_directories(dir_ / "certs");
    db_ = (dir_ / "batch.db").string();
    sim_config_ = (dir_ / "batch.json").string();
    // SIM-0003's gyro 2 has a scale-factor error of 3000 ppm, SIM-0004's exactly 1000 ppm: the
    // sheet allows ±1000.
    std::ofstream(sim_config_) << R"({"units": [{"serial": "SIM-0002"},
        {"serial": "SIM-0003", "gyros": [{}, {"sf_ppm": 3000}, {}, {}]},
        {"serial": "SIM-0004", "gyros": [{}, {"sf_ppm": 1000}, {}, {}]}]})";
  }
  void TearDown() override { std::filesystem::remove_all(dir_); }

  std::vector<std::string> demo_args(std::vector<std::string> extra) const {
    std::vector<std::string> a = {"demo",
                                  "--procedure",
                                  "acceptance",
                                  "--param",
                                  "spec=" + sheet_,
                                  "--param",
                                  "multiposition.positions=4",
                                  "--param",
                                  "multiposition.dwell_s=20",
                                  "--param",
                                  "rate-ladder.rates_dps=2,10",
                                  "--param",
                                  "rate-ladder.dwell_s=10",
                                  "--sim-config",
                                  sim_config_,
                                  "--db",
                                  db_,
                                  "--port",
                                  "0",
                                  "--quiet"};
    a.insert(a.end(), extra.begin(), extra.end());
    return a;
  }

  std::filesystem::path dir_;
  std::string db_, sim_config_;
  std::string sheet_ =
      (std::filesystem::path(FOGRIG_SOURCE_DIR) / "test" / "data" / "batch-acceptance-sheet.json").string();
};

TEST_F(DemoAcceptanceTest, ABatchOfFourUnitsGivesFourAcceptances) {
  const std::string key = (dir_ / "station.pem").string();
  auto [kc, kout] = test::run_command(FOGRIG_CLI, {"keygen", "--out", key}, 30s);
  ASSERT_EQ(kc, 0) << kout;

  test::ChildProcess demo(
      FOGRIG_CLI, demo_args({"--param", "key=" + key, "--param", "out=" + (dir_ / "certs").string()}));
  std::string out, url;
  const std::regex api(R"(API (http://127\.0\.0\.1:[0-9]+))");
  const auto deadline = std::chrono::steady_clock::now() + 180s;
  while (std::chrono::steady_clock::now() < deadline) {
    const auto line = demo.read_line(1s);
    if (!line) continue;
    out += *line + "\n";
    std::smatch m;
    if (url.empty() && std::regex_search(*line, m, api)) url = m[1];
    if (line->find("serving; Ctrl-C to stop") != std::string::npos) break;
  }
  ASSERT_NE(out.find("serving; Ctrl-C to stop"), std::string::npos) << out;
  ASSERT_FALSE(url.empty()) << out;

  // GET /api/v1/units: the four units the runs recorded.
  auto client = web::HttpClient::from_url(url);
  const json units = client.get("/api/v1/units").json();
  std::set<std::string> listed;
  for (const auto& u : units["units"]) listed.insert(u["serial"].get<std::string>());
  EXPECT_EQ(listed, (std::set<std::string>{"SIM-0001", "SIM-0002", "SIM-0003", "SIM-0004"})) << units.dump();
  demo.signal(SIGINT);
  const auto code = demo.wait(30s);
  ASSERT_TRUE(code.has_value());
  EXPECT_EQ(*code, 1) << "a unit failed: exit code 1\n" << out;
  // SIM-0004's outcome follows its conditional verdict (a conditional pass counts for this sheet).
  EXPECT_TRUE(std::regex_search(out, std::regex("acceptance: SIM-0001 pass \\(acceptance 1\\), SIM-0002 pass "
                                                "\\(acceptance 2\\), SIM-0003 fail \\(acceptance 3\\), "
                                                "SIM-0004 (pass|fail) \\(acceptance 4\\)")))
      << out;

  // The procedures ran once for the batch: 3 runs (2 multi-position turn-ons + 1 rate ladder),
  // each recording the four units, one stream each, and each stream judged by its own results.
  storage::UnitStore unit_store(db_);
  storage::SampleReader reader(db_);
  storage::RunStore run_store(db_);
  EXPECT_EQ(run_store.list_runs({}).size(), 3u);
  for (std::int64_t run = 1; run <= 3; ++run) {
    std::set<std::string> serials;
    for (const auto& u : unit_store.units_of_run(run)) serials.insert(u.serial);
    EXPECT_EQ(serials.size(), 4u) << "run " << run;
    EXPECT_EQ(reader.streams(run).size(), 4u) << "run " << run;
    std::set<int> judged;
    for (const auto& r : run_store.results(run)) judged.insert(r.stream);
    EXPECT_EQ(judged, (std::set<int>{0, 1, 2, 3})) << "run " << run;
  }

  // Four acceptances, each judged from its own unit's stream of the runs.
  storage::AcceptanceStore acceptances(db_);
  const auto all = acceptances.list({});
  ASSERT_EQ(all.size(), 4u);
  for (const auto& a : all) {
    const std::string serial = a.unit_serial;
    if (serial != "SIM-0004") {
      EXPECT_EQ(a.outcome, serial == "SIM-0003" ? "fail" : "pass") << serial;
    }
    ASSERT_EQ(a.runs.size(), 3u) << serial;
    for (const auto& rs : a.record["run_streams"]) {
      bool on_it = false;
      for (const auto& u : unit_store.units_of_run(rs["run"].get<std::int64_t>()))
        on_it = on_it || (u.serial == serial && u.stream == rs["stream"].get<int>());
      EXPECT_TRUE(on_it) << serial << " is the judged stream of its run " << rs.dump();
    }
    std::set<std::string> not_passed;
    for (const auto& m : a.record["measurements"]) {
      if (m["verdict"] != "pass")
        not_passed.insert(m["requirement"].get<std::string>() + "/" + m["parameter"].get<std::string>());
      if (serial != "SIM-0004" || m["parameter"] != "sf_g2") continue;
      // At the limit (1000 ppm injected): the estimate lies within U of it in 95 % of runs with
      // an honest standard error (k = 2), so the verdict is conditional and the probability of
      // conformance strictly between 0 and 1; the outcome follows it. In the other runs the
      // estimate is a plain pass or fail: the rule is checked on what was stated, and the truth
      // must still lie within 4 standard errors.
      const std::string v = m["verdict"];
      const double x = m["estimate"], se = m["std_error"], U = m["expanded_uncertainty"];
      EXPECT_LT(std::abs(x - 1000.0), 4.0 * se) << "the truth beyond 4 SE: " << m.dump();
      const bool near = std::abs(x - 1000.0) < U;
      if (near) {
        EXPECT_TRUE(v == "conditional_pass" || v == "conditional_fail") << m.dump();
        const double p = m["probability_of_conformance"];
        EXPECT_GT(p, 0.0) << m.dump();
        EXPECT_LT(p, 1.0) << m.dump();
      } else {
        EXPECT_EQ(v, x < 1000.0 ? "pass" : "fail") << m.dump();
      }
      EXPECT_EQ(a.outcome, (v == "conditional_pass" || v == "pass") ? "pass" : "fail") << a.record.dump();
    }
    if (serial == "SIM-0003")
      EXPECT_EQ(not_passed, (std::set<std::string>{"scale_factor/sf_g2"})) << a.record.dump();
    else if (serial == "SIM-0004")
      EXPECT_TRUE(not_passed.empty() || not_passed == std::set<std::string>{"scale_factor/sf_g2"})
          << a.record.dump();
    else
      EXPECT_TRUE(not_passed.empty()) << a.record.dump();
    for (const char* ext : {"json", "html", "pdf"}) {
      const auto cert = dir_ / "certs" / (serial + "-acceptance-" + std::to_string(a.id) + "." + ext);
      EXPECT_TRUE(std::filesystem::is_regular_file(cert)) << cert;
      EXPECT_GT(std::filesystem::file_size(cert), 500u) << cert;
    }
  }
  auto [vc, vout] = test::run_command(
      FOGRIG_CLI,
      {"verify", "--certificate", (dir_ / "certs" / "SIM-0003-acceptance-3.json").string(), "--db", db_},
      60s);
  EXPECT_EQ(vc, 0) << vout;
}

// One set of runs judges the whole batch: the four acceptances name the same runs, each on the
// stream that recorded its unit, and each unit's results carry its serial.
TEST_F(DemoAcceptanceTest, TheFourAcceptancesNameTheSameRuns) {
  auto [code, out] = test::run_command(FOGRIG_CLI, demo_args({"--exit"}), 300s);
  EXPECT_EQ(code, 1) << "a unit failed: exit code 1\n" << out;
  storage::AcceptanceStore acceptances(db_);
  const auto all = acceptances.list({});
  ASSERT_EQ(all.size(), 4u) << out;
  std::set<int> streams;
  for (const auto& a : all) {
    EXPECT_EQ(a.runs, all.front().runs) << a.unit_serial << " is judged from the same runs";
    const auto& rs = a.record["run_streams"];
    ASSERT_EQ(rs.size(), a.runs.size()) << a.record.dump();
    const int stream = rs[0]["stream"].get<int>();
    for (const auto& r : rs) EXPECT_EQ(r["stream"], stream) << a.unit_serial << ": one stream in every run";
    streams.insert(stream);
    storage::RunStore store(db_);
    for (const auto& r : store.results(a.runs.front(), stream))
      EXPECT_EQ(r.result["unit_serial"], a.unit_serial) << r.pipeline << " of stream " << stream;
  }
  EXPECT_EQ(streams, (std::set<int>{0, 1, 2, 3})) << "each unit its own stream";
  EXPECT_EQ(storage::RunStore(db_).list_runs({}).size(), all.front().runs.size()) << "no other run";
}

TEST_F(DemoAcceptanceTest, BadParamsAreRefusedBeforeTheRigStarts) {
  auto [c1, o1] = test::run_command(
      FOGRIG_CLI, {"demo", "--procedure", "acceptance", "--param", "spec=/nonexistent/sheet.json", "--exit"},
      30s);
  EXPECT_EQ(c1, 2) << o1;
  EXPECT_NE(o1.find("--param spec=/nonexistent/sheet.json"), std::string::npos) << o1;
  auto [c2, o2] = test::run_command(FOGRIG_CLI, demo_args({"--param", "serial=SIM-0009", "--exit"}), 30s);
  EXPECT_EQ(c2, 2) << o2;
  EXPECT_NE(
      o2.find("--param serial=SIM-0009: no such unit on the table (units: SIM-0001, SIM-0002, SIM-0003, "
              "SIM-0004)"),
      std::string::npos)
      << o2;
  auto [c3, o3] = test::run_command(FOGRIG_CLI, demo_args({"--param", "noise.duration_s=60", "--exit"}), 30s);
  EXPECT_EQ(c3, 2) << o3;
  EXPECT_NE(o3.find("noise is not a procedure of the sheet batch-test"), std::string::npos) << o3;
  EXPECT_FALSE(std::filesystem::exists(db_)) << "nothing ran";
}

}  // namespace
}  // namespace fogrig
