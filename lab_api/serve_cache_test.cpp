// lab serve's run list from memory (lab_api/page_cache.hpp over lab/change_listener.hpp): every
// page it serves is the store's own answer (the same bytes as a lab serve without the cache),
// and a rig's upload is seen by the next requests; /metrics tells each rig's runs and upload and
// the cache's state.
#include <fmt/format.h>
#include <gtest/gtest.h>

#include <chrono>
#include <fstream>
#include <string>
#include <thread>
#include <vector>

#include "core/sha256.hpp"
#include "lab/push.hpp"
#include "lab/testing/rig_tables.hpp"
#include "lab_api/serve_api.hpp"
#include "lab_api/testing/pushed_lab.hpp"
#include "web/auth.hpp"

namespace fogrig::lab_api {
namespace {

using namespace std::chrono_literals;
using nlohmann::json;
using test_support::body;
using test_support::get;

class LabServeCache : public ::testing::Test {
 protected:
  void SetUp() override {
    if (!lab_testing::postgres_bin_dir()) GTEST_SKIP() << test_support::kNoPostgres;
    lab_ = test_support::PushedLab::make({"rig-a", "rig-b"}, [](const test_support::PushedLab::Dbs& dbs) {
      lab_test::RigBuilder a(dbs.at("rig-a"));
      a.add_run(400, false, 1);
      a.add_run(300, true, 2);
      lab_test::RigBuilder b(dbs.at("rig-b"));
      b.add_run(500, false, 3);
    });
    ASSERT_TRUE(lab_);
  }
  void push(const std::string& rig) {
    lab::PushOptions o;
    o.rig_id = rig;
    lab::LabPusher(lab_->db(rig), lab_->conninfo(), o).push_all();
  }
  LabServeOptions uncached() const {
    auto o = lab_->options();
    o.cache = false;
    return o;
  }
  std::unique_ptr<test_support::PushedLab> lab_;
};

// The pages the tests compare: the first page, a rig's, filters, a search and paging cursors.
std::vector<std::string> pages() {
  return {"/api/v1/runs",
          "/api/v1/runs?limit=1",
          "/api/v1/runs?rig=rig-a",
          "/api/v1/runs?rig=rig-a&limit=1",
          "/api/v1/runs?status=running",
          "/api/v1/runs?procedure=noise&rig=rig-b",
          "/api/v1/runs?q=NOISE",
          "/api/v1/runs?rig=rig-a&before=2"};
}

TEST_F(LabServeCache, EveryPageFromMemoryIsTheStoresOwnAndAnUploadIsSeenAtOnce) {
  LabApi cached(lab_->options());
  LabApi direct(uncached());
  const auto hc = cached.handler();
  const auto hd = direct.handler();
  const auto same_everywhere = [&] {
    for (int round = 0; round < 2; ++round)  // the second round from memory
      for (const auto& p : pages()) {
        const auto c = get(hc, p), d = get(hd, p);
        EXPECT_EQ(c.status, 200) << p << ": " << c.body;
        EXPECT_EQ(c.body, d.body) << p << " (round " << round << ")";
      }
  };
  same_everywhere();
  EXPECT_EQ(get(hc, "/api/v1/runs?rig=rig-nope").status, 404);  // an error is never kept
  EXPECT_EQ(get(hc, "/api/v1/runs?rig=rig-nope").status, 404);
  EXPECT_EQ(body(get(hc, "/api/v1/runs"))["runs"].size(), 3u);

  // rig-a's running run ends and a new run starts; rig-a pushes. The page from memory follows as
  // soon as the listener has the notification (normally within milliseconds of the commit).
  {
    lab_test::RigBuilder a(lab_->db("rig-a"));
    a.runs.set_status(2, storage::RunStatus::completed, "ended by the test");
    a.add_run(200, true, 4);
  }
  const auto t0 = std::chrono::steady_clock::now();
  push("rig-a");
  const auto pushed = std::chrono::steady_clock::now();
  json now;
  while (std::chrono::steady_clock::now() - pushed < 2s) {
    now = body(get(hc, "/api/v1/runs"));
    if (now["runs"].size() == 4u) break;
    std::this_thread::sleep_for(1ms);
  }
  const auto seen = std::chrono::steady_clock::now();
  ASSERT_EQ(now["runs"].size(), 4u) << now.dump();
  std::printf("  the upload seen %.1f ms after the push returned (the push took %.0f ms)\n",
              std::chrono::duration<double, std::milli>(seen - pushed).count(),
              std::chrono::duration<double, std::milli>(pushed - t0).count());
  same_everywhere();
  const auto a_runs = body(get(hc, "/api/v1/runs?rig=rig-a"))["runs"];
  ASSERT_EQ(a_runs.size(), 3u);
  EXPECT_EQ(a_runs[1]["status"], "completed");
  EXPECT_EQ(a_runs[1]["reason"], "ended by the test");
}

TEST_F(LabServeCache, MetricsTellEachRigsRunsAndUploadAndTheCache) {
  LabApi lab(lab_->options());
  const auto h = lab.handler();
  for (int i = 0; i < 3; ++i) ASSERT_EQ(get(h, "/api/v1/runs").status, 200);
  const auto m = get(h, "/metrics");
  ASSERT_EQ(m.status, 200) << m.body;
  EXPECT_NE(m.content_type.find("text/plain; version=0.0.4"), std::string::npos);
  const auto has = [&](const std::string& line) {
    EXPECT_NE(m.body.find("\n" + line + "\n"), std::string::npos) << line << "\n" << m.body;
  };
  has("fogrig_lab_store_up 1");
  has(R"(fogrig_lab_runs{rig="rig-a",status="completed"} 1)");
  has(R"(fogrig_lab_runs{rig="rig-a",status="running"} 1)");
  has(R"(fogrig_lab_runs{rig="rig-b",status="completed"} 1)");
  has(R"(fogrig_lab_runs{rig="rig-b",status="failed"} 0)");
  has("fogrig_lab_serve_change_listener_up 1");
  has("fogrig_lab_serve_change_listener_connections_total 1");
  has("fogrig_lab_serve_run_list_cache_hits_total 2");
  has("fogrig_lab_serve_run_list_cache_misses_total 1");
  has("fogrig_lab_serve_run_list_cache_pages 1");
  has(R"(fogrig_http_requests_total{method="GET",route="/api/v1/runs",status="200"} 3)");
  for (const char* rig : {"rig-a", "rig-b"}) {
    const std::string key = fmt::format("fogrig_lab_rig_last_upload_timestamp_seconds{{rig=\"{}\"}} ", rig);
    const auto at = m.body.find(key);
    ASSERT_NE(at, std::string::npos) << key;
    const double t = std::stod(m.body.substr(at + key.size()));
    const double now =
        std::chrono::duration<double>(std::chrono::system_clock::now().time_since_epoch()).count();
    EXPECT_NEAR(t, now, 120.0) << rig;
  }

  // The store gone: /metrics still answers with the serve's own families.
  lab_->server().stop();
  const auto down = get(h, "/metrics");
  EXPECT_EQ(down.status, 200);
  EXPECT_NE(down.body.find("\nfogrig_lab_store_up 0\n"), std::string::npos) << down.body;
  EXPECT_EQ(get(h, "/api/v1/runs").status, 503);
  lab_->server().start();
}

TEST_F(LabServeCache, MetricsNeedAViewerTokenWhenTokensAreOn) {
  const std::string viewer = web::random_token();
  const auto file = lab_->file("tokens.json");
  {
    std::ofstream f(file);
    f << json{{"tokens", {{{"name", "scraper"}, {"role", "viewer"}, {"sha256", core::sha256_hex(viewer)}}}}}
             .dump();
  }
  auto o = lab_->options();
  o.auth = load_token_file(file);
  LabApi lab(o);
  const auto h = lab.handler();
  EXPECT_EQ(get(h, "/metrics").status, 401);
  EXPECT_EQ(get(h, "/metrics", viewer).status, 200);
}

}  // namespace
}  // namespace fogrig::lab_api
