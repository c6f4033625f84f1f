#include "core/gyro_model.hpp"

#include <gtest/gtest.h>

#include <cmath>

#include "core/units.hpp"

namespace fogrig::core {
namespace {

TEST(GyroModel, NominalAxes) {
  const Misalignment none;
  EXPECT_LT((sensitive_axis(1, none) - Vec3::UnitX()).norm(), 1e-15);
  EXPECT_LT((sensitive_axis(2, none) - Vec3::UnitY()).norm(), 1e-15);
  EXPECT_LT((sensitive_axis(3, none) - Vec3::UnitZ()).norm(), 1e-15);
  EXPECT_LT((sensitive_axis(4, none) + Vec3(1, 1, 1).normalized()).norm(), 1e-15);
  // γ = 125°15′52″ to the arcsecond.
  EXPECT_NEAR(units::rad_to_deg(skew_gamma_rad()), 125.0 + 15.0 / 60 + 52.0 / 3600, 1.0 / 3600);
  EXPECT_THROW(sensitive_axis(5, none), std::out_of_range);
}

TEST(GyroModel, MisalignmentTiltsAxesAsMethodsSection6) {
  Misalignment m;
  m.d12 = units::arcsec_to_rad(30);
  m.d13 = units::arcsec_to_rad(-20);
  const Vec3 a1 = sensitive_axis(1, m);
  EXPECT_NEAR(a1.y(), m.d13, 1e-11);  // normalisation: second order in δ
  EXPECT_NEAR(a1.z(), -m.d12, 1e-11);
  m = {};
  m.d43 = units::arcsec_to_rad(60);
  const Vec3 a4 = sensitive_axis(4, m);
  EXPECT_NEAR(std::atan2(a4.y(), a4.x()) - (-3.0 * units::kPi / 4.0), m.d43, 1e-12);
}

TEST(GyroModel, OutputCombinesScaleFactorAsymmetryBias) {
  GyroErrorModel e;
  e.bias_dph = 1.0;
  e.sf_ppm = 400;
  e.asym_ppm = 15;
  const Vec3 axis = Vec3::UnitZ();
  const Vec3 coil = coil_direction(3, axis, 0.0);
  EXPECT_NEAR(coil.dot(axis), 0.0, 1e-15);
  const double w = units::dps_to_rads(5.0);
  const double up = gyro_output_rads(e, axis, coil, Vec3(0, 0, w), Vec3::Zero(), 25.0, 0.0);
  const double down = gyro_output_rads(e, axis, coil, Vec3(0, 0, -w), Vec3::Zero(), 25.0, 0.0);
  const double b = units::dph_to_rads(1.0);
  EXPECT_NEAR(up, (1 + 415e-6) * w + b, 1e-15);
  EXPECT_NEAR(down, -(1 + 385e-6) * w + b, 1e-15);
}

TEST(GyroModel, MagneticSensitivityAlongCoilDirection) {
  GyroErrorModel e;
  e.mag_dph_per_ut = 0.004;
  e.mag_axial_dph_per_ut = 0.0002;
  const Vec3 axis = Vec3::UnitX();
  const Vec3 coil = coil_direction(1, axis, 30.0);
  const Vec3 field = units::ut_to_tesla(50.0) * coil;  // 50 µT in the coil direction
  EXPECT_NEAR(units::rads_to_dph(gyro_output_rads(e, axis, coil, Vec3::Zero(), field, 25, 0)), 0.2, 1e-12);
  const Vec3 axial = units::ut_to_tesla(50.0) * axis;
  EXPECT_NEAR(units::rads_to_dph(gyro_output_rads(e, axis, coil, Vec3::Zero(), axial, 25, 0)), 0.01, 1e-12);
}

TEST(GyroModel, ThermalPresets) {
  const ThermalModel none = ThermalModel::preset_model("none", 0);
  EXPECT_EQ(none.drift_dph(40, 0.25), 0.0);
  const ThermalModel b1 = ThermalModel::preset_model("batch1", 0);
  EXPECT_NE(b1.drift_dph(40, 0.0), b1.drift_dph(10, 0.0));  // temperature matters
  const ThermalModel b2 = ThermalModel::preset_model("batch2", 0);
  EXPECT_EQ(b2.drift_dph(40, 0.0), b2.drift_dph(10, 0.0));  // batch II: gradient only
  EXPECT_NE(b2.drift_dph(20, 0.25), b2.drift_dph(20, -0.25));
  EXPECT_THROW(ThermalModel::preset_model("batch3", 0), std::invalid_argument);
}

}  // namespace
}  // namespace fogrig::core
