// The lab's read API against the rigs' own: two rig databases built with the storage API, pushed
// into a throwaway PostgreSQL cluster; every run's JSON from the lab equals the rig's web::Api
// answer on its SQLite file (minus the added "rig").
#include "lab_api/serve_api.hpp"

#include <fmt/format.h>
#include <gtest/gtest.h>

#include <fstream>
#include <map>
#include <set>

#include "core/sha256.hpp"
#include "lab/push.hpp"
#include "lab/testing/rig_tables.hpp"
#include "lab_api/testing/pushed_lab.hpp"
#include "web/api.hpp"
#include "web/client.hpp"
#include "web/server.hpp"

namespace fogrig::lab_api {
namespace {

using nlohmann::json;
using test_support::body;
using test_support::get;
using test_support::without_rig;

// Two rigs pushed into one lab: rig-a with two completed runs and one still running, rig-b with
// one completed run (its ids overlap rig-a's: the lab keys them by rig).
class LabServe : public ::testing::Test {
 protected:
  static void SetUpTestSuite() {
    lab_ = test_support::PushedLab::make({"rig-a", "rig-b"}, [](const test_support::PushedLab::Dbs& dbs) {
      lab_test::RigBuilder a(dbs.at("rig-a"));
      a.add_run(1300, false, 1);
      a.add_acceptance(a.add_run(700, false, 2));
      a.add_run(450, true, 3);
      lab_test::RigBuilder b(dbs.at("rig-b"));
      // Its reason is one the run list must escape: quotes, a backslash, controls, non-ASCII (set
      // as it ends: a final status keeps its reason).
      b.runs.set_status(b.add_run(900, true, 4), storage::RunStatus::completed,
                        "operator note: \"s3\" redone \\ température 70 °C\n\x01 (ü)");
    });
  }
  static void TearDownTestSuite() { lab_.reset(); }
  void SetUp() override {
    if (!lab_testing::postgres_bin_dir()) GTEST_SKIP() << test_support::kNoPostgres;
    ASSERT_TRUE(lab_) << "the suite's set-up failed (above)";
  }

