#include "sim/world.hpp"

#include <gtest/gtest.h>

#include <cmath>

#include "core/earth.hpp"
#include "core/units.hpp"

namespace {

using fogrig::core::Vec3;
using fogrig::sim::parse_sim_config;
using fogrig::sim::SimConfig;
using fogrig::sim::World;
using nlohmann::json;
namespace units = fogrig::units;
namespace daq = fogrig::daq;

SimConfig ideal_config(double lat_deg) {
  return parse_sim_config(
      json{{"site", {{"lat_deg", lat_deg}}}, {"imu", {{"noise", false}, {"errors", false}}}});
}

}  // namespace

// docs/methods/conventions.md: with no errors and no noise a level unit at azimuth ψ reads ω_X = Ω_N cos ψ,
// ω_Y = Ω_N sin ψ, ω_Z = Ω_U, and the skew gyro −(ω_X + ω_Y + ω_Z)/√3 — to the LSB.
TEST(World, IdealGyrosReadTheEarthRateProjectionToTheLsb) {
  for (double lat_deg : {0.0, 30.0, 50.0480, -45.0, 89.0}) {
    World world(ideal_config(lat_deg));
    const double omega_n = fogrig::core::kEarthRateRadS * std::cos(units::deg_to_rad(lat_deg));
    const double omega_u = fogrig::core::kEarthRateRadS * std::sin(units::deg_to_rad(lat_deg));
    for (double psi_deg : {0.0, 37.0, 90.0, 180.0, 271.5, -45.0, 123.456}) {
      const double psi = units::deg_to_rad(psi_deg);
      world.set_level_azimuth(psi);
      const auto s = world.step();
      const double wx = omega_n * std::cos(psi), wy = omega_n * std::sin(psi), wz = omega_u;
      const double expected[4] = {wx, wy, wz, -(wx + wy + wz) / std::sqrt(3.0)};
      for (int g = 0; g < 4; ++g) {
        EXPECT_EQ(s.frame.rate[g], daq::rate_rads_to_counts(expected[g]))
            << "lat " << lat_deg << " psi " << psi_deg << " gyro " << g + 1;
      }
      EXPECT_EQ(s.frame.unit_status, daq::kUnitAllValid);
      EXPECT_TRUE(s.frame.healthy());
    }
  }
  // The reference value of docs/methods/conventions.md: a vertical gyro at the paper's site reads 11.5302
  // °/h.
  World kharkiv(ideal_config(50.0480));
  const auto s = kharkiv.step();
  const double half_lsb_dph = 0.5 * daq::kRateLsbDps * 3600.0;  // 0.00086 °/h
  EXPECT_NEAR(units::rads_to_dph(daq::rate_counts_to_rads(s.frame.rate[2])), 11.5302, half_lsb_dph + 0.0001);
}

TEST(World, ClockCounterTimeTagAndTemperatures) {
  SimConfig c = SimConfig::defaults();
  World world(c);
  EXPECT_DOUBLE_EQ(world.sample_period_s(), 0.005);
  world.set_temperature(20.0, 0.25 / 60.0);  // +0.25 °C/min
  fogrig::sim::WorldSample s;
  for (int i = 0; i < 70000; ++i) s = world.step();
  EXPECT_EQ(world.samples(), 70000);
  EXPECT_EQ(s.index, 69999);
  EXPECT_EQ(s.frame.counter, 69999 % 65536);  // wraps
  EXPECT_EQ(s.frame.time_us, 69999u * 5000u);
  const double t_c = 20.0 + 0.25 / 60.0 * 69999 * 0.005;
  for (int g = 0; g < 4; ++g) {
    EXPECT_NEAR(daq::temp_counts_to_c(s.frame.temp[g]), t_c + c.imu.gyros[g].temp_offset_c, 1.0 / 256.0);
  }
  EXPECT_NEAR(world.state().temp_c, t_c + 0.25 / 60.0 * 0.005, 1e-9);
}

TEST(World, ReproducibleFromItsSeed) {
  World a(SimConfig::defaults()), b(SimConfig::defaults());
  SimConfig other_seed = SimConfig::defaults();
  other_seed.seed = 43;
  World c(other_seed);
  int differ = 0;
  for (int i = 0; i < 2000; ++i) {
    const auto sa = a.step(), sb = b.step(), sc = c.step();
    ASSERT_EQ(sa.frame, sb.frame) << "sample " << i;
    differ += sa.frame.rate != sc.frame.rate;
  }
  EXPECT_GT(differ, 1990);
}

