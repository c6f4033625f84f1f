#include "procedures/pipelines/thermal.hpp"

#include <algorithm>
#include <cmath>
#include <limits>
#include <map>
#include <numeric>
#include <set>
#include <stdexcept>

#include "core/gyro_model.hpp"
#include "core/parallel.hpp"
#include "core/units.hpp"
#include "procedures/pipelines/text_format.hpp"
#include "procedures/pipelines/thermal_model.hpp"

namespace fogrig::pipelines {

Result analyze_thermal_cells(const std::vector<AnovaCell>& cells, const std::string& suffix) {
  return analyze_thermal_cells(summarize_anova(cells), suffix);
}

Result analyze_thermal_cells(const AnovaSummary& cells, const std::string& suffix) {
  const PaperAnova a = paper_anova(cells);
  const Type2Anova t2 = type2_anova(cells);
  Result r;
  r.pipeline = "thermal";
  r.version = 1;
  for (const FTest* t : {&a.F_T, &a.F_G, &a.F_TG}) r.tests.push_back(t->to_test(suffix));
  const bool sig = thermal_factor_significant(a);
  r.diagnostics["anova" + suffix] = to_json(a);
  r.diagnostics["type2_anova" + suffix] = to_json(t2);
  r.diagnostics["thermal_model_indicated" + suffix] = sig;
  r.verdict =
      printf_string("F_T %.2f, F_G %.2f, F_TG %.2f (5 %% critical %.2f, %.2f, %.2f): %s", a.F_T.statistic,
                    a.F_G.statistic, a.F_TG.statistic, a.F_T.critical_5, a.F_G.critical_5, a.F_TG.critical_5,
                    sig ? "a thermal factor is significant — build the thermal drift model"
                        : "no thermal factor is significant — thermal compensation is not effective for this "
                          "unit; skipped");
  return r;
}

namespace {

// Nominal axis of gyro g (1-based) and ω* for a segment.
double reference_rads(const RunData& d, const SegmentData& s, int g) {
  const core::Vec3 a = core::sensitive_axis(g, core::Misalignment{});
  const double psi = units::deg_to_rad(s.conditions.azimuth_deg.value_or(0.0));
  return a.dot(R_L_P_setup(s.conditions.setup, psi).transpose() * core::earth_rate_L(d.site));
}

// One gyro's ANOVA and drift model: its tests, parameters and diagnostics, and its verdict.
Result thermal_gyro(const RunData& data, const ThermalOptions& opt, int g) {
  const std::string sfx = "_g" + std::to_string(g);
  // The cells' segments are views of the rates: Y = ω̃ − ω* in °/h, no copy of a sample.
  std::map<std::pair<double, double>, AnovaCellView> cells;
  for (const auto& s : data.segments) {
    const auto& c = s.conditions;
    if (!c.temp_level_c || !c.grad_level_c_per_min) continue;
    auto& cell = cells[{*c.temp_level_c, *c.grad_level_c_per_min}];
    cell.temp_level_c = *c.temp_level_c;
    cell.grad_level_c_per_min = *c.grad_level_c_per_min;
    cell.segments.push_back({s.rate_rads[g - 1], reference_rads(data, s, g), units::rads_to_dph(1.0)});
  }
  std::vector<AnovaCellView> list;
  list.reserve(cells.size());
  for (auto& [k, c] : cells) list.push_back(std::move(c));
  if (list.empty())
    throw std::invalid_argument("thermal: no segment has temp_level_c and grad_level_c_per_min");
  Result r = analyze_thermal_cells(summarize_anova(list), sfx);
  std::string verdict = "gyro " + std::to_string(g) + ": " + r.verdict;
  r.verdict.clear();
  const auto done = [&](const std::string& tail) {
    r.verdict = verdict + tail;
    return r;
  };
  if (!r.diagnostics["thermal_model_indicated" + sfx].get<bool>()) return done(". ");
  // Drift model: 10 s means of the temperature series, cycle 1 for the fit, cycle 2 to validate.
  std::vector<ThermalPoint> fit_pts, val_pts;
  std::set<double> fit_grad_levels;  // a polynomial in G of degree ≥ their number is not identifiable
  bool any_cycle = false;
  for (const auto& s : data.segments) any_cycle = any_cycle || s.conditions.cycle.has_value();
  for (const auto& s : data.segments) {
    if (s.temp_c.size() < static_cast<std::size_t>(g) || s.temp_c[g - 1].size() != s.samples()) continue;
    const double ref = reference_rads(data, s, g);
    std::vector<double> e;
    e.reserve(s.samples());
    for (double w : s.rate_rads[g - 1]) e.push_back(units::rads_to_dph(w - ref));
    const auto pts = window_means(s.temp_c[g - 1], e, data.rate_hz, opt.window_s,
                                  s.start_s.value_or(std::numeric_limits<double>::quiet_NaN()));
    // With cycles marked, only cycle 1 (fit) and cycle 2 (validation) take part.
    const int cyc = any_cycle ? s.conditions.cycle.value_or(0) : 1;
    if (cyc == 1) {
      fit_pts.insert(fit_pts.end(), pts.begin(), pts.end());
      if (s.conditions.grad_level_c_per_min) fit_grad_levels.insert(*s.conditions.grad_level_c_per_min);
    }
    if (cyc == 2) val_pts.insert(val_pts.end(), pts.begin(), pts.end());
  }
  if (fit_pts.empty()) return done("; no temperature series in the segments: drift model not fitted. ");
  DriftModel m;
  try {
    m = fit_drift_model(fit_pts, opt.reference_temp_c, opt.degree,
                        fit_grad_levels.empty() ? -1 : static_cast<int>(fit_grad_levels.size()) - 1);
  } catch (const std::invalid_argument& e) {
    r.diagnostics["drift_model" + sfx] = {{"error", e.what()}};
    return done(std::string("; ") + e.what() + ". ");
  }
  for (std::size_t k = 0; k < m.terms.size(); ++k)
    r.parameters.push_back({DriftModel::coeff_name(m.terms[k].first, m.terms[k].second) + sfx, "deg/h",
                            m.coeffs[k], m.std_errors[k], std::nullopt});
  r.diagnostics["drift_model" + sfx] = m.to_json();
  const DriftValidation fit_v = validate_drift_model(m, fit_pts);
  r.diagnostics["drift_fit_cycle" + sfx] = fit_v.to_json();
  if (val_pts.size() >= 2) {
    const DriftValidation v = validate_drift_model(m, val_pts);
    r.diagnostics["drift_validation" + sfx] = v.to_json();
    verdict += printf_string("; drift model validated on cycle 2: bias variation (1σ) %.4f → %.4f °/h. ",
                             v.before_std_dph, v.after_std_dph);
  } else {
    verdict += printf_string("; drift model on the fit cycle: %.4f → %.4f °/h (no cycle 2 to validate). ",
                             fit_v.before_std_dph, fit_v.after_std_dph);
  }
  return done("");
}

}  // namespace

Result analyze_thermal(const RunData& data, const ThermalOptions& opt) {
  validate(data, 1);
  const int n_gyros = static_cast<int>(data.segments.empty() ? 0 : data.segments.front().rate_rads.size());
  std::vector<int> gyros = opt.gyros;
  if (gyros.empty())
    for (int g = 1; g <= n_gyros; ++g) gyros.push_back(g);
  for (int g : gyros)
    if (g < 1 || g > n_gyros)
      throw std::invalid_argument("thermal: gyro " + std::to_string(g) + " is not in the data");
  // The gyros side by side on the caller's executor, merged in their order.
  std::vector<Result> parts(gyros.size());
  core::for_each_task(opt.executor, gyros.size(), true,
                      [&](std::size_t i) { parts[i] = thermal_gyro(data, opt, gyros[i]); });
  Result r;
  r.pipeline = "thermal";
  r.version = 1;
  r.run = data.run;
  for (auto& part : parts) {
    for (auto& t : part.tests) r.tests.push_back(std::move(t));
    for (auto& p : part.parameters) r.parameters.push_back(std::move(p));
    for (auto& [k, v] : part.diagnostics.items()) r.diagnostics[k] = std::move(v);
    r.verdict += part.verdict;
  }
  return r;
}

std::vector<AnovaCell> thermal_cells_from_columns(std::span<const NamedColumn> columns) {
  std::size_t rows = 0;
  auto col = [&](const char* name) -> std::span<const double> {
    for (const NamedColumn& c : columns)
      if (c.name == name) {
        if (rows != 0 && c.values.size() != rows)
          throw std::invalid_argument(std::string("thermal CSV: column '") + name + "' has " +
                                      std::to_string(c.values.size()) + " rows, the others " +
                                      std::to_string(rows));
        rows = c.values.size();
        return c.values;
      }
    throw std::invalid_argument(std::string("thermal CSV: missing column '") + name + "'");
  };
  const auto& tl = col("temp_level_c");
  const auto& gl = col("grad_level_c_per_min");
  const auto& seg = col("segment");
  const auto& smp = col("sample");
  const auto& err = col("error_dph");
  struct Seg {
    double t, g;
    std::vector<std::pair<double, double>> samples;  // (sample, error)
  };
  std::map<double, Seg> segs;
  for (std::size_t i = 0; i < rows; ++i) {
    auto [it, fresh] = segs.try_emplace(seg[i], Seg{tl[i], gl[i], {}});
    if (!fresh && (it->second.t != tl[i] || it->second.g != gl[i]))
      throw std::invalid_argument("thermal CSV: segment " + printf_string("%g", seg[i]) +
                                  " changes its temperature or gradient level at data row " +
                                  std::to_string(i + 1));
    it->second.samples.emplace_back(smp[i], err[i]);
  }
  std::map<std::pair<double, double>, AnovaCell> cells;
  for (auto& [id, s] : segs) {
    if (!std::is_sorted(s.samples.begin(), s.samples.end()))
      std::stable_sort(s.samples.begin(), s.samples.end(),
                       [](const auto& a, const auto& b) { return a.first < b.first; });
    auto& c = cells[{s.t, s.g}];
    c.temp_level_c = s.t;
    c.grad_level_c_per_min = s.g;
    std::vector<double> y;
    y.reserve(s.samples.size());
    for (const auto& p : s.samples) y.push_back(p.second);
    c.segments.push_back(std::move(y));
  }
  std::vector<AnovaCell> out;
  out.reserve(cells.size());
  for (auto& [k, c] : cells) out.push_back(std::move(c));
  return out;
}

}  // namespace fogrig::pipelines
