#include "core/geomagnetic.hpp"

#include <gtest/gtest.h>

#include <cmath>
#include <random>

#include "core/units.hpp"

namespace fogrig::core {
namespace {

using units::deg_to_rad;
using units::nt_to_tesla;
using units::rad_to_deg;
using units::tesla_to_nt;

TEST(Geomagnetic, PaperSiteFiguresFromTheVectorDipole) {
  // docs/methods/ground.md §3: the vector dipole gives ≈ B_N 20 760, B_W 5 960, B_U −44 470 nT at Kharkiv.
  const Vec3 b = dipole_field_L(paper_dipole(), kharkiv_site());
  EXPECT_NEAR(tesla_to_nt(b.x()), 20760.0, 15.0);
  EXPECT_NEAR(tesla_to_nt(b.y()), 5960.0, 15.0);
  EXPECT_NEAR(tesla_to_nt(b.z()), -44470.0, 15.0);
  // Declination ≈ 16° W; inclination atan(44 470 / 21 600) ≈ 64.1° down.
  EXPECT_NEAR(rad_to_deg(declination_rad(b)), -16.0, 0.1);
  EXPECT_NEAR(rad_to_deg(inclination_rad(b)), 64.09, 0.05);
}

TEST(Geomagnetic, KnownDiscrepancyWithThePapersPrintedFigures) {
  // The paper prints B0x = 21 846.0, B0y = 5 967.0, B0z = −42 340.0 nT. Our model does NOT
  // reproduce them: it is off by ~1 100 nT north and ~2 100 nT up. The printed numbers come
  // from a variant of its η formula, η = atan(cos φm cos Ωm / sin φm) with Ωm in place of Ω_Σ,
  // which this test reproduces to ~10 nT — recorded here, deliberately not adopted.
  const Vec3 b = dipole_field_L(paper_dipole(), kharkiv_site());
  EXPECT_GT(std::abs(tesla_to_nt(b.x()) - 21846.0), 1000.0);
  EXPECT_GT(std::abs(tesla_to_nt(b.z()) + 42340.0), 2000.0);

  const double b0 = 31000.0, pm = deg_to_rad(78.5), om = deg_to_rad(69.1);
  const double lam = deg_to_rad(36.0 + 17.0 / 60.0), u = deg_to_rad(50.0 + 3.0 / 60.0);
  const double os = om + lam;  // i = 90°
  const double sin_xi = std::sqrt(1.0 - std::pow(std::cos(pm) * std::sin(os), 2));
  const double eta_variant = std::atan(std::cos(pm) * std::cos(om) / std::sin(pm));
  EXPECT_NEAR(b0 * sin_xi * std::sin(u - eta_variant), 21846.0, 10.0);
  EXPECT_NEAR(b0 * std::sqrt(1.0 - sin_xi * sin_xi), 5967.0, 10.0);
  EXPECT_NEAR(-2.0 * b0 * sin_xi * std::cos(u - eta_variant), -42340.0, 10.0);
}

TEST(Geomagnetic, DipoleLimits) {
  DipoleModel m = paper_dipole();
  m.pole_lat_rad = units::kPi / 2.0;  // axial dipole
  Site equator{0.0, deg_to_rad(10.0), 0.0};
  Vec3 b = dipole_field_L(m, equator);
  EXPECT_NEAR(tesla_to_nt(b.x()), 31000.0, 1e-6);  // north, magnitude B0
  EXPECT_NEAR(b.y(), 0.0, 1e-15);
  EXPECT_NEAR(b.z(), 0.0, 1e-15);
  Site pole{units::kPi / 2.0, 0.0, 0.0};
  b = dipole_field_L(m, pole);
  EXPECT_NEAR(tesla_to_nt(b.z()), -62000.0, 1e-6);  // down, 2·B0
  EXPECT_NEAR(geomagnetic_colatitude_rad(m, pole), 0.0, 1e-7);
  // Height: (R/r)³.
  Site high = equator;
  high.height_m = m.earth_radius_m;  // r = 2R
  EXPECT_NEAR(tesla_to_nt(dipole_field_L(m, high).x()), 31000.0 / 8.0, 1e-6);
  EXPECT_THROW(dipole_field_E(m, Vec3::Zero()), std::invalid_argument);
}

TEST(Geomagnetic, HorizontalAndVerticalFromColatitude) {
  // H = B0 sin θm, Z = −2 B0 cos θm (docs/methods/ground.md §3), for random sites.
  std::mt19937_64 rng(7);
  std::uniform_real_distribution<double> lat(-1.5, 1.5), lon(-3.1, 3.1);
  const DipoleModel m = paper_dipole();
  for (int k = 0; k < 50; ++k) {
    const Site s{lat(rng), lon(rng), 0.0};
    const Vec3 b = dipole_field_L(m, s);
    const double th = geomagnetic_colatitude_rad(m, s);
    EXPECT_NEAR(b.head<2>().norm(), m.b0_tesla * std::sin(th), 1e-15);
    EXPECT_NEAR(b.z(), -2.0 * m.b0_tesla * std::cos(th), 1e-15);
  }
}

TEST(Geomagnetic, OrbitalElementsFormAgreesWithTheVectorFormula) {
  std::mt19937_64 rng(11);
  std::uniform_real_distribution<double> inc(0.0, units::kPi), ang(-units::kPi, units::kPi), alt(0.0, 2e6);
  const DipoleModel m = paper_dipole();
  for (int k = 0; k < 200; ++k) {
    const OrbitPoint o{inc(rng), ang(rng), ang(rng), m.earth_radius_m + alt(rng)};
    const Vec3 expected = R_E_O(o).transpose() * dipole_field_E(m, orbit_position_E(o));
    const Vec3 got = dipole_field_orbital(m, o);
    EXPECT_LT((got - expected).norm(), nt_to_tesla(1e-6)) << "case " << k;
  }
  // At a site, a polar orbit through it has O = NWU.
  const Site s = kharkiv_site();
  const OrbitPoint o{units::kPi / 2.0, s.lat_rad, s.lon_rad, m.earth_radius_m + s.height_m};
  EXPECT_LT((dipole_field_orbital(m, o) - dipole_field_L(m, s)).norm(), nt_to_tesla(1e-6));
}

TEST(Geomagnetic, FieldInP) {
  const Vec3 b_L(2e-5, 6e-6, -4e-5);
  const Vec3 b0 = field_P_level(b_L, 0.0);
  EXPECT_NEAR((b0 - b_L).norm(), 0.0, 1e-20);
  // X_P at azimuth 90° (East): B_X = B_E = −B_W, B_Y = B_N (Y_P points North).
  const Vec3 b90 = field_P_level(b_L, units::kPi / 2.0);
  EXPECT_NEAR(b90.x(), -6e-6, 1e-18);
  EXPECT_NEAR(b90.y(), 2e-5, 1e-18);
}

}  // namespace
}  // namespace fogrig::core
