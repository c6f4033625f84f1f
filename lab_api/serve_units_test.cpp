// The lab's units, acceptances and fleet against the rigs' own answers: two rig databases built
// with the storage API (units on both rigs, acceptances with measurements), pushed with LabPusher
// into a throwaway PostgreSQL cluster; the lab's JSON equals the rig's web::Api answer minus "rig".
// Also: the lab's OpenAPI document has exactly the routes the lab router has.
#include <gtest/gtest.h>

#include <fstream>
#include <functional>
#include <map>
#include <set>
#include <tuple>

#include "core/sha256.hpp"
#include "lab/push.hpp"
#include "lab/testing/rig_tables.hpp"
#include "lab_api/serve_api.hpp"
#include "lab_api/testing/pushed_lab.hpp"
#include "web/api.hpp"
#include "web/client.hpp"
#include "web/server.hpp"

namespace fogrig::lab_api::units_test {  // a namespace of its own: the test sources build as one unity unit
namespace {

using nlohmann::json;
using test_support::body;
using test_support::calibration_result;
using test_support::get;
using test_support::without_rig;

// The entries of `list` of one rig, "rig" removed.
json of_rig(const json& list, const std::string& rig) {
  json out = json::array();
  for (const auto& e : list)
    if (e.at("rig") == rig) out.push_back(without_rig(e));
  return out;
}

void add_acceptance(const std::string& db, const std::string& serial, std::int64_t run,
                    const std::string& outcome, double estimate_dph) {
  storage::AcceptanceStore store(db);
  storage::NewAcceptance n;
  n.unit_serial = serial;
  n.spec_name = "fog-x";
  n.spec_version = "2";
  n.spec_sha256 = std::string(64, 'b');
  n.spec_text = "name: fog-x\n";
  n.decision_rule = "guarded";
  n.outcome = outcome;
  n.runs = {run};
  n.record = {{"outcome", outcome},
              {"measurements",
               {{{"requirement", "bias"},
                 {"parameter", "bias_dph"},
                 {"estimate", estimate_dph},
                 {"std_error", 0.01},
                 {"unit", "deg/h"},
                 {"lower_limit", -1.0},
                 {"upper_limit", 1.0},
                 {"verdict", outcome}}}}};
  n.authorised_by = "qa";
  store.add(n);
}

// rig-a: runs 1 (SN-1 on stream 0, SN-7 on stream 1) and 2 (SN-2); rig-b: run 1 (SN-1). SN-1's
// run on each rig has a ground-calibration result with a calibration file. Parts:
// SN-1 and SN-7 FOG-X, SN-2 FOG-Y. Acceptances, in this order: rig-a 1 SN-2 (a record without
// measurements), 2 SN-1 pass 0.4, 3 SN-7 pass 0.9, 4 SN-1 fail 1.5; rig-b 1 SN-1 pass 0.6.
class LabUnits : public ::testing::Test {
 protected:
  static void SetUpTestSuite() {
    lab_ = test_support::PushedLab::make({"rig-a", "rig-b"}, [](const test_support::PushedLab::Dbs& dbs) {
      const auto& a = dbs.at("rig-a");
      const auto& b = dbs.at("rig-b");
      lab_test::RigBuilder ra(a);
      const auto run1 = ra.add_run(240, false, 1);
      ra.units.link_run_unit(run1, 1, "SN-7", "lv", "request");
      ra.add_acceptance(ra.add_run(240, false, 2));
      ra.units.upsert_unit(storage::make_unit_record("SN-1", "FOG-X", "space4", "B", "1.2.0"));
      ra.units.upsert_unit(storage::make_unit_record("SN-7", "FOG-X", "lv6"));
      ra.units.upsert_unit(storage::make_unit_record("SN-2", "FOG-Y"));
      ra.runs.put_result(run1, "ground-calibration", 1, calibration_result("SN-1", 0.11), 0);
      add_acceptance(a, "SN-1", run1, "pass", 0.4);
      add_acceptance(a, "SN-7", run1, "pass", 0.9);
      add_acceptance(a, "SN-1", run1, "fail", 1.5);
      lab_test::RigBuilder rb(b);
      const auto run = rb.add_run(240, false, 3);
      rb.units.upsert_unit(storage::make_unit_record("SN-1", "FOG-X", "space4", "C", "1.3.0"));
      rb.runs.put_result(run, "ground-calibration", 1, calibration_result("SN-1", 0.22), 0);
      add_acceptance(b, "SN-1", run, "pass", 0.6);
    });
  }
  static void TearDownTestSuite() { lab_.reset(); }
  void SetUp() override {
    if (!lab_testing::postgres_bin_dir()) GTEST_SKIP() << test_support::kNoPostgres;
    ASSERT_TRUE(lab_) << "the suite's set-up failed (above)";
  }

