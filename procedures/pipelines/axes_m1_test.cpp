#include "procedures/pipelines/axes_m1.hpp"

#include <gtest/gtest.h>

#include <cmath>
#include <random>

#include "core/units.hpp"
#include "procedures/pipelines/testing/coverage.hpp"
#include "procedures/pipelines/testing/synthetic.hpp"

namespace fogrig::pipelines {
namespace {

using units::arcsec_to_rad;

const char* const kNames[8] = {"d12", "d13", "d21", "d23", "d31", "d32", "d42", "d43"};

core::Misalignment random_misalignment(std::mt19937_64& rng) {
  std::uniform_real_distribution<double> u(-60.0, 60.0);
  core::Misalignment m;
  for (double* d : {&m.d12, &m.d13, &m.d21, &m.d23, &m.d31, &m.d32, &m.d42, &m.d43})
    *d = arcsec_to_rad(u(rng));
  return m;
}

double truth_arcsec(const core::Misalignment& m, int k) {
  const double v[8] = {m.d12, m.d13, m.d21, m.d23, m.d31, m.d32, m.d42, m.d43};
  return units::rad_to_arcsec(v[k]);
}

SyntheticConfig axes_config(std::uint64_t seed, bool noise, double bi_dph = 0.02) {
  std::mt19937_64 rng(seed);
  SyntheticConfig c;
  c.seed = seed;
  c.noise = noise;
  c.rate_hz = 200.0;
  c.misalignment = random_misalignment(rng);
  std::uniform_real_distribution<double> bias(-1.0, 1.0), sf(-500.0, 500.0), asym(-20.0, 20.0);
  for (auto& g : c.gyros) {
    g.bias_dph = bias(rng);
    g.sf_ppm = sf(rng);
    g.asym_ppm = asym(rng);
    g.arw_deg_rth = 0.005;
    g.bias_instability_dph = bi_dph;
  }
  return c;
}

// Per setup: a static segment, then turns (by `turn_deg` at 10 °/s; both directions when asked).
RunData axes_run(SyntheticRig& rig, double turn_deg, bool both_directions, double static_s = 120.0,
                 int repeats = 1) {
  RunData d;
  d.site = rig.config().site;
  d.rate_hz = rig.config().rate_hz;
  for (pipelines::Setup s : {pipelines::Setup::z_up, pipelines::Setup::x_up, pipelines::Setup::y_up}) {
    const std::string n(to_string(s));
    d.segments.push_back(rig.static_segment("static_" + n, s, 30.0, static_s));
    for (int k = 0; k < repeats; ++k) {
      d.segments.push_back(rig.motion_segment("turn+_" + n, "turn", s, 30.0, 10.0, turn_deg));
      if (both_directions)
        d.segments.push_back(rig.motion_segment("turn-_" + n, "turn", s, 30.0 - turn_deg, -10.0, -turn_deg));
    }
    d.segments.push_back(
        rig.static_segment("static2_" + n, s, 30.0 - (both_directions ? 0.0 : turn_deg), static_s));
  }
  return d;
}

TEST(AxesM1, ReferenceAnglesMatchNumericalIntegration) {
  const core::Site site = core::kharkiv_site();
  for (pipelines::Setup s : {pipelines::Setup::z_up, pipelines::Setup::x_up, pipelines::Setup::y_up}) {
    const double psi0 = 0.7, turn = 2.0, T = 40.0, omega = turn / T;
    core::Vec3 sum = core::Vec3::Zero();
    const int n = 200000;
    for (int k = 0; k < n; ++k) {
      const double t = (k + 0.5) * T / n;
      sum +=
          (R_L_P_setup(s, psi0 - omega * t).transpose() * core::earth_rate_L(site) + omega * up_axis_P(s)) *
          T / n;
    }
    EXPECT_LT((sum - turn_reference_angles(site, s, psi0, turn, T)).norm(), 1e-11) << to_string(s);
  }
}

TEST(AxesM1, RecoversRandomAnglesWithoutNoise) {
  // docs/methods/ground.md §6: random ±60″ angles come back to ≈ 0.2″ without noise (biases ±1 °/h, scale
  // factors ±500 ppm, asymmetry ±20 ppm injected too).
  for (std::uint64_t seed = 1; seed <= 5; ++seed) {
    const SyntheticConfig c = axes_config(seed, false);
    SyntheticRig rig(c);
    const Result r = analyze_axes_m1(axes_run(rig, 360.0, false));
    for (int k = 0; k < 8; ++k)
      EXPECT_NEAR(r.find(kNames[k])->estimate, truth_arcsec(c.misalignment, k), 0.2)
          << kNames[k] << " seed " << seed;
  }
}

TEST(AxesM1, TurnsRecordedWholeWithStillPartsKeepTheAccuracy) {
  // A real turn segment starts with the move command and ends after the table settled: still
  // parts at both ends. The reference angles follow the measured profile (from the gyro along
  // the turn axis), so the angles stay exact; a uniform-rate profile over the segment would be
  // off by Ω_N × still time (several arcseconds here).
  for (std::uint64_t seed = 1; seed <= 3; ++seed) {
    const SyntheticConfig c = axes_config(seed, false);
    SyntheticRig rig(c);
    RunData d = axes_run(rig, 360.0, false);
    for (auto& s : d.segments) {
      if (s.kind != "turn") continue;
      const double psi0 = *s.conditions.azimuth_deg, turn = *s.conditions.turn_deg;
      SegmentData before = rig.static_segment("b", s.conditions.setup, psi0, 20.0);
      SegmentData after = rig.static_segment("a", s.conditions.setup, psi0 - turn, 30.0);
      for (std::size_t j = 0; j < s.rate_rads.size(); ++j) {
        std::vector<double> whole = before.rate_rads[j];
        whole.insert(whole.end(), s.rate_rads[j].begin(), s.rate_rads[j].end());
        whole.insert(whole.end(), after.rate_rads[j].begin(), after.rate_rads[j].end());
        s.rate_rads[j] = std::move(whole);
      }
    }
    const Result r = analyze_axes_m1(d);
    for (int k = 0; k < 8; ++k)
      EXPECT_NEAR(r.find(kNames[k])->estimate, truth_arcsec(c.misalignment, k), 0.2)
          << kNames[k] << " seed " << seed;
  }
}

TEST(AxesM1, ATurnSegmentCutShortIsNamed) {
  // The segment ends while the table still moves (3.6° of 360° missing): method 1 cannot use it.
  SyntheticRig rig(axes_config(2, false));
  RunData d = axes_run(rig, 360.0, false);
  for (auto& s : d.segments)
    if (s.kind == "turn")
      for (auto& ch : s.rate_rads) ch.resize(ch.size() * 99 / 100);
  try {
    analyze_axes_m1(d);
    FAIL() << "expected an error";
  } catch (const std::invalid_argument& e) {
    EXPECT_NE(std::string(e.what()).find("does not hold the whole turn"), std::string::npos) << e.what();
    EXPECT_NE(std::string(e.what()).find("turn+_Z"), std::string::npos) << e.what();
  }
}

TEST(AxesM1, MeetsTheTargetWithRealisticNoise) {
  // N = 0.005 °/√h, B = 0.02 °/h, one 360° turn per setup at 10 °/s, 2-minute static segments.
  double worst = 0, worst_z = 0;
  for (std::uint64_t seed = 11; seed <= 12; ++seed) {
    const SyntheticConfig c = axes_config(seed, true);
    SyntheticRig rig(c);
    const Result r = analyze_axes_m1(axes_run(rig, 360.0, false));
    for (int k = 0; k < 8; ++k) {
      const Parameter* p = r.find(kNames[k]);
      const double e = p->estimate - truth_arcsec(c.misalignment, k);
      worst = std::max(worst, std::abs(e));
      worst_z = std::max(worst_z, std::abs(e) / *p->std_error);
    }
  }
  std::printf("axes-m1, 360° turns: worst error %.2f arcsec, worst |error|/SE %.1f\n", worst, worst_z);
  EXPECT_LT(worst, 10.0);
  EXPECT_LT(worst_z, 5.0);
}

// ErrorCoverage campaign (issue 18): the eight angles over seeds, each error against its SE.
TEST(AxesM1, ErrorsAreWithinTheirStandardErrorsOverSeeds) {
  ErrorCoverage cov;
  const int seeds = campaign_seeds(12, 100);
  for (int k = 0; k < seeds; ++k) {
    const std::uint64_t seed = 5000 + static_cast<std::uint64_t>(k);
    const SyntheticConfig c = axes_config(seed, true);
    SyntheticRig rig(c);
    const Result r = analyze_axes_m1(axes_run(rig, 360.0, false));
    for (int a = 0; a < 8; ++a) {
      const Parameter* p = r.find(kNames[a]);
      cov.add(p->estimate - truth_arcsec(c.misalignment, a), *p->std_error);
    }
  }
  std::printf("%s\n", cov.summary("axes-m1 angles").c_str());
  EXPECT_TRUE(cov.within_goal()) << cov.summary("axes-m1 angles");
}

TEST(AxesM1, NeedsTurnsInAllThreeSetups) {
  SyntheticRig rig(axes_config(1, false));
  RunData d = axes_run(rig, 360.0, false);
  std::erase_if(d.segments,
                [](const SegmentData& s) { return s.conditions.setup == pipelines::Setup::y_up; });
  EXPECT_THROW(analyze_axes_m1(d), std::invalid_argument);
  RunData none;
  none.site = d.site;
  EXPECT_THROW(analyze_axes_m1(none), std::invalid_argument);
}

TEST(AxesJoint, RecoversAnglesScaleFactorsAsymmetryAndBias) {
  for (std::uint64_t seed : {21u}) {
    const SyntheticConfig c = axes_config(seed, true, 0.01);
    SyntheticRig rig(c);
    const Result r = analyze_axes_joint(axes_run(rig, 360.0, true, 300.0, 2));
    double worst_angle = 0, worst_sf = 0, worst_asym = 0, worst_bias = 0;
    for (int k = 0; k < 8; ++k)
      worst_angle =
          std::max(worst_angle, std::abs(r.find(kNames[k])->estimate - truth_arcsec(c.misalignment, k)));
    for (int g = 1; g <= 4; ++g) {
      const auto& e = c.gyros[g - 1];
      const std::string s = "_g" + std::to_string(g);
      ASSERT_NE(r.find("sf" + s), nullptr) << r.diagnostics.dump();
      worst_sf = std::max(worst_sf, std::abs(r.find("sf" + s)->estimate - e.sf_ppm));
      worst_asym = std::max(worst_asym, std::abs(r.find("sf_asym" + s)->estimate - e.asym_ppm));
      worst_bias = std::max(worst_bias, std::abs(r.find("bias" + s)->estimate - e.bias_dph));
    }
    std::printf("joint: worst angle %.2f arcsec, sf %.2f ppm, asym %.2f ppm, bias %.4f deg/h\n", worst_angle,
                worst_sf, worst_asym, worst_bias);
    EXPECT_LT(worst_angle, 10.0);
    EXPECT_LT(worst_sf, 10.0);
    EXPECT_LT(worst_asym, 5.0);
    EXPECT_LT(worst_bias, 0.05);
  }
}

}  // namespace
}  // namespace fogrig::pipelines
