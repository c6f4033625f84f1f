#include "core/noise.hpp"

#include <gtest/gtest.h>

#include <cmath>
#include <vector>

#include "core/units.hpp"

namespace fogrig::core {
namespace {

double variance(const std::vector<double>& v) {
  double m = 0;
  for (double x : v) m += x;
  m /= v.size();
  double s = 0;
  for (double x : v) s += (x - m) * (x - m);
  return s / (v.size() - 1);
}

TEST(Noise, ReproducibleFromSeed) {
  NoiseParams p;
  p.arw_rad_rts = units::deg_rth_to_rad_rts(0.005);
  p.bias_instability_rads = units::dph_to_rads(0.02);
  p.rrw_rad_s_rts = units::dph_rth_to_rad_s_rts(0.002);
  GyroNoise a(p, 0.005, 42), b(p, 0.005, 42), c(p, 0.005, 43);
  bool differs = false;
  for (int i = 0; i < 1000; ++i) {
    const double x = a.noise_rads();
    EXPECT_EQ(x, b.noise_rads());
    differs |= x != c.noise_rads();
  }
  EXPECT_TRUE(differs);
  EXPECT_NE(channel_seed(42, 0), channel_seed(42, 1));
}

TEST(Noise, WhiteNoiseVarianceGivesArw) {
  NoiseParams p;
  p.arw_rad_rts = units::deg_rth_to_rad_rts(0.005);
  const double dt = 0.005;
  GyroNoise g(p, dt, 1);
  std::vector<double> v(200000);
  for (auto& x : v) x = g.noise_rads();
  const double expected = p.arw_rad_rts / std::sqrt(dt);
  // 200 000 samples: the relative standard error of σ is 1/√(2n) ≈ 0.16 %.
  EXPECT_NEAR(std::sqrt(variance(v)) / expected, 1.0, 0.01);
}

TEST(Noise, RateRandomWalkGrowsLinearlyInVariance) {
  NoiseParams p;
  p.rrw_rad_s_rts = units::dph_rth_to_rad_s_rts(0.002);
  const double dt = 0.005, t = 100.0;
  const int steps = static_cast<int>(t / dt), runs = 400;
  std::vector<double> ends;
  for (int r = 0; r < runs; ++r) {
    GyroNoise g(p, dt, channel_seed(9, r));
    double x = 0;
    for (int i = 0; i < steps; ++i) x = g.noise_rads();
    ends.push_back(x);
  }
  const double expected = p.rrw_rad_s_rts * p.rrw_rad_s_rts * t;
  // 400 runs: relative standard error of the variance ≈ √(2/400) = 7 %; allow 4σ.
  EXPECT_NEAR(variance(ends) / expected, 1.0, 0.28);
}

TEST(Noise, BiasInstabilityVarianceMatchesSumOfTerms) {
  NoiseParams p;
  p.bias_instability_rads = units::dph_to_rads(0.02);
  p.bi_tau_min_s = 0.2;
  p.bi_tau_max_s = 2.0;  // short correlation times so a short series is ergodic
  GyroNoise g(p, 0.005, 3);
  std::vector<double> v(400000);
  for (auto& x : v) x = g.noise_rads();
  // Terms at τ = 0.2, 0.632, 2.0 s, each of variance q² = (ln10/2)·B²/π.
  const double q2 = std::log(10.0) / 2.0 * p.bias_instability_rads * p.bias_instability_rads / units::kPi;
  EXPECT_NEAR(variance(v) / (3.0 * q2), 1.0, 0.1);
}

TEST(Noise, GaussMarkovMeanCovarianceMatchesTheDoubleIntegral) {
  // (1/(T1 T2)) ∫∫ e^{−|t−s|/τ} by the midpoint rule, for one interval and for two apart.
  auto numeric = [](double tau, double t1, double t2, double start2) {
    const int n = 1000;
    double sum = 0;
    for (int i = 0; i < n; ++i)
      for (int j = 0; j < n; ++j) {
        const double t = (i + 0.5) * t1 / n, s = start2 + (j + 0.5) * t2 / n;
        sum += std::exp(-std::abs(t - s) / tau);
      }
    return sum / (static_cast<double>(n) * n);
  };
  for (double tau : {0.5, 20.0, 600.0, 2.0e4}) {
    EXPECT_NEAR(gauss_markov_mean_covariance(tau, 100.0, 100.0, -1.0), numeric(tau, 100.0, 100.0, 0.0), 2e-4)
        << tau;
    EXPECT_NEAR(gauss_markov_mean_covariance(tau, 100.0, 50.0, 30.0), numeric(tau, 100.0, 50.0, 130.0), 2e-4)
        << tau;
  }
  EXPECT_NEAR(gauss_markov_mean_covariance(1e9, 10.0, 10.0, -1.0), 1.0, 1e-6);  // τ ≫ T: the full variance
}

TEST(Noise, FlickerTermsAreThoseTheGeneratorUses) {
  const auto t = flicker_terms(2.0, 0.2, 3.0e4);
  ASSERT_EQ(t.size(), 11u);  // 0.2 s … 2·10⁴ s, two per decade
  EXPECT_NEAR(t.back().tau_s, 2.0e4, 1e-6);
  for (const auto& x : t) EXPECT_NEAR(x.sigma * x.sigma, std::log(10.0) / 2.0 * 4.0 / units::kPi, 1e-12);
}

TEST(Noise, QuantizationKeepsAngleOnGrid) {
  NoiseParams p;
  p.quant_rad = units::arcsec_to_rad(0.5);
  const double dt = 0.005, step = p.quant_rad * std::sqrt(12.0);
  GyroNoise g(p, dt, 5);
  double angle = 0, truth = 0;
  const double w = units::dps_to_rads(0.0123);
  for (int i = 0; i < 10000; ++i) {
    angle += g.sample(w) * dt;
    truth += w * dt;
    const double k = angle / step;
    EXPECT_NEAR(k, std::round(k), 1e-6);
    EXPECT_LE(std::abs(angle - truth), 0.5 * step + 1e-12);
  }
}

}  // namespace
}  // namespace fogrig::core
