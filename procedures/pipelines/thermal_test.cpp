#include "procedures/pipelines/thermal.hpp"

#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <cstdlib>
#include <map>
#include <random>
#include <sstream>
#include <tuple>

#include "core/units.hpp"
#include "procedures/pipelines/testing/coverage.hpp"
#include "procedures/pipelines/testing/synthetic.hpp"
#include "procedures/pipelines/thermal_model.hpp"

namespace fogrig::pipelines {
namespace {

constexpr double kRateHz = 10.0;  // tests use 10 Hz: the ANOVA and the 10 s means only need the noise level

SyntheticConfig thermal_config(const std::string& preset, double bi_dph, std::uint64_t seed,
                               double rate_hz = kRateHz) {
  SyntheticConfig c;
  c.rate_hz = rate_hz;
  c.seed = seed;
  for (int j = 0; j < 4; ++j) {
    auto& g = c.gyros[static_cast<std::size_t>(j)];
    g.bias_dph = 0.5;
    g.arw_deg_rth = 0.005;
    g.bias_instability_dph = bi_dph;
    g.thermal = core::ThermalModel::preset_model(preset, j);
  }
  return c;
}

// The paper's 10 cells: holds at T (G = 0, 4 segments) and ramps through T (2 segments).
RunData anova_run(SyntheticRig& rig, double segment_s) {
  RunData d;
  d.site = rig.config().site;
  d.rate_hz = rig.config().rate_hz;
  for (double T : {10.0, 20.0, 30.0, 40.0})
    for (double G : {-0.25, 0.0, 0.25}) {
      if ((T == 10.0 && G == -0.25) || (T == 40.0 && G == 0.25)) continue;
      const int m = G == 0.0 ? 4 : 2;
      for (int k = 0; k < m; ++k) {
        auto temp = [=](double t) { return T + G * (t - segment_s / 2.0) / 60.0; };
        d.segments.push_back(rig.thermal_segment("T" + std::to_string(int(T)) + "G" + std::to_string(G),
                                                 segment_s, temp, T, G));
      }
    }
  return d;
}

// One temperature cycle: 10…40 °C with gradients up to ~0.3 °C/min, two incommensurate harmonics
// so that T and G are not tied to each other.
double cycle_temp(double t) {
  const double w = 2.0 * units::kPi / 24000.0;
  return 25.0 + 11.0 * std::sin(w * t) + 4.0 * std::sin(2.7 * w * t + 0.6);
}

TEST(Thermal, TableFormMatchesTheCellAnova) {
  // A table in the CSV contract: temp_level_c,grad_level_c_per_min,segment,sample,error_dph,
  // one row per sample, the segments' rows interleaved (the reader groups them by segment id).
  std::vector<double> tl, gl, sg, sm, er;
  std::vector<AnovaCell> cells;
  int seg = 0;
  std::uint64_t state = 12345;
  auto rnd = [&] {
    state = state * 6364136223846793005ULL + 1442695040888963407ULL;
    return double(state >> 11) / 9007199254740992.0 - 0.5;
  };
  for (double T : {10.0, 20.0, 30.0})
    for (double G : {-0.25, 0.0, 0.25}) {
      AnovaCell c{T, G, {}};
      for (int k = 0; k < 2; ++k, ++seg) {
        std::vector<double> y;
        y.reserve(200);
        for (int i = 0; i < 200; ++i) y.push_back(0.01 * T + 0.2 * G + 0.1 * rnd());
        c.segments.push_back(y);
      }
      cells.push_back(c);
    }
  for (int i = 0; i < 200; ++i)
    for (std::size_t c = 0; c < cells.size(); ++c)
      for (std::size_t k = 0; k < 2; ++k) {
        tl.push_back(cells[c].temp_level_c);
        gl.push_back(cells[c].grad_level_c_per_min);
        sg.push_back(static_cast<double>(2 * c + k));
        sm.push_back(i);
        er.push_back(cells[c].segments[k][static_cast<std::size_t>(i)]);
      }
  const std::vector<double> extra(tl.size(), 7.0);
  const NamedColumn table[] = {{"error_dph", er}, {"segment", sg},      {"note", extra},
                               {"sample", sm},    {"temp_level_c", tl}, {"grad_level_c_per_min", gl}};
  const auto parsed = thermal_cells_from_columns(table);
  ASSERT_EQ(parsed.size(), 9u);
  for (std::size_t c = 0; c < cells.size(); ++c) {
    EXPECT_EQ(parsed[c].temp_level_c, cells[c].temp_level_c);
    EXPECT_EQ(parsed[c].grad_level_c_per_min, cells[c].grad_level_c_per_min);
    EXPECT_EQ(parsed[c].segments, cells[c].segments);
  }
  const Result from_table = analyze_thermal_cells(parsed);
  const PaperAnova direct = paper_anova(cells);
  ASSERT_EQ(from_table.tests.size(), 3u);
  EXPECT_EQ(from_table.tests[0].name, "F_T");
  EXPECT_EQ(from_table.tests[2].name, "F_TG");
  EXPECT_NEAR(from_table.tests[0].statistic / direct.F_T.statistic, 1.0, 1e-9);
  EXPECT_NEAR(from_table.tests[1].statistic / direct.F_G.statistic, 1.0, 1e-9);
  EXPECT_NEAR(from_table.tests[2].statistic / direct.F_TG.statistic, 1.0, 1e-9);

  const std::vector<double> one = {10}, zero = {0}, id = {1}, err = {0.1};
  const NamedColumn missing[] = {
      {"temp_level_c", one}, {"segment", id}, {"sample", zero}, {"error_dph", err}};
  EXPECT_THROW(thermal_cells_from_columns(missing), std::invalid_argument);
  const std::vector<double> two = {10, 20}, still = {0, 0}, same = {1, 1}, steps = {0, 1}, errs = {0.1, 0.1};
  const NamedColumn moving[] = {{"temp_level_c", two},
                                {"grad_level_c_per_min", still},
                                {"segment", same},
                                {"sample", steps},
                                {"error_dph", errs}};
  EXPECT_THROW(thermal_cells_from_columns(moving), std::invalid_argument);
  const NamedColumn ragged[] = {{"temp_level_c", two},
                                {"grad_level_c_per_min", still},
                                {"segment", same},
                                {"sample", steps},
                                {"error_dph", err}};
  EXPECT_THROW(thermal_cells_from_columns(ragged), std::invalid_argument);
}

TEST(Thermal, RunAnovaFindsTheBatch1GradientEffect) {
  SyntheticRig rig(thermal_config("batch1", 0.0, 3));
  const Result r = analyze_thermal(anova_run(rig, 300.0), ThermalOptions{{3}, 10.0, 25.0, 3});
  ASSERT_EQ(r.tests.size(), 3u);
  EXPECT_EQ(r.tests[1].name, "F_G_g3");
  EXPECT_NEAR(r.tests[0].critical_5, 6.591, 1e-3);
  EXPECT_TRUE(r.tests[1].significant_5) << r.tests[1].statistic;
  EXPECT_TRUE(r.diagnostics["thermal_model_indicated_g3"].get<bool>());
  EXPECT_TRUE(r.diagnostics.contains("type2_anova_g3"));
}

TEST(Thermal, NoThermalEffectSkipsTheModel) {
  SyntheticRig rig(thermal_config("none", 0.0, 7));  // white noise only
  const Result r = analyze_thermal(anova_run(rig, 120.0), ThermalOptions{{3}, 10.0, 25.0, 3});
  for (const auto& t : r.tests)
    EXPECT_FALSE(t.significant_5) << t.name << " " << t.statistic << " " << r.verdict;
  EXPECT_NE(r.verdict.find("not effective"), std::string::npos) << r.verdict;
  EXPECT_TRUE(r.parameters.empty());
}

// Two temperature cycles of cycle_s each (cycle 1 to fit the drift model, cycle 2 to validate it),
// appended to the ANOVA cells.
void add_cycles(SyntheticRig& rig, RunData& d, double cycle_s) {
  for (int cyc : {1, 2}) {
    SegmentData s = rig.thermal_segment("cycle" + std::to_string(cyc), cycle_s, cycle_temp, 25.0, 0.0);
    s.conditions.temp_level_c.reset();
    s.conditions.grad_level_c_per_min.reset();
    s.conditions.cycle = cyc;
    d.segments.push_back(std::move(s));
  }
}

TEST(Thermal, GyrosSideBySideGiveTheSameResultAsOneAfterAnother) {
  SyntheticRig rig(thermal_config("batch1", 0.0, 3));
  RunData d = anova_run(rig, 120.0);
  add_cycles(rig, d, 6000.0);
  const Result serial = analyze_thermal(d);
  core::ThreadExecutor two(2);
  ThermalOptions opt;
  opt.executor = &two;
  const Result parallel = analyze_thermal(d, opt);
  ASSERT_EQ(serial.parameters.size(), 4u * 10u) << serial.verdict;  // the cubic model of every gyro
  EXPECT_EQ(parallel.to_json().dump(), serial.to_json().dump());
}

void drift_case(double bi_dph, double max_model_rms) {
  SyntheticConfig c = thermal_config("batch1", bi_dph, 5, 2.0);  // 2 Hz: 20 samples per 10 s mean
  SyntheticRig rig(c);
  RunData d = anova_run(rig, 120.0);
  add_cycles(rig, d, 24000.0);
  const Result r = analyze_thermal(d, ThermalOptions{{3}, 10.0, 25.0, 3});
  ASSERT_TRUE(r.diagnostics.contains("drift_model_g3")) << r.verdict;
  const core::ThermalModel& truth = c.gyros[2].thermal;
  // The fitted polynomial must follow the true drift over the validation cycle.
  double sq = 0;
  int n = 0;
  const DriftModel m = [&] {
    DriftModel dm;
    dm.reference_temp_c = 25.0;
    for (const auto& co : r.diagnostics["drift_model_g3"]["coefficients"]) {
      dm.terms.emplace_back(co["p"].get<int>(), co["q"].get<int>());
      dm.coeffs.push_back(co["estimate"].get<double>());
    }
    return dm;
  }();
  for (double t = 100; t < 24000; t += 50) {
    const double T = cycle_temp(t), G = (cycle_temp(t + 0.5) - cycle_temp(t - 0.5)) * 60.0;
    sq += std::pow(m.drift_dph(T, G) - (0.5 + truth.drift_dph(T, G)), 2);
    ++n;
  }
  const double model_error_rms = std::sqrt(sq / n);
  const auto& v = r.diagnostics["drift_validation_g3"];
  std::printf(
      "B %.3f: drift model: model-vs-truth RMS %.4f deg/h; cycle 2 bias variation %.4f -> %.4f deg/h\n",
      bi_dph, model_error_rms, v["before_std_dph"].get<double>(), v["after_std_dph"].get<double>());
  EXPECT_LT(model_error_rms, max_model_rms);
  EXPECT_LT(v["after_std_dph"].get<double>(), v["before_std_dph"].get<double>());
  // The leading coefficients against the injected ones, within 4 standard errors.
  for (const auto& term : truth.terms) {
    if (term.p + term.q > 2) continue;
    const Parameter* p = r.find(DriftModel::coeff_name(term.p, term.q) + "_g3");
    ASSERT_NE(p, nullptr);
    std::printf("  %s %+.5f vs %+.5f, SE %.5f (%+.1f SE)\n", p->name.c_str(), p->estimate, term.coeff_dph,
                *p->std_error, (p->estimate - term.coeff_dph) / *p->std_error);
    EXPECT_LT(std::abs(p->estimate - term.coeff_dph), 4.0 * *p->std_error + 1e-4)
        << p->name << " " << p->estimate << " vs " << term.coeff_dph << " ± " << *p->std_error;
  }
}

TEST(Thermal, DriftModelRecoversBatch1AndValidatesOnTheSecondCycle) {
  // White noise only: the fit is limited by ARW (10 s means: 0.095 °/h per point).
  drift_case(0.0, 0.01);
  // With bias instability 0.02 °/h the slow bias wander (flicker, τ up to 8 h) is what the
  // polynomial cannot tell from temperature: the model error sits at that level.
  drift_case(0.02, 0.05);
}

TEST(ThermalModel, WindowMeansAndExactFit) {
  std::vector<double> temp, err;
  for (int i = 0; i < 36000; ++i) {
    const double t = i / 10.0;
    temp.push_back(cycle_temp(t * 6.0));
    err.push_back(0.0);
  }
  auto pts = window_means(temp, err, 10.0, 10.0);
  ASSERT_EQ(pts.size(), 360u);
  // A known cubic on the points is reproduced exactly.
  for (auto& p : pts)
    p.error_dph = 0.3 + 0.01 * (p.temp_c - 25) + 0.5 * p.grad_c_per_min -
                  0.002 * std::pow(p.temp_c - 25, 2) * p.grad_c_per_min;
  const DriftModel m = fit_drift_model(pts, 25.0, 3);
  EXPECT_NEAR(m.coeffs[0], 0.3, 1e-9);
  EXPECT_NEAR(m.residual_rms_dph, 0.0, 1e-9);
  EXPECT_NEAR(m.drift_dph(30.0, 0.1), 0.3 + 0.05 + 0.05 - 0.002 * 25 * 0.1, 1e-8);
  EXPECT_THROW(fit_drift_model(std::vector<ThermalPoint>(5), 25.0, 3), std::invalid_argument);
}

TEST(ThermalModel, ThreeGradientLevelsDropTheCubeOfGAndCorrelatedResidualsWidenTheErrors) {
  // The cyclogram's design: G only at −0.25, 0, +0.25 °C/min, T spread over 7.5…42.5 °C.
  std::vector<ThermalPoint> pts;
  std::mt19937 rng(7);
  std::normal_distribution<double> white(0.0, 0.01);
  double ar = 0.0;
  for (double G : {-0.25, 0.0, 0.25})
    for (int i = 0; i < 400; ++i) {
      const double T = 7.5 + 35.0 * i / 399.0, t = T - 25;
      ar = 0.9 * ar + white(rng);  // slowly correlated noise, like a wandering bias
      pts.push_back({T, G, 0.7 + 0.004 * t + 0.4 * G + 1e-4 * t * t + 0.008 * t * G + 0.2 * G * G + ar});
    }
  // A full cubic cannot be fitted: G³ = 0.0625·G on these points.
  EXPECT_THROW(fit_drift_model(pts, 25.0, 3), std::invalid_argument);
  const DriftModel m = fit_drift_model(pts, 25.0, 3, 2);
  EXPECT_EQ(m.dropped_terms, std::vector<std::string>{"c_03"});
  ASSERT_EQ(m.terms.size(), 9u);
  auto coeff = [&](int p, int q) {
    for (std::size_t k = 0; k < m.terms.size(); ++k)
      if (m.terms[k] == std::pair{p, q}) return std::pair{m.coeffs[k], m.std_errors[k]};
    return std::pair{std::nan(""), std::nan("")};
  };
  for (auto [p, q, truth] : {std::tuple{0, 1, 0.4}, {1, 0, 0.004}, {0, 2, 0.2}, {1, 1, 0.008}}) {
    const auto [est, se] = coeff(p, q);
    EXPECT_LT(std::abs(est - truth), 4 * se) << DriftModel::coeff_name(p, q) << " " << est << " ± " << se;
  }
  // AR(1) with φ = 0.9 in point order: the least-squares residuals show a lag-1 autocorrelation
  // below it (the polynomial absorbs slow noise), REML finds φ itself, and the constant's error is
  // about sqrt(1.9/0.1) ≈ 4.4 times the plain least-squares one.
  EXPECT_GT(m.residual_lag1_autocorrelation, 0.8);
  EXPECT_NEAR(m.noise_ar1_phi, 0.9, 0.03);
  EXPECT_LT(m.noise_white_fraction, 0.1);
  EXPECT_NEAR(m.noise_std_dph, 0.01 / std::sqrt(1 - 0.81), 0.005);
  EXPECT_GT(m.std_error_inflation, 3.0);
  EXPECT_LT(m.std_error_inflation, 6.0);
  EXPECT_EQ(m.to_json()["std_error_method"], "gls-ar1-white-reml");
  for (double nu : m.std_error_dof) EXPECT_GT(nu, 5.0);
  EXPECT_EQ(m.to_json()["dropped_terms"], nlohmann::json::array({"c_03"}));
}

TEST(ThermalModel, PointTimesOrderTheNoiseModelAndGapsLoosenIt) {
  std::vector<double> temp(600), err(600, 0.0);
  for (std::size_t i = 0; i < temp.size(); ++i) temp[i] = 20.0 + 0.01 * static_cast<double>(i);
  const auto w = window_means(temp, err, 2.0, 10.0, 100.0);
  ASSERT_EQ(w.size(), 30u);
  EXPECT_DOUBLE_EQ(w[0].time_s, 105.0);
  EXPECT_DOUBLE_EQ(w[29].time_s, 395.0);
  EXPECT_TRUE(std::isnan(window_means(temp, err, 2.0, 10.0)[0].time_s));

  // Two segments of 10 s means with AR(1) noise, the second an hour after the first.
  std::mt19937 rng(11);
  std::normal_distribution<double> white(0.0, 0.01);
  std::vector<ThermalPoint> pts;
  double ar = 0.0;
  for (int seg = 0; seg < 2; ++seg)
    for (int i = 0; i < 300; ++i) {
      const double T = 10.0 + 30.0 * i / 299.0 + seg, G = seg == 0 ? 0.0 : 0.25;
      ar = 0.9 * ar + white(rng);
      pts.push_back({T, G, 0.1 + 0.002 * (T - 25) + ar, seg * 6600.0 + 10.0 * i});
    }
  const DriftModel in_order = fit_drift_model(pts, 25.0, 2, 1);
  std::vector<ThermalPoint> shuffled = pts;
  std::shuffle(shuffled.begin(), shuffled.end(), rng);
  const DriftModel any_order = fit_drift_model(shuffled, 25.0, 2, 1);
  for (std::size_t k = 0; k < in_order.coeffs.size(); ++k) {
    EXPECT_NEAR(any_order.coeffs[k], in_order.coeffs[k], 1e-9 + 1e-6 * std::abs(in_order.coeffs[k]));
    EXPECT_NEAR(any_order.std_errors[k], in_order.std_errors[k], 1e-6 * in_order.std_errors[k]);
  }
  EXPECT_NEAR(any_order.residual_lag1_autocorrelation, in_order.residual_lag1_autocorrelation, 1e-12);
  // Without times the points are consecutive windows: the gap's hour is gone, and so is the
  // independence of the two segments' noise it gave.
  std::vector<ThermalPoint> untimed = pts;
  for (auto& p : untimed) p.time_s = std::nan("");
  const DriftModel consecutive = fit_drift_model(untimed, 25.0, 2, 1);
  EXPECT_NE(consecutive.std_errors[0], in_order.std_errors[0]);
  EXPECT_NEAR(consecutive.noise_ar1_phi, in_order.noise_ar1_phi, 0.05);
}

// The correlated noise of a coverage campaign, per 10 s mean (°/h), in point order and continuing
// across the three gradient blocks.
enum class DriftNoise {
  ar1_090,             // AR(1), φ = 0.9, innovations 0.01: slowly correlated, like a wandering bias
  ar1_097,             // AR(1), φ = 0.97: a correlation time of 33 points, 12 per block
  ar1_090_plus_white,  // the first plus white 0.02 (angle random walk): what a gyro's means look like
  flicker,             // white 0.095 plus 8 Gauss–Markov terms of 0.012, τ 1…3162 points (2 per decade):
                       // the demo unit's 10 s means (N 0.005 °/√h, flicker B 0.02 °/h up to 9 h)
  random_walk_plus_white,  // a random walk of 0.001 per point plus white 0.02
};

// ErrorCoverage campaign (issue 18): the drift model's coefficients over seeds — random injected
// polynomials on the cyclogram's design (G ∈ {−0.25, 0, +0.25}, 3 × 400 points, T running
// 7.5…42.5 °C in each block), each error against its SE.
ErrorCoverage drift_coverage(DriftNoise noise, int seeds) {
  ErrorCoverage cov;
  for (int seed = 0; seed < seeds; ++seed) {
    std::mt19937 rng(static_cast<unsigned>(1000 + seed));
    std::uniform_real_distribution<double> u(-1.0, 1.0);
    // c_pq in °/h per °C^p (°C/min)^q, a batch-like spread of sizes.
    const std::map<std::pair<int, int>, double> truth = {
        {{0, 0}, 0.7 * u(rng)},  {{1, 0}, 0.005 * u(rng)}, {{0, 1}, 0.4 * u(rng)},
        {{2, 0}, 1e-4 * u(rng)}, {{1, 1}, 0.01 * u(rng)},  {{0, 2}, 0.2 * u(rng)},
        {{3, 0}, 2e-6 * u(rng)}, {{2, 1}, 2e-4 * u(rng)},  {{1, 2}, 0.004 * u(rng)}};
    std::normal_distribution<double> white(0.0, 0.01), unit(0.0, 1.0);
    std::vector<double> gm;  // the flicker's Gauss–Markov states, stationary start
    if (noise == DriftNoise::flicker)
      for (int j = 0; j < 8; ++j) gm.push_back(unit(rng));
    std::vector<ThermalPoint> pts;
    double ar = 0.0;
    for (double G : {-0.25, 0.0, 0.25})
      for (int i = 0; i < 400; ++i) {
        const double T = 7.5 + 35.0 * i / 399.0, t = T - 25;
        double y = 0.0;
        switch (noise) {
          case DriftNoise::ar1_090:
            y = ar = 0.9 * ar + white(rng);
            break;
          case DriftNoise::ar1_097:
            y = ar = 0.97 * ar + white(rng);
            break;
          case DriftNoise::ar1_090_plus_white:
            ar = 0.9 * ar + white(rng);
            y = ar + 0.02 * unit(rng);
            break;
          case DriftNoise::flicker:
            for (std::size_t j = 0; j < gm.size(); ++j) {
              const double phi = std::exp(-1.0 / std::pow(10.0, 0.5 * static_cast<double>(j)));
              gm[j] = phi * gm[j] + std::sqrt(1.0 - phi * phi) * unit(rng);
              y += 0.012 * gm[j];
            }
            y += 0.095 * unit(rng);
            break;
          case DriftNoise::random_walk_plus_white:
            ar += 0.001 * unit(rng);
            y = ar + 0.02 * unit(rng);
            break;
        }
        for (const auto& [pq, c] : truth) y += c * std::pow(t, pq.first) * std::pow(G, pq.second);
        pts.push_back({T, G, y});
      }
    const DriftModel m = fit_drift_model(pts, 25.0, 3, 2);
    for (std::size_t k = 0; k < m.terms.size(); ++k)
      cov.add(m.coeffs[k] - truth.at(m.terms[k]), m.std_errors[k]);
  }
  return cov;
}

// The campaign: AR(1) noise with φ = 0.9. The standard errors were the least-squares
// ones × sqrt((1 + ρ)/(1 − ρ)) from the residuals' lag-1 autocorrelation ρ, biased low by the
// polynomial's absorbing slow noise: 8.1 % / 1.2 % / 2 beyond 2/3/5 SE in the long campaign.
TEST(ThermalModel, CoefficientErrorsAreWithinTheirStandardErrorsOverSeeds) {
  const ErrorCoverage cov = drift_coverage(DriftNoise::ar1_090, campaign_seeds(60, 600));
  std::printf("%s\n", cov.summary("thermal drift coefficients, AR(1) 0.9").c_str());
  EXPECT_TRUE(cov.within_goal()) << cov.summary("thermal drift coefficients");
  // Not bought by inflating them: about as many beyond 2 SE as for normal errors (4.6 %), and the
  // median |error|/SE near a normal's 0.674.
  EXPECT_GT(cov.pct2(), 2.0) << "standard errors grossly inflated";
  EXPECT_GT(cov.median(), 0.5) << "standard errors grossly inflated";
}

// The same with noise the method does not assume exactly: a longer correlation time (its SEs rest
// on fewer independent stretches: the Satterthwaite degrees of freedom) and AR(1) plus white.
TEST(ThermalModel, CoefficientErrorsHoldForOtherCorrelatedNoise) {
  for (auto [noise, name] : {std::pair{DriftNoise::ar1_097, "AR(1) 0.97"},
                             std::pair{DriftNoise::ar1_090_plus_white, "AR(1) 0.9 + white"}}) {
    const ErrorCoverage cov = drift_coverage(noise, campaign_seeds(20, 600));
    const std::string what = std::string("thermal drift coefficients, ") + name;
    std::printf("%s\n", cov.summary(what).c_str());
    EXPECT_TRUE(cov.within_goal()) << cov.summary(what);
  }
}

// Not met, measured (long mode only): wander on the scale of the whole record — flicker's slow
// terms, a random walk — looks like the polynomial in T (which runs with time in every block) and
// the residuals cannot show it; the SEs of c_00, c_01 and c_02 above all are too small. See
// docs/methods/coverage.md.
TEST(ThermalModel, CoefficientErrorsUnderRecordLongWanderAreMeasured) {
  if (!std::getenv("FOGRIG_LONG")) GTEST_SKIP() << "long mode only (FOGRIG_LONG=1)";
  for (auto [noise, name] : {std::pair{DriftNoise::flicker, "flicker + white"},
                             std::pair{DriftNoise::random_walk_plus_white, "random walk + white"}}) {
    const ErrorCoverage cov = drift_coverage(noise, 200);
    std::printf("%s\n", cov.summary(std::string("thermal drift coefficients, ") + name).c_str());
  }
}

}  // namespace
}  // namespace fogrig::pipelines
