#include "sim/turntable_model.hpp"

#include <gtest/gtest.h>

#include <cmath>

namespace fogrig::sim {
namespace {

constexpr double kArcsecRad = 3.14159265358979323846 / 180.0 / 3600.0;

// Angle between two unit vectors, accurate for tiny angles.
double angle(const core::Vec3& a, const core::Vec3& b) { return std::atan2(a.cross(b).norm(), a.dot(b)); }

TurntableConfig ideal() {
  TurntableConfig c;
  c.position_noise_arcsec = 0;
  c.resolution_arcsec = 0;
  c.rate_stability_ppm = 0;
  c.wobble_arcsec = 0;
  c.axis_nonorthogonality_arcsec = 0;
  c.level_error_arcsec = {0, 0};
  return c;
}

TEST(TurntableModel, TrapezoidRespectsLimitsAndLandsExactly) {
  TurntableModelOptions o;
  o.profile = MotionProfile::trapezoidal;
  o.natural_freq_hz = 0;
  TurntableModel m(ideal(), 1, o);
  m.set_mode(1, AxisMode::position);
  m.set_rate_limit(AxisMode::position, 1, 20);
  m.set_acc_limit(AxisMode::position, 1, 10);
  m.demand_position(1, 90);
  double vmax = 0, amax = 0, t = 0;
  for (; t < 20; t += 0.001) {
    m.advance_to(t);
    vmax = std::max(vmax, std::abs(m.reference_rate_dps(1)));
    amax = std::max(amax, std::abs(m.reference_acc_dps2(1)));
  }
  EXPECT_LE(vmax, 20 + 1e-9);
  EXPECT_GT(vmax, 19.9);
  EXPECT_LE(amax, 10 + 1e-6);
  EXPECT_EQ(m.true_position_deg(1), 90.0);
  // 90° at 20°/s, 10°/s²: 2 s ramps + 2.5 s cruise = 6.5 s, then the 0.5 s dwell.
  TurntableModel m2(ideal(), 1, o);
  m2.set_mode(1, AxisMode::position);
  m2.set_rate_limit(AxisMode::position, 1, 20);
  m2.set_acc_limit(AxisMode::position, 1, 10);
  m2.demand_position(1, 90);
  double t_settle = -1;
  for (t = 0; t < 10; t += 0.001) {
    m2.advance_to(t);
    if (t_settle < 0 && m2.status(1).state == AxisState::settled) t_settle = t;
  }
  EXPECT_NEAR(t_settle, 7.0, 0.1);  // measured 7.076 s: the discrete landing adds ~76 ms
}

TEST(TurntableModel, SCurveBoundsJerkAndOvershootSettles) {
  TurntableModelOptions o;  // S-curve, follower with overshoot
  TurntableModel m(ideal(), 1, o);
  m.set_mode(1, AxisMode::position);
  m.set_acc_limit(AxisMode::position, 1, 50);
  m.demand_position(1, -120);
  double jerk = 0, prev_a = 0, overshoot = 0;
  for (double t = 0.001; t < 15; t += 0.001) {
    m.advance_to(t);
    jerk = std::max(jerk, std::abs(m.reference_acc_dps2(1) - prev_a) / 0.001);
    prev_a = m.reference_acc_dps2(1);
    overshoot = std::max(overshoot, -120 - m.true_position_deg(1));
  }
  EXPECT_LE(jerk, 2 * 50 / o.t_jerk_s * 1.05);  // the acceleration flips ±a: ≤ 2a / t_jerk
  EXPECT_GT(overshoot, 1e-4);                   // the follower overshoots the target...
  EXPECT_LT(overshoot, 0.5);
  EXPECT_EQ(m.status(1).state, AxisState::settled);  // ...and settles exactly
  EXPECT_NEAR(m.true_position_deg(1), -120.0, 1e-9);
}

TEST(TurntableModel, RateStabilityHasConfiguredPpm) {
  TurntableConfig c = ideal();
  c.rate_stability_ppm = 50;
  TurntableModelOptions o;
  o.natural_freq_hz = 0;
  o.profile = MotionProfile::trapezoidal;
  o.rate_noise_tau_s = 0.1;
  TurntableModel m(c, 7, o);
  m.set_mode(1, AxisMode::rate);
  m.demand_rate(1, 100);
  m.advance_to(5);
  double s = 0, s2 = 0;
  int n = 0;
  for (double t = 5; t < 65; t += 0.01, ++n) {
    m.advance_to(t);
    const double e = (m.true_rate_dps(1) / 100 - 1) * 1e6;
    s += e;
    s2 += e * e;
  }
  const double mean = s / n, rms = std::sqrt(s2 / n - mean * mean);
  EXPECT_NEAR(rms, 50, 10);
  EXPECT_LT(std::abs(mean), 10);
  EXPECT_EQ(m.status(1).state, AxisState::settled);
}

TEST(TurntableModel, IdealGeometryIsRzRx) {
  TurntableModelOptions o;
  o.natural_freq_hz = 0;
  TurntableModel m(ideal(), 1, o);
  for (int ax = 1; ax <= 2; ++ax) m.set_mode(ax, AxisMode::position);
  m.demand_position(1, 30);
  m.demand_position(2, -45);
  m.advance_to(20);
  const core::Mat3 want =
      core::rot_z(30 * 3.14159265358979323846 / 180) * core::rot_x(-45 * 3.14159265358979323846 / 180);
  EXPECT_LT((m.R_L_T() - want).norm(), 1e-12);
  m.set_mode(1, AxisMode::rate);
  m.demand_rate(1, 10);
  m.advance_to(40);
  // ω in T: rotation about L's up seen in T axes.
  const core::Vec3 w_L = m.R_L_T() * m.omega_T();
  EXPECT_LT((w_L - core::Vec3(0, 0, 10 * 3.14159265358979323846 / 180)).norm(),
            1e-9);  // rates by differencing
}

TEST(TurntableModel, GeometryErrorsHaveConfiguredMagnitudes) {
  TurntableConfig c = ideal();
  c.level_error_arcsec = {3, -4};  // tilt of the base: 5″
  TurntableModelOptions o;
  o.natural_freq_hz = 0;
  {
    TurntableModel m(c, 1, o);
    const double tilt = angle(m.R_L_T().col(2), core::Vec3::UnitZ());
    EXPECT_NEAR(tilt / kArcsecRad, 5.0, 1e-6);
  }
  c.level_error_arcsec = {0, 0};
  c.wobble_arcsec = 2;
  {
    TurntableModel m(c, 1, o);
    m.set_mode(1, AxisMode::position);
    for (double az : {0.0, 90.0, 200.0}) {
      m.demand_position(1, az);
      m.advance_to(m.time_s() + 30);
      const core::Vec3 z = m.R_L_T().col(2);
      EXPECT_NEAR(angle(z, core::Vec3::UnitZ()) / kArcsecRad, 2.0, 1e-6) << az;
    }
  }
  c.wobble_arcsec = 0;
  c.axis_nonorthogonality_arcsec = 6;
  {
    TurntableModel m(c, 1, o);
    m.set_mode(2, AxisMode::rate);
    m.demand_rate(2, 5);
    m.advance_to(10);
    // The inner axis in L is ω direction; its angle to the horizontal plane is δ.
    const core::Vec3 w_L = (m.R_L_T() * m.omega_T()).normalized();
    EXPECT_NEAR(std::asin(w_L.z()) / kArcsecRad, 6.0, 1e-4);
  }
}

TEST(TurntableModel, ReadbackNoiseAndResolution) {
  TurntableConfig c = ideal();
  c.position_noise_arcsec = 2;
  c.resolution_arcsec = 0.36;
  TurntableModel m(c, 3);
  double s2 = 0;
  const int n = 20000;
  for (int i = 0; i < n; ++i) {
    const double r = m.read_position_deg(1) * 3600;
    EXPECT_NEAR(std::remainder(r, 0.36), 0.0, 1e-6);
    s2 += r * r;
  }
  EXPECT_NEAR(std::sqrt(s2 / n), 2.0, 0.1);
}

TEST(TurntableModel, InterlockAndFaultsStopTheAxisAndRefuseMotion) {
  TurntableModel m(ideal(), 1);
  m.set_mode(1, AxisMode::rate);
  m.demand_rate(1, 50);
  m.advance_to(5);
  EXPECT_NEAR(m.true_rate_dps(1), 50, 1e-6);
  m.interlock_open(1);
  EXPECT_EQ(m.mode(1), AxisMode::off);
  EXPECT_EQ(m.status_byte() & 0x40, 0x40);
  m.advance_to(7);
  EXPECT_NEAR(m.true_rate_dps(1), 0, 1e-6);
  try {
    m.set_mode(1, AxisMode::rate);
    FAIL();
  } catch (const TableCommandError& e) {
    EXPECT_EQ(e.code(), TableErrc::interlock_open);
  }
  m.interlock_close(1);
  m.set_mode(1, AxisMode::position);
  m.arm_fault(1, 42, 0.5);
  m.demand_position(1, 100);
  m.advance_to(7.4);
  EXPECT_EQ(m.status(1).state, AxisState::moving);
  m.advance_to(7.6);
  EXPECT_EQ(m.status(1).state, AxisState::fault);
  EXPECT_EQ(m.status(1).code, 42);
  EXPECT_EQ(m.status_byte() & 1, 1);
  EXPECT_THROW(m.interlock_close(1), TableCommandError);
  m.interlock_reset(1);
  m.interlock_close(1);
  EXPECT_EQ(m.status_byte(), 0);
  EXPECT_THROW(m.demand_position(1, 500), TableCommandError);
  EXPECT_THROW(m.demand_position(3, 5), TableCommandError);
}

}  // namespace
}  // namespace fogrig::sim
