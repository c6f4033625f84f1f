#include "web/metrics.hpp"

#include <fmt/format.h>

#include <algorithm>
#include <array>
#include <string_view>

namespace fogrig::web {

std::string prometheus_escape(std::string_view v) {
  std::string out;
  out.reserve(v.size());
  for (char c : v) {
    if (c == '\\')
      out += "\\\\";
    else if (c == '"')
      out += "\\\"";
    else if (c == '\n')
      out += "\\n";
    else
      out += c;
  }
  return out;
}

namespace {
std::string label_text(const PromLabels& labels) {
  if (labels.empty()) return {};
  std::string s = "{";
  for (std::size_t i = 0; i < labels.size(); ++i)
    s += fmt::format("{}{}=\"{}\"", i ? "," : "", labels[i].first, prometheus_escape(labels[i].second));
  return s + "}";
}
std::string number(double v) {
  if (v == static_cast<double>(static_cast<long long>(v)) && v < 1e15 && v > -1e15)
    return fmt::format("{}", static_cast<long long>(v));
  return fmt::format("{:.9g}", v);
}
}  // namespace

void prometheus_family(std::string& out, const std::string& name, const std::string& type,
                       const std::string& help, const std::vector<std::pair<PromLabels, double>>& samples) {
  out += fmt::format("# HELP {} {}\n# TYPE {} {}\n", name, help, name, type);
  for (const auto& [labels, value] : samples) out += name + label_text(labels) + " " + number(value) + "\n";
}

void HttpMetrics::observe(const std::string& method, const std::string& route, int status, double seconds) {
  // The method as a label only when it is a standard one: a client may send any token as its
  // method, and each would be a new series kept forever (memory, and /metrics repeating what
  // any client sent).
  static constexpr std::array<std::string_view, 9> kMethods = {
      "GET", "HEAD", "POST", "PUT", "DELETE", "PATCH", "OPTIONS", "TRACE", "CONNECT"};
  const bool known = std::find(kMethods.begin(), kMethods.end(), method) != kMethods.end();
  std::lock_guard lk(mu_);
  ++requests_[{known ? method : std::string("other"), route, status}];
  auto& h = latency_[route];
  ++h.count;
  h.sum += seconds;
  for (std::size_t i = 0; i < kBuckets.size(); ++i) {
    if (seconds <= kBuckets[i]) {
      ++h.buckets[i];
      break;
    }
  }
}

void HttpMetrics::write(std::string& out) const {
  std::lock_guard lk(mu_);
  out +=
      "# HELP fogrig_http_requests_total HTTP requests answered, by method, route pattern and status\n"
      "# TYPE fogrig_http_requests_total counter\n";
  for (const auto& [key, n] : requests_) {
    const auto& [method, route, status] = key;
    out += fmt::format("fogrig_http_requests_total{{method=\"{}\",route=\"{}\",status=\"{}\"}} {}\n",
                       prometheus_escape(method), prometheus_escape(route), status, n);
  }
  out +=
      "# HELP fogrig_http_request_duration_seconds Time in the API handler, by route pattern\n"
      "# TYPE fogrig_http_request_duration_seconds histogram\n";
  for (const auto& [route, h] : latency_) {
    const auto r = prometheus_escape(route);
    std::uint64_t cum = 0;
    for (std::size_t i = 0; i < kBuckets.size(); ++i) {
      cum += h.buckets[i];
      out += fmt::format("fogrig_http_request_duration_seconds_bucket{{route=\"{}\",le=\"{}\"}} {}\n", r,
                         kBuckets[i], cum);
    }
    out += fmt::format("fogrig_http_request_duration_seconds_bucket{{route=\"{}\",le=\"+Inf\"}} {}\n", r,
                       h.count);
    out += fmt::format("fogrig_http_request_duration_seconds_sum{{route=\"{}\"}} {:.9g}\n", r, h.sum);
    out += fmt::format("fogrig_http_request_duration_seconds_count{{route=\"{}\"}} {}\n", r, h.count);
  }
}

}  // namespace fogrig::web
