// `fogrig accept` and `fogrig acceptances` through the CLI binary, on a real SQLite file whose
// runs and results are written with RunStore (the values of the virtual rig's default unit,
// docs/sim-config.md), judged against the shipped sheet specs/space-4fog-turn-on.json.
#include <gtest/gtest.h>
#include <unistd.h>

#include <filesystem>
#include <fstream>
#include <iterator>

#include "procedures/pipelines/result.hpp"
#include "storage/acceptance_store.hpp"
#include "storage/certificate_store.hpp"
#include "storage/run_store.hpp"
#include "storage/sample_store.hpp"
#include "storage/testing/support.hpp"
#include "storage/unit_store.hpp"
#include "test/child_process.hpp"

namespace fogrig {
namespace {

using namespace std::chrono_literals;
using nlohmann::json;
using pipelines::Parameter;
using pipelines::Result;

class AcceptTest : public ::testing::Test {
 protected:
  void SetUp() override {
    dir_ = std::filesystem::temp_directory_path() /
           ("fogrig_accept_e2e_" + std::to_string(::getpid()) + "_" +
            ::testing::UnitTest::GetInstance()->current_test_info()->name());
    std::filesystem::remove_all(dir_);
    std::filesystem::create_directories(dir_);
    db_ = (dir_ / "accept.db").string();
    sheet_ = (std::filesystem::path(FOGRIG_SOURCE_DIR) / "specs" / "space-4fog-turn-on.json").string();
  }
  void TearDown() override { std::filesystem::remove_all(dir_); }

  std::int64_t run(const std::string& procedure, const std::vector<Parameter>& ps,
                   storage::RunStatus status = storage::RunStatus::completed) {
    storage::RunStore store(db_);
    const auto id =
        store.create_run(procedure, json::object(), json::object(), json::object(), nullptr, "test");
    store.set_status(id, storage::RunStatus::running);
    {  // a second of raw samples: what a certificate's samples digest rests on
      storage::SampleWriter w(db_);
      w.open_stream(id, 0, storage::StreamLayout{});
      storage::testing::RealisticStream gen(static_cast<std::uint64_t>(id));
      for (int i = 0; i < 200; ++i) w.push(id, 0, gen.next());
      w.flush();
    }
    store.set_status(id, status);
    if (status == storage::RunStatus::completed) {
      Result r;
      r.pipeline = procedure;
      r.run = id;
      r.parameters = ps;
      store.put_result(id, procedure, 1, r.to_json());
    }
    return id;
  }
  static std::vector<Parameter> per_gyro(const std::string& prefix, const std::string& unit,
                                         const std::vector<double>& v, double se) {
    std::vector<Parameter> ps;
    for (std::size_t g = 0; g < v.size(); ++g)
      ps.push_back({prefix + "_g" + std::to_string(g + 1), unit, v[g], se, std::nullopt});
    return ps;
  }
  std::int64_t multiposition(double offset = 0.0, double g4 = -0.95) {
    return run("multiposition",
               per_gyro("bias", "deg/h", {0.80 + offset, -0.60 + offset, 0.45 + offset, g4}, 0.02));
  }
  std::int64_t rate_ladder(double sf_g1 = 400.0, double se = 2.0) {
    auto ps = per_gyro("sf", "ppm", {sf_g1, -250, 310, -380}, se);
    for (auto& p : per_gyro("sf_asym", "ppm", {15, 10, -12, 8}, 2.0)) ps.push_back(p);
    return run("rate-ladder", ps);
  }
  std::int64_t noise(storage::RunStatus status = storage::RunStatus::completed) {
    auto ps = per_gyro("N", "deg/rth", {0.0050, 0.0052, 0.0048, 0.0051}, 0.0001);
    for (auto& p : per_gyro("B", "deg/h", {0.020, 0.021, 0.019, 0.022}, 0.002)) ps.push_back(p);
    return run("noise", ps, status);
  }
  // A default unit: three turn-ons (multi-position runs), a rate ladder and a noise run.
  std::vector<std::int64_t> good_unit() {
    return {multiposition(0.0), multiposition(0.01), multiposition(-0.01), rate_ladder(), noise()};
  }
  static std::string ids(const std::vector<std::int64_t>& v) {
    std::string s;
    for (auto id : v) s += (s.empty() ? "" : ",") + std::to_string(id);
    return s;
  }
  std::pair<int, std::string> fogrig(const std::vector<std::string>& args) {
    test::ChildProcess p(FOGRIG_CLI, args);
    std::string out = p.read_all(60s);
    const auto code = p.wait(10s);
    return {code.value_or(-1), out};
  }
  std::pair<int, std::string> accept(const std::vector<std::int64_t>& runs, const std::string& sheet = "") {
    return fogrig({"accept", "--db", db_, "--unit", "SN-0042", "--spec", sheet.empty() ? sheet_ : sheet,
                   "--runs", ids(runs), "--json", "--authorised-by", "QA"});
  }
  std::int64_t stored() { return storage::AcceptanceStore(db_).count(); }
  std::string write_sheet(const json& j) {
    auto p = (dir_ / "sheet.json").string();
    std::ofstream(p) << j.dump(2);
    return p;
  }
  static const json* measurement_of(const json& rec, const std::string& req, const std::string& param) {
    for (const auto& m : rec["measurements"])
      if (m["requirement"] == req && m["parameter"] == param) return &m;
    return nullptr;
  }

