#include "procedures/pipelines/thermal_model.hpp"

#include <algorithm>
#include <cmath>
#include <limits>
#include <numeric>
#include <stdexcept>

#include "procedures/pipelines/gls_ar1.hpp"
#include "procedures/pipelines/lsq.hpp"

namespace fogrig::pipelines {

namespace {
template <typename T>
std::vector<ThermalPoint> window_means_of(std::span<const T> temp, std::span<const double> err,
                                          double rate_hz, double window_s, double start_s) {
  if (temp.size() != err.size())
    throw std::invalid_argument("window_means: temperature and error differ in length");
  if (!(rate_hz > 0.0) || !(window_s > 0.0))
    throw std::invalid_argument("window_means: rate_hz and window_s must be > 0");
  const auto w = static_cast<std::size_t>(std::max(1.0, std::round(window_s * rate_hz)));
  const std::size_t n = temp.size() / w;
  std::vector<ThermalPoint> pts(n);
  if (n < 2) return {};
  for (std::size_t k = 0; k < n; ++k) {
    long double st = 0, se = 0;
    for (std::size_t i = k * w; i < (k + 1) * w; ++i) {
      st += temp[i];
      se += err[i];
    }
    pts[k].temp_c = static_cast<double>(st / w);
    pts[k].error_dph = static_cast<double>(se / w);
    pts[k].time_s = start_s + (static_cast<double>(k) + 0.5) * static_cast<double>(w) / rate_hz;
  }
  const double dt_min = static_cast<double>(w) / rate_hz / 60.0;
  for (std::size_t k = 0; k < n; ++k) {
    const std::size_t a = k == 0 ? 0 : k - 1, b = k + 1 == n ? n - 1 : k + 1;
    pts[k].grad_c_per_min = (pts[b].temp_c - pts[a].temp_c) / (static_cast<double>(b - a) * dt_min);
  }
  return pts;
}
}  // namespace

std::vector<ThermalPoint> window_means(std::span<const float> temp, std::span<const double> err,
                                       double rate_hz, double window_s, double start_s) {
  return window_means_of(temp, err, rate_hz, window_s, start_s);
}

std::vector<ThermalPoint> window_means(std::span<const double> temp, std::span<const double> err,
                                       double rate_hz, double window_s, double start_s) {
  return window_means_of(temp, err, rate_hz, window_s, start_s);
}

namespace {
std::vector<std::pair<int, int>> make_terms(int degree) {
  std::vector<std::pair<int, int>> t;
  for (int d = 0; d <= degree; ++d)
    for (int q = 0; q <= d; ++q) t.emplace_back(d - q, q);
  return t;
}
}  // namespace

double DriftModel::drift_dph(double temp_c, double grad) const {
  const double t = temp_c - reference_temp_c;
  double s = 0.0;
  for (std::size_t k = 0; k < terms.size(); ++k)
    s += coeffs[k] * std::pow(t, terms[k].first) * std::pow(grad, terms[k].second);
  return s;
}

std::string DriftModel::coeff_name(int p, int q) { return "c_" + std::to_string(p) + std::to_string(q); }

nlohmann::json DriftModel::to_json() const {
  nlohmann::json c = nlohmann::json::array();
  for (std::size_t k = 0; k < terms.size(); ++k) {
    const double dof = k < std_error_dof.size() ? std_error_dof[k] : std::numeric_limits<double>::infinity();
    c.push_back({{"name", coeff_name(terms[k].first, terms[k].second)},
                 {"p", terms[k].first},
                 {"q", terms[k].second},
                 {"estimate", coeffs[k]},
                 {"std_error", std_errors[k]},
                 {"std_error_dof", std::isfinite(dof) ? nlohmann::json(dof) : nlohmann::json(nullptr)}});
  }
  return {{"reference_temp_c", reference_temp_c},
          {"degree", degree},
          {"coefficients", c},
          {"dropped_terms", dropped_terms},
          {"residual_rms_dph", residual_rms_dph},
          {"residual_lag1_autocorrelation", residual_lag1_autocorrelation},
          {"std_error_inflation", std_error_inflation},
          {"std_error_method", std_error_method},
          {"noise_ar1_phi", noise_ar1_phi},
          {"noise_white_fraction", noise_white_fraction},
          {"noise_std_dph", noise_std_dph},
          {"points", points}};
}

DriftModel fit_drift_model(const std::vector<ThermalPoint>& pts, double ref, int degree, int max_grad_power) {
  if (degree < 0 || degree > 5) throw std::invalid_argument("drift model: degree must be 0..5");
  DriftModel m;
  m.reference_temp_c = ref;
  m.degree = degree;
  for (const auto& t : make_terms(degree)) {
    if (max_grad_power >= 0 && t.second > max_grad_power)
      m.dropped_terms.push_back(DriftModel::coeff_name(t.first, t.second));
    else
      m.terms.push_back(t);
  }
  const auto cols = static_cast<Eigen::Index>(m.terms.size());
  // Two more points than coefficients: the noise model's two parameters.
  if (static_cast<Eigen::Index>(pts.size()) < cols + 3)
    throw std::invalid_argument("drift model: " + std::to_string(pts.size()) + " points for " +
                                std::to_string(cols) + " coefficients and 2 noise parameters");
  // Scale T and G to O(1) for conditioning; coefficients are unscaled afterwards.
  double ts = 1e-12, gs = 1e-12;
  for (const auto& p : pts) {
    ts = std::max(ts, std::abs(p.temp_c - ref));
    gs = std::max(gs, std::abs(p.grad_c_per_min));
  }
  Eigen::MatrixXd A(pts.size(), cols);
  Eigen::VectorXd b(pts.size());
  for (std::size_t i = 0; i < pts.size(); ++i) {
    const double t = (pts[i].temp_c - ref) / ts, g = pts[i].grad_c_per_min / gs;
    for (Eigen::Index k = 0; k < cols; ++k)
      A(static_cast<Eigen::Index>(i), k) = std::pow(t, m.terms[k].first) * std::pow(g, m.terms[k].second);
    b(static_cast<Eigen::Index>(i)) = pts[i].error_dph;
  }
  LsqFit f;
  try {
    f = least_squares(A, b);
  } catch (const std::invalid_argument&) {
    throw std::invalid_argument(
        "drift model: the temperatures and gradients of the fit cycle do not determine the " +
        std::to_string(cols) + " coefficients (too few distinct T/G values)");
  }
  // The estimates and their errors: GLS with AR(1)-plus-white noise in time, its parameters by
  // REML (procedures/pipelines/gls_ar1.hpp). With every point's time known, the rows go in time
  // order, spaced by their time apart in units of the median spacing (a gap between segments
  // weakens the link); otherwise consecutively in the order given.
  std::vector<std::size_t> order(pts.size());
  std::iota(order.begin(), order.end(), std::size_t{0});
  std::vector<double> steps;
  if (std::all_of(pts.begin(), pts.end(), [](const ThermalPoint& p) { return std::isfinite(p.time_s); })) {
    std::stable_sort(order.begin(), order.end(),
                     [&](std::size_t i, std::size_t j) { return pts[i].time_s < pts[j].time_s; });
    std::vector<double> dt;
    for (std::size_t i = 1; i < order.size(); ++i) {
      const double d = pts[order[i]].time_s - pts[order[i - 1]].time_s;
      if (d > 0.0) dt.push_back(d);
    }
    if (!dt.empty()) {
      std::nth_element(dt.begin(), dt.begin() + static_cast<std::ptrdiff_t>(dt.size() / 2), dt.end());
      const double base = dt[dt.size() / 2];
      steps.assign(order.size(), 1.0);
      for (std::size_t i = 1; i < order.size(); ++i)
        steps[i] = (pts[order[i]].time_s - pts[order[i - 1]].time_s) / base;
    }
  }
  // The plain least-squares residuals' lag-1 autocorrelation (in time order), a diagnostic of the
  // correlation.
  double num = 0, den = 0;
  for (std::size_t i = 0; i < order.size(); ++i) {
    const double r = f.residuals(static_cast<Eigen::Index>(order[i]));
    den += r * r;
    if (i > 0) num += r * f.residuals(static_cast<Eigen::Index>(order[i - 1]));
  }
  m.residual_lag1_autocorrelation = den > 0 ? num / den : 0.0;
  Eigen::MatrixXd As(A.rows(), A.cols());
  Eigen::VectorXd bs(b.size());
  for (std::size_t i = 0; i < order.size(); ++i) {
    As.row(static_cast<Eigen::Index>(i)) = A.row(static_cast<Eigen::Index>(order[i]));
    bs(static_cast<Eigen::Index>(i)) = b(static_cast<Eigen::Index>(order[i]));
  }
  const GlsAr1Fit g = gls_ar1_white(As, bs, steps);
  const double ols_se00 = f.std_errors()(0);  // terms[0] is c_00
  m.std_error_inflation = ols_se00 > 0.0 ? g.std_errors(0) / ols_se00 : 1.0;
  m.noise_ar1_phi = g.phi;
  m.noise_white_fraction = g.white_fraction();
  m.noise_std_dph = std::sqrt(g.noise_variance());
  for (Eigen::Index k = 0; k < cols; ++k) {
    const double scale = std::pow(ts, m.terms[k].first) * std::pow(gs, m.terms[k].second);
    m.coeffs.push_back(g.x(k) / scale);
    m.std_errors.push_back(g.std_errors(k) / scale);
    m.std_error_dof.push_back(g.dof(k));
  }
  double rss = 0;
  for (Eigen::Index i = 0; i < g.residuals.size(); ++i) rss += g.residuals(i) * g.residuals(i);
  m.residual_rms_dph = std::sqrt(rss / static_cast<double>(g.residuals.size()));
  m.points = static_cast<int>(pts.size());
  return m;
}

DriftValidation validate_drift_model(const DriftModel& m, const std::vector<ThermalPoint>& pts) {
  if (pts.size() < 2) throw std::invalid_argument("drift validation: needs at least 2 points");
  DriftValidation v;
  v.points = static_cast<int>(pts.size());
  std::vector<double> before, after;
  for (const auto& p : pts) {
    before.push_back(p.error_dph);
    after.push_back(p.error_dph - m.drift_dph(p.temp_c, p.grad_c_per_min));
  }
  auto stats = [](const std::vector<double>& x, double& sd, double& pp, double& mean) {
    long double s = 0;
    for (double e : x) s += e;
    mean = static_cast<double>(s / x.size());
    long double q = 0;
    for (double e : x) q += (e - mean) * (e - mean);
    sd = std::sqrt(static_cast<double>(q / (x.size() - 1)));
    pp = *std::max_element(x.begin(), x.end()) - *std::min_element(x.begin(), x.end());
  };
  double mb = 0;
  stats(before, v.before_std_dph, v.before_pp_dph, mb);
  stats(after, v.after_std_dph, v.after_pp_dph, v.after_mean_dph);
  return v;
}

nlohmann::json DriftValidation::to_json() const {
  return {{"points", points},
          {"before_std_dph", before_std_dph},
          {"after_std_dph", after_std_dph},
          {"before_pp_dph", before_pp_dph},
          {"after_pp_dph", after_pp_dph},
          {"after_mean_dph", after_mean_dph}};
}

}  // namespace fogrig::pipelines
