// Earth magnetic field: the tilted dipole of docs/methods/ground.md §3 (the paper's model).
//
// B = B0·(R/r)³·(3 (m̂·r̂) r̂ − m̂), with m̂ the unit dipole moment, which points to the SOUTH
// geomagnetic pole (so the field points north on the magnetic equator and down near the north
// geomagnetic pole). The Earth is a sphere of radius R: a site's geodetic latitude is used as
// its spherical latitude (the paper does the same; the 0.19° geodetic–geocentric difference at
// 50° N moves the field by ~100 nT, far below the dipole model's own error against the real
// field). Pure functions, no state; thread-safe. Units: tesla, rad, m.
#pragma once

#include "core/earth.hpp"
#include "core/frames.hpp"

namespace fogrig::core {

struct DipoleModel {
  double pole_lat_rad = 0.0;         // north geomagnetic pole, latitude (north positive)
  double pole_lon_rad = 0.0;         // north geomagnetic pole, longitude (east positive)
  double b0_tesla = 0.0;             // field magnitude on the magnetic equator at r = R
  double earth_radius_m = 6371.2e3;  // reference radius R of the dipole
};

// The paper's dipole: pole 78.5° N, 69.1° W, B0 = 31 000 nT.
DipoleModel paper_dipole();

// Unit vector to the point at spherical latitude/longitude, in Earth-fixed (ECEF) axes.
Vec3 unit_ecef(double lat_rad, double lon_rad);

// R_E_L: columns are North, West, Up of the site in ECEF axes (v_E = R_E_L * v_L).
Mat3 R_E_L(const Site& site);

// Field (tesla) at the Earth-fixed position r_E (m, |r_E| > 0) in ECEF axes.
Vec3 dipole_field_E(const DipoleModel& model, const Vec3& r_E);

// Field (tesla) at the site in L = North–West–Up.
Vec3 dipole_field_L(const DipoleModel& model, const Site& site);

// Geomagnetic colatitude θm of the site (rad): angle between the site and the north pole.
double geomagnetic_colatitude_rad(const DipoleModel& model, const Site& site);

// Declination D (rad, east positive) of a field given in L: D = atan2(B_E, B_N), B_E = −B_W.
double declination_rad(const Vec3& field_L);
// Inclination I (rad, positive when the field points down).
double inclination_rad(const Vec3& field_L);

// The orbital-elements form of the dipole (the paper's formula, docs/methods/ground.md §3), in the orbital
// frame O: X along-track (direction of motion of a circular orbit), Y orbit normal (r × v), Z
// radial outward — at a site seen as a polar orbit through it (i = 90°, u = φ, node at the
// site's longitude) O is North–West–Up. With sin ξ, cos ξ = p̂·n̂ (ξ: inclination of the orbit to
// the magnetic equator) and η = atan2(sin φm sin i − cos φm cos i sin Ω_Σ, cos φm cos Ω_Σ),
// Ω_Σ = λ_node − λ_pole:
//   B_X = −B0 (R/r)³ sin ξ sin(u − η),  B_Y = B0 (R/r)³ cos ξ,  B_Z = −2 B0 (R/r)³ sin ξ cos(u − η).
// The paper prints B_X with a + sign and η with a plain arctan; no branch of η makes both of its
// signs right, so this is the corrected reading (tested against dipole_field_E).
struct OrbitPoint {
  double inclination_rad = 0.0;   // i
  double arg_latitude_rad = 0.0;  // u, from the ascending node
  double node_lon_rad = 0.0;      // Earth-fixed longitude of the ascending node now (Ω − θ_G(t))
  double radius_m = 0.0;          // r (> 0)
};
Vec3 dipole_field_orbital(const DipoleModel& model, const OrbitPoint& orbit);

// Position (m, ECEF) and the orbital frame R_E_O (columns X, Y, Z of O in ECEF) of an orbit point.
Vec3 orbit_position_E(const OrbitPoint& orbit);
Mat3 R_E_O(const OrbitPoint& orbit);

// Field in P for a level unit (Z_P up) with X_P at azimuth ψ (docs/methods/conventions.md).
Vec3 field_P_level(const Vec3& field_L, double azimuth_rad);

}  // namespace fogrig::core
