#include "procedures/pipelines/noise.hpp"

#include <bit>
#include <cmath>
#include <limits>
#include <numbers>
#include <sstream>
#include <stdexcept>
#include <tuple>

#include "core/units.hpp"

namespace fogrig::pipelines {

namespace {

constexpr double kNaN = std::numeric_limits<double>::quiet_NaN();
constexpr double kFlicker = 0.6643;  // √(2 ln2/π): σ floor per unit B
double slope_point_edf(const AllanPoint& p) {
  if (p.edf > 0.0) return p.edf;
  return std::max(1.0, static_cast<double>(p.n) / static_cast<double>(p.m));  // CIs off: rough white-FM EDF
}

// Points with fewer EDF than this (σ uncertain by more than ~±35 %) are not used for slope
// reading: a single low point at the longest τ would otherwise pass for the flat bottom.
constexpr double kMinSlopeEdf = 4.0;

// The approximately octave-spaced subset used for local slopes (dense τ sets make them noise).
std::vector<AllanPoint> thin_to_octaves(const AllanCurve& c) {
  std::vector<AllanPoint> out;
  for (const AllanPoint& p : c.points)
    if (p.adev > 0.0 && slope_point_edf(p) >= kMinSlopeEdf &&
        (out.empty() || p.tau_s >= 1.9 * out.back().tau_s))
      out.push_back(p);
  return out;
}

// Fixed-slope line through the longest run of points with local slope within ±0.2 of `slope`,
// evaluated at tau_read; NaN when there is no run.
double read_line(const std::vector<AllanPoint>& pts, double slope, double tau_read) {
  constexpr double kTolerance = 0.2;
  std::size_t best_first = 0, best_last = 0;
  double best_weight = -1.0;
  std::size_t k = 0;
  while (k + 1 < pts.size()) {
    auto seg_ok = [&](std::size_t i) {
      const double s = std::log(pts[i + 1].adev / pts[i].adev) / std::log(pts[i + 1].tau_s / pts[i].tau_s);
      return std::abs(s - slope) <= kTolerance;
    };
    if (!seg_ok(k)) {
      ++k;
      continue;
    }
    std::size_t last = k + 1;
    while (last + 1 < pts.size() && seg_ok(last)) ++last;
    double weight = 0.0;
    for (std::size_t i = k; i <= last; ++i) weight += slope_point_edf(pts[i]);
    const std::size_t len = last - k, best_len = best_last - best_first;
    if (best_weight < 0.0 || len > best_len || (len == best_len && weight > best_weight)) {
      best_first = k;
      best_last = last;
      best_weight = weight;
    }
    k = last;
  }
  if (best_weight < 0.0) return kNaN;
  double sw = 0.0, sc = 0.0;
  for (std::size_t i = best_first; i <= best_last; ++i) {
    const double w = slope_point_edf(pts[i]);
    sw += w;
    sc += w * (std::log(pts[i].adev) - slope * std::log(pts[i].tau_s));
  }
  return std::exp(sc / sw + slope * std::log(tau_read));
}

}  // namespace

NoiseCoefficients read_slopes(const AllanCurve& curve) {
  const std::vector<AllanPoint> pts = thin_to_octaves(curve);
  NoiseCoefficients c;
  c.q = read_line(pts, -1.0, std::sqrt(3.0));  // σ = √3·Q/τ  → σ(√3) = Q
  c.n = read_line(pts, -0.5, 1.0);             // σ = N/√τ    → σ(1) = N
  c.k = read_line(pts, 0.5, 3.0);              // σ = K√(τ/3) → σ(3) = K
  c.r = read_line(pts, 1.0, std::sqrt(2.0));   // σ = Rτ/√2   → σ(√2) = R
  double smin = kNaN;
  for (const AllanPoint& p : curve.points)
    if (p.adev > 0.0 && slope_point_edf(p) >= kMinSlopeEdf && !(p.adev >= smin)) smin = p.adev;
  c.b = smin / kFlicker;
  return c;
}

NoiseCoefficients to_report_units(const NoiseCoefficients& si) {
  return {units::rad_to_arcsec(si.q), units::rad_rts_to_deg_rth(si.n), units::rads_to_dph(si.b),
          units::rad_s_rts_to_dph_rth(si.k), units::rad_s2_to_dphh(si.r)};
}

// ------------------------------------------------------------------------------ pipeline

namespace {

nlohmann::json number_or_null(double v) {
  return std::isfinite(v) ? nlohmann::json(v) : nlohmann::json(nullptr);
}

const char* const kCoefficientKeys[kNoiseTerms] = {"Q_arcsec", "N_deg_rth", "B_dph", "K_dph_rth", "R_dph_h"};

nlohmann::json coefficients_json(const NoiseCoefficients& c) {
  nlohmann::json j = nlohmann::json::object();
  for (int t = 0; t < kNoiseTerms; ++t) j[kCoefficientKeys[t]] = number_or_null(c.get(t));
  return j;
}

// Where each coefficient came from: the ADEV GLS, or K from the block-mean REML.
nlohmann::json method_json(const CoefficientFit& fit) {
  nlohmann::json m = nlohmann::json::object();
  for (int t = 0; t < kNoiseTerms; ++t) m[kCoefficientKeys[t]] = "adev_gls";
  m[kCoefficientKeys[3]] = fit.k_method;
  if (fit.k_method == "block_reml") {
    m["K_blocks"] = fit.k_blocks;
    m["K_block_s"] = fit.k_block_s;
  }
  return m;
}

nlohmann::json fit_json(const CoefficientFit& fit, const NoiseCoefficients& value,
                        const NoiseCoefficients& se, const NoiseCoefficients& upper) {
  nlohmann::json resolved = nlohmann::json::object();
  for (int t = 0; t < kNoiseTerms; ++t) resolved[kCoefficientKeys[t]] = fit.is_resolved(t);
  nlohmann::json alternatives = nlohmann::json::array();
  for (std::size_t i = 1; i < fit.models.size() && alternatives.size() < 4; ++i)
    alternatives.push_back({{"terms", terms_label(fit.models[i].terms)},
                            {"delta_aic", fit.models[i].aic - fit.aic},
                            {"chi2", fit.models[i].chi2}});
  const auto dof = static_cast<std::int64_t>(fit.points) - std::popcount(fit.kept);
  return {{"coefficients", coefficients_json(value)},
          {"std_error", coefficients_json(se)},
          {"upper_95", coefficients_json(upper)},
          {"resolved", std::move(resolved)},
          {"model",
           {{"kept", terms_label(fit.kept)},
            {"criterion", "AIC = chi2 + 2 terms (GLS, full covariance of the AVAR estimates)"},
            {"aic", fit.aic},
            {"chi2", fit.chi2},
            {"dof", dof},
            {"full_covariance", fit.full_covariance},
            {"alternatives", std::move(alternatives)}}},
          {"method", method_json(fit)},
          {"chi2_per_dof", fit.chi2_per_dof},
          {"points", fit.points}};
}

// One series of the input: SI doubles, or counts × scale.
struct Series {
  std::span<const double> si;
  std::span<const std::int32_t> counts;
  double scale = 1.0;
  bool is_counts = false;
  std::size_t size() const { return is_counts ? counts.size() : si.size(); }
  double operator[](std::size_t i) const {
    return is_counts ? static_cast<double>(counts[i]) * scale : si[i];
  }
};

// Series g of `si` or, when it is empty, of `counts`; throws when both are given or their count
// differs from the names'.
std::size_t series_count(const std::vector<std::vector<double>>& si, const std::vector<CountSeries>& counts,
                         std::size_t names, const char* what) {
  if (!si.empty() && !counts.empty())
    throw std::invalid_argument(std::string("noise: ") + what + " given both in SI and as counts");
  const std::size_t n = si.empty() ? counts.size() : si.size();
  if (n != names)
    throw std::invalid_argument("noise: " + std::to_string(names) + " " + what + " names for " +
                                std::to_string(n) + " series");
  return n;
}
Series series_at(const std::vector<std::vector<double>>& si, const std::vector<CountSeries>& counts,
                 std::size_t g) {
  Series s;
  if (si.empty()) {
    s.counts = counts[g].counts;
    s.scale = counts[g].scale;
    s.is_counts = true;
  } else {
    s.si = si[g];
  }
  return s;
}
void release(std::vector<std::vector<double>>& si, std::vector<CountSeries>& counts, std::size_t g) {
  if (si.empty())
    core::CountColumn().swap(counts[g].counts);
  else
    std::vector<double>().swap(si[g]);
}

// The overlapping ADEV of one series (≥ 64 samples), for gyros and accelerometers alike.
AllanCurve allan_curve(const std::string& name, const Series& series, double rate_hz,
                       const NoiseOptions& opt) {
  if (series.size() < 64)
    throw std::invalid_argument("noise: series '" + name + "' has " + std::to_string(series.size()) +
                                " samples (need ≥ 64)");
  AllanOptions aopt;
  aopt.taus = opt.taus;
  aopt.edf = opt.edf;
  aopt.executor = opt.executor;
  return series.is_counts ? overlapping_adev(series.counts, series.scale, rate_hz, aopt)
                          : overlapping_adev(series.si, rate_hz, aopt);
}

// A gyro's IEEE-952 fit of its curve, K from the block-mean REML of the series (its rate random
// walk). Serial: the caller runs the gyros' fits side by side.
CoefficientFit gyro_fit(const AllanCurve& curve, const Series& series, double rate_hz) {
  return series.is_counts ? fit_noise_model(curve, series.counts, series.scale, rate_hz)
                          : fit_noise_model(curve, series.si, rate_hz);
}

// An accelerometer's curve and fit: its reported terms are N and B, so its K is the curve's.
std::pair<AllanCurve, CoefficientFit> accel_fit(const std::string& name, const Series& series, double rate_hz,
                                                const NoiseOptions& opt) {
  AllanCurve curve = allan_curve(name, series, rate_hz, opt);
  CoefficientFit fit = fit_allan_model(curve);
  return {std::move(curve), std::move(fit)};
}

}  // namespace

Result run_noise(NoiseInput input) {
  if (input.names.empty()) throw std::invalid_argument("noise: no gyro series");
  series_count(input.rates_rads, input.rate_counts, input.names.size(), "gyro");
  if (!(input.rate_hz > 0.0)) throw std::invalid_argument("noise: rate_hz must be > 0");
  const NoiseOptions& opt = input.options;
  Result result;
  result.pipeline = "noise";
  result.version = 1;
  nlohmann::json gyros = nlohmann::json::object();
  nlohmann::json unresolved = nlohmann::json::object();  // parameter → its 95 % upper bound
  std::ostringstream verdict;
  verdict.precision(3);
  double worst_n = 0.0;
  // Every gyro's curve (the ADEV splits over the executor itself), then their fits side by side,
  // a gyro a task (each fit, its block REML most, is serial); every series is still loaded here.
  const std::size_t gyro_count = input.names.size();
  std::vector<AllanCurve> curves;
  curves.reserve(gyro_count);
  for (std::size_t g = 0; g < gyro_count; ++g)
    curves.push_back(
        allan_curve(input.names[g], series_at(input.rates_rads, input.rate_counts, g), input.rate_hz, opt));
  std::vector<CoefficientFit> fits(gyro_count);
  const auto fit_one = [&](std::size_t g) {
    fits[g] = gyro_fit(curves[g], series_at(input.rates_rads, input.rate_counts, g), input.rate_hz);
  };
  if (opt.executor)
    opt.executor->for_each(gyro_count, fit_one);
  else
    for (std::size_t g = 0; g < gyro_count; ++g) fit_one(g);
  for (std::size_t g = 0; g < gyro_count; ++g) {
    const std::string& name = input.names[g];
    const Series rate = series_at(input.rates_rads, input.rate_counts, g);
    // References, not a structured binding: the verdict's lambda below uses `fit` (clang 14
    // cannot capture a binding).
    const AllanCurve& curve = curves[g];
    const CoefficientFit& fit = fits[g];
    const NoiseCoefficients est = to_report_units(fit.value);
    const NoiseCoefficients se = to_report_units(fit.std_error);
    const NoiseCoefficients upper = to_report_units(fit.upper_95);
    const NoiseCoefficients slopes = to_report_units(read_slopes(curve));
    const struct {
      const char* prefix;
      const char* unit;
      double value, error;
    } rows[] = {{"Q_", "arcsec", est.q, se.q},
                {"N_", "deg/rth", est.n, se.n},
                {"B_", "deg/h", est.b, se.b},
                {"K_", "deg/h/rth", est.k, se.k},
                {"R_", "deg/h/h", est.r, se.r}};
    for (int t = 0; t < kNoiseTerms; ++t)
      if (!fit.is_resolved(t) && std::isfinite(upper.get(t)))
        unresolved[std::string(rows[t].prefix) + name] = upper.get(t);
    for (const auto& row : rows) {
      Parameter p;
      p.name = std::string(row.prefix) + name;
      p.unit = row.unit;
      p.estimate = std::isfinite(row.value) ? row.value : 0.0;
      if (std::isfinite(row.error)) p.std_error = row.error;
      result.parameters.push_back(std::move(p));
    }
    // PSD in (°/h)²/Hz: Welch's estimate is quadratic in the series, so it is taken of the rate
    // in rad/s and scaled, rather than of a converted copy of the series.
    WelchOptions welch = opt.welch;
    if (welch.executor == nullptr) welch.executor = opt.executor;
    Spectrum psd = rate.is_counts ? welch_psd(rate.counts, rate.scale, input.rate_hz, welch)
                                  : welch_psd(rate.si, input.rate_hz, welch);
    const double dph_per_rads = units::rads_to_dph(1.0);
    for (double& v : psd.psd) v *= dph_per_rads * dph_per_rads;
    double density = kNaN;
    try {
      density =
          noise_density_deg_rth(band_mean(psd, opt.white_band_lo_hz, opt.white_band_hi_frac * input.rate_hz));
    } catch (const std::invalid_argument&) {
      // band outside the spectrum (very short record): no density
    }
    const Spectrum shown = log_decimate(psd, opt.psd_points_per_decade);
    nlohmann::json allan = {{"tau_s", nlohmann::json::array()},     {"adev_dph", nlohmann::json::array()},
                            {"ci_lo_dph", nlohmann::json::array()}, {"ci_hi_dph", nlohmann::json::array()},
                            {"n", nlohmann::json::array()},         {"alpha", nlohmann::json::array()},
                            {"edf", nlohmann::json::array()}};
    for (const AllanPoint& p : curve.points) {
      allan["tau_s"].push_back(p.tau_s);
      allan["adev_dph"].push_back(units::rads_to_dph(p.adev));
      allan["ci_lo_dph"].push_back(units::rads_to_dph(p.ci_lo));
      allan["ci_hi_dph"].push_back(units::rads_to_dph(p.ci_hi));
      allan["n"].push_back(p.n);
      allan["alpha"].push_back(p.alpha);
      allan["edf"].push_back(p.edf);
    }
    gyros[name] = {{"samples", rate.size()},
                   {"allan", std::move(allan)},
                   {"fit", fit_json(fit, est, se, upper)},
                   {"slope_read", coefficients_json(slopes)},
                   {"psd",
                    {{"f_hz", shown.f_hz},
                     {"psd_dph2_hz", shown.psd},
                     {"segments", psd.segments},
                     {"segment_len", psd.f_hz.size() > 1 ? 2 * (psd.f_hz.size() - 1) : 0}}},
                   {"noise_density_deg_rth", number_or_null(density)},
                   {"white_band_hz", {opt.white_band_lo_hz, opt.white_band_hi_frac * input.rate_hz}}};
    if (g > 0) verdict << "; ";
    const CoefficientFit& kept_fit = fit;  // a structured binding is not captured (C++17 rules)
    auto term = [&](int t, double v, const char* unit) {
      if (kept_fit.is_resolved(t))
        verdict << v << " " << unit;
      else
        verdict << "not resolved (< " << upper.get(t) << " " << unit << ")";
    };
    verdict << name << ": N ";
    term(1, est.n, "deg/rth");
    verdict << " (PSD " << density << "), B ";
    term(2, est.b, "deg/h");
    verdict << ", K ";
    term(3, est.k, "deg/h/rth");
    verdict << " [" << terms_label(fit.kept) << "]";
    if (std::isfinite(est.n)) worst_n = std::max(worst_n, est.n);
    release(input.rates_rads, input.rate_counts, g);  // analysed: its memory goes back
  }
  result.diagnostics = {
      {"rate_hz", input.rate_hz},
      {"estimator",
       "overlapping ADEV on the integrated angle; coefficients by GLS on the AVAR estimates' full "
       "covariance, terms chosen by AIC; K by the exact Gaussian REML of the rate's block means"},
      {"gyros", std::move(gyros)},
      {"unresolved", std::move(unresolved)}};
  verdict << ". Worst N " << worst_n << " deg/rth vs the paper's 0.005 deg/rth.";
  if (!input.accel_names.empty()) {
    series_count(input.accels_mps2, input.accel_counts, input.accel_names.size(), "accelerometer");
    constexpr double kUg = 9.80665e-6;  // m/s² per µg
    nlohmann::json accels = nlohmann::json::object();
    verdict << " Accelerometers:";
    for (std::size_t a = 0; a < input.accel_names.size(); ++a) {
      const std::string& name = input.accel_names[a];
      const Series acc = series_at(input.accels_mps2, input.accel_counts, a);
      const auto [curve, fit] = accel_fit(name, acc, input.rate_hz, opt);  // N in m/s²·√s, B in m/s²
      const double n_ug = fit.value.n / kUg, b_ug = fit.value.b / kUg;
      const double n_se = fit.std_error.n / kUg, b_se = fit.std_error.b / kUg;
      for (const auto& [prefix, unit, value, error] :
           {std::tuple{"N_", "ug/rtHz", n_ug, n_se}, std::tuple{"B_", "ug", b_ug, b_se}}) {
        Parameter p;
        p.name = std::string(prefix) + name;
        p.unit = unit;
        p.estimate = std::isfinite(value) ? value : 0.0;
        if (std::isfinite(error)) p.std_error = error;
        result.parameters.push_back(std::move(p));
      }
      double mean = 0.0;
      for (std::size_t i = 0; i < acc.size(); ++i) mean += acc[i];
      mean /= static_cast<double>(acc.size());
      nlohmann::json allan = {{"tau_s", nlohmann::json::array()},
                              {"adev_ug", nlohmann::json::array()},
                              {"ci_lo_ug", nlohmann::json::array()},
                              {"ci_hi_ug", nlohmann::json::array()}};
      for (const AllanPoint& p : curve.points) {
        allan["tau_s"].push_back(p.tau_s);
        allan["adev_ug"].push_back(p.adev / kUg);
        allan["ci_lo_ug"].push_back(p.ci_lo / kUg);
        allan["ci_hi_ug"].push_back(p.ci_hi / kUg);
      }
      accels[name] = {{"samples", acc.size()},
                      {"mean_mps2", mean},
                      {"allan", std::move(allan)},
                      {"noise_density_ug_rthz", number_or_null(n_ug)},
                      {"velocity_random_walk_m_s_rth", number_or_null(fit.value.n * 60.0)},
                      {"bias_instability_ug", number_or_null(b_ug)},
                      {"chi2_per_dof", fit.chi2_per_dof}};
      verdict << (a ? "; " : " ") << name << ": N " << n_ug << " ug/rtHz, B " << b_ug << " ug";
    }
    verdict << ".";
    result.diagnostics["accelerometers"] = std::move(accels);
  }
  result.verdict = verdict.str();
  return result;
}

}  // namespace fogrig::pipelines