  std::filesystem::path dir_;
  std::string db_, sheet_;
};

TEST_F(AcceptTest, PassingUnitIsStoredAndListed) {
  const auto runs = good_unit();
  auto [code, out] = accept(runs);
  ASSERT_EQ(code, 0) << out;
  const json rec = json::parse(out);
  EXPECT_EQ(rec["outcome"], "pass");
  EXPECT_EQ(rec["unit"]["serial"], "SN-0042");
  EXPECT_EQ(rec["spec"]["name"], "space-4fog-turn-on");
  EXPECT_EQ(rec["spec"]["sha256"].get<std::string>().size(), 64u);
  EXPECT_EQ(rec["runs"], json(runs));
  EXPECT_EQ(rec["decision_rule"], "ilac-g8");
  EXPECT_EQ(rec["authorised_by"], "QA");
  // 4 bias + 4 repeatability + 4 sf + 4 asym + 4 N + 4 B.
  EXPECT_EQ(rec["measurements"].size(), 24u);
  const json* rep = measurement_of(rec, "bias_turn_on_repeatability", "bias_g1");
  ASSERT_NE(rep, nullptr);
  EXPECT_NEAR((*rep)["estimate"].get<double>(), 0.01, 1e-9);
  EXPECT_EQ((*rep)["runs"].size(), 3u);
  const json* bias = measurement_of(rec, "bias", "bias_g1");
  EXPECT_EQ((*bias)["runs"], json::array({runs[2]}));  // the newest multi-position run
  EXPECT_DOUBLE_EQ((*bias)["expanded_uncertainty"].get<double>(), 0.04);
  EXPECT_EQ((*bias)["lower_limit"], -2.0);
  EXPECT_EQ(stored(), 1);
  storage::AcceptanceStore store(db_);
  const auto row = store.get(rec["id"].get<std::int64_t>());
  ASSERT_TRUE(row);
  EXPECT_EQ(row->record, rec);
  std::ifstream f(sheet_, std::ios::binary);
  const std::string text((std::istreambuf_iterator<char>(f)), std::istreambuf_iterator<char>());
  EXPECT_EQ(row->spec_text, text);
  auto [lc, list] = fogrig({"acceptances", "--db", db_, "--unit", "SN-0042", "--json"});
  ASSERT_EQ(lc, 0) << list;
  EXPECT_EQ(json::parse(list).at(0)["id"], rec["id"]);
  auto [tc, table] = fogrig({"acceptances", "--db", db_, "--outcome", "fail"});
  EXPECT_EQ(tc, 0);
  EXPECT_NE(table.find("(no acceptances)"), std::string::npos) << table;
  // The text table of accept names every requirement.
  auto [xc, text_out] =
      fogrig({"accept", "--db", db_, "--unit", "SN-0042", "--spec", sheet_, "--runs", ids(runs)});
  EXPECT_EQ(xc, 0) << text_out;
  EXPECT_NE(text_out.find("bias_turn_on_repeatability"), std::string::npos) << text_out;
  EXPECT_NE(text_out.find(": pass"), std::string::npos) << text_out;
}

TEST_F(AcceptTest, FailingRequirementIsNamed) {
  auto runs = good_unit();
  runs.push_back(multiposition(0.0, -2.5));  // gyro 4 out of ±2 °/h in the newest turn-on
  auto [code, out] = accept(runs);
  ASSERT_EQ(code, 1) << out;
  const json rec = json::parse(out);
  EXPECT_EQ(rec["outcome"], "fail");
  EXPECT_EQ((*measurement_of(rec, "bias", "bias_g4"))["verdict"], "fail");
  EXPECT_EQ((*measurement_of(rec, "bias", "bias_g1"))["verdict"], "pass");
  EXPECT_EQ(stored(), 1);
}

TEST_F(AcceptTest, ConditionalVerdictHasAProbabilityBetweenZeroAndOne) {
  const std::vector<std::int64_t> runs = {multiposition(), multiposition(0.01), multiposition(-0.01),
                                          rate_ladder(990.0, 10.0), noise()};
  auto [code, out] = accept(runs);
  ASSERT_EQ(code, 1) << out;  // a conditional pass does not count for this sheet
  const json rec = json::parse(out);
  const json& m = *measurement_of(rec, "scale_factor", "sf_g1");
  EXPECT_EQ(m["verdict"], "conditional_pass");
  const double p = m["probability_of_conformance"].get<double>();
  EXPECT_GT(p, 0.0);
  EXPECT_LT(p, 1.0);
  EXPECT_NEAR(p, 0.8413447, 1e-6);  // Φ((1000 − 990)/10)
  EXPECT_EQ(rec["outcome"], "fail");
}

TEST_F(AcceptTest, FailedRunGivesAnErrorOutcomeNamingIt) {
  const std::vector<std::int64_t> runs = {multiposition(), multiposition(0.01), multiposition(-0.01),
                                          rate_ladder(), noise(storage::RunStatus::failed)};
  auto [code, out] = accept(runs);
  ASSERT_EQ(code, 3) << out;
  const json rec = json::parse(out);
  EXPECT_EQ(rec["outcome"], "error");
  ASSERT_FALSE(rec["errors"].empty());
  const std::string e = rec["errors"][0];
  EXPECT_NE(e.find("N_g1 missing"), std::string::npos) << e;
  EXPECT_NE(e.find("is failed"), std::string::npos) << e;
  EXPECT_EQ(stored(), 1);
}

TEST_F(AcceptTest, BadInputIsRefusedAndNothingStored) {
  const auto runs = good_unit();
  std::ifstream f(sheet_);
  const json good = json::parse(f);
  struct Case {
    std::string what;
    std::vector<std::int64_t> runs;
    json sheet;  // null: the shipped one
    std::string expect;
  };
  json unknown_key = good, unknown_param = good, wrong_unit = good;
  unknown_key["requirements"][2]["tolerance"] = 5;
  unknown_param["requirements"][2]["parameter"] = "sf_gyro*";
  wrong_unit["requirements"][2]["unit"] = "deg/h";
  auto no_noise = runs;
  no_noise.pop_back();
  auto missing = runs;
  missing.push_back(999);
  const std::vector<Case> cases = {
      {"malformed sheet", runs, unknown_key, "requirements[2].tolerance: unknown key"},
      {"unknown parameter", runs, unknown_param, "requirements[2].parameter: 'sf_gyro*' names no parameter"},
      {"wrong unit", runs, wrong_unit, "requirements[2].unit: 'deg/h' (angular rate) cannot judge sf_g1"},
      {"missing run", missing, nullptr, "run 999 not found"},
      {"needed procedure without a run", no_noise, nullptr, "needs a noise run"},
  };
  for (const auto& c : cases) {
    auto [code, out] = accept(c.runs, c.sheet.is_null() ? "" : write_sheet(c.sheet));
    EXPECT_EQ(code, 2) << c.what << ": " << out;
    EXPECT_NE(out.find(c.expect), std::string::npos) << c.what << ": " << out;
  }
  auto [code, out] = fogrig({"accept", "--db", db_, "--unit", "SN-1", "--spec", (dir_ / "nope.json").string(),
                             "--runs", ids(runs)});
  EXPECT_EQ(code, 2) << out;
  EXPECT_NE(out.find("cannot read"), std::string::npos) << out;
  // A run still going is refused too.
  storage::RunStore store(db_);
  const auto live = store.create_run("noise", json::object(), json::object(), json::object(), nullptr, "t");
  store.set_status(live, storage::RunStatus::running);
  auto r = runs;
  r.back() = live;
  auto [lc, lout] = accept(r);
  EXPECT_EQ(lc, 2) << lout;
  EXPECT_NE(lout.find("is running"), std::string::npos) << lout;
  EXPECT_EQ(stored(), 0);
}

}  // namespace
}  // namespace fogrig

