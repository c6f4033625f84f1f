#include "procedures/pipelines/psd.hpp"

#include <gtest/gtest.h>

#include <cmath>
#include <numbers>
#include <random>

#include "core/parallel.hpp"

namespace fogrig::pipelines {
namespace {

TEST(Psd, WhiteNoiseLevelAndParseval) {
  // White noise of variance σ² at fs: one-sided PSD 2σ²/fs; its integral is the variance.
  std::mt19937_64 rng(3);
  std::normal_distribution<double> g(0.0, 2.0);
  std::vector<double> x(1 << 18);
  for (double& v : x) v = g(rng);
  const Spectrum s = welch_psd(x, 200.0);
  EXPECT_EQ(s.f_hz.size(), 16384u + 1);  // segment 32768 = N/8
  EXPECT_EQ(s.segments, 15u);            // 50 % overlap: (2^18 − 32768)/16384 + 1
  double integral = 0.0;
  for (std::size_t k = 0; k < s.psd.size(); ++k) integral += s.psd[k] * 200.0 / 32768.0;
  EXPECT_NEAR(integral / 4.0, 1.0, 0.01);
  EXPECT_NEAR(band_median(s, 1.0, 90.0) / (2.0 * 4.0 / 200.0), 1.0, 0.06);  // ν ≈ 28: −2.4 % bias
  EXPECT_NEAR(band_mean(s, 1.0, 90.0) / (2.0 * 4.0 / 200.0), 1.0, 0.01);
  // Noise density: 0.005 °/√h is a white level of 2·(0.3 °/h)² per Hz.
  EXPECT_NEAR(noise_density_deg_rth(2.0 * 0.3 * 0.3), 0.005, 1e-12);
  EXPECT_THROW(band_median(s, 150.0, 160.0), std::invalid_argument);
  EXPECT_THROW(welch_psd(std::vector<double>(10, 0.0), 200.0, {.segment = 16}), std::invalid_argument);
}

TEST(Psd, CountsAndThreadsGiveTheSpectrumOfTheSiSeries) {
  // 2^21 samples (parallel from 2^20): the counts × scale and the SI series, on the calling
  // thread and on 2 threads, give the same bins to the last bit (fixed tasks added in order).
  std::mt19937_64 rng(9);
  std::normal_distribution<double> g(-3000.0, 250.0);
  const double scale = 1.5e-7;
  std::vector<std::int32_t> counts(1u << 21);
  std::vector<double> si(counts.size());
  for (std::size_t i = 0; i < counts.size(); ++i) {
    counts[i] = static_cast<std::int32_t>(std::lround(g(rng)));
    si[i] = static_cast<double>(counts[i]) * scale;
  }
  const Spectrum ref = welch_psd(si, 200.0);
  EXPECT_EQ(ref.segments, 63u);  // 65536-sample segments, 50 % overlap
  core::ThreadExecutor ex(2);
  for (const Spectrum& got : {welch_psd(si, 200.0, {.executor = &ex}), welch_psd(counts, scale, 200.0),
                              welch_psd(counts, scale, 200.0, {.executor = &ex})}) {
    ASSERT_EQ(got.psd.size(), ref.psd.size());
    EXPECT_EQ(got.segments, ref.segments);
    for (std::size_t k = 0; k < ref.psd.size(); ++k) ASSERT_EQ(got.psd[k], ref.psd[k]) << "bin " << k;
  }
}

TEST(Psd, SineLandsInItsBinWithItsPower) {
  const double fs = 100.0, f0 = 12.5, a = 3.0;  // f0 on a bin of the 1024-point segments
  std::vector<double> x(16384);
  for (std::size_t i = 0; i < x.size(); ++i)
    x[i] = a * std::sin(2.0 * std::numbers::pi * f0 * static_cast<double>(i) / fs);
  const Spectrum s = welch_psd(x, fs, {.segment = 1024});
  std::size_t peak = 0;
  double power = 0.0;
  for (std::size_t k = 0; k < s.psd.size(); ++k) {
    if (s.psd[k] > s.psd[peak]) peak = k;
    power += s.psd[k] * fs / 1024.0;
  }
  EXPECT_DOUBLE_EQ(s.f_hz[peak], f0);
  EXPECT_NEAR(power, a * a / 2.0, 1e-6 * a * a);
}

TEST(Psd, LogDecimationKeepsTheLevel) {
  Spectrum s;
  for (int k = 0; k <= 10000; ++k) {
    s.f_hz.push_back(k * 0.01);
    s.psd.push_back(5.0);
  }
  const Spectrum d = log_decimate(s, 10);
  ASSERT_GT(d.f_hz.size(), 30u);
  ASSERT_LT(d.f_hz.size(), 45u);  // 0.01…100 Hz: 4 decades × 10
  for (std::size_t k = 0; k < d.f_hz.size(); ++k) {
    EXPECT_DOUBLE_EQ(d.psd[k], 5.0);
    if (k > 0) {
      EXPECT_GT(d.f_hz[k], d.f_hz[k - 1]);
    }
  }
}

}  // namespace
}  // namespace fogrig::pipelines
