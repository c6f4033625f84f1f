// Earth rate at a site, in the local level frame L = North–West–Up (docs/methods/conventions.md).
#pragma once

#include "core/frames.hpp"

namespace fogrig::core {

// ω_E (rad/s), WGS-84 / IERS value.
inline constexpr double kEarthRateRadS = 7.2921151467e-5;

struct Site {
  double lat_rad = 0.0;  // geodetic latitude, north positive
  double lon_rad = 0.0;  // longitude, east positive
  double height_m = 0.0;
};

// The paper's test site, Kharkiv: φ = 50.0480°, λ = 36.2833°, 150 m.
Site kharkiv_site();

// Earth rate in L (rad/s): (ω_E cos φ, 0, ω_E sin φ).
Vec3 earth_rate_L(const Site& site);

// Earth-rate projections on the P axes of a level unit (Z_P up) at azimuth ψ:
// (Ω_N cos ψ, Ω_N sin ψ, Ω_U), rad/s.
Vec3 earth_rate_P_level(const Site& site, double azimuth_rad);

}  // namespace fogrig::core
