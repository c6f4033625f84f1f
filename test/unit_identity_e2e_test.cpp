// End to end: the unit's identity (?ID) through `fogrig sim` and fogrigd. The daemon records
// which unit is on the table with each run's stream (GET /api/v1/units, `fogrig units`), refuses
// a run whose unit_serial disagrees with the unit (400 naming both serials), and needs the serial
// in the request for a unit that reports no identity (400 naming the unit).
#include <gtest/gtest.h>
#include <signal.h>
#include <unistd.h>

#include <filesystem>
#include <fstream>

#include "test/child_process.hpp"
#include "web/client.hpp"

namespace fogrig {
namespace {

using nlohmann::json;
using namespace std::chrono_literals;

class UnitIdentityE2E : public ::testing::Test {
 protected:
  void SetUp() override {
    dir_ = std::filesystem::temp_directory_path() /
           ("fogrig_unit_id_" + std::to_string(::getpid()) + "_" +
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

  json start_sim(const json& sim_config) {
    const auto path = (dir_ / ("sim" + std::to_string(sims_.size()) + ".json")).string();
    std::ofstream(path) << sim_config.dump();
    sims_.push_back(std::make_unique<test::ChildProcess>(
        FOGRIG_CLI, std::vector<std::string>{"sim", "--free-ports", "--speed", "1", "--sim-config", path}));
    auto line = sims_.back()->read_line(30s);
    if (!line) throw std::runtime_error("fogrig sim printed no endpoints line");
    return json::parse(*line);
  }

  std::string start_daemon(const json& config) {
    const auto path = (dir_ / "fogrigd.json").string();
    std::ofstream(path) << config.dump(2);
    const std::string url = test::start_daemon(FOGRIGD, path, daemon_);
    if (url.empty()) throw std::runtime_error("fogrigd did not start");
    return url;
  }

  // Waits until the run is final and returns its record.
  static json wait_final(web::HttpClient& c, std::int64_t id) {
    json run;
    test::eventually(
        [&] {
          run = c.get("/api/v1/runs/" + std::to_string(id)).json();
          const std::string st = run.value("status", "");
          return st != "running" && st != "planned" && st != "paused";
        },
        60s, 50ms);
    return run;
  }

  static json error_of(const web::ClientResponse& r) { return r.json().value("error", json::object()); }

  std::filesystem::path dir_;
  std::string db_;
  std::vector<std::unique_ptr<test::ChildProcess>> sims_;
  std::unique_ptr<test::ChildProcess> daemon_;
};

TEST_F(UnitIdentityE2E, IdentityIsRecordedWithTheRunAndAWrongSerialIsRefused) {
  const json ep = start_sim(
      {{"imu", {{"serial", "FOG-000142"}, {"part_number", "IMU-4F-200"}, {"hardware_revision", "C"}}}});
  auto c = web::HttpClient::from_url(
      start_daemon({{"db", db_}, {"imu", {{"device", ep["imu"]["device"]}}}, {"http", {{"port", 0}}}}));

  // Asked at start-up: GET /api/v1/rig shows it and the units table has it.
  json rig;
  ASSERT_TRUE(test::eventually(
      [&] {
        rig = c.get("/api/v1/rig").json();
        return rig["imu"]["identity"].is_object();
      },
      20s, 50ms))
      << rig.dump(1);
  EXPECT_EQ(rig["imu"]["identity"]["serial"], "FOG-000142");
  EXPECT_EQ(rig["imu"]["identity"]["part_number"], "IMU-4F-200");
  EXPECT_EQ(rig["imu"]["identity"]["hardware_revision"], "C");
  EXPECT_EQ(rig["imu"]["identity"]["firmware"], "1.2.3");
  json units = c.get("/api/v1/units").json();
  ASSERT_EQ(units["units"].size(), 1u) << units.dump(1);
  EXPECT_EQ(units["units"][0]["serial"], "FOG-000142");
  EXPECT_EQ(units["units"][0]["unit_type"], "space4");
  EXPECT_EQ(units["units"][0]["run_count"], 0);

  // The wrong unit on the table: refused, naming both serials; no run is created.
  const auto wrong =
      c.post("/api/v1/runs",
             {{"procedure", "noise"}, {"params", {{"duration_s", 2}}}, {"unit_serial", "FOG-000999"}});
  ASSERT_EQ(wrong.status, 400) << wrong.body;
  EXPECT_EQ(error_of(wrong)["field"], "unit_serial");
  const std::string msg = error_of(wrong).value("message", "");
  EXPECT_NE(msg.find("FOG-000999"), std::string::npos) << msg;
  EXPECT_NE(msg.find("FOG-000142"), std::string::npos) << msg;
  EXPECT_TRUE(c.get("/api/v1/runs").json()["runs"].empty());
  const auto typed = c.post("/api/v1/runs", {{"procedure", "noise"}, {"unit_serial", 142}});
  EXPECT_EQ(typed.status, 400);
  EXPECT_EQ(error_of(typed)["field"], "unit_serial");

  // The right serial, and no serial at all (the unit's own reply is enough): both run.
  const auto ok =
      c.post("/api/v1/runs",
             {{"procedure", "noise"}, {"params", {{"duration_s", 2}}}, {"unit_serial", "FOG-000142"}});
  ASSERT_EQ(ok.status, 201) << ok.body;
  const auto id = ok.json()["id"].get<std::int64_t>();
  EXPECT_EQ(wait_final(c, id).value("status", ""), "completed");
  const auto ok2 = c.post("/api/v1/runs", {{"procedure", "noise"}, {"params", {{"duration_s", 1}}}});
  ASSERT_EQ(ok2.status, 201) << ok2.body;
  const auto id2 = ok2.json()["id"].get<std::int64_t>();
  EXPECT_EQ(wait_final(c, id2).value("status", ""), "completed");

  const auto unit = c.get("/api/v1/units/FOG-000142");
  ASSERT_EQ(unit.status, 200) << unit.body;
  const json u = unit.json();
  EXPECT_EQ(u["run_count"], 2);
  ASSERT_EQ(u["runs"].size(), 2u) << u.dump(1);
  EXPECT_EQ(u["runs"][0]["run_id"], id2);  // newest first
  EXPECT_EQ(u["runs"][1]["run_id"], id);
  EXPECT_EQ(u["runs"][1]["stream"], 0);
  EXPECT_EQ(u["runs"][1]["unit_name"], "imu");
  EXPECT_EQ(u["runs"][1]["source"], "reported");
  EXPECT_EQ(u["runs"][1]["procedure"], "noise");
  EXPECT_EQ(c.get("/api/v1/units/NOBODY").status, 404);
  // The unit checked at the run's start is an event of the run.
  const json events = c.get("/api/v1/runs/" + std::to_string(id) + "/events").json();
  bool identity_event = false;
  for (const auto& e : events["events"])
    identity_event =
        identity_event ||
        e.value("message", "").find("unit imu on stream 0: serial FOG-000142") != std::string::npos;
  EXPECT_TRUE(identity_event) << events.dump(1);

  // fogrig units lists it (the daemon still running: WAL readers are fine).
  const auto [rc, out] = test::run_command(FOGRIG_CLI, {"units", "--db", db_, "--json"}, 30s);
  ASSERT_EQ(rc, 0) << out;
  const json listed = json::parse(out);
  ASSERT_EQ(listed.size(), 1u) << out;
  EXPECT_EQ(listed[0]["serial"], "FOG-000142");
  EXPECT_EQ(listed[0]["part_number"], "IMU-4F-200");
  EXPECT_EQ(listed[0]["run_count"], 2);
  const auto [rc2, table] = test::run_command(FOGRIG_CLI, {"units", "--db", db_}, 30s);
  EXPECT_EQ(rc2, 0);
  EXPECT_NE(table.find("FOG-000142"), std::string::npos) << table;
  EXPECT_NE(table.find("IMU-4F-200"), std::string::npos) << table;
  const auto [rc3, one] =
      test::run_command(FOGRIG_CLI, {"units", "--db", db_, "--serial", "FOG-000142"}, 30s);
  EXPECT_EQ(rc3, 0);
  EXPECT_NE(one.find("reported"), std::string::npos) << one;
}

// Two units under test in one run: one reports no identity (its firmware does not know ?ID), the
// other does. The first needs its serial in the request; each stream is linked to its unit.
TEST_F(UnitIdentityE2E, SeveralUnitsAndAUnitWithoutIdentity) {
  const json a = start_sim({{"imu", {{"serial", ""}}}, {"seed", 1}});
  const json b = start_sim({{"imu", {{"serial", "SN-B"}}}, {"seed", 2}});
  auto c = web::HttpClient::from_url(start_daemon({{"db", db_},
                                                   {"units",
                                                    {{{"name", "left"}, {"device", a["imu"]["device"]}},
                                                     {{"name", "right"}, {"device", b["imu"]["device"]}}}},
                                                   {"http", {{"port", 0}}}}));
  ASSERT_TRUE(test::eventually(
      [&] { return c.get("/api/v1/rig").json()["units"][1]["identity"].is_object(); }, 20s, 50ms));
  const json noise = {{"duration_s", 2}};

  auto r = c.post("/api/v1/runs", {{"procedure", "noise"}, {"params", noise}});
  ASSERT_EQ(r.status, 400) << r.body;
  EXPECT_EQ(error_of(r)["field"], "unit_serial");
  EXPECT_NE(error_of(r).value("message", "").find("unit left"), std::string::npos) << r.body;
  EXPECT_NE(error_of(r).value("message", "").find("no reply to ?ID"), std::string::npos) << r.body;

  r = c.post("/api/v1/runs", {{"procedure", "noise"},
                              {"params", noise},
                              {"unit_serial", "SN-A"},
                              {"unit_serials", {{"right", "SN-WRONG"}}}});
  ASSERT_EQ(r.status, 400) << r.body;
  EXPECT_EQ(error_of(r)["field"], "unit_serials.right");
  EXPECT_NE(error_of(r).value("message", "").find("SN-WRONG"), std::string::npos) << r.body;
  EXPECT_NE(error_of(r).value("message", "").find("'SN-B'"), std::string::npos) << r.body;

  r = c.post("/api/v1/runs",
             {{"procedure", "noise"}, {"params", noise}, {"unit_serials", {{"middle", "X"}}}});
  ASSERT_EQ(r.status, 400) << r.body;
  EXPECT_EQ(error_of(r)["field"], "unit_serials.middle");

  r = c.post(
      "/api/v1/runs",
      {{"procedure", "noise"}, {"params", noise}, {"unit_serials", {{"left", "SN-A"}, {"right", "SN-B"}}}});
  ASSERT_EQ(r.status, 201) << r.body;
  const auto id = r.json()["id"].get<std::int64_t>();
  EXPECT_EQ(wait_final(c, id).value("status", ""), "completed");

  const json ua = c.get("/api/v1/units/SN-A").json();
  ASSERT_EQ(ua["runs"].size(), 1u) << ua.dump(1);
  EXPECT_EQ(ua["runs"][0]["stream"], 0);
  EXPECT_EQ(ua["runs"][0]["unit_name"], "left");
  EXPECT_EQ(ua["runs"][0]["source"], "request");
  EXPECT_EQ(ua["part_number"], "");
  const json ub = c.get("/api/v1/units/SN-B").json();
  ASSERT_EQ(ub["runs"].size(), 1u) << ub.dump(1);
  EXPECT_EQ(ub["runs"][0]["stream"], 1);
  EXPECT_EQ(ub["runs"][0]["unit_name"], "right");
  EXPECT_EQ(ub["runs"][0]["source"], "reported");
  EXPECT_EQ(ub["part_number"], "FOG-S4-200");
  EXPECT_EQ(c.get("/api/v1/units").json()["units"].size(), 2u);
}

}  // namespace
}  // namespace fogrig
