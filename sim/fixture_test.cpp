// The fixture faces: the mounting convention of architecture.md, against pipelines::R_L_P_setup.
#include "sim/fixture.hpp"

#include <gtest/gtest.h>

#include <cmath>

#include "core/units.hpp"
#include "procedures/pipelines/segment_data.hpp"

namespace fogrig::sim {
namespace {

constexpr FixtureSetup kSetups[] = {FixtureSetup::z_up, FixtureSetup::x_up, FixtureSetup::y_up};

pipelines::Setup to_pipelines(FixtureSetup s) { return pipelines::parse_setup(to_string(s)); }

TEST(Fixture, ParsesExactlyTheSetupVocabulary) {
  EXPECT_EQ(parse_fixture_setup("Z"), FixtureSetup::z_up);
  EXPECT_EQ(parse_fixture_setup("X"), FixtureSetup::x_up);
  EXPECT_EQ(parse_fixture_setup("Y"), FixtureSetup::y_up);
  EXPECT_FALSE(parse_fixture_setup("z"));
  EXPECT_FALSE(parse_fixture_setup("W"));
  EXPECT_FALSE(parse_fixture_setup(""));
  for (auto s : kSetups) EXPECT_EQ(parse_fixture_setup(to_string(s)), s);
}

TEST(Fixture, SetupAttitudesAreTheContractsAxes) {
  const double psi = units::deg_to_rad(30.0);
  const core::Vec3 up = core::Vec3::UnitZ();
  // Azimuth 30°: north·cos − west·sin... X_P at ψ points to (cos 30°, −sin 30°, 0) in NWU.
  const core::Vec3 at_psi(std::cos(psi), -std::sin(psi), 0);
  const core::Vec3 at_psi_m90(std::cos(psi - M_PI / 2), -std::sin(psi - M_PI / 2), 0);
  const core::Mat3 z = setup_attitude(FixtureSetup::z_up, psi);
  EXPECT_TRUE(z.col(0).isApprox(at_psi, 1e-15));
  EXPECT_TRUE(z.col(1).isApprox(at_psi_m90, 1e-15));
  EXPECT_TRUE(z.col(2).isApprox(up, 1e-15));
  const core::Mat3 x = setup_attitude(FixtureSetup::x_up, psi);
  EXPECT_TRUE(x.col(0).isApprox(up, 1e-15));
  EXPECT_TRUE(x.col(1).isApprox(at_psi, 1e-15));
  EXPECT_TRUE(x.col(2).isApprox(at_psi_m90, 1e-15));
  const core::Mat3 y = setup_attitude(FixtureSetup::y_up, psi);
  EXPECT_TRUE(y.col(2).isApprox(at_psi, 1e-15));
  EXPECT_TRUE(y.col(1).isApprox(up, 1e-15));
  EXPECT_TRUE(y.col(0).isApprox(at_psi_m90, 1e-15));
  for (auto s : kSetups) {
    const core::Mat3 r = setup_attitude(s, psi);
    EXPECT_NEAR(r.determinant(), 1.0, 1e-14) << to_string(s);  // right-handed
    EXPECT_TRUE((r * up_axis_P(s)).isApprox(up, 1e-15)) << to_string(s);
  }
  // Z up is the level attitude of core (docs/methods/conventions.md).
  EXPECT_TRUE(z.isApprox(core::R_L_P_level(psi), 1e-15));
}

TEST(Fixture, TableTimesFaceIsThePipelinesAttitudeAtPsi0MinusTheta1) {
  for (double psi0_deg : {0.0, 30.0, -75.0, 200.0}) {
    for (double theta1_deg : {0.0, 45.0, 90.0, -135.0, 180.0, 317.5}) {
      const double theta1 = units::deg_to_rad(theta1_deg);
      const core::Mat3 R_L_T = core::rot_z(theta1);  // a perfect table at θ1 (θ2 = 0)
      const double psi_deg = fixture_azimuth_deg(theta1_deg, psi0_deg);
      for (auto s : kSetups) {
        const core::Mat3 got = R_L_T * R_T_P(s, units::deg_to_rad(psi0_deg));
        const core::Mat3 want = pipelines::R_L_P_setup(to_pipelines(s), units::deg_to_rad(psi_deg));
        EXPECT_LT((got - want).cwiseAbs().maxCoeff(), 1e-14)
            << to_string(s) << " psi0 " << psi0_deg << " theta1 " << theta1_deg;
      }
    }
  }
}

TEST(Fixture, AzimuthIsPsi0MinusTheta1Wrapped) {
  EXPECT_DOUBLE_EQ(fixture_azimuth_deg(0, 0), 0);
  EXPECT_DOUBLE_EQ(fixture_azimuth_deg(90, 0), 270);
  EXPECT_DOUBLE_EQ(fixture_azimuth_deg(-90, 30), 120);
  EXPECT_DOUBLE_EQ(fixture_azimuth_deg(400, 30), 350);
  EXPECT_DOUBLE_EQ(fixture_azimuth_deg(30, 30), 0);
}

}  // namespace
}  // namespace fogrig::sim
