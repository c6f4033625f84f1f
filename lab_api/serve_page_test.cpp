// The operator page served by `fogrig lab serve` (docs/operator-page.md "Lab mode"): the page
// this build made (web/ui) at /, health saying "mode": "lab", every API path the page asks for in
// lab mode answering 200 on a pushed lab, the page and its assets open with a token file while
// the API needs the viewer token, and the page in a real browser (test/browser/lab_page.mjs:
// chromium driven by playwright-core) over every view, sending nothing but GETs.
#include <gtest/gtest.h>
#include <sys/wait.h>

#include <array>
#include <cctype>
#include <cstdio>
#include <filesystem>
#include <fstream>
#include <regex>
#include <set>
#include <sstream>

#include "core/sha256.hpp"
#include "lab/testing/rig_tables.hpp"
#include "lab_api/serve_api.hpp"
#include "lab_api/testing/pushed_lab.hpp"
#include "service/certificate_service.hpp"
#include "web/auth.hpp"
#include "web/client.hpp"
#include "web/server.hpp"
#include "web/ui/static_dir.hpp"

namespace fogrig::lab_api::page_test {  // its own namespace: the test sources build as one unity unit
namespace {

using nlohmann::json;
using test_support::body;
using test_support::calibration_result;
using test_support::get;

void add_page_acceptance(const std::string& db, const std::string& serial, std::int64_t run,
                         double estimate_dph) {
  storage::AcceptanceStore store(db);
  storage::NewAcceptance n;
  n.unit_serial = serial;
  n.spec_name = "fog-x";
  n.spec_version = "2";
  n.spec_sha256 = std::string(64, 'c');
  n.spec_text = "name: fog-x\n";
  n.decision_rule = "guarded";
  n.outcome = "pass";
  n.runs = {run};
  n.record = {{"outcome", "pass"},
              {"spec", {{"name", "fog-x"}, {"version", "2"}, {"sha256", std::string(64, 'c')}}},
              {"unit", {{"serial", serial}, {"part_number", "FOG-X"}}},
              {"decision_rule", "guarded"},
              {"coverage_factor", 2.0},
              {"runs", {run}},
              {"authorised_by", "qa"},
              {"measurements",
               {{{"requirement", "bias"},
                 {"parameter", "bias_dph"},
                 {"estimate", estimate_dph},
                 {"expanded_uncertainty", 0.02},
                 {"unit", "deg/h"},
                 {"lower_limit", -1.0},
                 {"upper_limit", 1.0},
                 {"verdict", "pass"}}}}};
  n.authorised_by = "qa";
  store.add(n);
}

// As the page's URLSearchParams writes a query value.
std::string page_url_encode(const std::string& s) {
  static constexpr char kHex[] = "0123456789ABCDEF";
  std::string out;
  for (const char ch : s) {
    const auto c = static_cast<unsigned char>(ch);
    if (std::isalnum(c) || c == '-' || c == '_' || c == '.' || c == '*') {
      out += ch;
    } else {
      out += '%';
      out += kHex[c >> 4];
      out += kHex[c & 15];
    }
  }
  return out;
}

// The page's files: the operator page this build made (web/ui), or "" (FOGRIG_WEB_UI off).
std::string built_page_dir() {
  const auto dir = web::operator_page_dir();
  return !dir.empty() && std::filesystem::is_regular_file(std::filesystem::path(dir) / "app.js") ? dir : "";
}

// rig-a: run 1 (SN-1 on stream 0, SN-7 on stream 1; a ground calibration of SN-1), run 2 still
// running (SN-2); rig-b: run 1 (SN-1, a ground calibration). SN-1 and SN-7 are FOG-X, SN-2
// FOG-Y; acceptances with measurements: rig-a 1 SN-1 (0.4), 2 SN-7 (0.9); rig-b 1 SN-1 (0.6).
class LabPage : public ::testing::Test {
 protected:
  static void SetUpTestSuite() {
    lab_ = test_support::PushedLab::make({"rig-a", "rig-b"}, [](const test_support::PushedLab::Dbs& dbs) {
      const auto& a = dbs.at("rig-a");
      const auto& b = dbs.at("rig-b");
      lab_test::RigBuilder ra(a);
      const auto run1 = ra.add_run(2400, false, 1);
      ra.units.link_run_unit(run1, 1, "SN-7", "lv", "request");
      ra.add_run(600, true, 2);
      ra.units.upsert_unit(storage::make_unit_record("SN-1", "FOG-X", "space4", "B", "1.2.0"));
      ra.units.upsert_unit(storage::make_unit_record("SN-7", "FOG-X", "lv6"));
      ra.units.upsert_unit(storage::make_unit_record("SN-2", "FOG-Y"));
      ra.runs.put_result(run1, "ground-calibration", 1, calibration_result("SN-1", 0.11), 0);
      add_page_acceptance(a, "SN-1", run1, 0.4);
      add_page_acceptance(a, "SN-7", run1, 0.9);
      lab_test::RigBuilder rb(b);
      const auto run = rb.add_run(2400, false, 3);
      rb.units.upsert_unit(storage::make_unit_record("SN-1", "FOG-X", "space4", "C", "1.3.0"));
      rb.runs.put_result(run, "ground-calibration", 1, calibration_result("SN-1", 0.22), 0);
      add_page_acceptance(b, "SN-1", run, 0.6);
      // rig-b issued its acceptance's certificate: the lab's page lists it and opens it.
      service::Station station;
      station.id = "rig-b";
      station.site.name = "Lab 2";
      service::issue_certificate(b, 1, certificate::StationKey::generate(), station, "2026-12-20T15:30:00Z");
    });
  }
  static void TearDownTestSuite() { lab_.reset(); }
  void SetUp() override {
    if (!lab_testing::postgres_bin_dir()) GTEST_SKIP() << test_support::kNoPostgres;
    ASSERT_TRUE(lab_) << "the suite's set-up failed (above)";
    page_ = built_page_dir();
    if (page_.empty()) GTEST_SKIP() << "the operator page is not built (FOGRIG_WEB_UI=OFF)";
  }
  LabServeOptions options() const {
    auto o = lab_->options();
    o.static_dir = page_;
    return o;
  }
  // A token file with one viewer token; returns the token.
  std::string viewer_token_file(const std::string& file) const {
    std::string viewer = web::random_token();
    std::ofstream f(file);
    f << json{{"tokens",
               {{{"name", "lab viewer"}, {"role", "viewer"}, {"sha256", core::sha256_hex(viewer)}}}}}
             .dump();
    return viewer;
  }

