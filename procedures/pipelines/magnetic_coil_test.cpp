// The applied-field fit (magnetic_coil.hpp) on synthetic runs: exact without noise, and on
// realistic noise each gyro's sensitivity magnitude within 3 % and direction within 1° of the
// truth, the errors within their standard errors (coverage over seeds).
#include "procedures/pipelines/magnetic_coil.hpp"

#include <gtest/gtest.h>

#include <cmath>
#include <cstdio>

#include "core/geomagnetic.hpp"
#include "core/units.hpp"
#include "procedures/pipelines/magnetic.hpp"
#include "procedures/pipelines/testing/coverage.hpp"
#include "procedures/pipelines/testing/synthetic.hpp"

namespace fogrig::pipelines {
namespace {

constexpr double kUtPerA = 200.0;
constexpr double kElevationDeg = 35.26;

CoilGeometry coil_geometry() {
  CoilGeometry g;
  g.ut_per_a = kUtPerA;
  g.axis_L = core::lab_direction(units::deg_to_rad(20.0), units::deg_to_rad(kElevationDeg));
  return g;
}

SyntheticConfig coil_config(std::uint64_t seed, bool noise) {
  SyntheticConfig c;
  c.seed = seed;
  c.noise = noise;
  c.rate_hz = 10.0;
  c.field_L_tesla = core::dipole_field_L(core::paper_dipole(), c.site);
  for (int j = 0; j < 4; ++j) {
    auto& g = c.gyros[static_cast<std::size_t>(j)];
    g.bias_dph = 0.8 - 0.3 * j;
    g.sf_ppm = 400.0;
    g.arw_deg_rth = 0.006;
    g.bias_instability_dph = 0.02;
    g.rrw_dph_rth = 0.02;
    g.mag_dph_per_ut = (j % 2 ? -1.0 : 1.0) * (0.004 + 0.001 * j);
    g.mag_dir_deg = -150.0 + 70.0 * j;
    g.mag_axial_dph_per_ut = 0.0003 * (j - 1.5);
  }
  c.misalignment.d12 = units::arcsec_to_rad(20.0);
  c.misalignment.d21 = units::arcsec_to_rad(-30.0);
  return c;
}

// The magnetic procedure with the coil: `positions` azimuths `step` apart, each an Earth-field
// segment and ±I (order alternating), then the shielded pass.
RunData coil_run(SyntheticRig& rig, int positions, double step_deg, double current_a, double coil_s,
                 double earth_s = 60.0) {
  RunData d;
  d.site = rig.config().site;
  d.rate_hz = rig.config().rate_hz;
  const core::Vec3 earth = rig.config().field_L_tesla;
  const core::Vec3 coil_per_a = units::ut_to_tesla(kUtPerA) * coil_geometry().axis_L;
  for (int i = 0; i < positions; ++i) {
    const double psi = 10.0 + step_deg * i;
    rig.set_field_L_tesla(earth);
    d.segments.push_back(rig.static_segment("open-" + std::to_string(i), Setup::z_up, psi, earth_s));
    for (const double sign : i % 2 == 0 ? std::array{1.0, -1.0} : std::array{-1.0, 1.0}) {
      rig.set_field_L_tesla(earth + sign * current_a * coil_per_a);
      SegmentData s = rig.static_segment("coil-" + std::to_string(i), Setup::z_up, psi, coil_s);
      s.conditions.coil_current_a = sign * current_a;
      d.segments.push_back(std::move(s));
    }
  }
  rig.set_field_L_tesla(earth);
  for (int i = 0; i < positions; ++i)
    d.segments.push_back(
        rig.static_segment("shielded-" + std::to_string(i), Setup::z_up, 10.0 + step_deg * i, earth_s, true));
  return d;
}

double coil_angle_diff(double a, double b) { return std::remainder(a - b, 360.0); }

TEST(MagneticCoil, NoiseFreeRecoversEverySensitivityVector) {
  const SyntheticConfig c = coil_config(1, false);
  SyntheticRig rig(c);
  MagneticOptions opt;
  opt.coil = coil_geometry();
  const Result r = analyze_magnetic(coil_run(rig, 25, 15.0, 5.0, 45.0), opt);
  const auto truth = coil_sensitivity_truth(c.gyros, c.misalignment);
  for (const auto& t : truth) {
    const std::string g = "_g" + std::to_string(t.gyro);
    ASSERT_NE(r.find("mag_sens" + g), nullptr) << g;
    EXPECT_NEAR(r.find("mag_sens" + g)->estimate, t.sens_dph_per_ut, 1e-9) << g;
    EXPECT_NEAR(coil_angle_diff(r.find("mag_dir" + g)->estimate, t.dir_deg), 0.0, 1e-6) << g;
    EXPECT_NEAR(r.find("mag_axial" + g)->estimate, t.axial_dph_per_ut, 1e-9) << g;
  }
  // The truth's magnitude and direction are the model's (a negative s: the opposite direction).
  EXPECT_NEAR(truth[1].sens_dph_per_ut, 0.005, 1e-6);
  EXPECT_NEAR(coil_angle_diff(truth[1].dir_deg, -80.0 + 180.0), 0.0, 0.01);
  // The Earth-field terms are still there, from the segments without a current.
  EXPECT_NE(r.find("S_x_mag"), nullptr);
  EXPECT_NE(r.verdict.find("with the coil (25 azimuths)"), std::string::npos) << r.verdict;
}

// Realistic noise (ARW, flicker, rate random walk): the procedure's 25 azimuths 15° apart, ±5 A
// (1 mT), 45 s per polarity, 60 s of Earth field — about 1.6 h with the shielded pass. Targets: ≤ 3 %
// magnitude and ≤ 1° direction; every error within its SE (≤ 2 % of them beyond 3 SE, none beyond 5).
TEST(MagneticCoil, TargetsAndCoverageOnRealisticNoise) {
  const int seeds = campaign_seeds(40, 200);
  double worst_sens = 0, worst_dir = 0;
  ErrorCoverage cov;
  for (int seed = 1; seed <= seeds; ++seed) {
    const SyntheticConfig c = coil_config(static_cast<std::uint64_t>(seed) * 7919, true);
    SyntheticRig rig(c);
    MagneticOptions opt;
    opt.coil = coil_geometry();
    const Result r = analyze_magnetic(coil_run(rig, 25, 15.0, 5.0, 45.0), opt);
    for (const auto& t : coil_sensitivity_truth(c.gyros, c.misalignment)) {
      const std::string g = "_g" + std::to_string(t.gyro);
      const Parameter& s = *r.find("mag_sens" + g);
      const Parameter& d = *r.find("mag_dir" + g);
      const Parameter& a = *r.find("mag_axial" + g);
      worst_sens = std::max(worst_sens, std::abs(s.estimate / t.sens_dph_per_ut - 1));
      worst_dir = std::max(worst_dir, std::abs(coil_angle_diff(d.estimate, t.dir_deg)));
      cov.add(s.estimate - t.sens_dph_per_ut, *s.std_error);
      cov.add(coil_angle_diff(d.estimate, t.dir_deg), *d.std_error);
      cov.add(a.estimate - t.axial_dph_per_ut, *a.std_error);
    }
  }
  std::printf("coil fit, %d seeds: worst magnitude %.2f %%, direction %.2f°; %s\n", seeds, 100 * worst_sens,
              worst_dir, cov.summary("magnitude, direction, axial").c_str());
  EXPECT_LT(worst_sens, 0.03);
  EXPECT_LT(worst_dir, 1.0);
  EXPECT_TRUE(cov.within_goal()) << cov.summary("coil");
  EXPECT_LT(cov.pct2(), 10.0);
}

TEST(MagneticCoil, BadInputIsNamed) {
  const SyntheticConfig c = coil_config(3, false);
  SyntheticRig rig(c);
  RunData d = coil_run(rig, 4, 30.0, 4.0, 10.0);
  MagneticOptions opt;
  opt.coil = coil_geometry();
  try {
    fit_coil_sensitivity(d, *opt.coil);
    FAIL() << "4 azimuths accepted";
  } catch (const std::invalid_argument& e) {
    EXPECT_NE(std::string(e.what()).find("at least 5 azimuths"), std::string::npos) << e.what();
  }
  CoilGeometry flat = coil_geometry();
  flat.axis_L = core::lab_direction(0.0, 0.0);  // horizontal: the vertical part is not seen
  RunData d6 = coil_run(rig, 6, 30.0, 4.0, 10.0);
  try {
    fit_coil_sensitivity(d6, flat);
    FAIL() << "a horizontal coil axis accepted";
  } catch (const std::invalid_argument& e) {
    EXPECT_NE(std::string(e.what()).find("vertical part"), std::string::npos) << e.what();
  }
  // Without the rig's coil the segments are left out, and said so.
  const Result r = analyze_magnetic(d6);
  EXPECT_EQ(r.find("mag_sens_g1"), nullptr);
  EXPECT_EQ(r.diagnostics["coil"]["ignored_segments"], 12);
}

}  // namespace
}  // namespace fogrig::pipelines
