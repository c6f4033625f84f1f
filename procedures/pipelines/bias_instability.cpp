#include "procedures/pipelines/bias_instability.hpp"

#include <Eigen/Cholesky>
#include <Eigen/Eigenvalues>
#include <algorithm>
#include <cmath>
#include <limits>
#include <optional>
#include <stdexcept>

#include "core/noise.hpp"
#include "procedures/pipelines/lsq.hpp"

namespace fogrig::pipelines {

Eigen::MatrixXd flicker_mean_covariance(const std::vector<TimeSpan>& intervals, const FlickerModel& model) {
  const auto terms = core::flicker_terms(1.0, model.tau_min_s, model.tau_max_s);
  const auto n = static_cast<Eigen::Index>(intervals.size());
  Eigen::MatrixXd C = Eigen::MatrixXd::Zero(n, n);
  for (Eigen::Index i = 0; i < n; ++i)
    for (Eigen::Index j = i; j < n; ++j) {
      const TimeSpan& a = intervals[static_cast<std::size_t>(std::min(i, j))];
      const TimeSpan& b = intervals[static_cast<std::size_t>(std::max(i, j))];
      const TimeSpan& first = a.start_s <= b.start_s ? a : b;
      const TimeSpan& second = a.start_s <= b.start_s ? b : a;
      // Contiguous blocks can meet with a rounding overlap; any real overlap is a caller error.
      const double gap = i == j ? -1.0 : std::max(0.0, second.start_s - (first.start_s + first.duration_s));
      if (i != j && second.start_s - (first.start_s + first.duration_s) < -1e-6 * first.duration_s - 1e-9)
        throw std::invalid_argument("flicker_mean_covariance: intervals overlap");
      double c = 0;
      for (const auto& t : terms)
        c += t.sigma * t.sigma *
             core::gauss_markov_mean_covariance(t.tau_s, first.duration_s, second.duration_s, gap);
      C(i, j) = C(j, i) = c;
    }
  return C;
}

namespace {

// The REML likelihood of θ = B² for V(θ) = D + θ·C, in the basis where V is diagonal for every θ:
// with S = D^½·U, U Λ Uᵀ the eigendecomposition of D^-½ C D^-½, V = S (θΛ + I) Sᵀ. The one
// O(n³) step is that decomposition; each evaluation of the likelihood is then O(n·k²), so the
// search over θ costs no more than a few factorisations of V did once.
struct Reml {
  Eigen::VectorXd lambda;  // Λ
  Eigen::MatrixXd X;       // S⁻¹ X
  Eigen::VectorXd y;       // S⁻¹ y
  double logdet_d = 0.0;   // log det D

  Reml(const Eigen::VectorXd& y_in, const Eigen::VectorXd& d, const Eigen::MatrixXd& C,
       const Eigen::MatrixXd& X_in) {
    const Eigen::VectorXd s = d.cwiseSqrt().cwiseInverse();
    const Eigen::MatrixXd Ct = s.asDiagonal() * C * s.asDiagonal();
    const Eigen::SelfAdjointEigenSolver<Eigen::MatrixXd> es(Ct);
    if (es.info() != Eigen::Success)
      throw std::invalid_argument(
          "estimate_bias_instability: the flicker covariance has no eigendecomposition");
    lambda = es.eigenvalues();
    X = es.eigenvectors().transpose() * (s.asDiagonal() * X_in);
    y = es.eigenvectors().transpose() * s.cwiseProduct(y_in);
    logdet_d = d.array().log().sum();
  }

  // The weights (θΛ + I)⁻¹, or nothing when V(θ) is not positive definite.
  std::optional<Eigen::VectorXd> weights(double theta) const {
    Eigen::VectorXd w = (theta * lambda).array() + 1.0;
    if (!(w.minCoeff() > 0.0)) return std::nullopt;
    return w.cwiseInverse();
  }

  // Restricted log-likelihood at θ (scaled units), up to a constant.
  double loglik(double theta) const {
    const auto w = weights(theta);
    if (!w) return -std::numeric_limits<double>::infinity();
    double logdet = logdet_d - w->array().log().sum();
    Eigen::VectorXd r = y;
    if (X.cols() > 0) {
      const Eigen::MatrixXd WX = w->asDiagonal() * X;
      const Eigen::LLT<Eigen::MatrixXd> A(X.transpose() * WX);
      if (A.info() != Eigen::Success) return -std::numeric_limits<double>::infinity();
      r -= X * A.solve(WX.transpose() * y);
      for (Eigen::Index i = 0; i < A.rows(); ++i) logdet += 2.0 * std::log(A.matrixLLT()(i, i));
    }
    return -0.5 * (logdet + r.dot(w->cwiseProduct(r)));
  }