  static std::unique_ptr<test_support::PushedLab> lab_;
};
std::unique_ptr<test_support::PushedLab> LabServe::lab_;

TEST_F(LabServe, EveryRunsJsonEqualsTheRigsOwnAnswer) {
  LabApi lab(lab_->options());
  const auto lh = lab.handler();
  int compared = 0;
  for (const auto& [rig, db] : lab_->dbs()) {
    web::ApiContext ctx;
    ctx.db_path = db;
    web::Api rig_api(ctx);
    const auto rh = rig_api.handler();
    const auto runs = body(get(rh, "/api/v1/runs"))["runs"];
    ASSERT_FALSE(runs.empty());
    // The rig's run list is the lab's list of that rig, row for row.
    const auto lab_runs = get(lh, "/api/v1/runs?rig=" + rig);
    ASSERT_EQ(lab_runs.status, 200) << lab_runs.body;
    json stripped = json::array();
    const auto listed = body(lab_runs);
    for (const auto& r : listed["runs"]) {
      EXPECT_EQ(r["rig"], rig);
      stripped.push_back(without_rig(r));
    }
    EXPECT_EQ(stripped.dump(), runs.dump());
    // The page is written without a DOM: its bytes are nlohmann's dump of the same JSON.
    EXPECT_EQ(lab_runs.body, listed.dump()) << rig;
    for (const auto& run : runs) {
      const auto id = std::to_string(run["id"].get<std::int64_t>());
      std::vector<std::string> tails{"",         "/segments",         "/events", "/events?after=1&limit=1",
                                     "/results", "/results?stream=0", "/streams"};
      const auto streams = body(get(rh, "/api/v1/runs/" + id + "/streams"));
      for (const auto& s : streams["streams"]) {
        const auto st = std::to_string(s["stream"].get<int>());
        for (const std::string q : {"", "&channel=g2&max_points=7", "&channel=t1&max_points=1",
                                    "&max_points=10000&unit=dps", "&from=100&to=333&max_points=13"})
          tails.push_back(fmt::format("/samples?stream={}{}", st, q));
      }
      for (const auto& tail : tails) {
        const auto want = get(rh, fmt::format("/api/v1/runs/{}{}", id, tail));
        const auto got = get(lh, fmt::format("/api/v1/rigs/{}/runs/{}{}", rig, id, tail));
        ASSERT_EQ(want.status, 200) << tail << want.body;
        ASSERT_EQ(got.status, 200) << tail << got.body;
        const auto g = body(got);
        EXPECT_EQ(g["rig"], rig) << tail;
        EXPECT_EQ(without_rig(g).dump(), body(want).dump()) << rig << " run " << id << tail;
        ++compared;
      }
      // A decimated read really has buckets (the comparison is not of two empty answers).
      const auto samples =
          body(get(lh, fmt::format("/api/v1/rigs/{}/runs/{}/samples?max_points=7", rig, id)));
      EXPECT_FALSE(samples["mean"].empty()) << rig << " run " << id;
    }
  }
  EXPECT_GE(compared, 4 * 17);
}

TEST_F(LabServe, UnitsAcrossRigsAreEachRigsOwnList) {
  LabApi lab(lab_->options());
  const auto lh = lab.handler();
  std::size_t total = 0;
  for (const auto& [rig, db] : lab_->dbs()) {
    web::ApiContext ctx;
    ctx.db_path = db;
    web::Api rig_api(ctx);
    const auto want = body(get(rig_api.handler(), "/api/v1/units"));
    ASSERT_FALSE(want["units"].empty());
    const auto got = get(lh, "/api/v1/units?rig=" + rig);
    ASSERT_EQ(got.status, 200) << got.body;
    json stripped = json::array();
    const auto listed = body(got);
    for (const auto& u : listed["units"]) stripped.push_back(without_rig(u));
    EXPECT_EQ(stripped.dump(), want["units"].dump()) << rig;
    total += want["units"].size();
  }
  const auto all = body(get(lh, "/api/v1/units"));
  ASSERT_EQ(all["units"].size(), total);
  // By serial, then rig: SN-1 of rig-a before SN-1 of rig-b.
  EXPECT_EQ(all["units"][0]["serial"], "SN-1");
  EXPECT_EQ(all["units"][0]["rig"], "rig-a");
  EXPECT_EQ(all["units"][1]["serial"], "SN-1");
  EXPECT_EQ(all["units"][1]["rig"], "rig-b");
  EXPECT_EQ(get(lh, "/api/v1/units?rig=rig-z").status, 404);
}

TEST_F(LabServe, ListsRunsAcrossRigsPagesAndFiltersThem) {
  LabApi lab(lab_->options());
  const auto h = lab.handler();
  const auto rigs = body(get(h, "/api/v1/rigs"))["rigs"];
  ASSERT_EQ(rigs.size(), 2u) << rigs.dump();
  EXPECT_EQ(rigs[0]["rig"], "rig-a");
  EXPECT_EQ(rigs[0]["runs"], 3);
  EXPECT_EQ(rigs[1]["rig"], "rig-b");
  EXPECT_EQ(rigs[1]["runs"], 1);
  EXPECT_TRUE(rigs[1]["last_upload"].is_string());

  const auto all = body(get(h, "/api/v1/runs"));
  ASSERT_EQ(all["runs"].size(), 4u);
  EXPECT_TRUE(all["next_before"].is_null());
  for (std::size_t i = 1; i < all["runs"].size(); ++i)  // newest first
    EXPECT_GE(all["runs"][i - 1]["created_at"].get<std::string>(),
              all["runs"][i]["created_at"].get<std::string>());
  // Pages of one: every run once, then no next page.
  std::set<std::string> seen;
  std::string before;
  for (int page = 0; page < 10; ++page) {
    const auto r = get(h, "/api/v1/runs?limit=1" + (before.empty() ? "" : "&before=" + before));
    ASSERT_EQ(r.status, 200) << r.body;
    const auto b = body(r);
    ASSERT_EQ(b["runs"].size(), 1u) << b.dump();
    seen.insert(b["runs"][0]["rig"].get<std::string>() + "/" + std::to_string(b["runs"][0]["id"].get<int>()));
    if (b["next_before"].is_null()) break;
    before = b["next_before"].get<std::string>();
  }
  EXPECT_EQ(seen, (std::set<std::string>{"rig-a/1", "rig-a/2", "rig-a/3", "rig-b/1"}));

  const json running = body(get(h, "/api/v1/runs?status=running"))["runs"];
  ASSERT_EQ(running.size(), 1u);
  EXPECT_EQ(running[0]["rig"], "rig-a");
  EXPECT_EQ(body(get(h, "/api/v1/runs?rig=rig-b&procedure=noise"))["runs"].size(), 1u);
  EXPECT_EQ(body(get(h, "/api/v1/runs?procedure=thermal"))["runs"].size(), 0u);
  const auto paged = body(get(h, "/api/v1/runs?rig=rig-a&limit=2"));
  EXPECT_EQ(paged["next_before"], 2);
  EXPECT_EQ(body(get(h, "/api/v1/runs?rig=rig-a&before=2"))["runs"].size(), 1u);
}

// The text search (q) is the rig's: for each rig, the lab's page of matches is the rig's own page
// (case folded in ASCII only, a % or a backslash the text itself); across rigs the matches of
// every rig, paged with the cursor.
TEST_F(LabServe, TheTextSearchFindsWhatEachRigFinds) {
  LabApi lab(lab_->options());
  const auto lh = lab.handler();
  const std::vector<std::string> texts{
      "TESTER",           "running",          "noise", "2",  "%25", "%5C", "redone", "S3%22",
      "TEMP%C3%89RATURE", "temp%C3%A9rature", "",      "zzz"};
  std::map<std::string, std::size_t> across;  // q → matches over both rigs
  for (const auto& [rig, db] : lab_->dbs()) {
    web::ApiContext ctx;
    ctx.db_path = db;
    web::Api rig_api(ctx);
    const auto rh = rig_api.handler();
    for (const auto& q : texts) {
      const auto want = get(rh, "/api/v1/runs?q=" + q);
      const auto got = get(lh, fmt::format("/api/v1/runs?rig={}&q={}", rig, q));
      ASSERT_EQ(want.status, 200) << want.body;
      ASSERT_EQ(got.status, 200) << got.body;
      json stripped = json::array();
      const json listed = body(got);
      for (const auto& r : listed["runs"]) stripped.push_back(without_rig(r));
      EXPECT_EQ(stripped.dump(), body(want)["runs"].dump()) << rig << " q=" << q;
      across[q] += stripped.size();
    }
  }
  EXPECT_EQ(across["TESTER"], 4u) << "every run's operator";
  EXPECT_EQ(across["running"], 1u);
  EXPECT_EQ(across["redone"], 1u) << "rig-b's reason";
  EXPECT_EQ(across["%25"], 0u) << "a % is the text, not a wildcard";
  EXPECT_EQ(across["temp%C3%A9rature"], 1u);
  EXPECT_EQ(across["TEMP%C3%89RATURE"], 0u) << "non-ASCII letters are not folded, as on the rig";
  for (const auto& q : texts)
    EXPECT_EQ(body(get(lh, "/api/v1/runs?q=" + q))["runs"].size(), across[q]) << "across rigs, q=" << q;
  // Paging through the matches across rigs: each once.
  std::set<std::string> seen;
  std::string before;
  for (int page = 0; page < 10; ++page) {
    const auto b =
        body(get(lh, "/api/v1/runs?q=tester&limit=1" + (before.empty() ? "" : "&before=" + before)));
    ASSERT_EQ(b["runs"].size(), 1u) << b.dump();
    seen.insert(b["runs"][0]["rig"].get<std::string>() + "/" + std::to_string(b["runs"][0]["id"].get<int>()));
    if (b["next_before"].is_null()) break;
    before = b["next_before"].get<std::string>();
  }
  EXPECT_EQ(seen.size(), 4u);
  const auto too_long = get(lh, "/api/v1/runs?q=" + std::string(201, 'x'));
  EXPECT_EQ(too_long.status, 400);
  EXPECT_EQ(body(too_long)["error"]["field"], "q");
}

TEST_F(LabServe, BadQueriesNameTheFieldUnknownRigsAndRunsAre404) {
  LabApi lab(lab_->options());
  const auto h = lab.handler();
  const auto field = [&](const std::string& target, int status) {
    const auto r = get(h, target);
    EXPECT_EQ(r.status, status) << target << " " << r.body;
    const auto b = body(r);
    return b.contains("error") ? b["error"].value("field", std::string("-")) : std::string("no error");
  };
  EXPECT_EQ(field("/api/v1/runs?limit=0", 400), "limit");
  EXPECT_EQ(field("/api/v1/runs?status=sleeping", 400), "status");
  EXPECT_EQ(field("/api/v1/runs?rig=bad%20rig", 400), "rig");
  EXPECT_EQ(field("/api/v1/runs?before=17", 400), "before");
  EXPECT_EQ(field("/api/v1/runs?colour=red", 400), "colour");
  EXPECT_EQ(field("/api/v1/runs?rig=rig-z", 404), "rig");
  EXPECT_EQ(field("/api/v1/rigs/rig-z/runs/1", 404), "rig");
  EXPECT_EQ(field("/api/v1/rigs/rig-a/runs/99", 404), "id");
  EXPECT_EQ(field("/api/v1/rigs/rig-b/runs/2/segments", 404), "id");
  EXPECT_EQ(field("/api/v1/rigs/rig-a/runs/0", 400), "id");
  EXPECT_EQ(field("/api/v1/rigs/rig-a/runs/1/samples?stream=7", 404), "stream");
  EXPECT_EQ(field("/api/v1/rigs/rig-a/runs/1/samples?channel=zz", 400), "channel");
  EXPECT_EQ(field("/api/v1/rigs/rig-a/runs/1/samples?max_points=0", 400), "max_points");
  EXPECT_EQ(field("/api/v1/rigs/rig-a/runs/1/events?limit=x", 400), "limit");
}

TEST_F(LabServe, ATokenFileRequiresAViewerTokenOverRealHttp) {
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
  EXPECT_EQ(c.get("/api/v1/health").status, 200);
  const auto refused = c.get("/api/v1/runs");
  EXPECT_EQ(refused.status, 401);
  EXPECT_NE(refused.header("WWW-Authenticate").find("Bearer"), std::string::npos);
  c.set_bearer_token(web::random_token());
  EXPECT_EQ(c.get("/api/v1/rigs").status, 401);
  c.set_bearer_token(viewer);
  const auto ok = c.get("/api/v1/rigs/rig-b/runs/1/samples?max_points=5");
  ASSERT_EQ(ok.status, 200) << ok.body;
  EXPECT_EQ(ok.json()["rig"], "rig-b");
  EXPECT_EQ(c.get("/api/v1/runs").json()["runs"].size(), 4u);

  // A bad token file names the field.
  {
    std::ofstream f(file);
    f << R"({"tokens": [{"name": "x", "role": "viewer", "sha256": "abc"}]})";
  }
  try {
    load_token_file(file);
    FAIL();
  } catch (const std::invalid_argument& e) {
    EXPECT_NE(std::string(e.what()).find("tokens[0].sha256"), std::string::npos) << e.what();
  }
}

}  // namespace
}  // namespace fogrig::lab_api
