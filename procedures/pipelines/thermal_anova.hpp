// Two-factor analysis of variance of the thermal test (docs/methods/ground.md §5).
//
// Factors: temperature level T (rows j) and gradient level G (columns g); a cell (j, g) holds
// m_v ≥ 1 segments of N samples Y = ω̃ − ω* each (any unit; the thermal pipeline uses °/h).
// The cell sample is the sample-wise mean of its segments. All cells must have the same N; when
// segments differ in length every segment is cut to the shortest (reported as N).
//
// paper_anova(): the paper's statistics EXACTLY as docs/methods/ground.md §5 writes them (row, column,
// cell and grand means over the cells present; s0², sε², sT², sG², sTG²; F_T = sT²/sTG²,
// F_G = sG²/sTG², F_TG = sTG²/sε²), critical values from the F quantile (Boost.Math).
// type2_anova(): the unbalanced two-way ANOVA with type-II sums of squares of the linear
// model Y ~ T + G + T:G (dummy coding, SS by model comparison), as R's car::Anova(type = 2)
// or statsmodels' anova_lm(typ=2) compute it on the same cell samples.
// Both read the cells through summarize_anova(): per cell its sum and within-cell sum of squares,
// so the samples are read once (twice per cell) and never copied; a cell's segments may be views
// of longer series with an offset and a scale (the thermal pipeline's ω̃ − ω* in °/h).
// Pure; long-double accumulation; thread-safe. Errors: std::invalid_argument naming the problem.
#pragma once

#include <span>
#include <string>
#include <vector>

#include "procedures/pipelines/result.hpp"

namespace fogrig::pipelines {

struct AnovaCell {
  double temp_level_c = 0.0;
  double grad_level_c_per_min = 0.0;
  std::vector<std::vector<double>> segments;  // [segment][sample]
};

// A segment of a cell as a view: Y_i = (x_i − offset) · scale.
struct AnovaSegment {
  std::span<const double> x;
  double offset = 0.0;
  double scale = 1.0;
};

struct AnovaCellView {
  double temp_level_c = 0.0;
  double grad_level_c_per_min = 0.0;
  std::vector<AnovaSegment> segments;
};

// What both ANOVAs need of the cells: the levels, and per cell its place, segment count, the sum of
// its cell sample and the sum of squares about its mean.
struct AnovaSummary {
  std::vector<double> t_levels, g_levels;  // sorted distinct levels
  struct Cell {
    int j = 0, g = 0, segments = 0;
    long double sum = 0, ssw = 0;
  };
  std::vector<Cell> cells;  // in (T, G) level order
  long long N = 0;          // samples per cell (the shortest segment)
};

AnovaSummary summarize_anova(const std::vector<AnovaCellView>& cells);
AnovaSummary summarize_anova(const std::vector<AnovaCell>& cells);

struct FTest {
  std::string name;
  double statistic = 0.0;
  double dof1 = 0.0, dof2 = 0.0;
  double critical_5 = 0.0, critical_1 = 0.0;
  double p_value = 1.0;
  bool significant_5() const { return statistic > critical_5; }
  bool significant_1() const { return statistic > critical_1; }
  HypothesisTest to_test(const std::string& suffix = "") const;
};

// Upper-tail F quantile: the x with P(F(d1, d2) > x) = alpha.
double f_critical(double alpha, double dof1, double dof2);
// P(F(d1, d2) > x).
double f_p_value(double x, double dof1, double dof2);

struct PaperAnova {
  std::vector<double> temp_levels, grad_levels;  // sorted distinct levels (rows, columns)
  int u1 = 0, u2 = 0;                            // numbers of levels
  int n = 0;                                     // cells present
  long long N = 0;                               // samples per cell
  long long M = 0;                               // n·N
  std::vector<double> row_means, col_means;      // Ȳ_j, Ȳ'_g
  std::vector<std::vector<double>> cell_means;   // [j][g]; NaN where the cell is absent
  std::vector<std::vector<int>> cell_segments;   // m_v per cell (0 = absent)
  double grand_mean = 0.0;
  double s0_2 = 0.0, se_2 = 0.0, sT_2 = 0.0, sG_2 = 0.0, sTG_2 = 0.0;
  double nu0 = 0, nue = 0, nuT = 0, nuG = 0, nuTG = 0;
  FTest F_T, F_G, F_TG;
};

PaperAnova paper_anova(const AnovaSummary& cells);
PaperAnova paper_anova(const std::vector<AnovaCell>& cells);

struct Type2Anova {
  struct Term {
    std::string name;  // T, G, T:G
    double ss = 0.0, df = 0.0;
    FTest test;
  };
  std::vector<Term> terms;
  double ss_residual = 0.0, df_residual = 0.0;
};

Type2Anova type2_anova(const AnovaSummary& cells);
Type2Anova type2_anova(const std::vector<AnovaCell>& cells);

// The paper's decision rule: build a drift model when T, G or T×G is significant at 5 %.
bool thermal_factor_significant(const PaperAnova& a);

nlohmann::json to_json(const PaperAnova& a);
nlohmann::json to_json(const Type2Anova& a);

}  // namespace fogrig::pipelines
