// End to end over HTTP: fogrigd on the virtual rig (`fogrig sim`) records a short noise run of
// the emulated unit; POST /api/v1/acceptances judges it against a sheet of the daemon's specs
// directory (acceptance.specs_dir) and stores it; GET returns it; the daemon issues its
// certificate in the three formats with its station key (station.key) — the PDF read back with
// pdftotext, the JSON verified by `fogrig verify` against the station's public key and the
// database. Then a daemon whose equipment is overdue refuses the acceptance naming the item and
// stores nothing, without a key it serves no certificate, and with a bad key it does not start.
#include <gtest/gtest.h>
#include <signal.h>
#include <unistd.h>

#include <filesystem>
#include <fstream>
#include <map>

#include "core/sha256.hpp"
#include "storage/acceptance_store.hpp"
#include "test/child_process.hpp"
#include "web/auth.hpp"
#include "web/client.hpp"

namespace fogrig {
namespace {

using nlohmann::json;
using namespace std::chrono_literals;

class AcceptanceApiE2E : public ::testing::Test {
 protected:
  void SetUp() override {
    dir_ = std::filesystem::temp_directory_path() /
           ("fogrig_accept_api_" + std::to_string(::getpid()) + "_" +
            ::testing::UnitTest::GetInstance()->current_test_info()->name());
    std::filesystem::remove_all(dir_);
    std::filesystem::create_directories(dir_ / "specs");
    db_ = (dir_ / "a.db").string();
  }
  void TearDown() override {
    stop_daemon();
    sim_.reset();
    std::filesystem::remove_all(dir_);
  }
  void stop_daemon() {
    if (daemon_) {
      daemon_->signal(SIGTERM);
      daemon_->wait(20s);
    }
    daemon_.reset();
  }
  std::string start_daemon(const json& config) {
    const auto path = (dir_ / "fogrigd.json").string();
    std::ofstream(path) << config.dump(2);
    std::string url = test::start_daemon(FOGRIGD, path, daemon_);
    if (url.empty()) throw std::runtime_error("fogrigd did not start");
    return url;
  }
  std::pair<int, std::string> fogrig(const std::vector<std::string>& args) {
    return test::run_command(FOGRIG_CLI, args, 60s);
  }

