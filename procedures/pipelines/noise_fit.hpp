// The IEEE Std 952 coefficient fit of an overlapping Allan-variance curve, with honest standard
// errors and a model chosen by the data (docs/methods/noise.md, "IEEE-952 coefficients").
//
// Model (c_j = coefficient², one-sided PSDs, B the IEEE bias instability):
//     σ²(τ) = 3Q²/τ² + N²/τ + (2 ln2/π)·B² + K²·τ/3 + R²·τ²/2
// The AVAR estimates σ̂²(τ_i) at the curve's τ are strongly correlated; their full covariance
// V(c) follows from the model (Gaussian noise: Cov(d², d′²) = 2 Cov(d, d′)², with the phase's
// generalized covariance per noise type; a deterministic ramp R adds its cross term with the
// noise). The fit is generalized least squares with V evaluated on the fitted model
// (iterated), non-negative (exact: every support solved). Among the 31 term subsets the one of
// least AIC = χ² + 2·terms (χ² = r′V⁻¹r) is kept. Every term gets a standard error: a kept
// term from the GLS covariance of the kept model, a dropped term from the kept model plus that
// term; a term is "resolved" when kept and c > 1.645·se(c), and every term has a one-sided
// 95 % upper bound √(max(ĉ, 0) + 1.645·se(c)).
//
// The curve may be in any rate unit U; coefficients in U·s (Q), U·√s (N), U (B), U/√s (K),
// U/s (R) — SI for a rad/s curve. Pure functions, thread-safe, no I/O. A curve with fewer than
// 2 usable points throws std::invalid_argument.
#pragma once

#include <Eigen/Core>
#include <cstdint>
#include <string>
#include <vector>

#include "procedures/pipelines/allan.hpp"

namespace fogrig::pipelines {

inline constexpr int kNoiseTerms = 5;  // Q, N, B, K, R (index order everywhere)
const char* noise_term_name(int j);    // "Q" "N" "B" "K" "R"

struct NoiseCoefficients {
  double q = 0.0, n = 0.0, b = 0.0, k = 0.0, r = 0.0;
  double get(int j) const;
  void set(int j, double v);
};

// One candidate model: the terms (bit j = term j), its χ² and AIC with V fixed.
struct ModelScore {
  unsigned terms = 0;
  double chi2 = 0.0;
  double aic = 0.0;
};

struct CoefficientFit {
  NoiseCoefficients value;      // the kept model's estimates; 0 for a term not kept
  NoiseCoefficients std_error;  // every term (method: docs); NaN only when the fit failed
  NoiseCoefficients upper_95;   // one-sided 95 % upper bound of every term
  unsigned kept = 0;            // bit j: term j in the chosen model
  unsigned resolved = 0;        // bit j: kept and c_j > 1.645·se(c_j)
  double chi2 = 0.0;            // of the kept model (GLS, full covariance)
  double chi2_per_dof = 0.0;
  double aic = 0.0;
  bool full_covariance = true;  // false: the points had no consistent m, n (EDF weights used)
  std::size_t points = 0;
  std::vector<ModelScore> models;  // every admissible (all-positive) model, best AIC first

  bool is_kept(int j) const { return (kept >> j) & 1u; }
  bool is_resolved(int j) const { return (resolved >> j) & 1u; }
};

// "N+B+K" for a term set ("none" when empty).
std::string terms_label(unsigned terms);

CoefficientFit fit_allan_model(const AllanCurve& curve);

// --- building blocks (exposed for tests) ---------------------------------------------------

// Covariance of the overlapping AVAR estimates σ̂²(τ_i), τ_i = m_i·tau0_s with n_i second
// differences each, for the model c = (Q², N², B², K², R²) in the curve's unit². Built once
// per τ set (the per-pair sums for every noise-type pair), evaluated for any c.
class AvarCovariance {
 public:
  AvarCovariance(std::vector<std::int64_t> m, std::vector<std::int64_t> n, double tau0_s);
  Eigen::MatrixXd at(const Eigen::VectorXd& c) const;
  std::size_t size() const { return m_.size(); }

 private:
  std::vector<std::int64_t> m_, n_;
  double tau0_s_;
  // noise[t]: the scaled sums of noise-type pair t (QQ QN QB QK NN NB NK BB BK KK);
  // ramp[t]: the ramp's cross term with noise type t (Q N B K), ×R².
  Eigen::MatrixXd noise_[10];
  Eigen::MatrixXd ramp_[4];
};

}  // namespace fogrig::pipelines
