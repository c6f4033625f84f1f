#include "core/earth.hpp"

#include <cmath>

#include "core/units.hpp"

namespace fogrig::core {

Site kharkiv_site() { return Site{units::deg_to_rad(50.0480), units::deg_to_rad(36.2833), 150.0}; }

Vec3 earth_rate_L(const Site& site) {
  return Vec3(kEarthRateRadS * std::cos(site.lat_rad), 0.0, kEarthRateRadS * std::sin(site.lat_rad));
}

Vec3 earth_rate_P_level(const Site& site, double azimuth_rad) {
  return R_L_P_level(azimuth_rad).transpose() * earth_rate_L(site);
}

}  // namespace fogrig::core
