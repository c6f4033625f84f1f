// Linear least squares when the errors are correlated in row order: feasible generalised least
// squares with an AR(1)-plus-white-noise error model whose parameters are estimated by REML.
//
// Model: b = A x + e, e_i = a_i + w_i, a first-order autoregressive (Gauss–Markov) process
// a_i = φ^{m_i} a_{i−1} + η_i (m_i the step from the previous row in base intervals, 1 for
// evenly spaced rows; stationary start) with innovation variance σ² per base interval, and w white
// of variance λσ². This is the noise of window means of a gyro: the white part is its angle random
// walk, the AR(1) part a wandering bias. With λ = 0 it is plain AR(1) (Prais–Winsten), with large λ
// plain white noise (ordinary least squares).
//
// φ and λ maximise the restricted (residual) likelihood, which counts the degrees of freedom the
// fitted columns take: the autocorrelation of least-squares residuals is biased low because smooth
// columns (a polynomial in a temperature that runs in row order) absorb low-frequency noise; REML
// corrects that bias. σ² is RSS/(n − k) of the whitened fit. The covariance of x is the GLS one,
// σ²(Aᵀ V⁻¹ A)⁻¹; it rests on estimated noise parameters, so each variance is itself uncertain:
// its Satterthwaite degrees of freedom ν (from the REML information of σ², φ, λ) make error/SE
// Student-t, and the reported standard errors carry the t's variance, ν/(ν − 2) (3 for ν ≤ 3), as
// the coil fit's do. Pure; throws std::invalid_argument on mismatched sizes, fewer rows than
// columns + 2 or a rank-deficient design.
#pragma once

#include <Eigen/Core>
#include <vector>

namespace fogrig::pipelines {

struct GlsAr1Fit {
  Eigen::VectorXd x;           // estimate
  Eigen::MatrixXd cov;         // GLS covariance σ²(AᵀV⁻¹A)⁻¹ at the estimated noise parameters
  Eigen::VectorXd dof;         // Satterthwaite degrees of freedom of each variance (+inf: exact)
  Eigen::VectorXd std_errors;  // sqrt(cov_kk · ν_k/(ν_k − 2)), the reported ones
  Eigen::VectorXd residuals;   // b − A x
  double phi = 0.0;            // AR(1) coefficient per base interval, 0 … 0.9999
  double white_ratio = 0.0;    // λ: white variance / AR(1) innovation variance
  double sigma2 = 0.0;         // AR(1) innovation variance σ²
  double reml_loglik = 0.0;    // restricted log-likelihood at the estimate (up to a constant)
  int evaluations = 0;         // likelihood evaluations of the search

  // Variance of one error e_i (AR(1) stationary variance plus white), and the white share of it.
  double noise_variance() const { return sigma2 * (1.0 / (1.0 - phi * phi) + white_ratio); }
  double white_fraction() const { return white_ratio / (1.0 / (1.0 - phi * phi) + white_ratio); }
};

// steps: empty (rows evenly spaced) or one value per row, the spacing from the previous row in base
// intervals (> 0; the first value is ignored): gaps between segments weaken the AR(1) link.
GlsAr1Fit gls_ar1_white(const Eigen::MatrixXd& A, const Eigen::VectorXd& b,
                        const std::vector<double>& steps = {});

}  // namespace fogrig::pipelines