  static std::unique_ptr<test_support::PushedLab> lab_;
};
std::unique_ptr<test_support::PushedLab> LabUnits::lab_;

TEST_F(LabUnits, EveryAcceptanceJsonEqualsTheRigsOwnAnswer) {
  LabApi lab(lab_->options());
  const auto lh = lab.handler();
  int compared = 0;
  for (const auto& [rig, db] : lab_->dbs()) {
    web::ApiContext ctx;
    ctx.db_path = db;
    web::Api rig_api(ctx);
    const auto rh = rig_api.handler();
    for (const std::string q : {"", "?unit=SN-1", "?outcome=fail", "?outcome=pass&limit=1", "?unit=SN-404"}) {
      const auto want = get(rh, "/api/v1/acceptances" + q);
      const auto got = get(lh, "/api/v1/acceptances" + std::string(q.empty() ? "?" : q + "&") + "rig=" + rig);
      ASSERT_EQ(want.status, 200) << want.body;
      ASSERT_EQ(got.status, 200) << got.body;
      EXPECT_EQ(of_rig(body(got)["acceptances"], rig).dump(), body(want)["acceptances"].dump()) << rig << q;
      EXPECT_EQ(body(got)["acceptances"].size(), body(want)["acceptances"].size()) << rig << q;
    }
    const auto all = body(get(rh, "/api/v1/acceptances"))["acceptances"];
    ASSERT_FALSE(all.empty());
    for (const auto& a : all) {
      const auto id = std::to_string(a["id"].get<std::int64_t>());
      const auto want = get(rh, "/api/v1/acceptances/" + id);
      const auto got = get(lh, "/api/v1/rigs/" + rig + "/acceptances/" + id);
      ASSERT_EQ(want.status, 200) << want.body;
      ASSERT_EQ(got.status, 200) << got.body;
      EXPECT_EQ(body(got)["rig"], rig);
      EXPECT_EQ(without_rig(body(got)).dump(), body(want).dump()) << rig << " acceptance " << id;
      ++compared;
    }
  }
  EXPECT_EQ(compared, 5);
}

TEST_F(LabUnits, AUnitsHistorySpansBothRigsAsEachRigHasIt) {
  LabApi lab(lab_->options());
  const auto got = get(lab.handler(), "/api/v1/units/SN-1");
  ASSERT_EQ(got.status, 200) << got.body;
  const auto unit = body(got);
  EXPECT_EQ(unit["serial"], "SN-1");
  ASSERT_EQ(unit["rigs"].size(), 2u) << unit.dump();
  EXPECT_EQ(unit["rigs"][0]["rig"], "rig-a");
  EXPECT_EQ(unit["rigs"][1]["rig"], "rig-b");
  std::set<std::string> run_rigs, acceptance_rigs;
  for (const auto& r : unit["runs"]) run_rigs.insert(r["rig"].get<std::string>());
  for (const auto& a : unit["acceptances"]) acceptance_rigs.insert(a["rig"].get<std::string>());
  EXPECT_EQ(run_rigs, (std::set<std::string>{"rig-a", "rig-b"}));
  EXPECT_EQ(acceptance_rigs, run_rigs);
  for (std::size_t i = 1; i < unit["runs"].size(); ++i)  // newest first across rigs
    EXPECT_GE(unit["runs"][i - 1]["created_at"].get<std::string>(),
              unit["runs"][i]["created_at"].get<std::string>());
  for (std::size_t i = 0; i < 2; ++i) {
    const std::string rig = unit["rigs"][i]["rig"];
    web::ApiContext ctx;
    ctx.db_path = lab_->db(rig);
    web::Api rig_api(ctx);
    auto want = body(get(rig_api.handler(), "/api/v1/units/SN-1"));
    EXPECT_EQ(of_rig(unit["runs"], rig).dump(), want["runs"].dump()) << rig;
    EXPECT_EQ(of_rig(unit["acceptances"], rig).dump(), want["acceptances"].dump()) << rig;
    for (const char* k : {"runs", "calibration_files", "acceptances", "requirements"}) want.erase(k);
    EXPECT_EQ(without_rig(unit["rigs"][i]).dump(), want.dump()) << rig;
  }
  // Each rig's own identity of the unit (rig-b reported another revision).
  EXPECT_EQ(unit["rigs"][0]["hardware_revision"], "B");
  EXPECT_EQ(unit["rigs"][1]["hardware_revision"], "C");
  // The requirement's history across rigs, oldest first, each entry naming its rig's acceptance.
  ASSERT_EQ(unit["requirements"].size(), 1u) << unit.dump();
  const auto& history = unit["requirements"][0]["history"];
  ASSERT_EQ(history.size(), 3u) << history.dump();
  const std::vector<std::tuple<std::string, int, double>> want_history{
      {"rig-a", 2, 0.4}, {"rig-a", 4, 1.5}, {"rig-b", 1, 0.6}};
  for (std::size_t i = 0; i < 3; ++i) {
    EXPECT_EQ(history[i]["rig"], std::get<0>(want_history[i])) << i;
    EXPECT_EQ(history[i]["acceptance_id"], std::get<1>(want_history[i])) << i;
    EXPECT_EQ(history[i]["estimate"], std::get<2>(want_history[i])) << i;
  }
  // A unit of one rig only: its whole page is that rig's, plus "rig".
  const auto sn7 = body(get(lab.handler(), "/api/v1/units/SN-7"));
  ASSERT_EQ(sn7["rigs"].size(), 1u);
  EXPECT_EQ(sn7["runs"].size(), 1u);
  EXPECT_EQ(sn7["runs"][0]["stream"], 1);
  web::ApiContext ctx;
  ctx.db_path = lab_->db("rig-a");
  web::Api rig_a(ctx);
  const auto want7 = body(get(rig_a.handler(), "/api/v1/units/SN-7"));
  EXPECT_EQ(of_rig(sn7["acceptances"], "rig-a").dump(), want7["acceptances"].dump());
  json requirements = sn7["requirements"];
  for (auto& req : requirements)
    for (auto& h : req["history"]) h = without_rig(h);
  ASSERT_FALSE(want7["requirements"].empty());
  EXPECT_EQ(requirements.dump(), want7["requirements"].dump());
}

// A unit's calibration files on every rig: the rig's own list, each entry with "rig" and a link
// the lab serves; the file is the rig's bytes; a stream without one is a 404 naming it.
TEST_F(LabUnits, CalibrationFilesAcrossRigsAreTheRigsOwn) {
  LabApi lab(lab_->options());
  const auto h = lab.handler();
  const auto unit = body(get(h, "/api/v1/units/SN-1"));
  ASSERT_EQ(unit["calibration_files"].size(), 2u) << unit.dump();
  int served = 0;
  for (const auto& rig : {std::string("rig-a"), std::string("rig-b")}) {
    web::ApiContext ctx;
    ctx.db_path = lab_->db(rig);
    web::Api rig_api(ctx);
    const auto rh = rig_api.handler();
    const auto want = body(get(rh, "/api/v1/units/SN-1"))["calibration_files"];
    ASSERT_EQ(want.size(), 1u) << rig << want.dump();
    json mine = json::array();
    for (const auto& f : unit["calibration_files"])
      if (f["rig"] == rig) mine.push_back(f);
    ASSERT_EQ(mine.size(), 1u) << rig;
    json expect = want[0];
    expect["rig"] = rig;
    const std::string run = std::to_string(want[0]["run_id"].get<std::int64_t>());
    expect["href"] = "/api/v1/rigs/" + rig + "/runs/" + run + "/calibration.json?stream=0";
    EXPECT_EQ(mine[0], expect) << rig;
    const auto got = get(h, mine[0]["href"].get<std::string>());
    const auto rig_file = get(rh, want[0]["href"].get<std::string>());
    ASSERT_EQ(got.status, 200) << got.body;
    ASSERT_EQ(rig_file.status, 200) << rig_file.body;
    EXPECT_EQ(got.body, rig_file.body) << rig;
    EXPECT_EQ(got.content_type, rig_file.content_type);
    EXPECT_EQ(got.headers.at("Content-Disposition"),
              "attachment; filename=\"fogrig-" + rig + "-run-" + run + "-stream-0-calibration.json\"");
    ++served;
  }
  EXPECT_EQ(served, 2);
  const auto none = get(h, "/api/v1/rigs/rig-a/runs/1/calibration.json?stream=1");  // SN-7's: no file
  EXPECT_EQ(none.status, 404) << none.body;
  EXPECT_EQ(body(none)["error"]["field"], "stream") << none.body;
  EXPECT_EQ(get(h, "/api/v1/rigs/rig-a/runs/1/calibration.json?unit=1").status, 400);
}

TEST_F(LabUnits, ListsAcceptancesAcrossRigsAndFiltersThem) {
  LabApi lab(lab_->options());
  const auto h = lab.handler();
  const auto all = body(get(h, "/api/v1/acceptances"))["acceptances"];
  ASSERT_EQ(all.size(), 5u) << all.dump();
  for (std::size_t i = 1; i < all.size(); ++i)
    EXPECT_GE(all[i - 1]["created_at"].get<std::string>(), all[i]["created_at"].get<std::string>());
  EXPECT_EQ(all[0]["rig"], "rig-b");  // written last
  const auto fails = body(get(h, "/api/v1/acceptances?outcome=fail"))["acceptances"];
  ASSERT_EQ(fails.size(), 1u);
  EXPECT_EQ(fails[0]["rig"], "rig-a");
  EXPECT_EQ(fails[0]["id"], 4);
  const auto sn1 = body(get(h, "/api/v1/acceptances?unit=SN-1"))["acceptances"];
  ASSERT_EQ(sn1.size(), 3u);
  for (const auto& a : sn1) EXPECT_EQ(a["unit_serial"], "SN-1");
  EXPECT_EQ(body(get(h, "/api/v1/acceptances?unit=SN-1&outcome=pass&limit=1"))["acceptances"].size(), 1u);
  EXPECT_EQ(body(get(h, "/api/v1/acceptances?rig=rig-b"))["acceptances"].size(), 1u);
  EXPECT_EQ(body(get(h, "/api/v1/acceptances?limit=2"))["acceptances"].size(), 2u);
  EXPECT_EQ(body(get(h, "/api/v1/acceptances?outcome=error"))["acceptances"].size(), 0u);
}

TEST_F(LabUnits, FleetTakesEachUnitsNewestAcceptanceAcrossRigs) {
  LabApi lab(lab_->options());
  const auto h = lab.handler();
  const auto r = get(h, "/api/v1/fleet?part=FOG-X");
  ASSERT_EQ(r.status, 200) << r.body;
  const auto fleet = body(r);
  EXPECT_EQ(fleet["units"], (json{"SN-1", "SN-7"}));
  EXPECT_EQ(fleet["acceptances"], 4);
  EXPECT_TRUE(fleet["rig"].is_null());
  ASSERT_EQ(fleet["targets"].size(), 1u);
  const auto& t = fleet["targets"][0];
  EXPECT_EQ(t["requirement"], "bias");
  EXPECT_EQ(t["parameter"], "bias_dph");
  EXPECT_EQ(t["count"], 2);
  ASSERT_EQ(t["points"].size(), 2u);
  // SN-7 judged on rig-a (acceptance 3), then SN-1's newest: rig-b's 1, not rig-a's later id 4.
  EXPECT_EQ(t["points"][0]["serial"], "SN-7");
  EXPECT_EQ(t["points"][0]["rig"], "rig-a");
  EXPECT_EQ(t["points"][0]["acceptance_id"], 3);
  EXPECT_EQ(t["points"][1]["serial"], "SN-1");
  EXPECT_EQ(t["points"][1]["rig"], "rig-b");
  EXPECT_EQ(t["points"][1]["acceptance_id"], 1);
  EXPECT_NEAR(t["mean"]["value"].get<double>(), (0.9 + 0.6) / 2, 1e-12);

  // One rig: SN-1's newest there is rig-a's failed one.
  const auto a = body(get(h, "/api/v1/fleet?part=FOG-X&rig=rig-a"));
  EXPECT_EQ(a["rig"], "rig-a");
  EXPECT_EQ(a["acceptances"], 3);
  const auto& pa = a["targets"][0]["points"];
  ASSERT_EQ(pa.size(), 2u);
  EXPECT_EQ(pa[1]["serial"], "SN-1");
  EXPECT_EQ(pa[1]["acceptance_id"], 4);
  EXPECT_NEAR(a["targets"][0]["mean"]["value"].get<double>(), (0.9 + 1.5) / 2, 1e-12);
  EXPECT_EQ(body(get(h, "/api/v1/fleet?part=FOG-X&requirement=bias&parameter=bias_dph"))["targets"].size(),
            1u);

  const auto field = [&](const std::string& target, int status) {
    const auto res = get(h, target);
    EXPECT_EQ(res.status, status) << target << " " << res.body;
    return body(res)["error"].value("field", std::string("-"));
  };
  EXPECT_EQ(field("/api/v1/fleet", 400), "part");
  EXPECT_EQ(field("/api/v1/fleet?part=FOG-Z", 400), "part");
  EXPECT_EQ(field("/api/v1/fleet?part=FOG-X&requirement=drift", 400), "requirement");
  EXPECT_EQ(field("/api/v1/fleet?part=FOG-X&parameter=sf_g2", 400), "parameter");
  EXPECT_EQ(field("/api/v1/fleet?part=FOG-X&rig=rig-z", 404), "rig");
  EXPECT_EQ(field("/api/v1/fleet?part=FOG-X&colour=red", 400), "colour");
  // SN-2's record has no measurements: named, not a crash.
  const auto bad = get(h, "/api/v1/fleet?part=FOG-Y");
  EXPECT_EQ(bad.status, 409) << bad.body;
  EXPECT_NE(bad.body.find("acceptance 1 of rig 'rig-a'"), std::string::npos) << bad.body;
}

TEST_F(LabUnits, UnknownUnitsAndAcceptancesAre404BadQueriesNameTheField) {
  LabApi lab(lab_->options());
  const auto h = lab.handler();
  const auto error = [&](const std::string& target, int status) {
    const auto r = get(h, target);
    EXPECT_EQ(r.status, status) << target << " " << r.body;
    return body(r)["error"];
  };
  const auto unit = error("/api/v1/units/SN-404", 404);
  EXPECT_EQ(unit["field"], "serial");
  EXPECT_NE(unit["message"].get<std::string>().find("SN-404"), std::string::npos);
  const auto acc = error("/api/v1/rigs/rig-a/acceptances/99", 404);
  EXPECT_EQ(acc["field"], "id");
  EXPECT_NE(acc["message"].get<std::string>().find("acceptance 99 of rig 'rig-a'"), std::string::npos);
  EXPECT_EQ(error("/api/v1/rigs/rig-z/acceptances/1", 404)["field"], "rig");
  EXPECT_EQ(error("/api/v1/rigs/rig-a/acceptances/0", 400)["field"], "id");
  EXPECT_EQ(error("/api/v1/rigs/bad%20rig/acceptances/1", 400)["field"], "rig");
  EXPECT_EQ(error("/api/v1/acceptances?outcome=maybe", 400)["field"], "outcome");
  EXPECT_EQ(error("/api/v1/acceptances?limit=0", 400)["field"], "limit");
  EXPECT_EQ(error("/api/v1/acceptances?rig=bad%20rig", 400)["field"], "rig");
  EXPECT_EQ(error("/api/v1/acceptances?rig=rig-z", 404)["field"], "rig");
  EXPECT_EQ(error("/api/v1/acceptances?serial=SN-1", 400)["field"], "serial");
  EXPECT_EQ(error("/api/v1/units/SN-1?rig=rig-a", 400)["field"], "rig");
}

// Every route of the lab router is in docs/api/lab-openapi.json and every documented operation
// is a route; every $ref resolves; the served document is the compiled-in one.
TEST_F(LabUnits, OpenApiDocumentMatchesTheRoutes) {
  LabApi lab(lab_->options());
  const auto r = get(lab.handler(), "/api/v1/openapi.json");
  ASSERT_EQ(r.status, 200);
  EXPECT_EQ(r.content_type, "application/json; charset=utf-8");
  EXPECT_EQ(r.body, LabApi::openapi_document());
  const auto doc = body(r);
  EXPECT_EQ(doc["openapi"].get<std::string>().substr(0, 3), "3.0");
  std::set<std::string> documented;
  const std::set<std::string> verbs{"get", "put", "post", "delete", "patch", "head", "options"};
  for (const auto& [path, item] : doc["paths"].items())
    for (const auto& [verb, op] : item.items()) {
      if (!verbs.count(verb)) continue;
      std::string m = verb;
      for (auto& ch : m) ch = static_cast<char>(std::toupper(static_cast<unsigned char>(ch)));
      documented.insert(m + " " + path);
      EXPECT_TRUE(op.contains("responses")) << m << " " << path;
    }
  std::set<std::string> implemented;
  for (const auto& route : lab.routes()) implemented.insert(route.method + " " + route.pattern);
  for (const auto& d : documented)
    EXPECT_TRUE(implemented.count(d)) << "documented but not implemented: " << d;
  for (const auto& i : implemented)
    EXPECT_TRUE(documented.count(i)) << "implemented but not documented: " << i;
  EXPECT_GE(implemented.size(), 15u);
  std::function<void(const json&)> check_refs = [&](const json& j) {
    if (j.is_object()) {
      for (const auto& [k, v] : j.items()) {
        if (k == "$ref")
          EXPECT_TRUE(doc.contains(json::json_pointer(v.get<std::string>().substr(1)))) << v;
        else
          check_refs(v);
      }
    } else if (j.is_array()) {
      for (const auto& v : j) check_refs(v);
    }
  };
  check_refs(doc);
}

TEST_F(LabUnits, ATokenFileRequiresAViewerTokenForUnitsAndAcceptances) {
  const std::string viewer = web::random_token();
  const auto file = lab_->file("tokens.json");
  {
    std::ofstream f(file);
    f << json{{"tokens",
               {{{"name", "lab viewer"}, {"role", "viewer"}, {"sha256", core::sha256_hex(viewer)}}}}}
             .dump();
  }
  auto o = lab_->options();
  o.auth = load_token_file(file);
  LabApi lab(o);
  web::Server server(lab.handler(), {});
  auto c = web::HttpClient::from_url(server.url());
  for (const std::string t : {"/api/v1/units/SN-1", "/api/v1/acceptances", "/api/v1/rigs/rig-b/acceptances/1",
                              "/api/v1/fleet?part=FOG-X", "/api/v1/openapi.json"})
    EXPECT_EQ(c.get(t).status, 401) << t;
  c.set_bearer_token(viewer);
  const auto unit = c.get("/api/v1/units/SN-1");
  ASSERT_EQ(unit.status, 200) << unit.body;
  EXPECT_EQ(unit.json()["rigs"].size(), 2u);
  const auto acc = c.get("/api/v1/rigs/rig-b/acceptances/1");
  ASSERT_EQ(acc.status, 200) << acc.body;
  EXPECT_EQ(acc.json()["rig"], "rig-b");
  EXPECT_EQ(c.get("/api/v1/fleet?part=FOG-X").status, 200);
}

}  // namespace
}  // namespace fogrig::lab_api::units_test