  std::filesystem::path dir_;
  std::string db_;
  std::unique_ptr<test::ChildProcess> sim_, daemon_;
};

TEST_F(AcceptanceApiE2E, PostGetAndTheDaemonsSignedCertificateInThreeFormats) {
  const std::string token = web::random_token();
  sim_ = std::make_unique<test::ChildProcess>(
      FOGRIG_CLI, std::vector<std::string>{"sim", "--free-ports", "--speed", "1"});
  const auto line = sim_->read_line(30s);
  ASSERT_TRUE(line) << "fogrig sim printed no endpoints line";
  const json sim = json::parse(*line);
  const std::string key = (dir_ / "station.pem").string();
  auto [kc, kout] = fogrig({"keygen", "--out", key});
  ASSERT_EQ(kc, 0) << kout;
  // A sheet of one quick procedure, with limits a healthy unit meets after a few seconds.
  std::ofstream((dir_ / "specs" / "noise-quick.json").string())
      << json{{"name", "noise-quick"},
              {"version", "1.0"},
              {"part_numbers", {"FOG-S4-200"}},
              {"procedures", {"noise"}},
              {"decision_rule", "simple"},
              {"requirements",
               {{{"id", "angle_random_walk"}, {"parameter", "N_g*"}, {"unit", "deg/rth"}, {"max", 1.0}}}}}
             .dump(2);
  json config = {
      {"db", db_},
      {"imu", {{"device", sim["imu"]["device"]}, {"baud", sim["imu"]["baud"]}}},
      {"http", {{"port", 0}}},
      {"rig", {{"name", "Rig A"}, {"site", {{"name", "Lab 2"}, {"lat_deg", 43.6}, {"lon_deg", 1.44}}}}},
      {"station", {{"id", "rigA"}, {"key", key}}},
      {"acceptance", {{"specs_dir", (dir_ / "specs").string()}}},
      {"equipment",
       {{{"kind", "reference"}, {"model", "FOG-R"}, {"serial", "R-9"}, {"calibration_due", "2099-12-31"}}}},
      // The operator's token: the acceptance and its certificate name it (authorised_token).
      {"auth",
       {{"tokens", {{{"name", "qa-station"}, {"role", "operator"}, {"sha256", core::sha256_hex(token)}}}}}}};
  auto c = web::HttpClient::from_url(start_daemon(config));
  c.set_bearer_token(token);

  auto r = c.post("/api/v1/runs", {{"procedure", "noise"}, {"params", {{"duration_s", 3}}}});
  ASSERT_EQ(r.status, 201) << r.body;
  const auto run = r.json()["id"].get<std::int64_t>();
  ASSERT_TRUE(test::eventually(
      [&] { return c.get("/api/v1/runs/" + std::to_string(run)).json().value("status", "") == "completed"; },
      60s, 50ms));
  ASSERT_TRUE(test::eventually(
      [&] { return !c.get("/api/v1/runs/" + std::to_string(run) + "/results").json()["results"].empty(); },
      30s, 50ms));
  const json units = c.get("/api/v1/units").json()["units"];
  ASSERT_EQ(units.size(), 1u) << units.dump();
  const std::string serial = units[0]["serial"];

  // Bad input: 400 naming the field, nothing stored.
  for (const auto& [body, field] : std::vector<std::pair<json, std::string>>{
           {{{"unit_serial", "SN-NONE"}, {"spec", "noise-quick"}}, "unit_serial"},
           {{{"unit_serial", serial}, {"spec", "no-such-sheet"}}, "spec"},
           {{{"unit_serial", serial}, {"spec", "noise-quick"}, {"runs", {run + 100}}}, "runs"},
           {{{"unit_serial", serial}, {"spec_sheet", {{"name", "x"}}}}, "spec_sheet.version"}}) {
    const auto bad = c.post("/api/v1/acceptances", body);
    EXPECT_EQ(bad.status, 400) << body.dump() << ": " << bad.body;
    EXPECT_EQ(bad.json()["error"].value("field", ""), field) << bad.body;
  }
  EXPECT_EQ(c.get("/api/v1/acceptances").json()["acceptances"].size(), 0u);

  r = c.post("/api/v1/acceptances",
             {{"unit_serial", serial}, {"spec", "noise-quick"}, {"authorised_by", "QA"}});
  ASSERT_EQ(r.status, 201) << r.body;
  const json rec = r.json();
  EXPECT_EQ(rec["outcome"], "pass") << rec.dump(1);
  EXPECT_EQ(rec["runs"], json::array({run}));
  EXPECT_EQ(rec["spec"]["name"], "noise-quick");
  EXPECT_EQ(rec["authorised_by"], "QA");
  EXPECT_EQ(rec["authorised_token"], "qa-station") << "the token that posted it, whatever authorised_by says";
  ASSERT_EQ(rec["equipment"].size(), 1u);
  const std::string id = std::to_string(rec["id"].get<std::int64_t>());
  EXPECT_EQ(r.header("Location"), "/api/v1/acceptances/" + id);
  EXPECT_EQ(c.get("/api/v1/acceptances/" + id).json(), rec);
  EXPECT_EQ(c.get("/api/v1/acceptances?unit=" + serial + "&outcome=pass").json()["acceptances"].size(), 1u);
  const json unit = c.get("/api/v1/units/" + serial).json();
  ASSERT_EQ(unit["acceptances"].size(), 1u) << unit.dump();
  EXPECT_EQ(unit["requirements"].size(), 4u) << "N_g1..N_g4";
  EXPECT_EQ(unit["requirements"][0]["history"][0]["acceptance_id"], rec["id"]);

  std::string cert_id;
  std::map<std::string, std::pair<std::string, std::string>> handed_out;  // format -> (id, bytes)
  for (const std::string f : {"json", "html", "pdf"}) {
    const auto cr = c.get(std::string("/api/v1/acceptances/").append(id).append("/certificate.").append(f));
    ASSERT_EQ(cr.status, 200) << f << ": " << cr.body.substr(0, 300);
    const std::string want = f == "pdf"    ? "application/pdf"
                             : f == "html" ? "text/html; charset=utf-8"
                                           : "application/json";
    EXPECT_EQ(cr.header("Content-Type"), want);
    const std::string cd = cr.header("Content-Disposition");
    EXPECT_NE(cd.find("filename=\"FRC-rigA-" + id + "-"), std::string::npos) << cd;
    EXPECT_NE(cd.find("." + f + "\""), std::string::npos) << cd;
    std::ofstream((dir_ / ("cert." + f)).string(), std::ios::binary) << cr.body;
    const auto from = cd.find("filename=\"") + 10;
    handed_out[f] = {cd.substr(from, cd.rfind('.') - from), cr.body};
    if (f == "json") {
      cert_id = json::parse(cr.body)["certificate_id"];
      EXPECT_EQ(json::parse(cr.body)["authorised_token"], "qa-station");
      EXPECT_NE(cr.body.find("R-9"), std::string::npos) << "the equipment used is listed";
    }
  }
  EXPECT_EQ(cert_id.rfind("FRC-rigA-" + id + "-", 0), 0u) << cert_id;
  auto [tc, text] = test::run_command("/usr/bin/pdftotext", {(dir_ / "cert.pdf").string(), "-"}, 30s);
  ASSERT_EQ(tc, 0) << text;
  EXPECT_NE(text.find(serial), std::string::npos) << text;
  EXPECT_NE(text.find("N_g1"), std::string::npos) << text;
  EXPECT_NE(text.find("Signed in with token"), std::string::npos) << text;
  EXPECT_NE(text.find("qa-station"), std::string::npos) << text;
  // The daemon's certificate verifies with the station's public key and the database.
  const std::string pub = (dir_ / "station.pub.pem").string();  // keygen wrote it beside the key
  ASSERT_TRUE(std::filesystem::exists(pub));
  auto [vc, vout] =
      fogrig({"verify", "--certificate", (dir_ / "cert.json").string(), "--db", db_, "--public-key", pub});
  EXPECT_EQ(vc, 0) << vout;
  EXPECT_NE(vout.find("verified"), std::string::npos) << vout;
  EXPECT_EQ(c.get("/api/v1/acceptances/999/certificate.pdf").status, 404);
  // Each certificate handed out was recorded: listed, and served again by its id as the same bytes.
  const json listing = c.get("/api/v1/acceptances/" + id + "/certificates").json();
  EXPECT_EQ(listing["issuing"], true) << "a station key";
  const json& issued = listing["certificates"];
  ASSERT_GE(issued.size(), 1u) << issued.dump();
  EXPECT_LE(issued.size(), 3u) << "one per issue second";
  EXPECT_EQ(issued[0]["acceptance_id"].get<std::int64_t>(), rec["id"].get<std::int64_t>());
  for (const auto& [f, got] : handed_out) {
    bool listed = false;
    for (const auto& e : issued) listed = listed || e["certificate_id"] == got.first;
    EXPECT_TRUE(listed) << got.first;
    const auto again = c.get("/api/v1/certificates/" + got.first + "." + f);
    ASSERT_EQ(again.status, 200) << f << ": " << again.body.substr(0, 300);
    EXPECT_TRUE(again.body == got.second) << f << ": served again, not the bytes handed out";
  }
  EXPECT_EQ(c.get("/api/v1/certificates/FRC-rigA-999-20200101T000000Z.pdf").status, 404);
  const auto unknown = c.get("/api/v1/acceptances/999/certificates");
  EXPECT_EQ(unknown.status, 404);
  EXPECT_EQ(unknown.json()["error"]["field"], "id");

  // The same station with its reference unit overdue and no key: refused, nothing stored.
  stop_daemon();
  config["equipment"][0]["calibration_due"] = "2020-01-31";
  config.erase("station");
  c = web::HttpClient::from_url(start_daemon(config));
  c.set_bearer_token(token);
  r = c.post("/api/v1/acceptances", {{"unit_serial", serial}, {"spec", "noise-quick"}});
  EXPECT_EQ(r.status, 400) << r.body;
  EXPECT_EQ(r.json()["error"].value("field", ""), "equipment") << r.body;
  EXPECT_NE(r.body.find("FOG-R s/n R-9 (calibration due 2020-01-31)"), std::string::npos) << r.body;
  EXPECT_EQ(storage::AcceptanceStore(db_).count(), 1);
  EXPECT_EQ(c.get("/api/v1/acceptances/" + id + "/certificate.json").status, 404) << "no key, no certificate";
  // … but the certificates issued before are served still: no key is needed to serve them again.
  EXPECT_EQ(c.get("/api/v1/acceptances/" + id + "/certificates").json()["certificates"], issued);
  EXPECT_EQ(c.get("/api/v1/acceptances/" + id + "/certificates").json()["issuing"], false);
  EXPECT_TRUE(c.get("/api/v1/certificates/" + handed_out["pdf"].first + ".pdf").body ==
              handed_out["pdf"].second);
  EXPECT_EQ(c.get("/api/v1/acceptances/" + id).status, 200);

  // A station key that is not one stops the start (exit 2).
  stop_daemon();
  std::ofstream((dir_ / "bad.pem").string()) << "not a key\n";
  config["station"] = {{"key", (dir_ / "bad.pem").string()}};
  const auto path = (dir_ / "fogrigd.json").string();
  std::ofstream(path) << config.dump(2);
  EXPECT_TRUE(test::start_daemon(FOGRIGD, path, daemon_).empty());
  EXPECT_EQ(daemon_->wait(20s), 2);
  daemon_.reset();
}

}  // namespace
}  // namespace fogrig