// ARW only: the per-sample rates are white with σ = N/√T0. With n = 40000 samples the
// standard error of σ̂ is σ/√(2n) = 0.35 %; the tolerance is 2 % (≈ 5.7 standard errors), and
// the mean must be the Earth rate within 5 standard errors of the mean.
TEST(World, InjectedArwHasTheRightPerSampleVariance) {
  json j = {{"imu", {{"errors", false}}}};
  for (int g = 0; g < 4; ++g) {
    j["imu"]["gyros"][g] = {
        {"arw_deg_rth", 0.005 * (g + 1)}, {"bias_instability_dph", 0.0}, {"rrw_dph_rth", 0.0}};
  }
  World world(parse_sim_config(j));
  world.set_level_azimuth(units::deg_to_rad(30.0));
  const int n = 40000;
  double sum[4] = {}, sum2[4] = {}, truth[4] = {};
  for (int i = 0; i < n; ++i) {
    const auto s = world.step();
    for (int g = 0; g < 4; ++g) {
      const double r = daq::rate_counts_to_rads(s.frame.rate[g]);
      sum[g] += r;
      sum2[g] += r * r;
      truth[g] = s.true_rads[g];
    }
  }
  for (int g = 0; g < 4; ++g) {
    const double mean = sum[g] / n;
    const double sd = std::sqrt((sum2[g] - n * mean * mean) / (n - 1));
    const double expected = units::deg_rth_to_rad_rts(0.005 * (g + 1)) / std::sqrt(0.005);
    EXPECT_NEAR(sd / expected, 1.0, 0.02) << "gyro " << g + 1;
    EXPECT_NEAR(mean, truth[g], 5.0 * expected / std::sqrt(n)) << "gyro " << g + 1;
  }
}

TEST(World, ConstantErrorsShowAsTheyAreInjected) {
  // Bias only on gyro 1, scale factor only on gyro 3, magnetic sensitivity only on gyro 2.
  json j = json::parse(R"({"imu": {"noise": false, "errors": true, "gyros": [
      {"bias_dph": 0.8, "sf_ppm": 0, "asym_ppm": 0, "mag_dph_per_ut": 0, "mag_axial_dph_per_ut": 0, "thermal": {"preset": "none"}},
      {"bias_dph": 0, "sf_ppm": 0, "asym_ppm": 0, "mag_dph_per_ut": 0.1, "mag_dir_deg": 0, "mag_axial_dph_per_ut": 0, "thermal": {"preset": "none"}},
      {"bias_dph": 0, "sf_ppm": 1000, "asym_ppm": 0, "mag_dph_per_ut": 0, "mag_axial_dph_per_ut": 0, "thermal": {"preset": "none"}},
      {}]}})");
  World world(parse_sim_config(j));
  world.set_level_azimuth(0.0);
  const auto s = world.step();
  const double lsb = daq::rate_counts_to_rads(1);
  EXPECT_NEAR(daq::rate_counts_to_rads(s.frame.rate[0]) - s.true_rads[0], units::dph_to_rads(0.8), lsb);
  EXPECT_NEAR(daq::rate_counts_to_rads(s.frame.rate[2]), 1.001 * s.true_rads[2], lsb);
  // Gyro 2 (Y axis) with u = Z: the error is s·B_U; the shield divides it by 30.
  const double b_u_ut = units::tesla_to_ut(world.state().field_L_tesla.z());
  EXPECT_LT(b_u_ut, -40.0);  // the dipole at the paper's site: ≈ −44.5 µT (down)
  const double open = daq::rate_counts_to_rads(s.frame.rate[1]) - s.true_rads[1];
  EXPECT_NEAR(open, units::dph_to_rads(0.1 * b_u_ut), 2 * lsb);
  world.set_shielded(true);
  const auto sh = world.step();
  EXPECT_NEAR(daq::rate_counts_to_rads(sh.frame.rate[1]) - sh.true_rads[1], open / 30.0, 2 * lsb);
}

// A positive (right-hand about up) rotation makes ψ(t) = ψ0 − ω_t·t (docs/methods/conventions.md).
TEST(World, RotationAboutUpTurnsTheAzimuthBackwards) {
  World world(ideal_config(50.0480));
  world.set_level_azimuth(units::deg_to_rad(100.0));
  const double rate = units::dps_to_rads(10.0);
  world.set_rotation_rate(Vec3(0.0, 0.0, rate));
  fogrig::sim::WorldSample s;
  for (int i = 0; i < 1800; ++i) s = world.step();  // 9 s at 10 °/s = 90°
  const auto expected = fogrig::core::R_L_P_level(units::deg_to_rad(10.0));
  EXPECT_TRUE(world.state().R_L_P.isApprox(expected, 1e-9));
  EXPECT_NEAR(s.true_rads[2], rate + fogrig::core::earth_rate_L(world.config().site_si()).z(), 1e-12);
}

TEST(World, OverRangeSetsTheStatusBit) {
  World world(ideal_config(50.0));
  world.set_rotation_rate(Vec3(0.0, 0.0, units::dps_to_rads(12.0)));
  const auto s = world.step();
  EXPECT_EQ(s.frame.gyro_status[2], daq::kGyroValid | daq::kGyroOverRange);
  EXPECT_EQ(s.frame.gyro_status[0], daq::kGyroValid);
  EXPECT_FALSE(s.frame.healthy());
}

TEST(World, PreSampleHookDrivesTheState) {
  World world(ideal_config(50.0));
  world.set_pre_sample_hook([](std::int64_t n, double t_s, fogrig::sim::WorldState& st) {
    st.temp_c = 10.0 + t_s;
    (void)n;
  });
  world.step();
  const auto s = world.step();
  EXPECT_NEAR(s.temp_c[0], 10.005 + world.config().imu.gyros[0].temp_offset_c, 1e-12);
}
