#include "procedures/pipelines/multiposition.hpp"

#include <gtest/gtest.h>

#include <Eigen/Cholesky>
#include <algorithm>
#include <cmath>
#include <cstdio>
#include <random>

#include "core/parallel.hpp"
#include "core/units.hpp"
#include "procedures/pipelines/testing/synthetic.hpp"

namespace fogrig::pipelines {
namespace {

SyntheticConfig unit_config(std::uint64_t seed, double bias_instability_dph, double rate_hz) {
  std::mt19937_64 rng(seed);
  std::uniform_real_distribution<double> bias(-1.0, 1.0), sf(-500.0, 500.0), mis(-3e-4, 3e-4);
  SyntheticConfig c;
  c.seed = seed;
  c.rate_hz = rate_hz;
  for (auto& g : c.gyros) {
    g.bias_dph = bias(rng);
    g.sf_ppm = sf(rng);
    g.arw_deg_rth = 0.005;
    g.bias_instability_dph = bias_instability_dph;
  }
  for (double* d : {&c.misalignment.d12, &c.misalignment.d21, &c.misalignment.d31, &c.misalignment.d42})
    *d = mis(rng);
  return c;
}

// positions × 3 setups (Z, X, Y) of dwell_s each, contiguous.
RunData multiposition_run(SyntheticRig& rig, int positions, double dwell_s) {
  RunData d;
  d.site = rig.config().site;
  d.rate_hz = rig.config().rate_hz;
  for (pipelines::Setup s : {pipelines::Setup::z_up, pipelines::Setup::x_up, pipelines::Setup::y_up})
    for (int k = 0; k < positions; ++k)
      d.segments.push_back(rig.static_segment("pos", s, 360.0 * k / positions, dwell_s));
  return d;
}

struct Outcome {
  double error_dph, se_dph, se_white_dph, se_inst_dph, se_scatter_dph, b_hat_dph, per_b;
};

std::vector<Outcome> campaign(int seeds, double bi_dph, int positions, double dwell_s, double rate_hz) {
  std::vector<Outcome> v;
  for (int seed = 1; seed <= seeds; ++seed) {
    const SyntheticConfig c = unit_config(static_cast<std::uint64_t>(seed) * 7919u, bi_dph, rate_hz);
    SyntheticRig rig(c);
    const Result r = analyze_multiposition(multiposition_run(rig, positions, dwell_s));
    for (int g = 1; g <= 4; ++g) {
      const Parameter* p = r.find("bias_g" + std::to_string(g));
      const auto& d = r.diagnostics["gyros"]["g" + std::to_string(g)];
      v.push_back({p->estimate - c.gyros[g - 1].bias_dph, *p->std_error,
                   d["std_error_white_dph"].get<double>(), d["std_error_instability_dph"].get<double>(),
                   d["std_error_scatter_dph"].get<double>(),
                   d["instability"]["bias_instability_dph"].get<double>(),
                   d["instability"]["offset_per_B"].get<double>()});
    }
  }
  return v;
}

double rms(const std::vector<Outcome>& v, double Outcome::*f) {
  double s = 0;
  for (const auto& o : v) s += o.*f * o.*f;
  return std::sqrt(s / static_cast<double>(v.size()));
}

TEST(Multiposition, BiasesAgainstEarthRate) {
  // B = 0.005 °/h: 12 positions × 600 s, errors against the injected constant bias.
  double worst = 0, worst_z = 0;
  const auto v = campaign(6, 0.005, 4, 600.0, 5.0);
  for (const auto& o : v) {
    worst = std::max(worst, std::abs(o.error_dph));
    worst_z = std::max(worst_z, std::abs(o.error_dph) / o.se_dph);
  }
  const double inst = rms(v, &Outcome::se_inst_dph);
  std::printf(
      "multiposition B=0.005: worst bias error %.4f deg/h (|e|/SE %.1f), RMS SE %.4f (white %.4f, "
      "instability %.4f)\n",
      worst, worst_z, rms(v, &Outcome::se_dph), rms(v, &Outcome::se_white_dph), inst);
  EXPECT_LT(worst, 0.02);
  EXPECT_LT(worst_z, 4.0);
  // Small against the 0.022 °/h of the same test at B = 0.02; not 0.0045 (B × offset_per_B = 0.91 B):
  // two hours of statics do not tell B = 0.005 from B = 0.015 (see docs/methods/ground.md).
  EXPECT_LT(inst, 0.015);
}

// The flicker model's offset of the duration-weighted mean (B·√(wᵀCw) plus the white part)
// against the Monte-Carlo scatter of the bias error over seeds, at the injected B.
TEST(Multiposition, InstabilityTermMatchesMonteCarloOverSeeds) {
  const int seeds = std::getenv("FOGRIG_LONG") ? 100 : 30;
  const double B = 0.02;
  const auto v = campaign(seeds, B, 4, 600.0, 5.0);
  // The model's prediction with the true B (offset_per_B × B) and the white part.
  std::vector<Outcome> predicted = v;
  double b_hat = 0;
  for (auto& o : predicted) {
    o.se_inst_dph = o.per_b * B;
    b_hat += o.b_hat_dph / static_cast<double>(v.size());
  }
  const double model =
      std::hypot(rms(predicted, &Outcome::se_white_dph), rms(predicted, &Outcome::se_inst_dph));
  const double mc = rms(v, &Outcome::error_dph);
  std::printf(
      "multiposition B=0.02, %zu estimates: Monte-Carlo RMS error %.4f deg/h, model %.4f (white %.4f, "
      "instability %.4f at the true B), mean B estimate %.4f deg/h\n",
      v.size(), mc, model, rms(predicted, &Outcome::se_white_dph), rms(predicted, &Outcome::se_inst_dph),
      b_hat);
  // 120 estimates (30 seeds × 4 gyros): the RMS is good to ≈ 7 % (1σ) — but the gyros of a
  // seed are independent, and the slow flicker terms differ per gyro, so allow ±25 %.
  EXPECT_NEAR(mc / model, 1.0, 0.25);
  EXPECT_NEAR(b_hat / B, 1.0, 0.3);
}

TEST(Multiposition, TotalStandardErrorCoversTheInstabilityWhereTheOldOneDidNot) {
  const int seeds = std::getenv("FOGRIG_LONG") ? 60 : 20;
  // The ground-calibration's multi-position part: 8 positions × 3 setups × 120 s (200 Hz there;
  // 10 Hz here — the means do not depend on the rate).
  for (const auto& [positions, dwell] : {std::pair{4, 600.0}, std::pair{8, 120.0}}) {
    const auto v = campaign(seeds, 0.02, positions, dwell, 10.0);
    int beyond3 = 0, beyond3_old = 0;
    double worst = 0;
    for (const auto& o : v) {
      const double z = std::abs(o.error_dph) / o.se_dph;
      worst = std::max(worst, z);
      beyond3 += z > 3.0;
      beyond3_old += std::abs(o.error_dph) / std::max(o.se_white_dph, o.se_scatter_dph) > 3.0;
    }
    std::printf(
        "multiposition %d×3 × %.0f s, B=0.02, %zu estimates: |e| > 3 SE in %d (old SE: %d), worst %.2f SE; "
        "RMS SE %.4f (white %.4f, instability %.4f), RMS error %.4f deg/h\n",
        positions, dwell, v.size(), beyond3, beyond3_old, worst, rms(v, &Outcome::se_dph),
        rms(v, &Outcome::se_white_dph), rms(v, &Outcome::se_inst_dph), rms(v, &Outcome::error_dph));
    EXPECT_LE(beyond3, static_cast<int>(v.size()) / 40 + 1);  // ≈ 0.3 % expected; B̂ scatters
    EXPECT_LT(worst, 4.5);
    EXPECT_GT(beyond3_old, static_cast<int>(v.size()) / 8);  // the old SE misses the offset
  }
}

TEST(Multiposition, ExtraStaticSegmentsInformTheInstabilityEstimate) {
  // A 3600 s noise acquisition before 8 × 3 × 120 s positions (own mean), as in the
  // ground-calibration: B is far better determined than from the 120 s positions alone.
  double se_alone = 0, se_both = 0, mean_both = 0, worst_z = 0;
  int n = 0;
  for (std::uint64_t seed : {11u, 12u, 13u}) {
    const SyntheticConfig c = unit_config(seed, 0.02, 10.0);
    SyntheticRig rig(c);
    SegmentData noise = rig.static_segment("noise", Setup::z_up, 30.0, 3600.0);
    noise.start_s = 0.0;
    RunData d = multiposition_run(rig, 8, 120.0);
    for (std::size_t k = 0; k < d.segments.size(); ++k)
      d.segments[k].start_s = 3600.0 + 120.0 * static_cast<double>(k);
    MultipositionOptions opt;
    const Result alone = analyze_multiposition(d, opt);
    opt.instability_segments = {&noise};
    const Result both = analyze_multiposition(d, opt);
    for (int g = 1; g <= 4; ++g) {
      const auto& a = alone.diagnostics["gyros"]["g" + std::to_string(g)]["instability"];
      const auto& b = both.diagnostics["gyros"]["g" + std::to_string(g)]["instability"];
      EXPECT_EQ(b["blocks"].get<int>(), a["blocks"].get<int>() + 60);
      se_alone += a["bias_instability_se_dph"].get<double>();
      se_both += b["bias_instability_se_dph"].get<double>();
      mean_both += b["bias_instability_dph"].get<double>();
      worst_z = std::max(worst_z, std::abs(b["bias_instability_dph"].get<double>() - 0.02) /
                                      b["bias_instability_se_dph"].get<double>());
      ++n;
    }
  }
  std::printf(
      "B estimate, 12 gyros: mean SE %.4f deg/h from the positions alone, %.4f with the noise part; mean B "
      "%.4f (truth 0.02), worst %.1f SE\n",
      se_alone / n, se_both / n, mean_both / n, worst_z);
  EXPECT_LT(se_both, 0.7 * se_alone);
  EXPECT_NEAR(mean_both / n, 0.02, 0.005);
  EXPECT_LT(worst_z, 3.5);
}

TEST(Multiposition, GyrosSideBySideGiveTheSameResultAsOneAfterAnother) {
  SyntheticRig rig(unit_config(5, 0.02, 10.0));
  const RunData d = multiposition_run(rig, 8, 120.0);
  const Result serial = analyze_multiposition(d);
  core::ThreadExecutor two(2);
  MultipositionOptions opt;
  opt.executor = &two;
  EXPECT_EQ(analyze_multiposition(d, opt).to_json().dump(), serial.to_json().dump());
}

// The restricted likelihood of V = D + θC and its Fisher information as written (dense Cholesky
// factorisations of V), the oracle for the diagonalised form estimate_bias_instability uses.
struct DenseReml {
  Eigen::VectorXd y, d;
  Eigen::MatrixXd C, X;
  double loglik(double theta) const {
    Eigen::MatrixXd V = C * theta;
    V.diagonal() += d;
    const Eigen::LLT<Eigen::MatrixXd> L(V);
    const Eigen::MatrixXd ViX = L.solve(X);
    const Eigen::LLT<Eigen::MatrixXd> A(X.transpose() * ViX);
    const Eigen::VectorXd r = y - X * A.solve(X.transpose() * L.solve(y));
    double logdet = 0;
    for (Eigen::Index i = 0; i < V.rows(); ++i) logdet += 2.0 * std::log(L.matrixL()(i, i));
    for (Eigen::Index i = 0; i < A.rows(); ++i) logdet += 2.0 * std::log(A.matrixL()(i, i));
    return -0.5 * (logdet + r.dot(L.solve(r)));
  }
  double information(double theta) const {
    Eigen::MatrixXd V = C * theta;
    V.diagonal() += d;
    const Eigen::MatrixXd Vi = V.llt().solve(Eigen::MatrixXd::Identity(V.rows(), V.cols()));
    const Eigen::MatrixXd ViX = Vi * X;
    const Eigen::MatrixXd P = Vi - ViX * (X.transpose() * ViX).ldlt().solve(ViX.transpose());
    const Eigen::MatrixXd PC = P * C;
    return 0.5 * PC.cwiseProduct(PC.transpose()).sum();
  }
};

TEST(BiasInstability, DiagonalisedRemlAgreesWithTheDenseLikelihood) {
  // 40 blocks of 60 s in 4 groups with gaps, unequal white variances, a flicker B of 0.7 (units of
  // the means): B² from a fine search of the dense likelihood, and its standard error from the
  // dense information, against the estimate.
  std::mt19937_64 rng(17);
  std::normal_distribution<double> gauss;
  std::uniform_real_distribution<double> var(0.5, 2.0);
  BlockMeans bm;
  const int n = 40, groups = 4;
  bm.means.resize(n);
  bm.white_var.resize(n);
  bm.fixed = Eigen::MatrixXd::Zero(n, groups);
  double t = 0;
  for (int i = 0; i < n; ++i) {
    if (i % 10 == 0) t += 500.0;
    bm.intervals.push_back({t, 60.0});
    t += 60.0;
    bm.white_var(i) = var(rng);
    bm.fixed(i, i * groups / n) = 1.0;
  }
  const Eigen::MatrixXd C = flicker_mean_covariance(bm.intervals, FlickerModel{});
  Eigen::MatrixXd V = 0.49 * C;
  V.diagonal() += bm.white_var;
  Eigen::VectorXd z(n);
  for (int i = 0; i < n; ++i) z(i) = gauss(rng);
  bm.means = V.llt().matrixL() * z;
  const InstabilityEstimate est = estimate_bias_instability(bm, FlickerModel{});
  ASSERT_GT(est.bias_instability, 0.0);

  // The same scaling as the estimator: white variances averaging to 1, θ stays B².
  const double s2 = bm.white_var.mean();
  const DenseReml dense{bm.means / std::sqrt(s2), bm.white_var / s2, C / s2, bm.fixed};
  double a = std::log(1e-4), b = std::log(1e2);
  for (int it = 0; it < 200; ++it) {
    const double m1 = a + (b - a) / 3, m2 = b - (b - a) / 3;
    if (dense.loglik(std::exp(m1)) < dense.loglik(std::exp(m2)))
      a = m1;
    else
      b = m2;
  }
  const double theta = std::exp(0.5 * (a + b));
  EXPECT_NEAR(est.bias_instability * est.bias_instability, theta, 1e-6 * theta);
  EXPECT_NEAR(est.variance_std_error, 1.0 / std::sqrt(dense.information(theta)),
              1e-5 * est.variance_std_error);
}

}  // namespace
}  // namespace fogrig::pipelines