  static std::unique_ptr<test_support::PushedLab> lab_;
  std::string page_;
};
std::unique_ptr<test_support::PushedLab> LabPage::lab_;

TEST_F(LabPage, ServesThePageAndItsAssetsAndHealthSaysLabMode) {
  LabApi lab(options());
  const auto h = lab.handler();
  const auto index = get(h, "/");
  ASSERT_EQ(index.status, 200) << index.body;
  EXPECT_EQ(index.content_type, "text/html; charset=utf-8");
  EXPECT_NE(index.body.find("src=\"app.js\""), std::string::npos) << index.body;
  EXPECT_NE(index.body.find("href=\"app.css\""), std::string::npos);
  EXPECT_EQ(get(h, "/index.html").body, index.body);
  const auto js = get(h, "/app.js");
  ASSERT_EQ(js.status, 200);
  EXPECT_EQ(js.content_type, "text/javascript; charset=utf-8");
  // The bundle knows the lab's paths and its read-only guard (web/ui/src/mode.js, api.js).
  EXPECT_NE(js.body.find("/api/v1/rigs/"), std::string::npos);
  EXPECT_NE(js.body.find("the lab page is read-only"), std::string::npos);
  const auto css = get(h, "/app.css");
  ASSERT_EQ(css.status, 200);
  EXPECT_EQ(css.content_type, "text/css; charset=utf-8");
  // Health (open) tells the page it is the lab's.
  const auto health = body(get(h, "/api/v1/health"));
  EXPECT_EQ(health["mode"], "lab");
  EXPECT_EQ(health["lab_id"], lab.lab_id());
  // The files are read-only too, and no path escapes the page's directory; the API's 404 is JSON.
  auto post = web::Request::from_target("POST", "/", "{}");
  post.remote_address = "127.0.0.1";
  EXPECT_EQ(h(post).status, 405);
  EXPECT_EQ(get(h, "/../../etc/passwd").status, 404);
  const auto missing = get(h, "/api/v1/nothing");
  EXPECT_EQ(missing.status, 404);
  EXPECT_EQ(body(missing)["error"]["code"], "not_found");
  // Without a static_dir there is no page (the API alone, as before).
  LabApi bare(lab_->options());
  EXPECT_EQ(get(bare.handler(), "/").status, 404);
}

// The paths the page's views ask for in lab mode (web/ui/src: main.js, runs.js, run.js, units.js,
// unit.js, acceptances.js, fleet.js), each on the pushed lab: every one a 200. The calibration
// links come from the unit's page, the samples' channels from the run's streams, as the page
// takes them; the browser test below checks that the page asks for nothing else.
TEST_F(LabPage, EveryApiPathThePageUsesAnswers200OnAPushedLab) {
  LabApi lab(options());
  const auto h = lab.handler();
  std::vector<std::string> paths{"/api/v1/health",
                                 "/api/v1/rigs",
                                 "/api/v1/runs?limit=25",
                                 "/api/v1/runs?limit=25&rig=rig-b",
                                 "/api/v1/runs?limit=25&status=completed",
                                 "/api/v1/runs?limit=25&procedure=noise",
                                 "/api/v1/units",
                                 "/api/v1/acceptances?limit=1000",
                                 "/api/v1/acceptances?limit=200",
                                 "/api/v1/acceptances?limit=200&unit=SN-1&outcome=pass",
                                 "/api/v1/acceptances?unit=SN-1&limit=1000",
                                 "/api/v1/units/SN-1",
                                 "/api/v1/units/SN-7",
                                 "/api/v1/fleet?part=FOG-X",
                                 "/api/v1/fleet?part=FOG-X&requirement=bias",
                                 "/api/v1/fleet?part=FOG-X&requirement=bias&parameter=bias_dph",
                                 "/api/v1/acceptances?limit=200&rig=rig-a",
                                 "/api/v1/units?rig=rig-b",
                                 "/api/v1/fleet?part=FOG-X&rig=rig-b",
                                 "/api/v1/runs?limit=25&q=RUNNING",
                                 "/api/v1/rigs/rig-a/acceptances/1/certificates",
                                 "/api/v1/rigs/rig-b/acceptances/1/certificates",
                                 "/api/v1/rigs/rig-b/certificates/FRC-rig-b-1-20261220T153000Z.pdf",
                                 "/api/v1/rigs/rig-b/certificates/FRC-rig-b-1-20261220T153000Z.html",
                                 "/api/v1/rigs/rig-b/certificates/FRC-rig-b-1-20261220T153000Z.json"};
  for (const auto& [rig, id] :
       std::vector<std::pair<std::string, int>>{{"rig-a", 1}, {"rig-a", 2}, {"rig-b", 1}}) {
    const auto base = "/api/v1/rigs/" + rig + "/runs/" + std::to_string(id);
    for (const char* p : {"", "/segments", "/events?limit=10000", "/results", "/streams", "/report.html",
                          "/report.json", "/report.csv"})
      paths.push_back(base + p);
    const auto streams = get(h, base + "/streams");
    ASSERT_EQ(streams.status, 200) << streams.body;
    const auto listed = body(streams);  // kept: a range over a temporary's member would dangle
    for (const auto& s : listed["streams"]) {
      const auto& layout = s["layout"];
      for (const auto& ch : layout.value("channel_names", json::array()))
        paths.push_back(base + "/samples?stream=" + std::to_string(s["stream"].get<int>()) +
                        "&channel=" + ch.get<std::string>() + "&max_points=800");
      for (int t = 1; t <= layout.value("temp_channels", 0); ++t)
        paths.push_back(base + "/samples?stream=" + std::to_string(s["stream"].get<int>()) + "&channel=t" +
                        std::to_string(t) + "&max_points=800");
    }
  }
  // The paging link of the run list across rigs: its cursor back as `before`.
  const auto first = body(get(h, "/api/v1/runs?limit=1"));
  ASSERT_TRUE(first["next_before"].is_string()) << first.dump();
  paths.push_back("/api/v1/runs?limit=1&before=" + page_url_encode(first["next_before"].get<std::string>()));
  const auto unit = body(get(h, "/api/v1/units/SN-1"));
  ASSERT_EQ(unit["calibration_files"].size(), 2u) << unit.dump();
  for (const auto& f : unit["calibration_files"]) paths.push_back(f["href"].get<std::string>());
  const auto acceptances = body(get(h, "/api/v1/acceptances?limit=1000"));
  for (const auto& a : acceptances["acceptances"])
    paths.push_back("/api/v1/rigs/" + a["rig"].get<std::string>() + "/acceptances/" +
                    std::to_string(a["id"].get<std::int64_t>()));
  int samples = 0;
  for (const auto& p : paths) {
    const auto r = get(h, p);
    EXPECT_EQ(r.status, 200) << p << ": " << r.body.substr(0, 300);
    if (p.find("/samples?") != std::string::npos) ++samples;
  }
  EXPECT_GE(samples, 6) << "a run's stream channels";
}

TEST_F(LabPage, WithATokenFileThePageIsOpenAndTheApiNeedsTheViewerToken) {
  const auto viewer = viewer_token_file(lab_->file("page-tokens.json"));
  auto o = options();
  o.auth = load_token_file(lab_->file("page-tokens.json"));
  LabApi lab(o);
  web::Server server(lab.handler(), {});
  auto c = web::HttpClient::from_url(server.url());
  // As the rig daemon: the page's files and health are open, the rest of the API is not.
  for (const char* p : {"/", "/index.html", "/app.js", "/app.css", "/api/v1/health"})
    EXPECT_EQ(c.get(p).status, 200) << p;
  EXPECT_EQ(c.get("/api/v1/health").json()["mode"], "lab");
  for (const char* p : {"/api/v1/runs", "/api/v1/rigs", "/api/v1/rigs/rig-a/runs/1", "/api/v1/units",
                        "/api/v1/openapi.json"}) {
    const auto r = c.get(p);
    EXPECT_EQ(r.status, 401) << p;
    EXPECT_NE(r.header("WWW-Authenticate").find("Bearer"), std::string::npos) << p;
  }
  c.set_bearer_token(web::random_token());
  EXPECT_EQ(c.get("/").status, 200) << "a wrong token does not hide the page";
  EXPECT_EQ(c.get("/api/v1/runs").status, 401);
  c.set_bearer_token(viewer);
  EXPECT_EQ(c.get("/").status, 200);
  EXPECT_EQ(c.get("/api/v1/runs").status, 200);
  EXPECT_EQ(c.get("/api/v1/rigs/rig-b/runs/1/samples?max_points=5").status, 200);
}

// The output and exit status of a shell command (its stderr into `log`).
std::pair<int, std::string> run_shell(const std::string& cmd, const std::string& log) {
  std::string out;
  FILE* p = ::popen((cmd + " 2>" + log).c_str(), "r");
  if (!p) return {-1, ""};
  std::array<char, 4096> buf{};
  while (const auto n = std::fread(buf.data(), 1, buf.size(), p)) out.append(buf.data(), n);
  const int st = ::pclose(p);
  return {WIFEXITED(st) ? WEXITSTATUS(st) : 128 + WTERMSIG(st), out};
}

std::string quoted(const std::string& s) { return "'" + s + "'"; }

// The page in headless chromium over the lab served with a token file (test/browser/lab_page.mjs):
// every view, only GETs, every API answer after the token a 200; and each path it asked for is
// one of the lab's routes.
TEST_F(LabPage, InABrowserEveryViewReadsTheLabAndSendsOnlyGets) {
  const std::string node = "/usr/bin/node", chromium = "/usr/bin/chromium";
  const auto modules = std::string(FOGRIG_BINARY_DIR) + "/web/npm/node_modules";
  const auto script = std::string(FOGRIG_SOURCE_DIR) + "/test/browser/lab_page.mjs";
  if (!std::filesystem::exists(node) || !std::filesystem::exists(chromium) ||
      !std::filesystem::exists(modules + "/playwright-core"))
    GTEST_SKIP()
        << "needs /usr/bin/node, /usr/bin/chromium and the page's node_modules (scripts/install-deps)";
  const auto viewer = viewer_token_file(lab_->file("browser-tokens.json"));
  auto o = options();
  o.auth = load_token_file(lab_->file("browser-tokens.json"));
  LabApi lab(o);
  web::ServerOptions so;
  so.threads = 2;
  web::Server server(lab.handler(), so);
  const auto shots = std::string(FOGRIG_BINARY_DIR) + "/lab_api/browser";
  const auto log = lab_->file("lab_page.log");
  const auto [rc, out] = run_shell(node + " " + quoted(script) + " --url " + server.url() + " --token " +
                                       viewer + " --node-modules " + quoted(modules) + " --chromium " +
                                       chromium + " --out " + quoted(shots),
                                   log);
  std::ifstream in(log);
  std::stringstream err;
  err << in.rdbuf();
  ASSERT_EQ(rc, 0) << out << "\n" << err.str();
  const auto line = out.substr(0, out.find('\n'));
  const auto paths = json::parse(line)["api_paths"];
  // What it asked for: each path (query dropped) one of the lab's routes; the views' kinds all there.
  const auto routes = lab.routes();
  std::set<std::string> used;
  for (const auto& p : paths) {
    const auto path = p.get<std::string>().substr(0, p.get<std::string>().find('?'));
    std::string matched;
    for (const auto& r : routes) {
      const std::regex re("^" + std::regex_replace(r.pattern, std::regex(R"(\{[a-z_]+\})"), "[^/]+") + "$");
      if (r.method == "GET" && std::regex_match(path, re)) matched = r.pattern;
    }
    EXPECT_FALSE(matched.empty()) << "the page asked for " << p << ": not a route of the lab";
    used.insert(matched);
  }
  for (const char* want :
       {"/api/v1/health", "/api/v1/rigs", "/api/v1/runs", "/api/v1/rigs/{rig}/runs/{id}",
        "/api/v1/rigs/{rig}/runs/{id}/segments", "/api/v1/rigs/{rig}/runs/{id}/events",
        "/api/v1/rigs/{rig}/runs/{id}/results", "/api/v1/rigs/{rig}/runs/{id}/streams",
        "/api/v1/rigs/{rig}/runs/{id}/samples", "/api/v1/rigs/{rig}/runs/{id}/report.html",
        "/api/v1/rigs/{rig}/runs/{id}/calibration.json", "/api/v1/units", "/api/v1/units/{serial}",
        "/api/v1/acceptances", "/api/v1/rigs/{rig}/acceptances/{id}",
        "/api/v1/rigs/{rig}/acceptances/{id}/certificates",
        "/api/v1/rigs/{rig}/certificates/{certificate_id}.html", "/api/v1/fleet"})
    EXPECT_TRUE(used.count(want)) << "the page never asked for " << want << " (" << paths.dump() << ")";
}

}  // namespace
}  // namespace fogrig::lab_api::page_test
