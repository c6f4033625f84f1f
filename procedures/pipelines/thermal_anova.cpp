#include "procedures/pipelines/thermal_anova.hpp"

#include <Eigen/QR>
#include <algorithm>
#include <boost/math/distributions/fisher_f.hpp>
#include <cmath>
#include <limits>
#include <map>
#include <stdexcept>

namespace fogrig::pipelines {

namespace {

constexpr double kAnovaNaN = std::numeric_limits<double>::quiet_NaN();

// Levels are compared after rounding to 1e-9 so 0.25 from JSON and from CSV match.
long long level_key(double v) { return std::llround(v * 1e9); }

double segment_value(const AnovaSegment& s, std::size_t i) { return (s.x[i] - s.offset) * s.scale; }

}  // namespace

AnovaSummary summarize_anova(const std::vector<AnovaCellView>& in) {
  std::map<std::pair<long long, long long>, std::vector<const AnovaSegment*>> by_level;
  std::map<long long, double> tl, gl;
  std::size_t N = std::numeric_limits<std::size_t>::max();
  for (const auto& c : in) {
    if (c.segments.empty()) continue;
    const auto kt = level_key(c.temp_level_c), kg = level_key(c.grad_level_c_per_min);
    tl[kt] = c.temp_level_c;
    gl[kg] = c.grad_level_c_per_min;
    for (const auto& s : c.segments) {
      by_level[{kt, kg}].push_back(&s);
      N = std::min(N, s.x.size());
    }
  }
  if (by_level.empty()) throw std::invalid_argument("thermal ANOVA: no cells with segments");
  if (N < 2) throw std::invalid_argument("thermal ANOVA: every segment needs at least 2 samples");
  AnovaSummary p;
  p.N = static_cast<long long>(N);
  std::map<long long, int> ti, gi;
  for (auto& [k, v] : tl) {
    ti[k] = static_cast<int>(p.t_levels.size());
    p.t_levels.push_back(v);
  }
  for (auto& [k, v] : gl) {
    gi[k] = static_cast<int>(p.g_levels.size());
    p.g_levels.push_back(v);
  }
  if (p.t_levels.size() < 2)
    throw std::invalid_argument("thermal ANOVA: needs at least 2 temperature levels");
  if (p.g_levels.size() < 2) throw std::invalid_argument("thermal ANOVA: needs at least 2 gradient levels");
  for (const auto& [key, level_segs] : by_level) {
    const std::vector<const AnovaSegment*>& segs = level_segs;  // a lambda below reads them
    AnovaSummary::Cell c;
    c.j = ti[key.first];
    c.g = gi[key.second];
    c.segments = static_cast<int>(segs.size());
    const double m_v = static_cast<double>(segs.size());
    // The cell sample (the sample-wise mean of the segments), made again for the second pass.
    auto cell_sample = [&](std::size_t i) {
      double s = 0;
      for (const auto* seg : segs) s += segment_value(*seg, i);
      return s / m_v;
    };
    for (std::size_t i = 0; i < N; ++i) c.sum += cell_sample(i);
    const long double m = c.sum / static_cast<long double>(N);
    for (std::size_t i = 0; i < N; ++i) {
      const long double d = cell_sample(i) - m;
      c.ssw += d * d;
    }
    p.cells.push_back(c);
  }
  return p;
}

AnovaSummary summarize_anova(const std::vector<AnovaCell>& in) {
  std::vector<AnovaCellView> views;
  views.reserve(in.size());
  for (const auto& c : in) {
    AnovaCellView v{c.temp_level_c, c.grad_level_c_per_min, {}};
    for (const auto& s : c.segments) v.segments.push_back({s, 0.0, 1.0});
    views.push_back(std::move(v));
  }
  return summarize_anova(views);
}

namespace {

FTest make_test(const std::string& name, double stat, double d1, double d2) {
  FTest t;
  t.name = name;
  t.statistic = stat;
  t.dof1 = d1;
  t.dof2 = d2;
  t.critical_5 = f_critical(0.05, d1, d2);
  t.critical_1 = f_critical(0.01, d1, d2);
  t.p_value = std::isfinite(stat) ? f_p_value(stat, d1, d2) : kAnovaNaN;
  return t;
}

}  // namespace

double f_critical(double alpha, double d1, double d2) {
  if (!(d1 > 0 && d2 > 0)) throw std::invalid_argument("F quantile: degrees of freedom must be > 0");
  boost::math::fisher_f_distribution<double> f(d1, d2);
  return boost::math::quantile(boost::math::complement(f, alpha));
}

double f_p_value(double x, double d1, double d2) {
  if (!(d1 > 0 && d2 > 0)) throw std::invalid_argument("F p-value: degrees of freedom must be > 0");
  if (x <= 0) return 1.0;
  boost::math::fisher_f_distribution<double> f(d1, d2);
  return boost::math::cdf(boost::math::complement(f, x));
}

HypothesisTest FTest::to_test(const std::string& suffix) const {
  return {name + suffix, statistic, {dof1, dof2}, critical_5, critical_1, significant_5(), significant_1()};
}

PaperAnova paper_anova(const std::vector<AnovaCell>& in) { return paper_anova(summarize_anova(in)); }

PaperAnova paper_anova(const AnovaSummary& p) {
  PaperAnova a;
  a.temp_levels = p.t_levels;
  a.grad_levels = p.g_levels;
  a.u1 = static_cast<int>(p.t_levels.size());
  a.u2 = static_cast<int>(p.g_levels.size());
  a.n = static_cast<int>(p.cells.size());
  a.N = p.N;
  a.M = a.n * a.N;
  const auto N = static_cast<long double>(p.N);
  a.cell_means.assign(a.u1, std::vector<double>(a.u2, kAnovaNaN));
  a.cell_segments.assign(a.u1, std::vector<int>(a.u2, 0));
  std::vector<long double> row_sum(a.u1, 0), col_sum(a.u2, 0);
  std::vector<int> row_cells(a.u1, 0), col_cells(a.u2, 0);
  long double total = 0;
  for (const auto& c : p.cells) {
    a.cell_means[c.j][c.g] = static_cast<double>(c.sum / N);
    a.cell_segments[c.j][c.g] = c.segments;
    row_sum[c.j] += c.sum;
    col_sum[c.g] += c.sum;
    ++row_cells[c.j];
    ++col_cells[c.g];
    total += c.sum;
  }
  const long double grand = total / static_cast<long double>(a.M);
  a.grand_mean = static_cast<double>(grand);
  for (int j = 0; j < a.u1; ++j) a.row_means.push_back(static_cast<double>(row_sum[j] / (row_cells[j] * N)));
  for (int g = 0; g < a.u2; ++g) a.col_means.push_back(static_cast<double>(col_sum[g] / (col_cells[g] * N)));

  long double ss0 = 0, se_sum = 0, ssT = 0, ssG = 0, ssTG = 0;
  for (const auto& c : p.cells) {
    // Σᵢ (yᵢ − ȳ)² over the cell's samples: its own scatter plus N times its mean's offset.
    const long double off = c.sum / N - grand;
    ss0 += c.ssw + N * off * off;
    se_sum += c.ssw / (N - 1);
    const long double r = static_cast<long double>(c.sum / N) - row_sum[c.j] / (row_cells[c.j] * N) -
                          col_sum[c.g] / (col_cells[c.g] * N) + grand;
    ssTG += r * r;
  }
  for (int j = 0; j < a.u1; ++j) ssT += std::pow(row_sum[j] / (row_cells[j] * N) - grand, 2);
  for (int g = 0; g < a.u2; ++g) ssG += std::pow(col_sum[g] / (col_cells[g] * N) - grand, 2);

  a.nu0 = static_cast<double>(a.M - 1);
  a.nue = static_cast<double>(a.n) * static_cast<double>(a.N - 1);
  a.nuT = a.u1 - 1;
  a.nuG = a.u2 - 1;
  a.nuTG = a.nu0 - a.nue - a.nuT - a.nuG;
  if (a.nuTG < 1)
    throw std::invalid_argument("thermal ANOVA: no degrees of freedom left for the interaction (cells " +
                                std::to_string(a.n) + " for " + std::to_string(a.u1) + "×" +
                                std::to_string(a.u2) + " levels); add cells");
  a.s0_2 = static_cast<double>(ss0 / a.nu0);
  a.se_2 = static_cast<double>(se_sum / a.n);
  a.sT_2 = static_cast<double>(a.u2 * N / a.nuT * ssT);
  a.sG_2 = static_cast<double>(a.u1 * N / a.nuG * ssG);
  a.sTG_2 = static_cast<double>(N / a.nuTG * ssTG);
  a.F_T = make_test("F_T", a.sT_2 / a.sTG_2, a.nuT, a.nuTG);
  a.F_G = make_test("F_G", a.sG_2 / a.sTG_2, a.nuG, a.nuTG);
  a.F_TG = make_test("F_TG", a.sTG_2 / a.se_2, a.nuTG, a.nue);
  return a;
}

namespace {

struct ModelFit {
  long double rss = 0;
  int rank = 0;
};

// Cell-level least squares: every predictor is constant within a cell, so the sample-level
// RSS is the within-cell SS plus N·Σ_c (ȳ_c − ŷ_c)².
ModelFit fit_cells(const AnovaSummary& p, bool t, bool g, bool tg, long double ssw) {
  const int u1 = static_cast<int>(p.t_levels.size()), u2 = static_cast<int>(p.g_levels.size());
  const int cols = 1 + (t ? u1 - 1 : 0) + (g ? u2 - 1 : 0) + (tg ? (u1 - 1) * (u2 - 1) : 0);
  const auto n = static_cast<Eigen::Index>(p.cells.size());
  Eigen::MatrixXd A = Eigen::MatrixXd::Zero(n, cols);
  Eigen::VectorXd y(n);
  for (Eigen::Index r = 0; r < n; ++r) {
    const auto& c = p.cells[static_cast<std::size_t>(r)];
    int k = 0;
    A(r, k++) = 1.0;
    if (t)
      for (int l = 1; l < u1; ++l) A(r, k++) = c.j == l;
    if (g)
      for (int l = 1; l < u2; ++l) A(r, k++) = c.g == l;
    if (tg)
      for (int l = 1; l < u1; ++l)
        for (int m = 1; m < u2; ++m) A(r, k++) = (c.j == l && c.g == m);
    y(r) = static_cast<double>(c.sum / static_cast<long double>(p.N));
  }
  Eigen::ColPivHouseholderQR<Eigen::MatrixXd> qr(A);
  qr.setThreshold(1e-10);
  const Eigen::VectorXd x = qr.solve(y);
  ModelFit f;
  f.rank = static_cast<int>(qr.rank());
  f.rss = ssw + static_cast<long double>(p.N) * (y - A * x).squaredNorm();
  return f;
}

}  // namespace

Type2Anova type2_anova(const std::vector<AnovaCell>& in) { return type2_anova(summarize_anova(in)); }

Type2Anova type2_anova(const AnovaSummary& p) {
  long double ssw = 0;
  for (const auto& c : p.cells) ssw += c.ssw;
  const ModelFit full = fit_cells(p, true, true, true, ssw);
  const ModelFit tg_main = fit_cells(p, true, true, false, ssw);
  const ModelFit t_only = fit_cells(p, true, false, false, ssw);
  const ModelFit g_only = fit_cells(p, false, true, false, ssw);
  Type2Anova a;
  const double M = static_cast<double>(p.N) * static_cast<double>(p.cells.size());
  a.df_residual = M - full.rank;
  a.ss_residual = static_cast<double>(full.rss);
  if (a.df_residual < 1) throw std::invalid_argument("type-II ANOVA: no residual degrees of freedom");
  const double mse = a.ss_residual / a.df_residual;
  auto term = [&](const std::string& name, const ModelFit& reduced, const ModelFit& bigger) {
    Type2Anova::Term t;
    t.name = name;
    t.ss = static_cast<double>(reduced.rss - bigger.rss);
    t.df = bigger.rank - reduced.rank;
    t.test = make_test(name, t.df > 0 ? t.ss / t.df / mse : kAnovaNaN, std::max(t.df, 1.0), a.df_residual);
    return t;
  };
  a.terms.push_back(term("T", g_only, tg_main));
  a.terms.push_back(term("G", t_only, tg_main));
  a.terms.push_back(term("T:G", tg_main, full));
  return a;
}

bool thermal_factor_significant(const PaperAnova& a) {
  return a.F_T.significant_5() || a.F_G.significant_5() || a.F_TG.significant_5();
}

namespace {
nlohmann::json test_json(const FTest& t) {
  return {{"name", t.name},
          {"statistic", t.statistic},
          {"dof", {t.dof1, t.dof2}},
          {"critical_5", t.critical_5},
          {"critical_1", t.critical_1},
          {"p_value", t.p_value}};
}
nlohmann::json nan_null(const std::vector<std::vector<double>>& m) {
  nlohmann::json j = nlohmann::json::array();
  for (const auto& row : m) {
    nlohmann::json r = nlohmann::json::array();
    for (double v : row) r.push_back(std::isfinite(v) ? nlohmann::json(v) : nlohmann::json(nullptr));
    j.push_back(r);
  }
  return j;
}
}  // namespace

nlohmann::json to_json(const PaperAnova& a) {
  return {{"temp_levels_c", a.temp_levels},
          {"grad_levels_c_per_min", a.grad_levels},
          {"u1", a.u1},
          {"u2", a.u2},
          {"cells", a.n},
          {"N", a.N},
          {"M", a.M},
          {"row_means", a.row_means},
          {"col_means", a.col_means},
          {"cell_means", nan_null(a.cell_means)},
          {"cell_segments", a.cell_segments},
          {"grand_mean", a.grand_mean},
          {"s0_2", a.s0_2},
          {"se_2", a.se_2},
          {"sT_2", a.sT_2},
          {"sG_2", a.sG_2},
          {"sTG_2", a.sTG_2},
          {"dof", {{"nu0", a.nu0}, {"nue", a.nue}, {"nuT", a.nuT}, {"nuG", a.nuG}, {"nuTG", a.nuTG}}},
          {"tests", {test_json(a.F_T), test_json(a.F_G), test_json(a.F_TG)}}};
}

nlohmann::json to_json(const Type2Anova& a) {
  nlohmann::json terms = nlohmann::json::array();
  for (const auto& t : a.terms)
    terms.push_back({{"term", t.name},
                     {"ss", t.ss},
                     {"df", t.df},
                     {"F", t.test.statistic},
                     {"p_value", t.test.p_value},
                     {"critical_5", t.test.critical_5},
                     {"critical_1", t.test.critical_1}});
  return {{"terms", terms}, {"ss_residual", a.ss_residual}, {"df_residual", a.df_residual}};
}

}  // namespace fogrig::pipelines
