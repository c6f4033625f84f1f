// End to end: the reports of a `fogrig demo` noise run — `fogrig export --format html|bundle`
// offline and GET /api/v1/runs/{id}/report.html|json|csv from the demo's daemon are the same
// documents (web/report.cpp), with the plots and the estimates beside the injected truth.
#include <gtest/gtest.h>
#include <signal.h>
#include <unistd.h>

#include <filesystem>
#include <fstream>
#include <nlohmann/json.hpp>
#include <regex>
#include <sstream>

#include "test/child_process.hpp"
#include "web/client.hpp"

namespace fogrig {
namespace {

using nlohmann::json;
using namespace std::chrono_literals;

std::string slurp(const std::filesystem::path& p) {
  std::ifstream f(p, std::ios::binary);
  std::stringstream s;
  s << f.rdbuf();
  return s.str();
}

std::size_t count(const std::string& text, const std::string& what) {
  std::size_t n = 0;
  for (auto p = text.find(what); p != std::string::npos; p = text.find(what, p + 1)) ++n;
  return n;
}

TEST(ReportE2E, ExportAndApiServeTheSameReports) {
  const auto dir =
      std::filesystem::temp_directory_path() / ("fogrig_report_e2e_" + std::to_string(::getpid()));
  std::filesystem::remove_all(dir);
  std::filesystem::create_directories(dir);
  const std::string db = (dir / "r.db").string(), tokens = (dir / "t.json").string();
  test::ChildProcess demo(FOGRIG_CLI, {"demo", "--param", "duration_s=60", "--port", "0", "--db", db,
                                       "--quiet", "--token-file", tokens});
  std::string url;
  const std::regex api_line(R"(^API: (http://[0-9.]+:[0-9]+)/)");
  for (int i = 0; i < 100 && url.empty(); ++i) {
    auto line = demo.read_line(120s);
    ASSERT_TRUE(line) << "demo ended before printing its API URL";
    std::smatch m;
    if (std::regex_search(*line, m, api_line)) url = m[1];
  }
  ASSERT_FALSE(url.empty());
  {
    // The report below needs a completed run with its noise result; when it is not, say why
    // (status, reason, the run's last events) so that a failure here can be read.
    auto c = web::HttpClient::from_url(url);
    std::ifstream tf0(tokens);
    c.set_bearer_token(json::parse(tf0)["viewer"].get<std::string>());
    const auto run = c.get("/api/v1/runs/1");
    if (run.status != 200 || run.json().value("status", "") != "completed") {
      const auto ev = c.get("/api/v1/runs/1/events");
      ADD_FAILURE() << "the demo run did not complete: " << run.body
                    << "\nevents: " << ev.body.substr(0, 4000);
    }
  }

  // Offline, from the same database (the run is final: the demo is only serving now).
  const auto html_path = dir / "r.html";
  auto [c1, o1] = test::run_command(
      FOGRIG_CLI, {"export", "--run", "1", "--db", db, "--format", "html", "--out", html_path.string()}, 60s);
  ASSERT_EQ(c1, 0) << o1;
  const auto bundle = dir / "bundle";
  auto [c2, o2] = test::run_command(
      FOGRIG_CLI, {"export", "--run", "1", "--db", db, "--format", "bundle", "--out", bundle.string()}, 60s);
  ASSERT_EQ(c2, 0) << o2;
  auto [c3, o3] = test::run_command(
      FOGRIG_CLI, {"export", "--run", "1", "--db", db, "--format", "bundle", "--out", bundle.string()}, 60s);
  EXPECT_EQ(c3, 2);
  EXPECT_NE(o3.find("exists"), std::string::npos) << o3;

  const std::string html = slurp(html_path);
  EXPECT_EQ(html.rfind("<!doctype html>", 0), 0u);
  EXPECT_EQ(html.find("<script"), std::string::npos);
  EXPECT_EQ(count(html, "<svg"), 6u) << "g1..g4, temperatures, Allan deviation";
  EXPECT_NE(html.find("Allan deviation (noise) with confidence intervals"), std::string::npos);
  EXPECT_NE(html.find("<td>N_g1</td>"), std::string::npos);
  EXPECT_NE(html.find("virtual rig"), std::string::npos);
  EXPECT_EQ(slurp(bundle / "report.html"), html);

  std::ifstream tf(tokens);
  auto client = web::HttpClient::from_url(url);
  client.set_bearer_token(json::parse(tf)["viewer"].get<std::string>());
  auto r = client.get("/api/v1/runs/1/report.html");
  ASSERT_EQ(r.status, 200);
  EXPECT_EQ(r.body, html) << "the daemon serves the report fogrig export writes";
  r = client.get("/api/v1/runs/1/report.json");
  ASSERT_EQ(r.status, 200);
  EXPECT_EQ(r.json(), json::parse(slurp(bundle / "run.json")));
  r = client.get("/api/v1/runs/1/report.csv");
  ASSERT_EQ(r.status, 200);
  EXPECT_EQ(r.body, slurp(bundle / "results.csv"));
  EXPECT_NE(r.body.find(",N_g1,"), std::string::npos);
  // N_g1 near the injected 0.005 °/√h: the truth column is filled on the virtual rig.
  std::istringstream rows(r.body);
  bool found = false;
  for (std::string line; std::getline(rows, line);) {
    const auto p = line.find(",N_g1,");
    if (p == std::string::npos) continue;
    found = true;
    std::vector<std::string> f;
    std::stringstream ss(line.substr(p + 1));
    for (std::string x; std::getline(ss, x, ',');) f.push_back(x);
    ASSERT_GE(f.size(), 6u) << line;
    EXPECT_NEAR(std::stod(f[1]), std::stod(f[4]), 0.2 * std::stod(f[4])) << line;
  }
  EXPECT_TRUE(found);
  demo.signal(SIGINT);
  EXPECT_EQ(demo.wait(20s), std::optional<int>(0));
  std::filesystem::remove_all(dir);
}

}  // namespace
}  // namespace fogrig
