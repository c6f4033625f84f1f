#include "core/earth.hpp"

#include <gtest/gtest.h>

#include <cmath>

#include "core/units.hpp"

namespace fogrig::core {
namespace {

TEST(Earth, RateMagnitudeIsPaperValue) { EXPECT_NEAR(units::rads_to_dph(kEarthRateRadS), 15.041068, 1e-6); }

TEST(Earth, VerticalReferenceAtKharkiv) {
  // docs/methods/conventions.md: ω* = ω_E sin φ = 11.5302 °/h (the paper prints 11.530190).
  const Vec3 w = earth_rate_L(kharkiv_site());
  // 11.53022 at φ = 50.0480°; the paper's 11.530190 differs in the 5th decimal (its ω_E or φ rounding).
  EXPECT_NEAR(units::rads_to_dph(w.z()), 11.5302, 5e-5);
  EXPECT_DOUBLE_EQ(w.y(), 0.0);
}

TEST(Earth, LevelProjectionsFollowAzimuthConvention) {
  const Site site = kharkiv_site();
  const double omega_n = kEarthRateRadS * std::cos(site.lat_rad);
  for (double psi_deg : {0.0, 15.0, 90.0, 137.0, 180.0, 270.0, 359.0}) {
    const double psi = units::deg_to_rad(psi_deg);
    const Vec3 w = earth_rate_P_level(site, psi);
    EXPECT_NEAR(w.x(), omega_n * std::cos(psi), 1e-18) << psi_deg;
    EXPECT_NEAR(w.y(), omega_n * std::sin(psi), 1e-18) << psi_deg;
    EXPECT_NEAR(w.z(), kEarthRateRadS * std::sin(site.lat_rad), 1e-18) << psi_deg;
  }
}

}  // namespace
}  // namespace fogrig::core
