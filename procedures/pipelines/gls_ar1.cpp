#include "procedures/pipelines/gls_ar1.hpp"

#include <Eigen/Eigenvalues>
#include <Eigen/QR>
#include <algorithm>
#include <array>
#include <cmath>
#include <limits>
#include <stdexcept>
#include <string>

#include "procedures/pipelines/lsq.hpp"

namespace fogrig::pipelines {

namespace {

constexpr double kGlsPhiMax = 0.9999;       // a random walk is the limit; 1 itself has no stationary start
constexpr double kGlsLogLambdaMin = -14.0;  // λ = 8e-7: plain AR(1)
constexpr double kGlsLogLambdaMax = 14.0;   // λ = 1e6: plain white noise
constexpr double kGlsMinusInf = -std::numeric_limits<double>::infinity();

// The noise model's Kalman filter, run on every column of Z at once (its gains do not depend on the
// data): W = L⁻¹ Z with V = L Lᵀ the error covariance in units of σ². Returns log det V.
double gls_whiten(const Eigen::MatrixXd& Z, const std::vector<double>& steps, double phi, double lam,
                  Eigen::MatrixXd& W) {
  const Eigen::Index n = Z.rows();
  W.resize(n, Z.cols());
  std::vector<double> inv_sqrt_f(static_cast<std::size_t>(n)), gain(static_cast<std::size_t>(n)),
      trans(static_cast<std::size_t>(n));
  const double stationary = 1.0 / (1.0 - phi * phi);
  double p = stationary, logdet = 0.0;
  for (Eigen::Index t = 0; t < n; ++t) {
    const auto i = static_cast<std::size_t>(t);
    if (t > 0) {
      const double m = steps.empty() ? 1.0 : steps[i];
      const double f = m == 1.0 ? phi : std::pow(phi, m);
      trans[i] = f;
      p = f * f * p + (m == 1.0 ? 1.0 : (1.0 - f * f) * stationary);
    }
    const double F = p + lam;
    logdet += std::log(F);
    inv_sqrt_f[i] = 1.0 / std::sqrt(F);
    gain[i] = p / F;
    p *= lam / F;  // the filtered state's variance
  }
  for (Eigen::Index c = 0; c < Z.cols(); ++c) {
    const double* z = Z.col(c).data();
    double* w = W.col(c).data();
    double state = 0.0;
    for (Eigen::Index t = 0; t < n; ++t) {
      const auto i = static_cast<std::size_t>(t);
      if (t > 0) state *= trans[i];
      const double v = z[t] - state;
      w[t] = v * inv_sqrt_f[i];
      state += gain[i] * v;
    }
  }
  return logdet;
}

struct GlsEval {
  double loglik = kGlsMinusInf;  // profiled over σ² (REML)
  double rss = 0.0;
  Eigen::VectorXd var_unit;  // diag (AᵀV⁻¹A)⁻¹ (only when asked)
};

// The restricted log-likelihood at (φ, λ) with σ² = s2, or profiled over σ² when s2 ≤ 0.
GlsEval gls_reml(const Eigen::MatrixXd& Z, const std::vector<double>& steps, double phi, double lam,
                 double s2, bool want_var) {
  GlsEval e;
  const Eigen::Index n = Z.rows(), k = Z.cols() - 1;
  Eigen::MatrixXd W;
  const double logdet = gls_whiten(Z, steps, phi, lam, W);
  Eigen::HouseholderQR<Eigen::MatrixXd> qr(W);
  const auto& R = qr.matrixQR();
  double logdet_info = 0.0, rmax = 0.0;
  for (Eigen::Index i = 0; i < k; ++i) rmax = std::max(rmax, std::abs(R(i, i)));
  for (Eigen::Index i = 0; i < k; ++i) {
    if (!(std::abs(R(i, i)) > 1e-12 * rmax)) return e;  // the whitened design lost a column
    logdet_info += 2.0 * std::log(std::abs(R(i, i)));
  }
  e.rss = R(k, k) * R(k, k);
  const double dof = static_cast<double>(n - k);
  if (!std::isfinite(logdet) || !std::isfinite(e.rss)) return e;
  if (s2 <= 0.0) {
    if (!(e.rss > 0.0)) return e;
    e.loglik = -0.5 * (dof * std::log(e.rss / dof) + logdet + logdet_info + dof);
  } else {
    e.loglik = -0.5 * (dof * std::log(s2) + logdet + logdet_info + e.rss / s2);
  }
  if (want_var) {
    const Eigen::MatrixXd Rk = R.topLeftCorner(k, k).triangularView<Eigen::Upper>();
    const Eigen::MatrixXd Ri = Rk.triangularView<Eigen::Upper>().solve(Eigen::MatrixXd::Identity(k, k));
    e.var_unit = Ri.rowwise().squaredNorm();
  }
  return e;
}

double gls_phi_of(double a) { return kGlsPhiMax / (1.0 + std::exp(-a)); }
double gls_lambda_of(double l) { return std::exp(std::clamp(l, kGlsLogLambdaMin, kGlsLogLambdaMax)); }

}  // namespace

GlsAr1Fit gls_ar1_white(const Eigen::MatrixXd& A, const Eigen::VectorXd& b,
                        const std::vector<double>& steps) {
  const Eigen::Index n = A.rows(), k = A.cols();
  if (b.size() != n) throw std::invalid_argument("gls_ar1_white: A and b differ in rows");
  if (!steps.empty() && static_cast<Eigen::Index>(steps.size()) != n)
    throw std::invalid_argument("gls_ar1_white: steps must be empty or one per row");
  for (std::size_t i = 1; i < steps.size(); ++i)
    if (!(steps[i] >= 0.0) || !std::isfinite(steps[i]))
      throw std::invalid_argument("gls_ar1_white: steps must be finite and >= 0");
  if (n < k + 3)
    throw std::invalid_argument("gls_ar1_white: " + std::to_string(n) + " rows for " + std::to_string(k) +
                                " columns and the noise parameters");
  const LsqFit ols = least_squares(A, b);  // the rank check, and the start of the search
  Eigen::MatrixXd Z(n, k + 1);
  Z << A, b;

  // Start: moment estimates from the least-squares residuals (for AR(1) + white, the lag-j
  // autocorrelation is c·φ^j, j ≥ 1, c the AR(1) share of the variance).
  double c0 = 0.0, c1 = 0.0, c2 = 0.0;
  for (Eigen::Index i = 0; i < n; ++i) {
    c0 += ols.residuals(i) * ols.residuals(i);
    if (i >= 1) c1 += ols.residuals(i) * ols.residuals(i - 1);
    if (i >= 2) c2 += ols.residuals(i) * ols.residuals(i - 2);
  }
  const double r1 = c0 > 0.0 ? c1 / c0 : 0.0, r2 = c0 > 0.0 ? c2 / c0 : 0.0;
  const double phi0 = std::clamp(r1 > 0.02 ? r2 / r1 : 0.3, 0.05, 0.999);
  const double share0 = std::clamp(r1 / phi0, 1e-3, 1.0);
  const double lam0 = std::max((1.0 / share0 - 1.0) / (1.0 - phi0 * phi0), 1e-6);

  // Nelder–Mead on (logit φ/φ_max, log λ), maximising the profiled REML.
  int evals = 0;
  auto cost = [&](const Eigen::Vector2d& p) {
    ++evals;
    const double ll = gls_reml(Z, steps, gls_phi_of(p(0)), gls_lambda_of(p(1)), 0.0, false).loglik;
    return std::isfinite(ll) ? -ll : std::numeric_limits<double>::max();
  };
  std::array<Eigen::Vector2d, 3> s;
  s[0] = {std::log(phi0 / kGlsPhiMax / (1.0 - phi0 / kGlsPhiMax)), std::log(lam0)};
  s[1] = s[0] + Eigen::Vector2d(1.0, 0.0);
  s[2] = s[0] + Eigen::Vector2d(0.0, 2.0);
  std::array<double, 3> fv = {cost(s[0]), cost(s[1]), cost(s[2])};
  for (int it = 0; it < 400; ++it) {
    std::array<std::size_t, 3> o = {0, 1, 2};
    std::sort(o.begin(), o.end(), [&](std::size_t i, std::size_t j) { return fv[i] < fv[j]; });
    const std::array<Eigen::Vector2d, 3> s0 = s;
    const std::array<double, 3> f0 = fv;
    for (std::size_t i = 0; i < 3; ++i) {
      s[i] = s0[o[i]];
      fv[i] = f0[o[i]];
    }
    if (std::abs(fv[2] - fv[0]) < 1e-9 * (1.0 + std::abs(fv[0])) && (s[2] - s[0]).norm() < 1e-5 &&
        (s[1] - s[0]).norm() < 1e-5)
      break;
    const Eigen::Vector2d c = 0.5 * (s[0] + s[1]);
    const Eigen::Vector2d r = c + (c - s[2]);
    const double fr = cost(r);
    if (fr < fv[0]) {
      const Eigen::Vector2d x = c + 2.0 * (c - s[2]);
      const double fx = cost(x);
      s[2] = fx < fr ? x : r;
      fv[2] = std::min(fx, fr);
    } else if (fr < fv[1]) {
      s[2] = r;
      fv[2] = fr;
    } else {
      const Eigen::Vector2d x = c + 0.5 * (s[2] - c);
      const double fx = cost(x);
      if (fx < fv[2]) {
        s[2] = x;
        fv[2] = fx;
      } else {
        for (std::size_t i = 1; i < 3; ++i) {
          s[i] = s[0] + 0.5 * (s[i] - s[0]);
          fv[i] = cost(s[i]);
        }
      }
    }
  }
  const std::size_t best = static_cast<std::size_t>(std::min_element(fv.begin(), fv.end()) - fv.begin());

  GlsAr1Fit f;
  f.phi = gls_phi_of(s[best](0));
  const bool lam_at_bound = s[best](1) <= kGlsLogLambdaMin + 0.1;
  f.white_ratio = lam_at_bound ? 0.0 : gls_lambda_of(s[best](1));
  f.evaluations = evals;
  Eigen::MatrixXd W;
  gls_whiten(Z, steps, f.phi, f.white_ratio, W);
  const LsqFit g = least_squares(W.leftCols(k), W.col(k));
  f.x = g.x;
  f.cov = g.cov;
  f.sigma2 = g.sigma2;
  f.residuals = b - A * f.x;
  const GlsEval at = gls_reml(Z, steps, f.phi, f.white_ratio, 0.0, true);
  f.reml_loglik = at.loglik;

  f.dof = Eigen::VectorXd::Constant(k, std::numeric_limits<double>::infinity());
  f.std_errors = f.cov.diagonal().cwiseMax(0.0).cwiseSqrt();
  if (!(f.sigma2 > 0.0) || !std::isfinite(at.loglik)) return f;  // an exact fit: nothing to be uncertain of

  // Satterthwaite: θ = (log σ², φ, λ), those not at a bound of their range free. The REML
  // information by central differences of the unprofiled likelihood; each variance's gradient in θ
  // likewise (in log σ² it is the variance itself).
  const double s2 = f.sigma2;
  const std::array<double, 3> th = {std::log(s2), f.phi, f.white_ratio};
  // With λ at its upper bound the noise is white and φ has no say.
  const bool white_only = s[best](1) >= kGlsLogLambdaMax - 0.1;
  const std::array<bool, 3> free = {true, !white_only && f.phi > 1e-3 && f.phi < kGlsPhiMax - 1e-6,
                                    !lam_at_bound && !white_only};
  const std::array<double, 3> h = {1e-3, std::min({1e-4, 0.25 * f.phi, 0.25 * (kGlsPhiMax - f.phi)}),
                                   1e-3 * std::max(f.white_ratio, 1e-3)};
  auto ll_at = [&](const std::array<double, 3>& t) {
    return gls_reml(Z, steps, t[1], t[2], std::exp(t[0]), false).loglik;
  };
  std::vector<int> idx;
  for (int i = 0; i < 3; ++i)
    if (free[static_cast<std::size_t>(i)]) idx.push_back(i);
  const auto q = static_cast<Eigen::Index>(idx.size());
  Eigen::MatrixXd H(q, q);
  const double l0 = ll_at(th);
  for (Eigen::Index a = 0; a < q; ++a)
    for (Eigen::Index c = a; c < q; ++c) {
      const auto i = static_cast<std::size_t>(idx[static_cast<std::size_t>(a)]);
      const auto j = static_cast<std::size_t>(idx[static_cast<std::size_t>(c)]);
      auto at2 = [&](double di, double dj) {
        std::array<double, 3> t = th;
        t[i] += di * h[i];
        t[j] += dj * h[j];
        return ll_at(t);
      };
      if (i == j)
        H(a, a) = (at2(0.5, 0.5) - 2.0 * l0 + at2(-0.5, -0.5)) / (h[i] * h[i]);
      else
        H(a, c) = H(c, a) = (at2(1, 1) - at2(1, -1) - at2(-1, 1) + at2(-1, -1)) / (4.0 * h[i] * h[j]);
    }
  // Covariance of θ: the inverse information, over the directions the likelihood curves in.
  Eigen::MatrixXd Cth = Eigen::MatrixXd::Zero(q, q);
  if (H.allFinite()) {
    Eigen::SelfAdjointEigenSolver<Eigen::MatrixXd> es(-H);
    const double emax = es.eigenvalues().cwiseAbs().maxCoeff();
    for (Eigen::Index i = 0; i < q; ++i)
      if (es.eigenvalues()(i) > 1e-10 * emax)
        Cth += es.eigenvectors().col(i) * es.eigenvectors().col(i).transpose() / es.eigenvalues()(i);
  }
  Eigen::MatrixXd G(k, q);
  const Eigen::VectorXd v0 = s2 * at.var_unit;
  for (Eigen::Index a = 0; a < q; ++a) {
    const auto i = static_cast<std::size_t>(idx[static_cast<std::size_t>(a)]);
    if (i == 0) {
      G.col(a) = v0;
      continue;
    }
    std::array<double, 3> tp = th, tm = th;
    tp[i] += h[i];
    tm[i] -= h[i];
    const GlsEval ep = gls_reml(Z, steps, tp[1], tp[2], s2, true);
    const GlsEval em = gls_reml(Z, steps, tm[1], tm[2], s2, true);
    G.col(a) = s2 * (ep.var_unit - em.var_unit) / (2.0 * h[i]);
  }
  for (Eigen::Index c = 0; c < k; ++c) {
    const double var_of_var = G.row(c) * Cth * G.row(c).transpose();
    const double nu = var_of_var > 0.0 && G.row(c).allFinite() ? 2.0 * v0(c) * v0(c) / var_of_var
                                                               : std::numeric_limits<double>::infinity();
    f.dof(c) = nu;
    const double t_var = std::isinf(nu) ? 1.0 : (nu > 3.0 ? nu / (nu - 2.0) : 3.0);
    f.std_errors(c) = std::sqrt(f.cov(c, c) * t_var);
  }
  return f;
}

}  // namespace fogrig::pipelines
