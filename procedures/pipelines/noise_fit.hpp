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
#include <span>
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
  // Where K came from: "adev_gls" (this fit) or "block_reml" (fit_noise_model: the exact
  // Gaussian REML of the series' block means, k_blocks blocks of k_block_s seconds).
  std::string k_method = "adev_gls";
  std::size_t k_blocks = 0;
  double k_block_s = 0.0;

  bool is_kept(int j) const { return (kept >> j) & 1u; }
  bool is_resolved(int j) const { return (resolved >> j) & 1u; }
};

// "N+B+K" for a term set ("none" when empty).
std::string terms_label(unsigned terms);

CoefficientFit fit_allan_model(const AllanCurve& curve);

// K from the series itself (docs/methods/noise.md, "K by REML on block means"). The ADEV
// curve's longest octaves hold a handful of EDF each, so the GLS above leaves a rate random walk
// that dominates only the record's last octave or two mostly unresolved. The exact Gaussian
// likelihood of the block means uses that information in full: the rate is averaged in `blocks`
// equal blocks (T/blocks long), the first differences of the means (a stationary series: a
// constant bias drops out, a ramp R becomes their mean, removed by REML) have a Toeplitz
// covariance Σ = N²·G_N + B²·G_B + K²·G_K from the same phase covariances as AvarCovariance;
// (N², B², K²) ≥ 0 maximise the restricted likelihood (Fisher scoring, projected at 0) in each
// of the candidates N, N+B, N+K, N+B+K; the one of least AIC is kept. Errors: the inverse
// expected information, K²'s unconditional over the candidates (Akaike weights, as the ADEV
// fit's), its upper side with the information evaluated at K² + 1.645·se. `rate` in any unit, times `scale`
// gives the curve's unit; `start` seeds the iteration (the ADEV fit). ok = false when the record has fewer
// than 8·blocks samples.
struct BlockRemlFit {
  bool ok = false;
  std::size_t blocks = 0;
  double block_s = 0.0;
  double c[3] = {0.0, 0.0, 0.0};   // N², B², K² in the curve's unit² (·s, 1, /s)
  double se[3] = {0.0, 0.0, 0.0};  // of c
  double se_k_up = 0.0;            // of K², the information at K² + 1.645·se
  int iterations = 0;
  unsigned kept = 0;  // bit 0 N, 1 B, 2 K: the candidate of least AIC among N, N+B, N+K, N+B+K
};
BlockRemlFit fit_block_reml(std::span<const double> rate, double rate_hz, double scale,
                            const NoiseCoefficients& start, std::size_t blocks = 128);
// The same of stored counts of `lsb` each (the block sums those of the series counts × lsb, bit
// for bit).
BlockRemlFit fit_block_reml(std::span<const std::int32_t> counts, double lsb, double rate_hz, double scale,
                            const NoiseCoefficients& start, std::size_t blocks = 128);

// fit_allan_model(curve), then K (value, std_error, upper_95, kept and resolved bits) from
// fit_block_reml of the series the curve was computed from — unless the ADEV fit resolved K with
// a standard error no larger (K dominating many octaves), or the series is too short for the
// blocks: then the ADEV fit's K. The other terms are the ADEV fit's.
CoefficientFit fit_noise_model(const AllanCurve& curve, std::span<const double> rate, double rate_hz,
                               double scale = 1.0);
// Of stored counts of `lsb` each (the curve of counts × lsb: the same fit as of that series).
CoefficientFit fit_noise_model(const AllanCurve& curve, std::span<const std::int32_t> counts, double lsb,
                               double rate_hz, double scale = 1.0);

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
