#include "procedures/pipelines/axes_m2.hpp"

#include <gtest/gtest.h>

#include <cmath>
#include <random>

#include "core/units.hpp"
#include "procedures/pipelines/testing/coverage.hpp"
#include "procedures/pipelines/testing/synthetic.hpp"

namespace fogrig::pipelines {
namespace {

using units::arcsec_to_rad;
using units::rad_to_arcsec;

double truth_arcsec_of(const core::Misalignment& m, const std::string& name) {
  if (name == "d12") return rad_to_arcsec(m.d12);
  if (name == "d13") return rad_to_arcsec(m.d13);
  if (name == "d21") return rad_to_arcsec(m.d21);
  if (name == "d23") return rad_to_arcsec(m.d23);
  if (name == "d31") return rad_to_arcsec(m.d31);
  return rad_to_arcsec(m.d32);
}

SyntheticConfig m2_config(std::uint64_t seed, bool noise) {
  std::mt19937_64 rng(seed);
  SyntheticConfig c;
  c.seed = seed;
  c.noise = noise;
  std::uniform_real_distribution<double> ang(-60.0, 60.0), bias(-1.0, 1.0), sf(-500.0, 500.0),
      asym(-20.0, 20.0);
  for (double* d : {&c.misalignment.d12, &c.misalignment.d13, &c.misalignment.d21, &c.misalignment.d23,
                    &c.misalignment.d31, &c.misalignment.d32, &c.misalignment.d42, &c.misalignment.d43})
    *d = arcsec_to_rad(ang(rng));
  for (auto& g : c.gyros) {
    g.bias_dph = bias(rng);
    g.sf_ppm = sf(rng);
    g.asym_ppm = asym(rng);
    g.arw_deg_rth = 0.005;
    g.bias_instability_dph = 0.02;
  }
  return c;
}

// Per setup: a static segment at the start azimuth, a 180° flat turn at 10 °/s and the turn
// back, and a static segment in the reversed position (the paper's procedure, both directions).
RunData m2_run(SyntheticRig& rig, double static_s,
               std::vector<pipelines::Setup> setups = {pipelines::Setup::z_up, pipelines::Setup::x_up,
                                                       pipelines::Setup::y_up}) {
  RunData d;
  d.site = rig.config().site;
  d.rate_hz = rig.config().rate_hz;
  for (pipelines::Setup s : setups) {
    const std::string n(to_string(s));
    d.segments.push_back(rig.static_segment("static_" + n, s, 0.0, static_s));
    d.segments.push_back(rig.motion_segment("flat+_" + n, "turn", s, 0.0, 10.0, 180.0));
    d.segments.push_back(rig.static_segment("static_rev_" + n, s, -180.0, static_s));
    d.segments.push_back(rig.motion_segment("flat-_" + n, "turn", s, -180.0, -10.0, -180.0));
  }
  return d;
}

TEST(AxesM2, StrapdownHoldsAStaticAttitudeWithEarthRateCompensation) {
  const core::Site site = core::kharkiv_site();
  const core::Vec3 earth = core::earth_rate_L(site);
  for (pipelines::Setup s : {pipelines::Setup::z_up, pipelines::Setup::x_up, pipelines::Setup::y_up}) {
    const core::Mat3 R = R_L_P_setup(s, 0.4);
    std::vector<core::Vec3> w(200 * 600, R.transpose() * earth);  // 10 minutes of exact Earth rate
    const core::Quat q = strapdown_attitude(core::Quat(R), w, 200.0, earth);
    EXPECT_LT(rad_to_arcsec(core::quat_log(q * core::Quat(R).conjugate()).norm()), 1e-3) << to_string(s);
  }
}

TEST(AxesM2, StrapdownFollowsATurnToTheReferenceAttitude) {
  SyntheticConfig c;
  c.noise = false;
  SyntheticRig rig(c);
  const SegmentData seg = rig.motion_segment("t", "turn", pipelines::Setup::x_up, 20.0, 10.0, 180.0);
  std::vector<core::Vec3> w;
  for (std::size_t k = 0; k < seg.samples(); ++k)
    w.emplace_back(seg.rate_rads[0][k], seg.rate_rads[1][k], seg.rate_rads[2][k]);
  const core::Quat q =
      strapdown_attitude(core::Quat(R_L_P_setup(pipelines::Setup::x_up, units::deg_to_rad(20.0))), w, 200.0,
                         core::earth_rate_L(c.site));
  const core::Quat ref(R_L_P_setup(pipelines::Setup::x_up, units::deg_to_rad(20.0 - 180.0)));
  EXPECT_LT(rad_to_arcsec(core::quat_log(q * ref.conjugate()).norm()), 0.01);
}

TEST(AxesM2, RecoversRandomAnglesWithoutNoise) {
  // With scale-factor errors of ±500 ppm the horizontal gyros read the Earth rate (≈ 10 °/h)
  // unevenly while the body turns: ≈ k·Ω_N·T ≈ 0.1″ of tilt that is not a misalignment (the
  // method's own limit, not noise). Without SF errors the recovery is exact to the linearisation.
  for (bool sf : {false, true})
    for (std::uint64_t seed : {11u, 12u, 13u}) {
      SyntheticConfig c = m2_config(seed, false);
      if (!sf)
        for (auto& g : c.gyros) g.sf_ppm = g.asym_ppm = 0.0;
      SyntheticRig rig(c);
      const Result r = analyze_axes_m2(m2_run(rig, 20.0));
      ASSERT_EQ(r.parameters.size(), 6u);
      for (const auto& p : r.parameters)
        EXPECT_NEAR(p.estimate, truth_arcsec_of(c.misalignment, p.name), sf ? 0.15 : 0.01)
            << p.name << " seed " << seed << " sf " << sf;
      EXPECT_TRUE(r.diagnostics["attitude_error_dropped"].get<bool>());
      EXPECT_LT(r.diagnostics["tilt_rms_after_arcsec"].get<double>(), 0.3);
      EXPECT_GT(r.diagnostics["tilt_rms_before_arcsec"].get<double>(), 10.0);
    }
}

TEST(AxesM2, MeetsThreeArcsecondsWithRealisticNoise) {
  // docs/methods/ground.md §6 / issue 6: ≤ 3″ (paper ~5″). N = 0.005 °/√h, B = 0.02 °/h, biases ±1 °/h,
  // SF ±500 ppm; 60 s static segments, ±180° flat turns at 10 °/s in the three setups.
  std::mt19937_64 seeds(std::random_device{}());
  double worst = 0, worst_z = 0;
  for (int run = 0; run < 3; ++run) {
    const std::uint64_t seed = seeds();
    SyntheticRig rig(m2_config(seed, true));
    const Result r = analyze_axes_m2(m2_run(rig, 60.0));
    for (const auto& p : r.parameters) {
      const double e = p.estimate - truth_arcsec_of(rig.config().misalignment, p.name);
      EXPECT_LT(std::abs(e), 3.0) << p.name << " seed " << seed;
      worst = std::max(worst, std::abs(e));
      worst_z = std::max(worst_z, std::abs(e) / *p.std_error);
    }
  }
  EXPECT_LT(worst_z, 5.0);
  std::printf("axes-m2 worst error %.2f″, worst |error|/SE %.2f\n", worst, worst_z);
}

// ErrorCoverage campaign (issue 18): the six angles over seeds, each error against its SE.
TEST(AxesM2, ErrorsAreWithinTheirStandardErrorsOverSeeds) {
  ErrorCoverage cov;
  const int seeds = campaign_seeds(12, 100);
  for (int k = 0; k < seeds; ++k) {
    SyntheticRig rig(m2_config(7000 + static_cast<std::uint64_t>(k), true));
    const Result r = analyze_axes_m2(m2_run(rig, 60.0));
    for (const auto& p : r.parameters)
      cov.add(p.estimate - truth_arcsec_of(rig.config().misalignment, p.name), *p.std_error);
  }
  std::printf("%s\n", cov.summary("axes-m2 angles").c_str());
  EXPECT_TRUE(cov.within_goal()) << cov.summary("axes-m2 angles");
}

TEST(AxesM2, OneSetupGivesItsTwoAngles) {
  SyntheticRig rig(m2_config(5, false));
  const Result r = analyze_axes_m2(m2_run(rig, 10.0, {pipelines::Setup::z_up}));
  ASSERT_EQ(r.parameters.size(), 2u);
  EXPECT_EQ(r.parameters[0].name, "d12");
  EXPECT_EQ(r.parameters[1].name, "d21");
  EXPECT_EQ(r.diagnostics["undetermined"].size(), 4u);
  for (const auto& p : r.parameters)
    EXPECT_NEAR(p.estimate, truth_arcsec_of(rig.config().misalignment, p.name), 0.05);
}

TEST(AxesM2, PriorIsAddedTo) {
  SyntheticConfig c = m2_config(7, false);
  SyntheticRig rig(c);
  AxesM2Options o;
  o.prior = c.misalignment;
  o.prior.d12 += arcsec_to_rad(20.0);
  const Result r = analyze_axes_m2(m2_run(rig, 10.0), o);
  for (const auto& p : r.parameters)
    EXPECT_NEAR(p.estimate, truth_arcsec_of(c.misalignment, p.name), 0.05) << p.name;
}

TEST(AxesM2, BadInputIsNamed) {
  SyntheticRig rig(m2_config(3, false));
  RunData d = m2_run(rig, 5.0, {pipelines::Setup::z_up});
  RunData no_turns = d;
  std::erase_if(no_turns.segments, [](const SegmentData& s) { return s.kind == "turn"; });
  EXPECT_THROW(
      {
        try {
          analyze_axes_m2(no_turns);
        } catch (const std::invalid_argument& e) {
          EXPECT_NE(std::string(e.what()).find("turn"), std::string::npos);
          throw;
        }
      },
      std::invalid_argument);
  RunData no_static = d;
  std::erase_if(no_static.segments, [](const SegmentData& s) { return s.kind == "static"; });
  EXPECT_THROW(analyze_axes_m2(no_static), std::invalid_argument);
  RunData full_turns = d;
  for (auto& s : full_turns.segments) {
    if (s.kind != "turn") continue;
    s = rig.motion_segment(s.label, "turn", pipelines::Setup::z_up, 0.0, 10.0, 360.0);
  }
  EXPECT_THROW(analyze_axes_m2(full_turns), std::invalid_argument);  // 360° turns carry no tilt
}

}  // namespace
}  // namespace fogrig::pipelines