namespace fogrig {
namespace {

// The whole acceptance job through the CLI: the unit's runs found by its serial (the runs the
// daemon linked to it), a wrong unit's run refused, the certificate issued in the three formats
// with the station key, verified, and a tampered copy refused.
TEST_F(AcceptTest, TheUnitsRunsAreFoundByItsSerialAndItsCertificateVerifies) {
  const auto runs = good_unit();
  const auto other = multiposition(0.0);  // another unit's run, newer than the unit's
  {
    storage::UnitStore units(db_);
    units.upsert_unit(storage::make_unit_record("SN-0042", "FOG-S4-200", "space4", "A", "1.2.3"));
    for (const auto id : runs) units.link_run_unit(id, 0, "SN-0042", "imu", "reported");
    units.link_run_unit(other, 0, "SN-0099", "imu", "reported");
  }
  auto [code, out] = fogrig(
      {"accept", "--db", db_, "--unit", "SN-0042", "--spec", sheet_, "--json", "--authorised-by", "QA"});
  ASSERT_EQ(code, 0) << out;
  const json rec = json::parse(out);
  EXPECT_EQ(rec["outcome"], "pass");
  EXPECT_EQ(rec["unit"]["part_number"], "FOG-S4-200") << "the part number the unit reported";
  EXPECT_EQ(rec["unit"]["firmware"], "1.2.3");
  // Every completed run of this unit (not the other unit's newer one), oldest first; the bias is
  // read from its newest multi-position run.
  EXPECT_EQ(rec["runs"], json(runs)) << rec["runs"];
  EXPECT_EQ((*measurement_of(rec, "bias", "bias_g1"))["runs"], json::array({runs[2]}));
  // The other unit's run named explicitly: refused, nothing stored.
  const auto before = stored();
  auto [wc, wout] = fogrig({"accept", "--db", db_, "--unit", "SN-0042", "--spec", sheet_, "--runs",
                            ids({runs[0], runs[1], other, runs[3], runs[4]})});
  EXPECT_EQ(wc, 2) << wout;
  EXPECT_NE(wout.find("recorded unit SN-0099, not SN-0042"), std::string::npos) << wout;
  EXPECT_EQ(stored(), before);

  const std::string key = (dir_ / "station.pem").string();
  auto [kc, kout] = fogrig({"keygen", "--out", key});
  ASSERT_EQ(kc, 0) << kout;
  const std::string id = std::to_string(rec["id"].get<std::int64_t>());
  // The station's daemon config: its site and equipment go on the certificate.
  const std::string station = (dir_ / "station.json").string();
  std::ofstream(station) << R"({"rig": {"name": "Rig A", "site": {"name": "Lab 2", "lat_deg": 50.048}},
      "equipment": [{"kind": "turntable", "model": "ACT2000", "serial": "T-1001", "calibration_due": "2099-03-31"}]})";
  for (const std::string format : {"json", "html", "pdf"}) {
    const std::string file = (dir_ / ("cert." + format)).string();
    auto [cc, cout] = fogrig({"certificate", "--db", db_, "--acceptance", id, "--key", key, "--format",
                              format, "--out", file, "--station-id", "rigA", "--config", station});
    ASSERT_EQ(cc, 0) << format << ": " << cout;
    ASSERT_GT(std::filesystem::file_size(file), 500u) << format;
  }
  std::ifstream pdf((dir_ / "cert.pdf").string(), std::ios::binary);
  std::string head(5, '\0');
  pdf.read(head.data(), 5);
  EXPECT_EQ(head, "%PDF-");
  const std::string cert = (dir_ / "cert.json").string();
  std::ifstream cj(cert);
  const json doc = json::parse(cj);
  EXPECT_NE(doc.dump().find("T-1001"), std::string::npos) << "the equipment used is listed";
  EXPECT_EQ(doc["certificate_id"].get<std::string>().rfind("FRC-rigA-" + id + "-", 0), 0u)
      << doc["certificate_id"];
  auto [vc, vout] = fogrig({"verify", "--certificate", cert, "--db", db_});
  EXPECT_EQ(vc, 0) << vout;
  EXPECT_NE(vout.find("verified"), std::string::npos) << vout;
  // Each certificate the command wrote is recorded in the database, the JSON as written.
  {
    const auto recorded = storage::CertificateStore(db_).get(doc["certificate_id"].get<std::string>());
    ASSERT_TRUE(recorded) << "certificate " << doc["certificate_id"] << " not recorded";
    std::ifstream in(cert, std::ios::binary);
    EXPECT_TRUE(recorded->document == std::string(std::istreambuf_iterator<char>(in), {}));
    EXPECT_GE(storage::CertificateStore(db_).for_acceptance(std::stoll(id)).size(), 1u);
  }
  // Listed by the CLI, and written again by its id without the key: the same bytes.
  {
    const std::string cid = doc["certificate_id"].get<std::string>();
    auto [lc, lout] = fogrig({"certificate", "--db", db_, "--acceptance", id, "--list"});
    EXPECT_EQ(lc, 0) << lout;
    EXPECT_NE(lout.find(cid + "  issued "), std::string::npos) << lout;
    const std::string again = (dir_ / "again.json").string();
    auto [ac, aout] = fogrig({"certificate", "--db", db_, "--id", cid, "--format", "json", "--out", again});
    ASSERT_EQ(ac, 0) << aout;
    std::ifstream a(again, std::ios::binary), b(cert, std::ios::binary);
    EXPECT_TRUE(std::string(std::istreambuf_iterator<char>(a), {}) ==
                std::string(std::istreambuf_iterator<char>(b), {}));
    auto [uc, uout] = fogrig({"certificate", "--db", db_, "--id", "FRC-nope-1-20200101T000000Z", "--format",
                              "pdf", "--out", (dir_ / "nope.pdf").string()});
    EXPECT_EQ(uc, 2) << uout;
    EXPECT_NE(uout.find("no certificate of that id was issued"), std::string::npos) << uout;
    auto [nc, nout] = fogrig({"certificate", "--db", db_, "--acceptance", id, "--format", "pdf", "--out",
                              (dir_ / "nokey.pdf").string()});
    EXPECT_EQ(nc, 2) << nout;
    EXPECT_NE(nout.find("--key: required to issue"), std::string::npos) << nout;
  }
  // One changed estimate in a copy: refused.
  json tampered = doc;
  auto& results = tampered["results"];
  ASSERT_FALSE(results.empty());
  results[0]["estimate"] = results[0]["estimate"].get<double>() + 0.001;
  const std::string bad = (dir_ / "tampered.json").string();
  std::ofstream(bad) << tampered.dump(2);
  auto [tc, tout] = fogrig({"verify", "--certificate", bad});
  EXPECT_EQ(tc, 1) << tout;
  // A certificate of an acceptance that does not exist: a clear error.
  auto [mc, mout] = fogrig({"certificate", "--db", db_, "--acceptance", "999", "--key", key, "--format",
                            "pdf", "--out", (dir_ / "none.pdf").string()});
  EXPECT_EQ(mc, 2) << mout;
  EXPECT_NE(mout.find("no such acceptance"), std::string::npos) << mout;
  EXPECT_FALSE(std::filesystem::exists(dir_ / "none.pdf"));
}

}  // namespace
}  // namespace fogrig