  // REML Fisher information of θ: ½ tr(P C P C), P = V⁻¹ − V⁻¹X (XᵀV⁻¹X)⁻¹ XᵀV⁻¹; in the diagonal
  // basis ½ Σᵢⱼ λᵢ λⱼ P'ᵢⱼ² with P' = W − W X (Xᵀ W X)⁻¹ Xᵀ W, W = (θΛ + I)⁻¹.
  double information(double theta) const {
    const auto w = weights(theta);
    if (!w) return 0.0;
    Eigen::MatrixXd P = w->asDiagonal();
    if (X.cols() > 0) {
      const Eigen::MatrixXd WX = w->asDiagonal() * X;
      P -= WX * (X.transpose() * WX).ldlt().solve(WX.transpose());
    }
    const Eigen::MatrixXd PL = P * lambda.asDiagonal();
    return 0.5 * PL.cwiseProduct(PL.transpose()).sum();
  }
};

}  // namespace

InstabilityEstimate estimate_bias_instability(const BlockMeans& data, const FlickerModel& model) {
  const auto n = static_cast<Eigen::Index>(data.intervals.size());
  if (data.means.size() != n || data.white_var.size() != n || data.fixed.rows() != n)
    throw std::invalid_argument(
        "estimate_bias_instability: sizes of intervals, means, variances and design differ");
  // Independent fixed-effect columns only.
  Eigen::MatrixXd X(n, 0);
  for (Eigen::Index c = 0; c < data.fixed.cols(); ++c) {
    Eigen::MatrixXd t(n, X.cols() + 1);
    t << X, data.fixed.col(c);
    if (matrix_rank(t) == t.cols()) X = t;
  }
  InstabilityEstimate out;
  out.blocks = static_cast<int>(n);
  out.dof = static_cast<int>(n - X.cols());
  if (out.dof < 1) throw std::invalid_argument("estimate_bias_instability: no degree of freedom left");
  // Scaled means and variances (the white variances average to 1); θ stays B² in the unit².
  const double s2 = data.white_var.mean() > 0 ? data.white_var.mean() : 1.0;
  const Eigen::VectorXd y = data.means / std::sqrt(s2);
  const Eigen::VectorXd d = (data.white_var / s2).cwiseMax(1e-12);
  const Eigen::MatrixXd C = flicker_mean_covariance(data.intervals, model) / s2;
  const Reml f(y, d, C, X);
  // θ_ref: the B² at which the flicker variance of a mean equals its white variance.
  const double ref = 1.0 / std::max(C.diagonal().mean(), 1e-300);
  double best_theta = 0.0, best = f.loglik(0.0);
  const double step = std::pow(10.0, 0.25);
  double lo = 0, hi = ref * 1e-8;
  for (double th = ref * 1e-8; th <= ref * 1e4; th *= step) {
    const double v = f.loglik(th);
    if (v > best) best = v, best_theta = th, lo = th / step, hi = th * step;
  }
  if (best_theta > 0) {
    // Golden section in ln θ between the neighbours of the best grid point.
    double a = std::log(lo), b = std::log(hi);
    const double g = (std::sqrt(5.0) - 1.0) / 2.0;
    double x1 = b - g * (b - a), x2 = a + g * (b - a);
    double f1 = f.loglik(std::exp(x1)), f2 = f.loglik(std::exp(x2));
    for (int it = 0; it < 40; ++it) {
      if (f1 > f2) {
        b = x2, x2 = x1, f2 = f1, x1 = b - g * (b - a), f1 = f.loglik(std::exp(x1));
      } else {
        a = x1, x1 = x2, f1 = f2, x2 = a + g * (b - a), f2 = f.loglik(std::exp(x2));
      }
    }
    const double th = std::exp(0.5 * (a + b));
    if (f.loglik(th) > best) best_theta = th;
  }
  const double info = f.information(best_theta);
  const double se_theta = info > 0 ? 1.0 / std::sqrt(info) : std::numeric_limits<double>::infinity();
  const double B = std::sqrt(best_theta);
  out.bias_instability = B;
  out.variance_std_error = se_theta;
  out.std_error =
      std::min(B > 0 ? se_theta / (2.0 * B) : std::numeric_limits<double>::infinity(), std::sqrt(se_theta));
  return out;
}

}  // namespace fogrig::pipelines
