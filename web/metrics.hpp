// Prometheus text exposition (format 0.0.4) for GET /metrics: the HTTP request metrics of
// web::Api and small helpers for the daemon's own gauges and counters.
//
//   fogrig_http_requests_total{method="GET",route="/api/v1/runs/{id}",status="200"} 12
//   fogrig_http_request_duration_seconds_bucket{route="/api/v1/runs/{id}",le="0.001"} 10
//
// `route` is the matched route pattern (never the raw path, so ids do not multiply the series);
// a request no route matched is route="other". Thread-safe.
#pragma once

#include <array>
#include <cstdint>
#include <map>
#include <mutex>
#include <string>
#include <string_view>
#include <tuple>
#include <utility>
#include <vector>

namespace fogrig::web {

// A label value escaped for the text format (\\, \", \n).
std::string prometheus_escape(std::string_view v);

// Appends one metric family: "# HELP", "# TYPE" and a sample per (labels, value).
// labels: {{"unit","imu"}, ...}; type "counter" or "gauge".
using PromLabels = std::vector<std::pair<std::string, std::string>>;
void prometheus_family(std::string& out, const std::string& name, const std::string& type,
                       const std::string& help, const std::vector<std::pair<PromLabels, double>>& samples);

class HttpMetrics {
 public:
  static constexpr std::array<double, 12> kBuckets{0.0005, 0.001, 0.0025, 0.005, 0.01, 0.025,
                                                   0.05,   0.1,   0.25,   0.5,   1.0,  2.5};
  void observe(const std::string& method, const std::string& route, int status, double seconds);
  void write(std::string& out) const;

 private:
  struct Histogram {
    std::array<std::uint64_t, kBuckets.size()> buckets{};  // non-cumulative
    std::uint64_t count = 0;
    double sum = 0;
  };
  mutable std::mutex mu_;
  std::map<std::tuple<std::string, std::string, int>, std::uint64_t> requests_;
  std::map<std::string, Histogram> latency_;
};

}  // namespace fogrig::web
