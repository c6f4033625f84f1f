#include "procedures/pipelines/thermal_anova.hpp"

#include <gtest/gtest.h>

#include <Eigen/QR>
#include <cmath>
#include <random>

namespace fogrig::pipelines {
namespace {

// The paper's design (docs/methods/ground.md §5): 10 of 12 cells, 4 segments at G = 0, 2 on ramps.
std::vector<AnovaCell> paper_design(std::size_t N, std::uint64_t seed, double t_effect, double g_effect,
                                    double tg_effect, double noise = 0.05) {
  std::mt19937_64 rng(seed);
  std::normal_distribution<double> n01(0.0, 1.0);
  std::vector<AnovaCell> cells;
  for (double T : {10.0, 20.0, 30.0, 40.0})
    for (double G : {-0.25, 0.0, 0.25}) {
      if ((T == 10.0 && G == -0.25) || (T == 40.0 && G == 0.25)) continue;
      AnovaCell c{T, G, {}};
      const int m = G == 0.0 ? 4 : 2;
      const double mean =
          0.1 + t_effect * (T - 25.0) / 15.0 + g_effect * G / 0.25 + tg_effect * (T - 25.0) * G / 3.75;
      for (int k = 0; k < m; ++k) {
        std::vector<double> s(N);
        for (auto& v : s) v = mean + noise * n01(rng);
        c.segments.push_back(std::move(s));
      }
      cells.push_back(std::move(c));
    }
  return cells;
}

// A second, straightforward implementation of the §5 formulas: plain double loops over a dense
// 4×3 grid, cell samples built in place, nothing shared with paper_anova().
struct Reference {
  double s0, se, sT, sG, sTG, FT, FG, FTG, nuTG;
};
Reference reference_anova(const std::vector<AnovaCell>& cells) {
  const double Ts[4] = {10, 20, 30, 40}, Gs[3] = {-0.25, 0, 0.25};
  std::vector<double> Y[4][3];
  const std::size_t N = cells.front().segments.front().size();
  int n = 0;
  for (const auto& c : cells) {
    int j = 0, g = 0;
    while (Ts[j] != c.temp_level_c) ++j;
    while (Gs[g] != c.grad_level_c_per_min) ++g;
    Y[j][g].assign(N, 0.0);
    for (std::size_t i = 0; i < N; ++i) {
      for (const auto& s : c.segments) Y[j][g][i] += s[i];
      Y[j][g][i] /= static_cast<double>(c.segments.size());
    }
    ++n;
  }
  const double M = n * static_cast<double>(N);
  double grand = 0;
  for (auto& row : Y)
    for (auto& y : row)
      for (double v : y) grand += v;
  grand /= M;
  double cell[4][3] = {}, rowm[4] = {}, colm[3] = {};
  int ng[4] = {}, nj[3] = {};
  for (int j = 0; j < 4; ++j)
    for (int g = 0; g < 3; ++g) {
      if (Y[j][g].empty()) continue;
      for (double v : Y[j][g]) cell[j][g] += v;
      rowm[j] += cell[j][g];
      colm[g] += cell[j][g];
      cell[j][g] /= static_cast<double>(N);
      ++ng[j];
      ++nj[g];
    }
  for (int j = 0; j < 4; ++j) rowm[j] /= ng[j] * static_cast<double>(N);
  for (int g = 0; g < 3; ++g) colm[g] /= nj[g] * static_cast<double>(N);
  double s0 = 0, se = 0, sT = 0, sG = 0, sTG = 0;
  for (int j = 0; j < 4; ++j)
    for (int g = 0; g < 3; ++g) {
      if (Y[j][g].empty()) continue;
      double w = 0;
      for (double v : Y[j][g]) {
        s0 += (v - grand) * (v - grand);
        w += (v - cell[j][g]) * (v - cell[j][g]);
      }
      se += w / (static_cast<double>(N) - 1);
      sTG += std::pow(cell[j][g] - rowm[j] - colm[g] + grand, 2);
    }
  for (int j = 0; j < 4; ++j) sT += std::pow(rowm[j] - grand, 2);
  for (int g = 0; g < 3; ++g) sG += std::pow(colm[g] - grand, 2);
  const double nu0 = M - 1, nue = n * (static_cast<double>(N) - 1), nuTG = nu0 - nue - 3 - 2;
  Reference r;
  r.s0 = s0 / nu0;
  r.se = se / n;
  r.sT = 3 * static_cast<double>(N) / 3 * sT;
  r.sG = 4 * static_cast<double>(N) / 2 * sG;
  r.sTG = static_cast<double>(N) / nuTG * sTG;
  r.FT = r.sT / r.sTG;
  r.FG = r.sG / r.sTG;
  r.FTG = r.sTG / r.se;
  r.nuTG = nuTG;
  return r;
}

TEST(ThermalAnova, CriticalValuesFromTheFQuantile) {
  // docs/methods/ground.md §5: the paper's 6.59/6.94 (5 %) and 16.69/18.00 (1 %) for (3,4) and (2,4); for
  // (4, ∞) the exact 5 % value is 2.37 (the paper's 2.32 is a misprint) and 1 % 3.32.
  EXPECT_NEAR(f_critical(0.05, 3, 4), 6.591, 5e-4);
  EXPECT_NEAR(f_critical(0.05, 2, 4), 6.944, 5e-4);
  EXPECT_NEAR(f_critical(0.01, 3, 4), 16.694, 5e-4);
  EXPECT_NEAR(f_critical(0.01, 2, 4), 18.000, 5e-4);
  EXPECT_NEAR(f_critical(0.05, 4, 2.4e6), 2.372, 5e-4);  // νε = 10·(240 000 − 1)
  EXPECT_NEAR(f_critical(0.01, 4, 2.4e6), 3.319, 5e-4);
  EXPECT_GT(std::abs(f_critical(0.05, 4, 2.4e6) - 2.32), 0.04);
  EXPECT_NEAR(f_p_value(f_critical(0.05, 3, 4), 3, 4), 0.05, 1e-10);
  EXPECT_THROW(f_critical(0.05, 0, 4), std::invalid_argument);
}

TEST(ThermalAnova, PaperFormulasAgreeWithAnIndependentImplementation) {
  for (std::uint64_t seed : {1u, 2u, 3u}) {
    const auto cells = paper_design(5000, seed, 0.02 * seed, 0.05, 0.03 / seed);
    const PaperAnova a = paper_anova(cells);
    const Reference r = reference_anova(cells);
    EXPECT_EQ(a.n, 10);
    EXPECT_EQ(a.nuT, 3);
    EXPECT_EQ(a.nuG, 2);
    EXPECT_EQ(a.nuTG, 4);
    EXPECT_EQ(r.nuTG, 4);
    EXPECT_EQ(a.nue, 10.0 * 4999);
    auto rel = [](double x, double y) { return std::abs(x - y) / std::max(std::abs(y), 1e-300); };
    EXPECT_LT(rel(a.s0_2, r.s0), 1e-6);
    EXPECT_LT(rel(a.se_2, r.se), 1e-6);
    EXPECT_LT(rel(a.sT_2, r.sT), 1e-6);
    EXPECT_LT(rel(a.sG_2, r.sG), 1e-6);
    EXPECT_LT(rel(a.sTG_2, r.sTG), 1e-6);
    EXPECT_LT(rel(a.F_T.statistic, r.FT), 1e-6);
    EXPECT_LT(rel(a.F_G.statistic, r.FG), 1e-6);
    EXPECT_LT(rel(a.F_TG.statistic, r.FTG), 1e-6);
    EXPECT_NEAR(a.F_T.critical_5, 6.591, 5e-4);
    EXPECT_NEAR(a.F_G.critical_1, 18.000, 5e-4);
  }
}

TEST(ThermalAnova, SignificanceFollowsTheInjectedEffects) {
  // A purely additive gradient effect (0.2 °/h per 0.25 °C/min), no T, no interaction.
  const auto cells = paper_design(4000, 5, 0.0, 0.2, 0.0);
  const PaperAnova p = paper_anova(cells);
  const Type2Anova t2 = type2_anova(cells);
  std::printf("paper: F_T %.3f F_G %.3f F_TG %.1f | type II: T %.3f (p %.3f) G %.1f T:G %.3f (p %.3f)\n",
              p.F_T.statistic, p.F_G.statistic, p.F_TG.statistic, t2.terms[0].test.statistic,
              t2.terms[0].test.p_value, t2.terms[1].test.statistic, t2.terms[2].test.statistic,
              t2.terms[2].test.p_value);
  EXPECT_TRUE(p.F_G.significant_5());
  EXPECT_FALSE(p.F_T.significant_5());
  EXPECT_TRUE(thermal_factor_significant(p));
  // The paper's interaction term is not orthogonal in the unbalanced 10-of-12 design: an
  // additive G effect shifts the row means of the rows with a missing cell, so sTG² (and F_TG)
  // see an "interaction" that is not there. The type-II ANOVA keeps them apart.
  EXPECT_TRUE(p.F_TG.significant_1());
  EXPECT_TRUE(t2.terms[1].test.significant_1());
  EXPECT_FALSE(t2.terms[0].test.significant_1());
  EXPECT_FALSE(t2.terms[2].test.significant_1());
  // Pure noise: nothing is significant against the within-cell variance.
  const auto none = paper_design(4000, 6, 0.0, 0.0, 0.0);
  EXPECT_FALSE(paper_anova(none).F_TG.significant_5());
  for (const auto& term : type2_anova(none).terms) EXPECT_FALSE(term.test.significant_1()) << term.name;
}

TEST(ThermalAnova, RejectsDesignsWithoutInteractionDof) {
  std::vector<AnovaCell> cells{{10, 0, {{1, 2, 3}}}, {20, 0, {{1, 2, 3}}}};
  EXPECT_THROW(paper_anova(cells), std::invalid_argument);  // one gradient level
  cells.push_back({10, 0.25, {{1, 2, 4}}});
  EXPECT_THROW(paper_anova(cells), std::invalid_argument);  // 3 cells: νTG = 0
}

TEST(ThermalAnova, SegmentsOfDifferentLengthAreCutToTheShortest) {
  auto cells = paper_design(100, 9, 0.1, 0.1, 0.1);
  cells[0].segments[0].resize(150, 0.0);
  EXPECT_EQ(paper_anova(cells).N, 100);
}

// Sample-level regression with an explicit dummy design, for the type-II cross-check.
double sample_rss(const std::vector<AnovaCell>& cells, bool t, bool g, bool tg, int* rank) {
  const double Ts[4] = {10, 20, 30, 40}, Gs[3] = {-0.25, 0, 0.25};
  std::vector<std::vector<double>> rows;
  std::vector<double> y;
  for (const auto& c : cells) {
    int j = 0, k = 0;
    while (Ts[j] != c.temp_level_c) ++j;
    while (Gs[k] != c.grad_level_c_per_min) ++k;
    for (std::size_t i = 0; i < c.segments.front().size(); ++i) {
      double v = 0;
      for (const auto& s : c.segments) v += s[i] / static_cast<double>(c.segments.size());
      std::vector<double> row{1.0};
      if (t)
        for (int l = 1; l < 4; ++l) row.push_back(j == l);
      if (g)
        for (int l = 1; l < 3; ++l) row.push_back(k == l);
      if (tg)
        for (int l = 1; l < 4; ++l)
          for (int m = 1; m < 3; ++m) row.push_back(j == l && k == m);
      rows.push_back(row);
      y.push_back(v);
    }
  }
  Eigen::MatrixXd A(rows.size(), rows.front().size());
  Eigen::VectorXd b(rows.size());
  for (std::size_t r = 0; r < rows.size(); ++r) {
    for (std::size_t c = 0; c < rows[r].size(); ++c) A(r, c) = rows[r][c];
    b(r) = y[r];
  }
  Eigen::CompleteOrthogonalDecomposition<Eigen::MatrixXd> cod(A);
  *rank = static_cast<int>(cod.rank());
  return (b - A * cod.solve(b)).squaredNorm();
}

TEST(ThermalAnova, TypeTwoMatchesSampleLevelRegression) {
  const auto cells = paper_design(40, 11, 0.05, 0.08, 0.04);
  const Type2Anova a = type2_anova(cells);
  int rf, rtg, rt, rg;
  const double full = sample_rss(cells, true, true, true, &rf);
  const double main = sample_rss(cells, true, true, false, &rtg);
  const double t_only = sample_rss(cells, true, false, false, &rt);
  const double g_only = sample_rss(cells, false, true, false, &rg);
  EXPECT_EQ(rf, 10);
  EXPECT_EQ(rtg, 6);
  ASSERT_EQ(a.terms.size(), 3u);
  EXPECT_NEAR(a.terms[0].ss, g_only - main, 1e-9 * g_only);
  EXPECT_NEAR(a.terms[1].ss, t_only - main, 1e-9 * t_only);
  EXPECT_NEAR(a.terms[2].ss, main - full, 1e-9 * main);
  EXPECT_EQ(a.terms[0].df, 3);
  EXPECT_EQ(a.terms[1].df, 2);
  EXPECT_EQ(a.terms[2].df, 4);
  EXPECT_EQ(a.df_residual, 10 * 40 - 10);
  EXPECT_NEAR(a.ss_residual, full, 1e-9 * full);
  EXPECT_NEAR(a.terms[2].test.statistic, (main - full) / 4 / (full / 390), 1e-6);
}

TEST(ThermalAnova, TypeTwoEqualsClassicalSumsOfSquaresWhenBalanced) {
  std::mt19937_64 rng(4);
  std::normal_distribution<double> n01(0.0, 1.0);
  std::vector<AnovaCell> cells;
  const std::size_t N = 50;
  for (double T : {10.0, 20.0, 30.0})
    for (double G : {-0.25, 0.0, 0.25}) {
      std::vector<double> s(N);
      for (auto& v : s) v = 0.01 * T + 0.3 * G + 0.02 * T * G + n01(rng);
      cells.push_back({T, G, {s}});
    }
  const Type2Anova a = type2_anova(cells);
  const PaperAnova p = paper_anova(cells);  // balanced: the paper's SS are the classical ones
  EXPECT_NEAR(a.terms[0].ss, p.sT_2 * p.nuT, 1e-8);
  EXPECT_NEAR(a.terms[1].ss, p.sG_2 * p.nuG, 1e-8);
  EXPECT_NEAR(a.terms[2].ss, p.sTG_2 * p.nuTG, 1e-8);
}

}  // namespace
}  // namespace fogrig::pipelines
