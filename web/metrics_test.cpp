// GET /metrics over a real socket: Prometheus text format, runs by status, HTTP requests by
// route pattern and status, the latency histogram, the daemon's families from the hook.
#include <fmt/format.h>

#include <regex>
#include <sstream>

#include "core/sha256.hpp"
#include "web/testing/api_fixture.hpp"

namespace fogrig::web {
namespace {

// The value of the sample `series` (name with labels, exactly as written), or -1.
double value_of(const std::string& text, const std::string& series) {
  std::istringstream in(text);
  std::string line;
  while (std::getline(in, line)) {
    if (line.rfind(series + " ", 0) == 0) return std::stod(line.substr(series.size() + 1));
  }
  return -1;
}

class MetricsTest : public testing::ApiServerTest {};

TEST_F(MetricsTest, PrometheusTextWithRunsRequestsAndLatency) {
  ApiHooks hooks;
  hooks.metrics = [] {
    return std::string(
        "# HELP fogrig_imu_frames_total Valid frames\n# TYPE fogrig_imu_frames_total counter\n"
        "fogrig_imu_frames_total{unit=\"imu\"} 42\n");
  };
  live = std::make_shared<LiveHub>();
  start(hooks);
  for (int i = 0; i < 3; ++i) ASSERT_EQ(get("/api/v1/runs/1").status, 200);
  ASSERT_EQ(get("/api/v1/runs/99").status, 404);
  ASSERT_EQ(get("/nowhere/7").status, 404);
  const auto r = get("/metrics");
  ASSERT_EQ(r.status, 200);
  EXPECT_EQ(r.header("Content-Type"), "text/plain; version=0.0.4; charset=utf-8");
  const std::string& t = r.body;
  // Every line is a comment or `name{labels} value`.
  const std::regex sample(
      R"(^[a-zA-Z_:][a-zA-Z0-9_:]*(\{([a-zA-Z_][a-zA-Z0-9_]*="([^"\\]|\\.)*",?)*\})? [-+0-9.eEInfNa]+$)");
  std::istringstream in(t);
  std::string line;
  int samples = 0;
  while (std::getline(in, line)) {
    if (line.rfind("# HELP ", 0) == 0 || line.rfind("# TYPE ", 0) == 0) continue;
    EXPECT_TRUE(std::regex_match(line, sample)) << line;
    ++samples;
  }
  EXPECT_GT(samples, 20);
  EXPECT_EQ(value_of(t, "fogrig_imu_frames_total{unit=\"imu\"}"), 42);
  EXPECT_EQ(value_of(t, "fogrig_runs{status=\"completed\"}"), 1);
  EXPECT_EQ(value_of(t, "fogrig_runs{status=\"running\"}"), 1);
  EXPECT_EQ(value_of(t, "fogrig_runs{status=\"failed\"}"), 1);
  EXPECT_EQ(value_of(t, "fogrig_runs{status=\"aborted\"}"), 0);
  EXPECT_EQ(value_of(t, R"(fogrig_http_requests_total{method="GET",route="/api/v1/runs/{id}",status="200"})"),
            3);
  EXPECT_EQ(value_of(t, R"(fogrig_http_requests_total{method="GET",route="/api/v1/runs/{id}",status="404"})"),
            1);
  EXPECT_EQ(value_of(t, R"(fogrig_http_requests_total{method="GET",route="other",status="404"})"), 1)
      << "an unmatched path is not a label value of its own";
  const double count =
      value_of(t, R"(fogrig_http_request_duration_seconds_count{route="/api/v1/runs/{id}"})");
  EXPECT_EQ(count, 4);
  EXPECT_EQ(
      value_of(t, R"(fogrig_http_request_duration_seconds_bucket{route="/api/v1/runs/{id}",le="+Inf"})"),
      count);
  double prev = 0;
  for (double le : HttpMetrics::kBuckets) {
    const double b = value_of(
        t, fmt::format(
               R"(fogrig_http_request_duration_seconds_bucket{{route="/api/v1/runs/{{id}}",le="{}"}})", le));
    EXPECT_GE(b, prev) << "cumulative at le=" << le;
    prev = b;
  }
  EXPECT_GT(value_of(t, R"(fogrig_http_request_duration_seconds_sum{route="/api/v1/runs/{id}"})"), 0);
  EXPECT_EQ(value_of(t, "fogrig_live_clients"), 0);
  // The next scrape counts the previous one.
  EXPECT_EQ(value_of(get("/metrics").body,
                     R"(fogrig_http_requests_total{method="GET",route="/metrics",status="200"})"),
            1);
}

TEST_F(MetricsTest, NeedsAViewerTokenWithAuth) {
  auth.enabled = true;
  auth.tokens = {{"v", Role::viewer, core::sha256("tok")}};
  start();
  EXPECT_EQ(get("/metrics").status, 401);
  client->set_bearer_token("tok");
  const auto r = get("/metrics");
  EXPECT_EQ(r.status, 200);
  EXPECT_EQ(value_of(r.body, "fogrig_auth_failures_total"), 0);
  EXPECT_EQ(value_of(r.body, R"(fogrig_http_requests_total{method="GET",route="/metrics",status="401"})"), 1);
}

TEST(Metrics, LabelValuesAreEscaped) {
  EXPECT_EQ(prometheus_escape("a\"b\\c\nd"), "a\\\"b\\\\c\\nd");
  std::string out;
  prometheus_family(out, "x_total", "counter", "help", {{{{"dev", "/dev/tty\"1"}}, 2.5}, {{}, 3}});
  EXPECT_EQ(out,
            "# HELP x_total help\n# TYPE x_total counter\nx_total{dev=\"/dev/tty\\\"1\"} 2.5\nx_total 3\n");
}

}  // namespace
}  // namespace fogrig::web

namespace fogrig::web {
namespace {

// Regression (fuzz_http_request): any token a client sent as its method became a label value
// kept forever — unbounded series, and /metrics repeating what clients sent (a token's hash
// sent as a method showed up there for every viewer).
TEST(Metrics, UnknownMethodsShareOneLabel) {
  HttpMetrics m;
  for (int i = 0; i < 1000; ++i) m.observe("X" + std::to_string(i), "other", 405, 0.001);
  m.observe("GET", "/api/v1/runs", 200, 0.001);
  std::string out;
  m.write(out);
  EXPECT_EQ(out.find("X1"), std::string::npos) << out.substr(0, 400);
  EXPECT_NE(out.find(R"(fogrig_http_requests_total{method="other",route="other",status="405"} 1000)"),
            std::string::npos)
      << out.substr(0, 800);
  EXPECT_NE(out.find(R"(method="GET",route="/api/v1/runs",status="200"} 1)"), std::string::npos);
}

}  // namespace
}  // namespace fogrig::web
