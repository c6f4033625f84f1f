#include "acceptance/rules.hpp"

#include <gtest/gtest.h>

#include <array>
#include <cmath>
#include <limits>
#include <map>
#include <numbers>
#include <random>

namespace fogrig::acceptance {
namespace {

constexpr double kInf = std::numeric_limits<double>::infinity();
const double kNaN = std::nan("");

TEST(Rules, SimpleJudgesTheEstimateAlone) {
  const Limits lim{-2.0, 2.0};
  EXPECT_EQ(decide(DecisionRule::simple, 1.9, 0.5, 2, lim).verdict, Verdict::pass);
  EXPECT_EQ(decide(DecisionRule::simple, 2.0, 0.5, 2, lim).verdict, Verdict::pass);  // at the limit
  EXPECT_EQ(decide(DecisionRule::simple, 2.01, 0.5, 2, lim).verdict, Verdict::fail);
  EXPECT_EQ(decide(DecisionRule::simple, -2.0, 0.5, 2, lim).verdict, Verdict::pass);
  const Decision d = decide(DecisionRule::simple, 1.0, std::nullopt, 2, lim);  // no SE: still decides
  EXPECT_EQ(d.verdict, Verdict::pass);
  EXPECT_FALSE(d.probability_of_conformance);
  EXPECT_FALSE(d.expanded_uncertainty);
}

TEST(Rules, GuardedMovesTheAcceptanceLimitInByU) {
  const Limits lim{-kInf, 1.0};
  EXPECT_EQ(decide(DecisionRule::guarded, 0.5, 0.25, 2, lim).verdict, Verdict::pass);  // 0.5 = 1 − U
  EXPECT_EQ(decide(DecisionRule::guarded, 0.5000001, 0.25, 2, lim).verdict, Verdict::fail);
  EXPECT_EQ(decide(DecisionRule::guarded, 0.9, 0.0, 2, lim).verdict, Verdict::pass);  // u = 0: simple
  EXPECT_DOUBLE_EQ(*decide(DecisionRule::guarded, 0.5, 0.25, 3, lim).expanded_uncertainty, 0.75);
  EXPECT_EQ(decide(DecisionRule::guarded, 0.0, 0.6, 2, Limits{-1, 1}).verdict, Verdict::fail);  // 2U > width
  EXPECT_EQ(decide(DecisionRule::guarded, 0.0, std::nullopt, 2, lim).verdict, Verdict::error);
}

TEST(Rules, IlacG8HasFourZones) {
  const Limits lim{0.0, 10.0};  // U = 2
  EXPECT_EQ(decide(DecisionRule::ilac_g8, 5.0, 1.0, 2, lim).verdict, Verdict::pass);
  EXPECT_EQ(decide(DecisionRule::ilac_g8, 8.0, 1.0, 2, lim).verdict, Verdict::pass);  // inside by exactly U
  EXPECT_EQ(decide(DecisionRule::ilac_g8, 8.5, 1.0, 2, lim).verdict, Verdict::conditional_pass);
  EXPECT_EQ(decide(DecisionRule::ilac_g8, 10.0, 1.0, 2, lim).verdict,
            Verdict::conditional_pass);  // at the limit
  EXPECT_EQ(decide(DecisionRule::ilac_g8, 11.0, 1.0, 2, lim).verdict, Verdict::conditional_fail);
  EXPECT_EQ(decide(DecisionRule::ilac_g8, 12.0, 1.0, 2, lim).verdict, Verdict::fail);  // outside by exactly U
  EXPECT_EQ(decide(DecisionRule::ilac_g8, -1.0, 1.0, 2, lim).verdict, Verdict::conditional_fail);
  EXPECT_EQ(decide(DecisionRule::ilac_g8, 1.0, 1.0, 2, lim).verdict, Verdict::conditional_pass);
  EXPECT_EQ(decide(DecisionRule::ilac_g8, 10.0, 0.0, 2, lim).verdict, Verdict::pass);  // u = 0
  EXPECT_EQ(decide(DecisionRule::ilac_g8, 10.5, 0.0, 2, lim).verdict, Verdict::fail);
  const Decision d = decide(DecisionRule::ilac_g8, 1.0, std::nullopt, 2, lim);
  EXPECT_EQ(d.verdict, Verdict::error);
  EXPECT_NE(d.note.find("no standard error"), std::string::npos) << d.note;
}

TEST(Rules, NonFiniteInputIsAnErrorNeverAPass) {
  for (auto rule : {DecisionRule::simple, DecisionRule::guarded, DecisionRule::ilac_g8}) {
    for (double x : {kNaN, kInf, -kInf})
      EXPECT_EQ(decide(rule, x, 0.1, 2, Limits{-1, 1}).verdict, Verdict::error);
    for (double u : {kNaN, kInf, -0.1})
      EXPECT_EQ(decide(rule, 0.0, u, 2, Limits{-1, 1}).verdict, Verdict::error);
    EXPECT_FALSE(decide(rule, kNaN, 0.1, 2, Limits{-1, 1}).probability_of_conformance);
  }
}

TEST(Rules, ProbabilityOfConformance) {
  EXPECT_NEAR(probability_of_conformance(0.0, 1.0, {-1.96, 1.96}), 0.95000420970355, 1e-12);
  EXPECT_NEAR(probability_of_conformance(1.0, 0.5, {-kInf, 1.0}), 0.5, 1e-15);  // at a one-sided limit
  EXPECT_NEAR(probability_of_conformance(0.0, 1.0, {-kInf, 1.0}), 0.841344746068543, 1e-12);
  EXPECT_NEAR(probability_of_conformance(3.0, 1.0, {-kInf, 1.0}), 0.0227501319481792, 1e-12);
  EXPECT_DOUBLE_EQ(probability_of_conformance(1.0, 0.0, {-1.0, 1.0}), 1.0);
  EXPECT_DOUBLE_EQ(probability_of_conformance(1.5, 0.0, {-1.0, 1.0}), 0.0);
  EXPECT_DOUBLE_EQ(probability_of_conformance(0.0, 1e-3, {-1.0, 1.0}), 1.0);
}

// --- an independent implementation -----------------------------------------------------------
// Written from the expanded-uncertainty interval [x − U, x + U] against the tolerance interval
// [L, H] (interval containment and overlap), and the probability by numerical integration of
// the normal density (composite Simpson), not by the error function.

struct Reference {
  std::string verdict;
  bool has_p = false;
  double p = 0;
};

bool finite(double v) { return v - v == 0.0; }  // false for NaN and ±inf

double simpson_normal(double x, double u, double a, double b) {
  a = std::max(a, x - 40.0 * u);
  b = std::min(b, x + 40.0 * u);
  if (!(b > a)) return 0.0;
  const int n = 1000;  // h = 0.08 u: Simpson's error is far below the 2e-7 compared
  const double h = (b - a) / n;
  auto f = [&](double t) {
    const double z = (t - x) / u;
    return std::exp(-0.5 * z * z) / (u * std::sqrt(2.0 * std::numbers::pi));
  };
  double s = f(a) + f(b);
  for (int i = 1; i < n; ++i) s += f(a + i * h) * (i % 2 ? 4.0 : 2.0);
  return s * h / 3.0;
}

Reference reference(DecisionRule rule, double x, std::optional<double> u, double k, double L, double H) {
  Reference r;
  if (!finite(x) || (u && (!finite(*u) || *u < 0))) return {"error"};
  const bool inside = L <= x && x <= H;
  if (!u) {
    if (rule != DecisionRule::simple) return {"error"};
    return {inside ? "pass" : "fail"};
  }
  r.has_p = true;
  r.p = *u == 0.0 ? (inside ? 1.0 : 0.0) : simpson_normal(x, *u, L, H);
  const double U = k * *u, lo = x - U, hi = x + U;
  const bool contained = lo >= L && hi <= H;      // the whole interval within the limits
  const bool overlaps = x > H ? lo < H : hi > L;  // outside, but the interval reaches inside
  switch (rule) {
    case DecisionRule::simple:
      r.verdict = inside ? "pass" : "fail";
      break;
    case DecisionRule::guarded:
      r.verdict = contained ? "pass" : "fail";
      break;
    case DecisionRule::ilac_g8:
      r.verdict = contained ? "pass" : inside ? "conditional_pass" : overlaps ? "conditional_fail" : "fail";
      break;
  }
  return r;
}

TEST(Rules, AgreeWithAnIndependentImplementationOnRandomCases) {
  std::mt19937_64 rng(20261220);
  // Values on a 1/64 grid so that x ± U and the limits are exact: ties at a limit and at limit ± U
  // then happen exactly, as they do for round numbers on a sheet.
  auto grid = [&](int lo, int hi) { return std::uniform_int_distribution<int>(lo, hi)(rng) / 64.0; };
  const double ks[] = {0.5, 1.0, 2.0, 2.5, 3.0};
  const DecisionRule rules[] = {DecisionRule::simple, DecisionRule::guarded, DecisionRule::ilac_g8};
  std::map<std::string, int> seen;
  int at_limit = 0, at_limit_u = 0, zero_u = 0, non_finite = 0, no_se = 0;
  const int kCases = 30000;
  for (int i = 0; i < kCases; ++i) {
    const DecisionRule rule = rules[i % 3];
    const double k = ks[rng() % 5];
    double L = grid(-4096, 4096), H = L + grid(0, 4096);
    switch (rng() % 4) {
      case 0:
        L = -kInf;  // max only
        break;
      case 1:
        H = kInf;  // min only
        break;
      case 2: {  // max_abs
        const double m = grid(0, 4096);
        L = -m, H = m;
        break;
      }
      default:
        break;
    }
    std::optional<double> u = grid(0, 512);
    switch (rng() % 10) {
      case 0:
        u = 0.0, ++zero_u;
        break;
      case 1:
        u = std::nullopt, ++no_se;
        break;
      case 2:
        u = (rng() % 2) ? kNaN : kInf, ++non_finite;
        break;
      default:
        break;
    }
    const double U = u && finite(*u) ? k * *u : 0.0;
    const double finite_limit = finite(L) ? L : H;
    double x = grid(-8192, 8192);
    switch (rng() % 12) {
      case 0:
        x = finite_limit, ++at_limit;
        break;
      case 1:
        x = finite_limit + U, ++at_limit_u;
        break;
      case 2:
        x = finite_limit - U, ++at_limit_u;
        break;
      case 3:
        x = std::array<double, 3>{kNaN, kInf, -kInf}[rng() % 3], ++non_finite;
        break;
      case 4:
        if (finite(H) && finite(L)) x = H + ((rng() % 2) ? U : -U), ++at_limit_u;
        break;
      default:
        break;
    }
    const Decision d = decide(rule, x, u, k, Limits{L, H});
    const Reference r = reference(rule, x, u, k, L, H);
    ASSERT_EQ(to_string(d.verdict), r.verdict)
        << "case " << i << ": rule " << to_string(rule) << " x " << x << " u " << (u ? *u : -1) << " k " << k
        << " limits " << L << ".." << H;
    ASSERT_EQ(d.probability_of_conformance.has_value(), r.has_p && d.verdict != Verdict::error)
        << "case " << i;
    if (d.probability_of_conformance) {
      ASSERT_NEAR(*d.probability_of_conformance, r.p, 2e-7)
          << "case " << i << ": x " << x << " u " << *u << " limits " << L << ".." << H;
      ASSERT_GE(*d.probability_of_conformance, 0.0);
      ASSERT_LE(*d.probability_of_conformance, 1.0);
    }
    ++seen[to_string(rule) + ":" + r.verdict];
  }
  // The generator reached every zone and every special input (so the comparison could fail).
  for (const char* v : {"simple:pass", "simple:fail", "simple:error", "guarded:pass", "guarded:fail",
                        "guarded:error", "ilac-g8:pass", "ilac-g8:conditional_pass",
                        "ilac-g8:conditional_fail", "ilac-g8:fail", "ilac-g8:error"})
    EXPECT_GT(seen[v], 100) << v;
  EXPECT_GT(at_limit, 1000);
  EXPECT_GT(at_limit_u, 1000);
  EXPECT_GT(zero_u, 1000);
  EXPECT_GT(non_finite, 1000);
  EXPECT_GT(no_se, 1000);
}

TEST(Rules, AgreeOnContinuousRandomCases) {
  // Off-grid values: no ties; the probability by both routes over many scales.
  std::mt19937_64 rng(7);
  std::uniform_real_distribution<double> un(-1.0, 1.0);
  for (int i = 0; i < 10000; ++i) {
    const double scale = std::pow(10.0, un(rng) * 6.0);
    const double L = un(rng) * scale, H = L + std::abs(un(rng)) * scale;
    const double x = (L + H) / 2 + un(rng) * scale;
    const double u = std::abs(un(rng)) * scale * 0.5 + 1e-9 * scale;
    const double k = 1.0 + std::abs(un(rng)) * 2.0;
    for (auto rule : {DecisionRule::simple, DecisionRule::guarded, DecisionRule::ilac_g8}) {
      const Decision d = decide(rule, x, u, k, Limits{L, H});
      const Reference r = reference(rule, x, u, k, L, H);
      ASSERT_EQ(to_string(d.verdict), r.verdict) << i;
      ASSERT_NEAR(*d.probability_of_conformance, r.p, 2e-7) << i << " x " << x << " u " << u;
    }
  }
}

}  // namespace
}  // namespace fogrig::acceptance
