#include "procedures/pipelines/allan.hpp"

#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <cstdint>
#include <fstream>
#include <random>
#include <sstream>
#include <string>

namespace fogrig::pipelines {
namespace {

// Stable32 results on a public OCXO data set, kept with the tests (test/data/allan-reference/README.md).
std::string reference_path(const std::string& file) {
  return std::string(FOGRIG_SOURCE_DIR) + "/test/data/allan-reference/" + file;
}

std::vector<double> read_ocxo_fractional_frequency() {
  const std::string path = reference_path("ocxo_frequency.txt");
  std::ifstream in(path);
  if (!in) ADD_FAILURE() << "missing reference data " << path << " (test/data/allan-reference/)";
  std::vector<double> y;
  std::string line;
  while (std::getline(in, line)) {
    if (line.empty() || line[0] == '#') continue;
    // y = f/10 MHz − 1, computed as (f − 10 MHz)/10 MHz: the subtraction is exact in double.
    y.push_back((std::stod(line) - 1.0e7) / 1.0e7);
  }
  return y;
}

struct StableRow {
  double tau_s;
  long n;
  int alpha;
  double sigma;
};

std::vector<StableRow> read_stable32(const std::string& file) {
  const std::string path = reference_path(file);
  std::ifstream in(path);
  if (!in) ADD_FAILURE() << "missing reference data " << path << " (shared/ must sit beside the repository)";
  std::vector<StableRow> rows;
  std::string line;
  while (std::getline(in, line)) {
    if (line.empty() || line[0] == '#') continue;
    std::istringstream ls(line);
    double af = 0, tau = 0, lo = 0, sigma = 0, hi = 0;
    long n = 0;
    int alpha = 0;
    ls >> af >> tau >> n >> alpha >> lo >> sigma >> hi;
    if (ls) rows.push_back({tau, n, alpha, sigma});
  }
  return rows;
}

TEST(Allan, MatchesStable32OverlappingAdevAtEveryTau) {
  const std::vector<double> y = read_ocxo_fractional_frequency();
  ASSERT_EQ(y.size(), 19982u);
  const std::vector<StableRow> ref = read_stable32("stable32_oadev_alltau.txt");
  ASSERT_GT(ref.size(), 250u);
  AllanOptions opt;
  opt.taus.kind = TauSpec::Kind::list;
  for (const auto& r : ref) opt.taus.taus_s.push_back(r.tau_s);
  const AllanCurve c = overlapping_adev(y, 1.0, opt);
  ASSERT_EQ(c.points.size(), ref.size());
  double worst = 0.0;
  int alpha_agree = 0, acf_points = 0, acf_agree = 0, within_one = 0;
  for (std::size_t k = 0; k < ref.size(); ++k) {
    const AllanPoint& p = c.points[k];
    EXPECT_DOUBLE_EQ(p.tau_s, ref[k].tau_s);
    EXPECT_EQ(p.n, ref[k].n) << "tau " << p.tau_s;
    const double rel = std::abs(p.adev / ref[k].sigma - 1.0);
    worst = std::max(worst, rel);
    EXPECT_LT(rel, 1e-3) << "tau " << p.tau_s << " ours " << p.adev << " Stable32 " << ref[k].sigma;
    EXPECT_LT(p.ci_lo, p.adev);
    EXPECT_GT(p.ci_hi, p.adev);
    if (p.alpha == ref[k].alpha) ++alpha_agree;
    if (std::abs(p.alpha - ref[k].alpha) <= 1) ++within_one;
    if (static_cast<double>(y.size() + 1) / static_cast<double>(p.m) >= 30.0) {  // lag-1 ACF region
      ++acf_points;
      if (p.alpha == ref[k].alpha) ++acf_agree;
    }
  }
  // Stable32 prints 5 significant digits: agreement is at its rounding (≤ 5e−5 relative).
  EXPECT_LT(worst, 1e-4);
  // Our noise identification against Stable32's "Alpha" column (its own noise ID): where the
  // lag-1 ACF applies (≥ 30 decimated points) nearly always the same; in the B1 region (few
  // points, both methods uncertain) mostly within one step (measured: 268 of 273).
  const double agree = static_cast<double>(alpha_agree) / static_cast<double>(ref.size());
  EXPECT_GT(static_cast<double>(acf_agree) / acf_points, 0.95) << acf_agree << " of " << acf_points;
  EXPECT_GT(static_cast<double>(within_one) / static_cast<double>(ref.size()), 0.95);
  RecordProperty("worst_rel_error", std::to_string(worst));
  RecordProperty("alpha_agreement", std::to_string(agree));
  std::printf(
      "Stable32 OADEV: %zu taus, worst relative difference %.2e; noise ID: %d/%d agree (ACF region), "
      "%.1f %% overall\n",
      ref.size(), worst, acf_agree, acf_points, 100.0 * agree);
}

TEST(Allan, TauSetsFollowAllantools) {
  // 100 rate samples -> 101 phase points; m_max = (101 − 2)/2 = 49.
  EXPECT_EQ(averaging_factors(TauSpec::parse("octave"), 100, 1.0),
            (std::vector<std::int64_t>{1, 2, 4, 8, 16, 32}));
  EXPECT_EQ(averaging_factors(TauSpec::parse("decade"), 100, 1.0),
            (std::vector<std::int64_t>{1, 2, 4, 10, 20, 40}));
  const auto all = averaging_factors(TauSpec::parse("all"), 100, 1.0);
  ASSERT_EQ(all.size(), 49u);
  EXPECT_EQ(all.front(), 1);
  EXPECT_EQ(all.back(), 49);
  // A list in seconds at 200 Hz: rounded to m, out-of-range and duplicate τ dropped, sorted.
  EXPECT_EQ(averaging_factors(TauSpec::parse("1, 0.01,0.0101,1000,0.001"), 20000, 200.0),
            (std::vector<std::int64_t>{2, 200}));
  EXPECT_THROW(TauSpec::parse("1,abc"), std::invalid_argument);
  EXPECT_THROW(TauSpec::parse("-1"), std::invalid_argument);
  EXPECT_THROW(TauSpec::parse(""), std::invalid_argument);
  EXPECT_THROW(TauSpec::parse("1,,2"), std::invalid_argument);
  EXPECT_THROW(overlapping_adev(std::vector<double>{1.0, 2.0}, 1.0), std::invalid_argument);
  EXPECT_THROW(overlapping_adev(std::vector<double>(10, 1.0), 0.0), std::invalid_argument);
}

TEST(Allan, LargeMeanRateDoesNotCostPrecision) {
  std::mt19937_64 rng(7);
  std::normal_distribution<double> g(0.0, 1.0);
  std::vector<double> a(200000), b(200000);
  for (std::size_t i = 0; i < a.size(); ++i) {
    a[i] = 1e-3 * g(rng);
    b[i] = 1.0e3 + a[i];  // the Earth-rate-like offset is 10⁶ × the noise
  }
  AllanOptions opt;
  opt.confidence_intervals = false;
  const AllanCurve ca = overlapping_adev(a, 200.0, opt), cb = overlapping_adev(b, 200.0, opt);
  ASSERT_EQ(ca.points.size(), cb.points.size());
  for (std::size_t k = 0; k < ca.points.size(); ++k)
    EXPECT_NEAR(cb.points[k].adev / ca.points[k].adev, 1.0, 1e-6) << "m " << ca.points[k].m;
}

// A random-walk phase with a drift (the shape of a gyro's integrated rate): n_phase points.
std::vector<double> random_phase(std::size_t n_phase, std::uint64_t seed) {
  std::mt19937_64 rng(seed);
  std::normal_distribution<double> g(0.0, 1.0);
  std::vector<double> x(n_phase);
  double walk = 0.0;
  for (std::size_t i = 0; i < n_phase; ++i) {
    walk += 1e-3 * g(rng);
    x[i] = 0.5 * static_cast<double>(i) * 1e-4 + walk + 1e-4 * g(rng);
  }
  return x;
}

TEST(Allan, SweptSumsEqualThePlainPerTauKernel) {
  // The one-sweep kernel (doubling chains, runs split at 8, per-m clipping at N_x − 2m, fixed
  // chunks over threads) against the plain per-τ kernel and a long double brute force: sizes
  // that are not multiples of the 4-lane, 4096-term block or 131072-term chunk, tiny series,
  // and τ sets made of chains, single factors and chains not starting at 1.
  const std::vector<std::size_t> sizes = {3, 4, 5, 7, 8, 9, 33, 4097, 3 * 4096 + 5, 2 * 131072 + 777, 300001};
  for (std::size_t n_phase : sizes) {
    const std::vector<double> x = random_phase(n_phase, 11 + n_phase);
    const std::size_t n_rate = n_phase - 1;
    std::vector<std::vector<std::int64_t>> sets = {averaging_factors(TauSpec::parse("octave"), n_rate, 1.0),
                                                   averaging_factors(TauSpec::parse("decade"), n_rate, 1.0)};
    if (n_phase < 5000) sets.push_back(averaging_factors(TauSpec::parse("all"), n_rate, 1.0));
    std::vector<std::int64_t> mixed;
    for (std::int64_t m : {3, 6, 12, 24, 48, 96, 192, 384, 768, 1536, 5000, 7, 100, 200})
      if (2 * m + 1 <= static_cast<std::int64_t>(n_phase)) mixed.push_back(m);  // unsorted on purpose
    sets.push_back(mixed);
    for (const auto& ms : sets) {
      if (ms.empty()) continue;
      const std::vector<long double> one = second_difference_sums(x, ms);
      ASSERT_EQ(one.size(), ms.size());
      for (std::size_t k = 0; k < ms.size(); ++k) {
        const long double plain = second_difference_sum(x, ms[k]);
        ASSERT_GT(plain, 0.0L);
        EXPECT_NEAR(static_cast<double>(one[k] / plain), 1.0, 1e-12) << "N_x " << n_phase << " m " << ms[k];
        if (n_phase < 5000) {
          long double brute = 0.0L;
          const auto m = static_cast<std::size_t>(ms[k]);
          for (std::size_t i = 0; i + 2 * m < n_phase; ++i) {
            const long double d = static_cast<long double>(x[i + 2 * m]) - 2.0L * x[i + m] + x[i];
            brute += d * d;
          }
          EXPECT_NEAR(static_cast<double>(one[k] / brute), 1.0, 1e-12) << "N_x " << n_phase << " m " << ms[k];
        }
      }
      for (int threads : {2, 3}) {
        core::ThreadExecutor ex(threads);
        EXPECT_EQ(second_difference_sums(x, ms, &ex), one) << "N_x " << n_phase << " threads " << threads;
      }
    }
  }
  EXPECT_THROW(second_difference_sums(std::vector<double>(5, 0.0), std::vector<std::int64_t>{1, 3}),
               std::invalid_argument);
}

TEST(Allan, PhaseAndCurveDoNotDependOnTheThreadCount) {
  // 2.1 M samples: long enough that the phase build and the sums go parallel.
  std::mt19937_64 rng(3);
  std::normal_distribution<double> g(0.0, 1.0);
  std::vector<double> y(2100000);
  for (double& v : y) v = 15.0 + 4.2 * g(rng);
  // The phase against a long double running sum of (y − ȳ)·τ0.
  const std::vector<double> x = phase_from_rate(y, 200.0);
  ASSERT_EQ(x.size(), y.size() + 1);
  long double mean = 0.0L;
  for (double v : y) mean += v;
  mean /= static_cast<long double>(y.size());
  long double ref = 0.0L, worst = 0.0L;
  for (std::size_t i = 0; i < y.size(); ++i) {
    ref += (static_cast<long double>(y[i]) - mean) / 200.0L;
    worst = std::max(worst, std::abs(static_cast<long double>(x[i + 1]) - ref));
  }
  EXPECT_EQ(x[0], 0.0);
  EXPECT_LT(static_cast<double>(worst), 1e-9) << "phase error (°/h·s; one step is ~0.02)";
  AllanOptions opt;  // no executor: the calling thread
  const AllanCurve one = overlapping_adev(y, 200.0, opt);
  for (int threads : {1, 2, 4}) {
    core::ThreadExecutor ex(threads);
    opt.executor = &ex;
    const AllanCurve many = overlapping_adev(y, 200.0, opt);
    ASSERT_EQ(many.points.size(), one.points.size());
    for (std::size_t k = 0; k < one.points.size(); ++k) {
      EXPECT_EQ(many.points[k].adev, one.points[k].adev) << "threads " << threads << " m " << one.points[k].m;
      EXPECT_EQ(many.points[k].ci_lo, one.points[k].ci_lo);
      EXPECT_EQ(many.points[k].alpha, one.points[k].alpha);
    }
  }
  // And the curve from the phase the test can see agrees with the driver's own buffer.
  const std::vector<std::int64_t> ms = averaging_factors(TauSpec{}, y.size(), 200.0);
  const std::vector<long double> sums = second_difference_sums(x, ms);
  for (std::size_t k = 0; k < ms.size(); ++k) {
    const double tau = static_cast<double>(ms[k]) / 200.0;
    const double n = static_cast<double>(x.size()) - 2.0 * static_cast<double>(ms[k]);
    EXPECT_NEAR(std::sqrt(static_cast<double>(sums[k]) / (2.0 * tau * tau * n)) / one.points[k].adev, 1.0,
                1e-12);
  }
}

TEST(Allan, CountsGiveTheCurveOfTheirSiSeries) {
  // A series as the store's counts (× 2^-21 °/s in rad/s) against the same series in SI: the
  // same doubles enter the phase, so every figure is bit-identical, on any thread count.
  std::mt19937_64 rng(5);
  std::normal_distribution<double> g(8800.0, 400.0);
  const double scale = 2.0 * 3.14159265358979323846 / 360.0 / 2097152.0;
  std::vector<std::int32_t> counts(1200000);
  std::vector<double> si(counts.size());
  for (std::size_t i = 0; i < counts.size(); ++i) {
    counts[i] = static_cast<std::int32_t>(std::lround(g(rng)));
    si[i] = static_cast<double>(counts[i]) * scale;
  }
  const AllanCurve ref = overlapping_adev(si, 200.0);
  for (int threads : {1, 2}) {
    core::ThreadExecutor ex(threads);
    AllanOptions opt;
    opt.executor = &ex;
    const AllanCurve got = overlapping_adev(counts, scale, 200.0, opt);
    ASSERT_EQ(got.points.size(), ref.points.size());
    EXPECT_EQ(got.n_samples, ref.n_samples);
    for (std::size_t k = 0; k < ref.points.size(); ++k) {
      EXPECT_EQ(got.points[k].adev, ref.points[k].adev) << "m " << ref.points[k].m;
      EXPECT_EQ(got.points[k].edf, ref.points[k].edf);
      EXPECT_EQ(got.points[k].ci_hi, ref.points[k].ci_hi);
      EXPECT_EQ(got.points[k].alpha, ref.points[k].alpha);
    }
  }
}

TEST(Allan, NoiseIdentificationOfPureNoises) {
  std::mt19937_64 rng(11);
  std::normal_distribution<double> g(0.0, 1.0);
  const std::size_t n = 50000;
  std::vector<double> white_fm(n), rw_fm(n), white_pm(n);
  double walk = 0.0, prev = g(rng);
  for (std::size_t i = 0; i < n; ++i) {
    white_fm[i] = g(rng);
    walk += g(rng);
    rw_fm[i] = walk;
    const double next = g(rng);
    white_pm[i] = next - prev;  // rate = difference of white phase
    prev = next;
  }
  for (std::int64_t m : {1, 4, 16, 64}) {
    int a = 99;
    ASSERT_TRUE(identify_alpha_lag1(phase_from_rate(white_fm, 1.0), m, a));
    EXPECT_EQ(a, 0) << "white FM, m " << m;
    ASSERT_TRUE(identify_alpha_lag1(phase_from_rate(rw_fm, 1.0), m, a));
    EXPECT_EQ(a, -2) << "random-walk FM, m " << m;
    ASSERT_TRUE(identify_alpha_lag1(phase_from_rate(white_pm, 1.0), m, a));
    EXPECT_EQ(a, 2) << "white PM, m " << m;
  }
  int a = 0;
  EXPECT_FALSE(identify_alpha_lag1(phase_from_rate(white_fm, 1.0), 5000, a));  // 11 points < 30
}

TEST(Allan, EdfFormulasAgreeForWhiteFmAndGrowWithData) {
  const std::int64_t n = 1000000;
  // White FM at m = 1: the terms (y_{i+1} − y_i)² have lag-1 correlation ρ² = 1/4, so the
  // exact EDF is M/(1 + 2/4) = (2/3)·M — the simple formula's value.
  EXPECT_NEAR(edf_simple(0, 1, n) / (2.0 / 3.0 * (n - 2)), 1.0, 1e-3);
  // Large m: both tend to 1.5·N/m (Greenhall Table 2: 1/edf ≈ (2/3)/r); in between the two
  // models differ by up to ~20 % (Greenhall's continuous-time white FM at F = m).
  EXPECT_NEAR(edf_oadev_greenhall(0, 1000, n) / (1.5 * n / 1000), 1.0, 0.02);
  for (std::int64_t m : {1, 10, 1000})
    EXPECT_NEAR(edf_simple(0, m, n) / edf_oadev_greenhall(0, m, n), 1.0, 0.2) << "m " << m;
  for (int alpha : {2, 1, 0, -1, -2}) {
    EXPECT_GT(edf_oadev_greenhall(alpha, 8, 100000), edf_oadev_greenhall(alpha, 8, 10000)) << alpha;
    EXPECT_GT(edf_oadev_greenhall(alpha, 8, 10000), edf_oadev_greenhall(alpha, 64, 10000)) << alpha;
    EXPECT_GT(edf_oadev_greenhall(alpha, 2000, 10000), 0.0) << alpha;
  }
  const Interval ci = chi2_interval(1.0, 10.0, 0.683);
  // χ²(10) 15.85 % / 84.15 % quantiles 5.67866 and 14.32916 (closed-form CDF for even ν).
  EXPECT_NEAR(ci.lo, std::sqrt(10.0 / 14.32916), 1e-5);
  EXPECT_NEAR(ci.hi, std::sqrt(10.0 / 5.67866), 1e-5);
}

TEST(Allan, ConfidenceIntervalsCoverTheTruthAtTheStatedRate) {
  // White FM of unit variance: σ(τ = m) = 1/√m exactly. 400 independent records; the 68.3 %
  // interval must contain the truth in 68.3 ± 7 % of them (binomial 3σ ≈ 7 %).
  std::mt19937_64 rng(2024);
  std::normal_distribution<double> g(0.0, 1.0);
  AllanOptions opt;
  opt.taus = TauSpec::parse("1,8,64");
  const int records = 400;
  int inside[3] = {0, 0, 0};
  std::vector<double> y(2000);
  for (int r = 0; r < records; ++r) {
    for (double& v : y) v = g(rng);
    const AllanCurve c = overlapping_adev(y, 1.0, opt);
    for (int k = 0; k < 3; ++k) {
      const double truth = 1.0 / std::sqrt(static_cast<double>(c.points[k].m));
      if (c.points[k].ci_lo <= truth && truth <= c.points[k].ci_hi) ++inside[k];
    }
  }
  for (int k = 0; k < 3; ++k)
    EXPECT_NEAR(inside[k] / static_cast<double>(records), 0.683, 0.07) << "point " << k;
}

}  // namespace
}  // namespace fogrig::pipelines