namespace fogrig {
namespace {

// `fogrig accept --config`: the station's equipment. An item past its calibration due date
// refuses the acceptance (exit 2, naming it, nothing stored); items in date are recorded.
TEST_F(AcceptTest, OverdueEquipmentInTheConfigRefusesAndItemsInDateAreRecorded) {
  const auto runs = good_unit();
  const std::string station = (dir_ / "station.json").string();
  std::ofstream(station) << R"({"equipment": [
      {"kind": "turntable", "model": "ACT2000", "serial": "T-1001", "calibration_due": "2099-03-31"},
      {"kind": "chamber", "model": "F4T", "serial": "C-77", "calibration_due": "2021-06-30"}]})";
  auto [code, out] = fogrig({"accept", "--db", db_, "--unit", "SN-0042", "--spec", sheet_, "--runs",
                             ids(runs), "--config", station});
  EXPECT_EQ(code, 2) << out;
  EXPECT_NE(out.find("chamber F4T s/n C-77 (calibration due 2021-06-30)"), std::string::npos) << out;
  EXPECT_EQ(out.find("T-1001"), std::string::npos) << "only the overdue item is named: " << out;
  EXPECT_EQ(stored(), 0);
  std::ofstream(station) << R"({"equipment": [
      {"kind": "turntable", "model": "ACT2000", "serial": "T-1001", "calibration_due": "2099-03-31"}]})";
  auto [ok, rec_out] = fogrig({"accept", "--db", db_, "--unit", "SN-0042", "--spec", sheet_, "--runs",
                               ids(runs), "--config", station, "--json"});
  ASSERT_EQ(ok, 0) << rec_out;
  const json rec = json::parse(rec_out);
  ASSERT_EQ(rec["equipment"].size(), 1u) << rec_out;
  EXPECT_EQ(rec["equipment"][0]["serial"], "T-1001");
  // A malformed equipment list is refused naming the item.
  std::ofstream(station)
      << R"({"equipment": [{"kind": "turntable", "serial": "T-1", "calibration_due": "31/12/2026"}]})";
  auto [bc, bout] = fogrig({"accept", "--db", db_, "--unit", "SN-0042", "--spec", sheet_, "--runs", ids(runs),
                            "--config", station});
  EXPECT_EQ(bc, 2) << bout;
  EXPECT_NE(bout.find("equipment[0].calibration_due"), std::string::npos) << bout;
  EXPECT_EQ(stored(), 1);
}

}  // namespace
}  // namespace fogrig
