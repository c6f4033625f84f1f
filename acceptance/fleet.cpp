#include "acceptance/fleet.hpp"

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <limits>
#include <map>
#include <stdexcept>
#include <tuple>
#include <utility>

namespace fogrig::acceptance {
namespace {

using nlohmann::json;

// The X chart's limit factor 3/d2 (d2 = 1.128 for moving ranges of two) and the MR chart's D4.
constexpr double kXLimit = 2.66;
constexpr double kMrLimit = 3.267;

std::optional<double> optional_number(const json& j, const char* key) {
  const auto it = j.find(key);
  if (it == j.end() || !it->is_number()) return std::nullopt;
  const double v = it->get<double>();
  if (!std::isfinite(v)) return std::nullopt;
  return v;
}

json estimate_json(const std::optional<FleetEstimate>& e) {
  if (!e) return nullptr;
  return {{"value", e->value}, {"std_error", e->std_error}};
}

json json_or_null(const std::optional<double>& v) { return v ? json(*v) : json(nullptr); }

ControlChart individuals_chart(const std::vector<FleetPoint>& points, double centre) {
  ControlChart c;
  c.centre = centre;
  for (std::size_t i = 1; i < points.size(); ++i)
    c.moving_ranges.push_back(std::abs(points[i].estimate - points[i - 1].estimate));
  double sum = 0.0;
  for (const double mr : c.moving_ranges) sum += mr;
  c.mr_bar = sum / static_cast<double>(c.moving_ranges.size());
  c.lower = centre - kXLimit * c.mr_bar;
  c.upper = centre + kXLimit * c.mr_bar;
  c.mr_upper = kMrLimit * c.mr_bar;
  for (std::size_t i = 0; i < points.size(); ++i) {
    const double x = points[i].estimate;
    const bool x_out = x < c.lower || x > c.upper;
    const bool mr_out = i > 0 && c.moving_ranges[i - 1] > c.mr_upper;
    if (x_out || mr_out) c.out_of_control.push_back(i);
  }
  return c;
}

}  // namespace

FleetStats fleet_stats(const FleetTarget& target) {
  FleetStats s;
  s.target = target;
  const auto& pts = target.points;
  const std::size_t n = pts.size();
  s.count = n;
  if (n == 0) {
    s.notes.emplace_back("no unit has a value");
    return s;
  }
  const auto dn = static_cast<double>(n);
  double sum = 0.0;
  for (const auto& p : pts) sum += p.estimate;
  const double mean = sum / dn;

  bool all_u = true;
  double u2 = 0.0;
  for (const auto& p : pts) {
    if (!p.std_error || !std::isfinite(*p.std_error)) {
      all_u = false;
      break;
    }
    u2 += *p.std_error * *p.std_error;
  }
  if (all_u) s.rms_std_error = std::sqrt(u2 / dn);

  if (n < 2) {
    // One unit: its value, with its own measurement's standard error when it has one.
    if (pts[0].std_error) s.mean = FleetEstimate{mean, *pts[0].std_error};
    s.notes.emplace_back("one unit: no spread, Cpk or control chart (they need 2 units or more)");
    return s;
  }
  double ss = 0.0;
  for (const auto& p : pts) ss += (p.estimate - mean) * (p.estimate - mean);
  const double var = ss / (dn - 1.0);
  const double sd = std::sqrt(var);
  s.mean = FleetEstimate{mean, sd / std::sqrt(dn)};
  s.std_dev = FleetEstimate{sd, sd / std::sqrt(2.0 * (dn - 1.0))};
  s.chart = individuals_chart(pts, mean);

  if (!s.rms_std_error) {
    s.notes.emplace_back("net_std_dev, cpk: a unit's value has no standard error");
    return s;
  }
  const double u2_mean = u2 / dn;
  if (var <= u2_mean) {
    char note[160];
    std::snprintf(
        note, sizeof note,
        "net_std_dev, cpk: the spread (s = %.4g) is within the measurements' uncertainty (rms u = %.4g)", sd,
        *s.rms_std_error);
    s.notes.emplace_back(note);
    return s;
  }
  const double net = std::sqrt(var - u2_mean);
  s.net_std_dev = FleetEstimate{net, var * std::sqrt(2.0 / (dn - 1.0)) / (2.0 * net)};

  const bool has_lower = target.lower_limit.has_value(), has_upper = target.upper_limit.has_value();
  if (!has_lower && !has_upper) {
    s.notes.emplace_back("cpk: the requirement has no limit");
    return s;
  }
  double margin = std::numeric_limits<double>::infinity();
  if (has_upper) margin = std::min(margin, *target.upper_limit - mean);
  if (has_lower) margin = std::min(margin, mean - *target.lower_limit);
  const double cpk = margin / (3.0 * net);
  // Delta method on margin/(3σ_net): the mean's variance s²/n and σ_net's relative variance.
  // With no measurement uncertainty (σ_net = s) this is Bissell's √(1/(9n) + Cpk²/(2(n − 1))).
  const double rel_net = s.net_std_dev->std_error / net;
  s.cpk = FleetEstimate{cpk, std::sqrt(var / (9.0 * dn * net * net) + cpk * cpk * rel_net * rel_net)};
  return s;
}

std::vector<FleetTarget> fleet_targets(const std::vector<StoredAcceptance>& acceptances,
                                       const std::string& requirement) {
  // (requirement, parameter) -> serial -> (acceptance, the measurement)
  struct Chosen {
    const StoredAcceptance* acceptance;
    const json* measurement;
  };
  std::map<std::pair<std::string, std::string>, std::map<std::string, Chosen>> chosen;
  for (const auto& a : acceptances) {
    const auto it = a.record.find("measurements");
    if (!a.record.is_object() || it == a.record.end() || !it->is_array())
      throw std::invalid_argument("acceptance " + std::to_string(a.id) +
                                  ": its record has no measurements array");
    for (const auto& m : *it) {
      if (!m.is_object()) continue;
      const auto req = m.value("requirement", std::string());
      const auto par = m.value("parameter", std::string());
      if (req.empty() || par.empty() || !optional_number(m, "estimate")) continue;
      if (!requirement.empty() && req != requirement) continue;
      auto& by_unit = chosen[{req, par}];
      const auto found = by_unit.find(a.serial);
      if (found == by_unit.end() || found->second.acceptance->id < a.id) by_unit[a.serial] = Chosen{&a, &m};
    }
  }
  std::vector<FleetTarget> out;
  for (const auto& [key, by_unit] : chosen) {
    FleetTarget t;
    t.requirement = key.first;
    t.parameter = key.second;
    const Chosen* newest = nullptr;  // the limits and unit of the newest judgement
    for (const auto& [serial, c] : by_unit) {
      FleetPoint p;
      p.serial = serial;
      p.acceptance_id = c.acceptance->id;
      p.created_at = c.acceptance->created_at;
      p.estimate = *optional_number(*c.measurement, "estimate");
      p.std_error = optional_number(*c.measurement, "std_error");
      t.points.push_back(std::move(p));
      if (newest == nullptr || newest->acceptance->id < c.acceptance->id) newest = &c;
    }
    t.unit = newest->measurement->value("unit", std::string());
    t.lower_limit = optional_number(*newest->measurement, "lower_limit");
    t.upper_limit = optional_number(*newest->measurement, "upper_limit");
    std::sort(t.points.begin(), t.points.end(), [](const FleetPoint& a, const FleetPoint& b) {
      return std::tie(a.created_at, a.acceptance_id) < std::tie(b.created_at, b.acceptance_id);
    });
    out.push_back(std::move(t));
  }
  return out;
}

json to_json(const FleetStats& s) {
  json points = json::array();
  for (const auto& p : s.target.points)
    points.push_back({{"serial", p.serial},
                      {"acceptance_id", p.acceptance_id},
                      {"created_at", p.created_at},
                      {"estimate", p.estimate},
                      {"std_error", json_or_null(p.std_error)}});
  json chart = nullptr;
  if (s.chart)
    chart = {{"centre", s.chart->centre},
             {"mr_bar", s.chart->mr_bar},
             {"lower", s.chart->lower},
             {"upper", s.chart->upper},
             {"mr_upper", s.chart->mr_upper},
             {"moving_ranges", s.chart->moving_ranges},
             {"out_of_control", s.chart->out_of_control}};
  return {{"requirement", s.target.requirement},
          {"parameter", s.target.parameter},
          {"unit", s.target.unit},
          {"lower_limit", json_or_null(s.target.lower_limit)},
          {"upper_limit", json_or_null(s.target.upper_limit)},
          {"count", s.count},
          {"mean", estimate_json(s.mean)},
          {"std_dev", estimate_json(s.std_dev)},
          {"rms_std_error", json_or_null(s.rms_std_error)},
          {"net_std_dev", estimate_json(s.net_std_dev)},
          {"cpk", estimate_json(s.cpk)},
          {"chart", chart},
          {"points", points},
          {"notes", s.notes}};
}

}  // namespace fogrig::acceptance
