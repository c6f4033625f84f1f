// How the renderers (HTML, PDF) write a certificate's values, so both print the same text.
//
// Results follow the GUM's rounding: the expanded uncertainty U to two significant digits and
// the estimate to the same decimal place; limits with up to six significant digits; null
// (no limit, no uncertainty) as "—". Pure functions.
#pragma once

#include <cstddef>
#include <nlohmann/json.hpp>
#include <string>
#include <vector>

namespace fogrig::certificate {

struct FormattedResult {
  std::string estimate;     // "0.123"
  std::string uncertainty;  // "0.012", or "—"
  std::string lower;        // "—" when one-sided
  std::string upper;
  std::string probability;  // "98.7 %" or "—"
  std::string verdict;      // "PASS", "CONDITIONAL PASS", …
};

// Decimal places that show `u` with two significant digits (0 for u ≥ 10; at most 12).
int uncertainty_decimals(double u);
std::string format_fixed(double v, int decimals);
std::string format_limit(const nlohmann::json& v);  // number → "{:.6g}", null → "—"
std::string verdict_label(const std::string& verdict);
FormattedResult format_result(const nlohmann::json& measurement);

// Results drawn in one plot: same unit, at most `max_rows` per plot, in document order.
struct PlotGroup {
  std::string unit;
  std::vector<std::size_t> rows;  // indices into the document's results
};
std::vector<PlotGroup> plot_groups(const nlohmann::json& results, std::size_t max_rows = 8);

// The value range [lo, hi] a plot of `rows` spans: every estimate ± U and every finite limit,
// padded by 8 % each side (±1 around a single value).
std::pair<double, double> plot_range(const nlohmann::json& results, const std::vector<std::size_t>& rows);

// Text of the site: "Lab 2 (43.5600° N, 1.4700° E, 150 m)".
std::string site_text(const nlohmann::json& site);
// "unit temperature 24.8–25.9 °C, ambient_c 22, …" for a run's conditions object.
std::string conditions_text(const nlohmann::json& conditions);

}  // namespace fogrig::certificate
