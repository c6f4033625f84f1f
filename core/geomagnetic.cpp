#include "core/geomagnetic.hpp"

#include <algorithm>
#include <cmath>
#include <stdexcept>

#include "core/units.hpp"

namespace fogrig::core {

DipoleModel paper_dipole() {
  return DipoleModel{units::deg_to_rad(78.5), units::deg_to_rad(-69.1), units::nt_to_tesla(31000.0),
                     6371.2e3};
}

Vec3 unit_ecef(double lat_rad, double lon_rad) {
  return Vec3(std::cos(lat_rad) * std::cos(lon_rad), std::cos(lat_rad) * std::sin(lon_rad),
              std::sin(lat_rad));
}

Mat3 R_E_L(const Site& site) {
  const double sp = std::sin(site.lat_rad), cp = std::cos(site.lat_rad);
  const double sl = std::sin(site.lon_rad), cl = std::cos(site.lon_rad);
  Mat3 r;
  r.col(0) = Vec3(-sp * cl, -sp * sl, cp);  // North
  r.col(1) = Vec3(sl, -cl, 0.0);            // West = −East
  r.col(2) = Vec3(cp * cl, cp * sl, sp);    // Up
  return r;
}

Vec3 dipole_field_E(const DipoleModel& model, const Vec3& r_E) {
  const double r = r_E.norm();
  if (!(r > 0.0)) throw std::invalid_argument("dipole_field_E: position must not be the Earth's centre");
  const Vec3 rhat = r_E / r;
  const Vec3 m = -unit_ecef(model.pole_lat_rad, model.pole_lon_rad);  // towards the south pole
  const double scale = model.b0_tesla * std::pow(model.earth_radius_m / r, 3);
  return scale * (3.0 * m.dot(rhat) * rhat - m);
}

Vec3 dipole_field_L(const DipoleModel& model, const Site& site) {
  const Vec3 r_E = (model.earth_radius_m + site.height_m) * unit_ecef(site.lat_rad, site.lon_rad);
  return R_E_L(site).transpose() * dipole_field_E(model, r_E);
}

double geomagnetic_colatitude_rad(const DipoleModel& model, const Site& site) {
  const double c =
      unit_ecef(model.pole_lat_rad, model.pole_lon_rad).dot(unit_ecef(site.lat_rad, site.lon_rad));
  return std::acos(std::clamp(c, -1.0, 1.0));
}

double declination_rad(const Vec3& field_L) { return std::atan2(-field_L.y(), field_L.x()); }

double inclination_rad(const Vec3& field_L) { return std::atan2(-field_L.z(), field_L.head<2>().norm()); }

Vec3 field_P_level(const Vec3& field_L, double azimuth_rad) {
  return R_L_P_level(azimuth_rad).transpose() * field_L;
}

Vec3 dipole_field_orbital(const DipoleModel& model, const OrbitPoint& orbit) {
  if (!(orbit.radius_m > 0.0)) throw std::invalid_argument("dipole_field_orbital: radius_m must be > 0");
  const double pm = model.pole_lat_rad;
  const double i = orbit.inclination_rad;
  const double os = orbit.node_lon_rad - model.pole_lon_rad;
  const double cos_xi = std::sin(pm) * std::cos(i) + std::cos(pm) * std::sin(i) * std::sin(os);
  const double sin_xi = std::sqrt(std::max(0.0, 1.0 - cos_xi * cos_xi));
  const double eta = std::atan2(std::sin(pm) * std::sin(i) - std::cos(pm) * std::cos(i) * std::sin(os),
                                std::cos(pm) * std::cos(os));
  const double b = model.b0_tesla * std::pow(model.earth_radius_m / orbit.radius_m, 3);
  const double u = orbit.arg_latitude_rad;
  return Vec3(-b * sin_xi * std::sin(u - eta), b * cos_xi, -2.0 * b * sin_xi * std::cos(u - eta));
}

Mat3 R_E_O(const OrbitPoint& orbit) {
  const double cl = std::cos(orbit.node_lon_rad), sl = std::sin(orbit.node_lon_rad);
  const double ci = std::cos(orbit.inclination_rad), si = std::sin(orbit.inclination_rad);
  const Vec3 node(cl, sl, 0.0);
  const Vec3 in_plane(-sl * ci, cl * ci, si);  // 90° ahead of the node in the orbit plane
  const double cu = std::cos(orbit.arg_latitude_rad), su = std::sin(orbit.arg_latitude_rad);
  const Vec3 z = cu * node + su * in_plane;
  const Vec3 x = -su * node + cu * in_plane;
  Mat3 r;
  r.col(0) = x;
  r.col(1) = z.cross(x);
  r.col(2) = z;
  return r;
}

Vec3 orbit_position_E(const OrbitPoint& orbit) { return orbit.radius_m * R_E_O(orbit).col(2); }

}  // namespace fogrig::core
