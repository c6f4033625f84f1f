#include "certificate/format.hpp"

#include <fmt/format.h>

#include <algorithm>
#include <cmath>
#include <limits>

namespace fogrig::certificate {

using nlohmann::json;

namespace {

constexpr const char* kDash = "\u2014";

bool number(const json& m, const char* k) { return m.contains(k) && m.at(k).is_number(); }

}  // namespace

int uncertainty_decimals(double u) {
  u = std::fabs(u);
  if (!(u > 0) || !std::isfinite(u)) return 6;
  const int d = 1 - static_cast<int>(std::floor(std::log10(u)));
  return std::clamp(d, 0, 12);
}

std::string format_fixed(double v, int decimals) {
  std::string s = fmt::format("{:.{}f}", v, decimals);
  if (s.find_first_not_of("-0.") == std::string::npos && s[0] == '-') s.erase(0, 1);  // no "-0.00"
  return s;
}

std::string format_limit(const json& v) {
  if (!v.is_number()) return kDash;
  return fmt::format("{:.6g}", v.get<double>());
}

std::string verdict_label(const std::string& v) {
  if (v == "pass") return "PASS";
  if (v == "conditional_pass") return "CONDITIONAL PASS";
  if (v == "conditional_fail") return "CONDITIONAL FAIL";
  if (v == "fail") return "FAIL";
  if (v == "error") return "ERROR";
  return v;
}

FormattedResult format_result(const json& m) {
  FormattedResult r;
  const bool has_u = number(m, "expanded_uncertainty") && m.at("expanded_uncertainty").get<double>() > 0;
  if (has_u) {
    const double u = m.at("expanded_uncertainty").get<double>();
    const int d = uncertainty_decimals(u);
    r.uncertainty = format_fixed(u, d);
    r.estimate = number(m, "estimate") ? format_fixed(m.at("estimate").get<double>(), d) : kDash;
  } else {
    r.uncertainty = kDash;
    r.estimate = number(m, "estimate") ? fmt::format("{:.6g}", m.at("estimate").get<double>()) : kDash;
  }
  r.lower = format_limit(m.value("lower_limit", json()));
  r.upper = format_limit(m.value("upper_limit", json()));
  r.probability = number(m, "probability_of_conformance")
                      ? fmt::format("{:.1f} %", 100.0 * m.at("probability_of_conformance").get<double>())
                      : kDash;
  r.verdict = verdict_label(m.value("verdict", std::string()));
  return r;
}

std::vector<PlotGroup> plot_groups(const json& results, std::size_t max_rows) {
  std::vector<PlotGroup> out;
  if (!results.is_array()) return out;
  std::vector<std::string> units;
  for (const auto& m : results) {
    const std::string u = m.value("unit", std::string());
    if (std::find(units.begin(), units.end(), u) == units.end()) units.push_back(u);
  }
  for (const auto& u : units) {
    PlotGroup g{u, {}};
    for (std::size_t i = 0; i < results.size(); ++i) {
      if (results[i].value("unit", std::string()) != u || !number(results[i], "estimate")) continue;
      g.rows.push_back(i);
      if (g.rows.size() == max_rows) {
        out.push_back(g);
        g.rows.clear();
      }
    }
    if (!g.rows.empty()) out.push_back(std::move(g));
  }
  return out;
}

std::pair<double, double> plot_range(const json& results, const std::vector<std::size_t>& rows) {
  double lo = std::numeric_limits<double>::infinity(), hi = -lo;
  auto take = [&](double v) {
    if (!std::isfinite(v)) return;
    lo = std::min(lo, v);
    hi = std::max(hi, v);
  };
  for (const auto i : rows) {
    const json& m = results[i];
    const double e = m.at("estimate").get<double>();
    const double u =
        number(m, "expanded_uncertainty") ? std::fabs(m.at("expanded_uncertainty").get<double>()) : 0.0;
    take(e - u);
    take(e + u);
    if (number(m, "lower_limit")) take(m.at("lower_limit").get<double>());
    if (number(m, "upper_limit")) take(m.at("upper_limit").get<double>());
  }
  if (!(lo <= hi)) return {-1.0, 1.0};
  if (hi - lo <= 0) return {lo - 1.0, hi + 1.0};
  const double pad = 0.08 * (hi - lo);
  return {lo - pad, hi + pad};
}

std::string site_text(const json& site) {
  std::string out = site.value("name", std::string());
  const bool coords = number(site, "latitude_deg") && number(site, "longitude_deg");
  if (coords) {
    const double lat = site.at("latitude_deg").get<double>(), lon = site.at("longitude_deg").get<double>();
    std::string c = fmt::format("{:.4f}\u00b0 {}, {:.4f}\u00b0 {}", std::fabs(lat), lat < 0 ? 'S' : 'N',
                                std::fabs(lon), lon < 0 ? 'W' : 'E');
    if (number(site, "elevation_m")) c += fmt::format(", {:.0f} m", site.at("elevation_m").get<double>());
    out = out.empty() ? c : out + " (" + c + ")";
  }
  return out.empty() ? kDash : out;
}

std::string conditions_text(const json& c) {
  if (!c.is_object()) return kDash;
  std::string out;
  if (number(c, "unit_temp_min_c") && number(c, "unit_temp_max_c"))
    out = fmt::format("unit temperature {:.2f} to {:.2f} \u00b0C", c.at("unit_temp_min_c").get<double>(),
                      c.at("unit_temp_max_c").get<double>());
  for (const auto& [k, v] : c.items()) {
    if (k == "unit_temp_min_c" || k == "unit_temp_max_c" || v.is_null()) continue;
    if (!out.empty()) out += ", ";
    out += k + " " +
           (v.is_number()   ? fmt::format("{:.6g}", v.get<double>())
            : v.is_string() ? v.get<std::string>()
                            : v.dump());
  }
  return out.empty() ? kDash : out;
}

}  // namespace fogrig::certificate
