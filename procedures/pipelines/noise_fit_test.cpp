#include "procedures/pipelines/noise_fit.hpp"

#include <gtest/gtest.h>

#include <cmath>
#include <numbers>
#include <random>
#include <vector>

namespace fogrig::pipelines {
namespace {

// The octave points (m, n) of a series of ny samples, τ0 = 1/rate.
void octave_points(std::int64_t ny, std::vector<std::int64_t>& ms, std::vector<std::int64_t>& ns) {
  for (std::int64_t m = 1; m <= (ny - 1) / 2; m *= 2) {
    ms.push_back(m);
    ns.push_back(ny + 1 - 2 * m);
  }
}

TEST(NoiseFit, CovarianceDiagonalMatchesTheGreenhallEdf) {
  // Var(σ̂²) = 2σ⁴/EDF: the model covariance's diagonal against Greenhall & Riley's EDF for pure
  // white FM (α 0), flicker FM (−1) and random-walk FM (−2), 720 000 samples at 200 Hz. Both are
  // exact for power laws away from the shortest τ (Greenhall's shortcut tables differ at m ≤ 8);
  // flicker within 1 % (its discretisation).
  std::vector<std::int64_t> ms, ns;
  const std::int64_t ny = 720000;
  octave_points(ny, ms, ns);
  const AvarCovariance cov(ms, ns, 0.005);
  const int alpha[3] = {0, -1, -2};
  for (int t = 0; t < 3; ++t) {
    Eigen::VectorXd c = Eigen::VectorXd::Zero(kNoiseTerms);
    c(t + 1) = 1.0;
    const Eigen::MatrixXd v = cov.at(c);
    for (std::size_t i = 6; i < ms.size(); ++i) {
      const double tau = 0.005 * static_cast<double>(ms[i]);
      const double mu = t == 0 ? 1.0 / tau : t == 1 ? 2.0 * std::numbers::ln2 / std::numbers::pi : tau / 3.0;
      const auto ii = static_cast<Eigen::Index>(i);
      const double edf = 2.0 * mu * mu / v(ii, ii);
      EXPECT_NEAR(edf / edf_oadev_greenhall(alpha[t], ms[i], ny + 1), 1.0, t == 1 ? 0.01 : 2e-3)
          << "alpha " << alpha[t] << " m " << ms[i];
      if (i + 1 < ms.size() - 1) {
        // Neighbouring octave points are correlated (white FM ~0.53, RRW ~0.89).
        const double r = v(ii, ii + 1) / std::sqrt(v(ii, ii) * v(ii + 1, ii + 1));
        EXPECT_GT(r, 0.3);
        EXPECT_LT(r, 0.95);
      }
    }
  }
  // The exact discrete sum at m = 1 for white FM: d = y_{i+1} − y_i, EDF = 2n/3.
  Eigen::VectorXd c = Eigen::VectorXd::Zero(kNoiseTerms);
  c(1) = 1.0;
  const double tau = 0.005, v00 = cov.at(c)(0, 0);
  EXPECT_NEAR(2.0 / (tau * tau) / v00 / (2.0 * static_cast<double>(ns[0]) / 3.0), 1.0, 1e-4);
}

AllanCurve exact_curve(std::int64_t ny, double rate_hz, const NoiseCoefficients& c) {
  AllanCurve curve;
  curve.rate_hz = rate_hz;
  curve.n_samples = static_cast<std::size_t>(ny);
  std::vector<std::int64_t> ms, ns;
  octave_points(ny, ms, ns);
  for (std::size_t i = 0; i < ms.size(); ++i) {
    AllanPoint p;
    p.m = ms[i];
    p.n = ns[i];
    p.tau_s = static_cast<double>(p.m) / rate_hz;
    const double t = p.tau_s;
    p.adev = std::sqrt(3 * c.q * c.q / (t * t) + c.n * c.n / t +
                       2 * std::numbers::ln2 / std::numbers::pi * c.b * c.b + c.k * c.k * t / 3 +
                       c.r * c.r * t * t / 2);
    p.edf = 10.0;
    curve.points.push_back(p);
  }
  return curve;
}

TEST(NoiseFit, ExactCurveGivesItsTermsAndBoundsTheOthers) {
  // 10 h at 200 Hz, N and K only (SI): the fit returns them exactly, keeps N+K, resolves both,
  // and gives Q, B, R a standard error and a 95 % upper bound instead of a bare 0.
  NoiseCoefficients truth;
  truth.n = 1.7e-6;  // 0.006 °/√h
  truth.k = 9.7e-8;  // 0.02 °/h/√h
  const CoefficientFit fit = fit_allan_model(exact_curve(7200000, 200.0, truth));
  EXPECT_TRUE(fit.full_covariance);
  EXPECT_EQ(terms_label(fit.kept), "N+K");
  EXPECT_NEAR(fit.value.n / truth.n, 1.0, 1e-6);
  EXPECT_NEAR(fit.value.k / truth.k, 1.0, 1e-6);
  EXPECT_TRUE(fit.is_resolved(1));
  EXPECT_TRUE(fit.is_resolved(3));
  EXPECT_NEAR(fit.chi2, 0.0, 1e-6);
  // K from 10 h: a few tens of percent (the long-τ points have EDF 1…20).
  EXPECT_GT(fit.std_error.k / truth.k, 0.03);
  EXPECT_LT(fit.std_error.k / truth.k, 0.4);
  EXPECT_LT(fit.std_error.n / truth.n, 0.01);
  for (int j : {0, 2, 4}) {
    EXPECT_FALSE(fit.is_resolved(j)) << noise_term_name(j);
    EXPECT_EQ(fit.value.get(j), 0.0) << noise_term_name(j);
    EXPECT_GT(fit.std_error.get(j), 0.0) << noise_term_name(j);
    EXPECT_GT(fit.upper_95.get(j), 0.0) << noise_term_name(j);
    EXPECT_TRUE(std::isfinite(fit.upper_95.get(j))) << noise_term_name(j);
  }
  ASSERT_FALSE(fit.models.empty());
  EXPECT_EQ(fit.models.front().terms, fit.kept);
}

// White rate noise (N, unit·√s) plus a rate random walk (K, unit/√s) at 1 Hz.
std::vector<double> white_plus_walk(std::size_t count, double n, double k, std::uint64_t seed) {
  std::mt19937_64 rng(seed);
  std::normal_distribution<double> z(0.0, 1.0);
  std::vector<double> y(count);
  double walk = 0.0;
  for (double& v : y) {
    walk += k * z(rng);
    v = n * z(rng) + walk;
  }
  return y;
}

TEST(NoiseFit, BlockRemlIgnoresBiasAndRampAndCoversK) {
  // 65 536 s at 1 Hz, N = 1, K = 0.002 (K dominates from τ ≈ 870 s, T/τ ≈ 75): over 12 seeds
  // the REML's K² and N² lie within 3 SE of the truth, and a constant bias plus a rate ramp
  // leave every estimate unchanged (the first differences of the block means drop the bias;
  // the ramp is their mean, which REML projects out).
  const double n = 1.0, k = 0.002;
  int within2 = 0;
  for (std::uint64_t seed = 1; seed <= 12; ++seed) {
    std::vector<double> y = white_plus_walk(65536, n, k, seed);
    const BlockRemlFit fit = fit_block_reml(y, 1.0, 1.0, NoiseCoefficients{});
    ASSERT_TRUE(fit.ok);
    EXPECT_EQ(fit.blocks, 128u);
    EXPECT_DOUBLE_EQ(fit.block_s, 512.0);
    EXPECT_LE(std::abs(fit.c[2] - k * k), 3.0 * fit.se[2]) << "seed " << seed;
    EXPECT_LE(std::abs(fit.c[0] - n * n), 3.0 * fit.se[0]) << "seed " << seed;
    EXPECT_GE(fit.se_k_up, fit.se[2]);
    within2 += std::abs(fit.c[2] - k * k) <= 2.0 * fit.se[2];
    for (std::size_t i = 0; i < y.size(); ++i) y[i] += 3.0 + 1e-4 * static_cast<double>(i);
    const BlockRemlFit shifted = fit_block_reml(y, 1.0, 1.0, NoiseCoefficients{});
    ASSERT_TRUE(shifted.ok);
    for (int t = 0; t < 3; ++t)
      EXPECT_NEAR(shifted.c[t], fit.c[t], 1e-5 * (fit.c[t] + fit.se[t])) << "seed " << seed << " term " << t;
  }
  EXPECT_GE(within2, 10);
  // Too short for 128 blocks of 8 samples: not fitted.
  EXPECT_FALSE(fit_block_reml(white_plus_walk(1000, n, k, 1), 1.0, 1.0, NoiseCoefficients{}).ok);
}

TEST(NoiseFit, TermLabels) {
  EXPECT_EQ(terms_label(0), "none");
  EXPECT_EQ(terms_label(0b01010), "N+K");
  EXPECT_STREQ(noise_term_name(4), "R");
}

}  // namespace
}  // namespace fogrig::pipelines
