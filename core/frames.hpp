// Frames and attitude. Rotation matrices R_a_b map b-coordinates into a: v_L = R_L_P * v_P.
// Quaternions are Hamilton, scalar first (Eigen::Quaterniond(w, x, y, z)); q_L_P rotates P
// into L, and its kinematics are q̇ = ½ q ∘ (0, ω_P) with ω in body (P) axes.
//
// Frames: L = local level North–West–Up (NWU); P = instrument (IMU body) frame.
#pragma once

#include <Eigen/Core>
#include <Eigen/Geometry>

namespace fogrig::core {

using Vec3 = Eigen::Vector3d;
using Mat3 = Eigen::Matrix3d;
using Quat = Eigen::Quaterniond;

// Cross-product matrix: skew(a) * b == a.cross(b).
Mat3 skew(const Vec3& a);

// Rotation vector (axis·angle, rad) -> unit quaternion, with a small-angle branch.
Quat quat_exp(const Vec3& rotvec);
// Unit quaternion -> rotation vector (rad), angle in [0, π], small-angle branch.
Vec3 quat_log(const Quat& q);

// One step of q̇ = ½ q ∘ (0, ω): q ← q ∘ exp(ω·dt) with ω constant over dt (rad/s, s).
Quat integrate_body_rate(const Quat& q, const Vec3& omega_P, double dt_s);

// Attitude of a level unit, Z_P up, X_P at azimuth ψ (clockwise from North towards East,
// docs/methods/conventions.md). Then Y_P points to azimuth ψ − 90°.
Mat3 R_L_P_level(double azimuth_rad);

// A direction in L (NWU, unit length) from its azimuth (clockwise from North towards East) and
// its elevation above the horizontal (rad): (cos e cos ψ, −cos e sin ψ, sin e).
Vec3 lab_direction(double azimuth_rad, double elevation_rad);

// Elementary rotations about the coordinate axes by angle a (right hand, rad): R * v rotates v.
Mat3 rot_x(double a);
Mat3 rot_y(double a);
Mat3 rot_z(double a);

}  // namespace fogrig::core
