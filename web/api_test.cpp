// API v1 read routes over a real socket, on a temp SQLite database filled through storage.
#include <future>
#include <numbers>
#include <regex>
#include <set>
#include <thread>

#include "web/testing/api_fixture.hpp"

namespace fogrig::web {
namespace {

using testing::error_of;
using testing::SampleDb;

class ApiTest : public testing::ApiServerTest {
 protected:
  void SetUp() override { start(); }
};

TEST_F(ApiTest, Health) {
  const auto r = get("/api/v1/health");
  ASSERT_EQ(r.status, 200);
  EXPECT_EQ(r.header("Content-Type"), "application/json; charset=utf-8");
  const auto j = r.json();
  EXPECT_EQ(j["status"], "ok");
  EXPECT_TRUE(std::regex_match(j["version"].get<std::string>(), std::regex(R"(\d+\.\d+\.\d+)"))) << j;
  EXPECT_GE(j["uptime_s"].get<double>(), 0.0);
  // The database's file name, not its path: health is open to everyone.
  EXPECT_EQ(j["db"], "runs.db");
  EXPECT_EQ(r.body.find(dir.path().string()), std::string::npos) << r.body;
  EXPECT_EQ(error_of(get("/api/v1/health?verbose=1"))["field"], "verbose");
}

TEST_F(ApiTest, ListRunsNewestFirstWithFiltersAndPaging) {
  auto ids = [](const nlohmann::json& j) {
    std::vector<std::int64_t> out;
    for (const auto& r : j["runs"]) out.push_back(r["id"]);
    return out;
  };
  const auto all = get("/api/v1/runs").json();
  EXPECT_EQ(ids(all), (std::vector<std::int64_t>{db.run3, db.run2, db.run1}));
  EXPECT_TRUE(all["next_before"].is_null());
  const auto& first = all["runs"][2];
  EXPECT_EQ(first["procedure"], "static-bias");
  EXPECT_EQ(first["status"], "completed");
  EXPECT_EQ(first["operator_name"], "alice");
  EXPECT_EQ(first["simulated"], true);
  EXPECT_TRUE(first["started_at"].is_string());
  EXPECT_TRUE(first["ended_at"].is_string());
  EXPECT_FALSE(first.contains("plan"));  // summaries leave the big JSON out
  EXPECT_EQ(all["runs"][1]["simulated"], false);
  EXPECT_TRUE(all["runs"][1]["ended_at"].is_null());
  EXPECT_EQ(all["runs"][0]["reason"], "turntable fault");

  EXPECT_EQ(ids(get("/api/v1/runs?status=running").json()), std::vector<std::int64_t>{db.run2});
  EXPECT_EQ(ids(get("/api/v1/runs?procedure=static-bias").json()),
            (std::vector<std::int64_t>{db.run3, db.run1}));
  EXPECT_EQ(ids(get("/api/v1/runs?procedure=static-bias&status=failed").json()),
            std::vector<std::int64_t>{db.run3});
  const auto page = get("/api/v1/runs?limit=2").json();
  EXPECT_EQ(ids(page), (std::vector<std::int64_t>{db.run3, db.run2}));
  EXPECT_EQ(page["next_before"], db.run2);
  const auto last = get("/api/v1/runs?limit=2&before=" + std::to_string(db.run2)).json();
  EXPECT_EQ(ids(last), std::vector<std::int64_t>{db.run1});
  EXPECT_TRUE(last["next_before"].is_null());
  // A full last page does not point at an empty one.
  EXPECT_TRUE(get("/api/v1/runs?limit=3").json()["next_before"].is_null());
  const auto full_last = get("/api/v1/runs?limit=1&before=" + std::to_string(db.run2)).json();
  EXPECT_EQ(ids(full_last), std::vector<std::int64_t>{db.run1});
  EXPECT_TRUE(full_last["next_before"].is_null()) << full_last.dump();
  EXPECT_EQ(get("/api/v1/runs?procedure=static-bias&limit=1").json()["next_before"], db.run3)
      << "the check for more runs keeps the filter";
  EXPECT_TRUE(
      get("/api/v1/runs?procedure=static-bias&status=failed&limit=1").json()["next_before"].is_null());
  EXPECT_EQ(ids(get("/api/v1/runs?status=").json()).size(), 3u);  // blank = no filter
}

TEST_F(ApiTest, ListRunsTextSearchCoversEveryRunAndPages) {
  auto ids = [](const nlohmann::json& j) {
    std::vector<std::int64_t> out;
    for (const auto& r : j["runs"]) out.push_back(r["id"]);
    return out;
  };
  EXPECT_EQ(ids(get("/api/v1/runs?q=ALICE").json()), std::vector<std::int64_t>{db.run1})
      << "operator, any case";
  EXPECT_EQ(ids(get("/api/v1/runs?q=table%20fault").json()), std::vector<std::int64_t>{db.run3}) << "reason";
  EXPECT_EQ(ids(get("/api/v1/runs?q=noise").json()), std::vector<std::int64_t>{db.run2}) << "procedure";
  EXPECT_EQ(ids(get("/api/v1/runs?q=runn").json()), std::vector<std::int64_t>{db.run2}) << "status";
  EXPECT_EQ(ids(get("/api/v1/runs?q=" + std::to_string(db.run2)).json()).front(), db.run2) << "id";
  EXPECT_TRUE(get("/api/v1/runs?q=%25").json()["runs"].empty()) << "a % is the text, not a wildcard";
  EXPECT_TRUE(get("/api/v1/runs?q=nobody").json()["runs"].empty());
  EXPECT_EQ(ids(get("/api/v1/runs?q=&limit=5").json()).size(), 3u) << "blank = no filter";
  // Paging through the matches only, with the other filters.
  const auto p1 = get("/api/v1/runs?q=static&limit=1").json();
  EXPECT_EQ(ids(p1), std::vector<std::int64_t>{db.run3});
  ASSERT_EQ(p1["next_before"], db.run3);
  const auto p2 = get("/api/v1/runs?q=static&limit=1&before=" + std::to_string(db.run3)).json();
  EXPECT_EQ(ids(p2), std::vector<std::int64_t>{db.run1});
  EXPECT_TRUE(p2["next_before"].is_null());
  EXPECT_EQ(ids(get("/api/v1/runs?q=static&status=completed").json()), std::vector<std::int64_t>{db.run1});
  const auto r = get("/api/v1/runs?q=" + std::string(201, 'x'));
  EXPECT_EQ(r.status, 400);
  EXPECT_EQ(error_of(r)["field"], "q");
}

TEST_F(ApiTest, ListRunsBadInputNamesTheField) {
  struct Case {
    const char* query;
    const char* field;
  };
  for (const auto& c : {Case{"status=bogus", "status"}, Case{"limit=0", "limit"}, Case{"limit=1001", "limit"},
                        Case{"limit=ten", "limit"}, Case{"before=-3", "before"}, Case{"limt=5", "limt"},
                        Case{"limit=1&limit=2", "limit"}}) {
    const auto r = get(std::string("/api/v1/runs?") + c.query);
    EXPECT_EQ(r.status, 400) << c.query;
    const auto e = error_of(r);
    EXPECT_EQ(e["code"], "bad_request") << c.query;
    EXPECT_EQ(e["field"], c.field) << c.query;
  }
  EXPECT_EQ(error_of(get("/api/v1/runs?limit=0"))["message"], "limit must be an integer 1..1000");
  EXPECT_NE(error_of(get("/api/v1/runs?status=bogus"))["message"].get<std::string>().find("interrupted"),
            std::string::npos);
}

TEST_F(ApiTest, OneRun) {
  const auto j = get("/api/v1/runs/" + std::to_string(db.run1)).json();
  EXPECT_EQ(j["id"], db.run1);
  EXPECT_EQ(j["params"], (nlohmann::json{{"hours", 1}}));
  EXPECT_EQ(j["plan"]["steps"].size(), 2u);
  EXPECT_EQ(j["rig_config"]["imu"], "space4");
  EXPECT_EQ(j["sim_config"]["seed"], 42);
  EXPECT_TRUE(get("/api/v1/runs/" + std::to_string(db.run2)).json()["sim_config"].is_null());

  const auto missing = get("/api/v1/runs/999");
  EXPECT_EQ(missing.status, 404);
  EXPECT_EQ(error_of(missing)["code"], "not_found");
  EXPECT_EQ(error_of(missing)["field"], "id");
  const auto bad = get("/api/v1/runs/abc");
  EXPECT_EQ(bad.status, 400);
  EXPECT_EQ(error_of(bad)["field"], "id");
  for (const char* sub : {"segments", "events", "results", "streams", "samples"}) {
    EXPECT_EQ(get(std::string("/api/v1/runs/999/") + sub).status, 404) << sub;
  }
}

TEST_F(ApiTest, SegmentsEventsResults) {
  const auto base = "/api/v1/runs/" + std::to_string(db.run1);
  const auto seg = get(base + "/segments").json();
  ASSERT_EQ(seg["segments"].size(), 2u);
  EXPECT_EQ(seg["segments"][0]["id"], db.seg_closed);
  EXPECT_EQ(seg["segments"][0]["last_sample"], 999);
  EXPECT_EQ(seg["segments"][0]["conditions"]["azimuth_deg"], 0);
  EXPECT_TRUE(seg["segments"][1]["last_sample"].is_null());  // still open
  EXPECT_EQ(seg["segments"][1]["first_sample"], 1000);

  const auto ev = get(base + "/events").json();
  ASSERT_EQ(ev["events"].size(), 3u);
  EXPECT_EQ(ev["events"][0]["message"], "started");
  EXPECT_TRUE(ev["events"][0]["sample"].is_null());
  EXPECT_EQ(ev["events"][1]["sample"], 500);
  EXPECT_EQ(ev["events"][1]["data"]["lost"], 2);
  EXPECT_EQ(ev["events"][1]["level"], "warning");
  EXPECT_EQ(ev["last_id"], db.ev3);
  const auto newer = get(base + "/events?after=" + std::to_string(db.ev1)).json();
  ASSERT_EQ(newer["events"].size(), 2u);
  EXPECT_EQ(newer["events"][0]["id"], db.ev2);
  const auto none = get(base + "/events?after=" + std::to_string(db.ev3)).json();
  EXPECT_TRUE(none["events"].empty());
  EXPECT_EQ(none["last_id"], db.ev3);
  EXPECT_EQ(get(base + "/events?limit=1").json()["events"].size(), 1u);
  EXPECT_EQ(error_of(get(base + "/events?after=x"))["field"], "after");

  const auto res = get(base + "/results").json();
  ASSERT_EQ(res["results"].size(), 2u);
  std::set<std::string> pipelines;
  for (const auto& r : res["results"]) pipelines.insert(r["pipeline"]);
  EXPECT_EQ(pipelines, (std::set<std::string>{"allan", "bias"}));
  EXPECT_EQ(res["results"][0]["result"]["verdict"], "pass");

  const auto streams = get(base + "/streams").json();
  ASSERT_EQ(streams["streams"].size(), 1u);
  EXPECT_EQ(streams["streams"][0]["samples"], SampleDb::kSamples);
  EXPECT_EQ(streams["streams"][0]["last_index"], SampleDb::kSamples - 1);
  EXPECT_EQ(streams["streams"][0]["layout"]["rate_hz"], 200.0);
}

TEST_F(ApiTest, SamplesDecimatedInDegPerHour) {
  const auto base = "/api/v1/runs/" + std::to_string(db.run1) + "/samples";
  const auto j = get(base + "?max_points=10").json();
  EXPECT_EQ(j["unit"], "deg/h");
  EXPECT_EQ(j["channel"], "g1");
  EXPECT_EQ(j["rate_hz"], 200.0);
  ASSERT_EQ(j["min"].size(), 10u);
  std::int64_t total = 0;
  for (std::size_t k = 0; k < 10; ++k) {
    EXPECT_EQ(j["from"][k], static_cast<std::int64_t>(k) * 200);
    EXPECT_EQ(j["to"][k], static_cast<std::int64_t>(k) * 200 + 199);
    for (const char* f : {"min", "max", "mean"}) EXPECT_NEAR(j[f][k].get<double>(), SampleDb::g1_dph(), 1e-9);
    total += j["count"][k].get<std::int64_t>();
  }
  EXPECT_EQ(total, SampleDb::kSamples);

  // g2 is a ramp of one count per sample: bucket min/max are its ends.
  const auto ramp = get(base + "?channel=g2&from=100&to=299&max_points=2&unit=rad_s").json();
  EXPECT_EQ(ramp["unit"], "rad/s");
  ASSERT_EQ(ramp["min"].size(), 2u);
  const double lsb_rads = std::ldexp(1.0, -21) * std::numbers::pi / 180.0;
  EXPECT_NEAR(ramp["min"][0].get<double>(), 100 * lsb_rads, 1e-15);
  EXPECT_NEAR(ramp["max"][0].get<double>(), 199 * lsb_rads, 1e-15);
  EXPECT_NEAR(ramp["mean"][1].get<double>(), 249.5 * lsb_rads, 1e-15);
  EXPECT_EQ(get(base + "?channel=g1&unit=dps&max_points=1").json()["unit"], "deg/s");

  const auto temp = get(base + "?channel=t1&max_points=1").json();
  EXPECT_EQ(temp["unit"], "degC");
  EXPECT_NEAR(temp["min"][0].get<double>(), 25.0, 1e-12);
  EXPECT_NEAR(temp["max"][0].get<double>(), 25.0 + 1.0 / 256, 1e-12);
  EXPECT_EQ(get(base + "?from=5000").json()["min"].size(), 0u);  // beyond the stored range
}

TEST_F(ApiTest, SamplesBadInputNamesTheField) {
  const auto base = "/api/v1/runs/" + std::to_string(db.run1) + "/samples";
  struct Case {
    std::string query;
    int status;
    const char* field;
  };
  for (const auto& c : {Case{"channel=g9", 400, "channel"}, Case{"channel=t1&unit=dph", 400, "unit"},
                        Case{"unit=furlong", 400, "unit"}, Case{"max_points=0", 400, "max_points"},
                        Case{"from=10&to=5", 400, "from"}, Case{"from=-1", 400, "from"},
                        Case{"stream=1", 404, "stream"}, Case{"chanel=g1", 400, "chanel"}}) {
    const auto r = get(base + "?" + c.query);
    EXPECT_EQ(r.status, c.status) << c.query;
    EXPECT_EQ(error_of(r)["field"], c.field) << c.query;
  }
  // A run without samples has no stream 0.
  EXPECT_EQ(error_of(get("/api/v1/runs/" + std::to_string(db.run2) + "/samples"))["field"], "stream");
}

TEST_F(ApiTest, MethodsAndMissingRoutes) {
  const auto r = client->request("DELETE", "/api/v1/runs/1");
  EXPECT_EQ(r.status, 405);
  EXPECT_EQ(r.header("Allow"), "GET");
  EXPECT_EQ(error_of(r)["code"], "method_not_allowed");
  // Without hooks the control endpoints do not exist: nothing pretends to start a run.
  const auto post = client->post("/api/v1/runs", {{"procedure", "noise"}});
  EXPECT_EQ(post.status, 405);
  EXPECT_EQ(post.header("Allow"), "GET");
  for (const char* p : {"/api/v1/runs/1/pause", "/api/v1/runs/1/stop", "/api/v1/runs/1/prompt"}) {
    EXPECT_EQ(client->post(p, nlohmann::json::object()).status, 404) << p;
  }
  EXPECT_EQ(get("/api/v1/rig").status, 404);
  EXPECT_EQ(get("/api/v1/procedures").status, 404);
  EXPECT_EQ(get("/").status, 404);  // no static_dir
  EXPECT_EQ(get("/api/v2/runs").status, 404);
}

TEST_F(ApiTest, KeepAliveAcrossRoutes) {
  const auto id = std::to_string(db.run1);
  const std::vector<std::string> targets{
      "/api/v1/health",     "/api/v1/runs",
      "/api/v1/runs/" + id, "/api/v1/runs/" + id + "/segments",
      "/api/v1/runs/999",   "/api/v1/runs/" + id + "/samples?max_points=5"};
  for (const auto& t : targets) {
    const auto r = get(t);
    EXPECT_TRUE(r.keep_alive) << t;
  }
  EXPECT_EQ(client->connects(), 1);
  EXPECT_EQ(server->stats().connections, 1u);
}

TEST_F(ApiTest, ConcurrentClientsEachGetTheirOwnStore) {
  const auto target = "/api/v1/runs/" + std::to_string(db.run1) + "/samples?channel=g2&max_points=50";
  const auto want = get(target).body;
  std::vector<std::future<int>> workers;
  for (int t = 0; t < 4; ++t) {
    workers.push_back(std::async(std::launch::async, [&] {
      HttpClient c("127.0.0.1", server->port());
      int same = 0;
      for (int i = 0; i < 25; ++i) {
        same += c.get(target).body == want;
        same += c.get("/api/v1/runs?limit=2").status == 200;
      }
      return same;
    }));
  }
  for (auto& w : workers) EXPECT_EQ(w.get(), 50);
}

}  // namespace
}  // namespace fogrig::web
