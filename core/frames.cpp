#include "core/frames.hpp"

#include <cmath>

namespace fogrig::core {

Mat3 skew(const Vec3& a) {
  Mat3 m;
  m << 0.0, -a.z(), a.y(),  //
      a.z(), 0.0, -a.x(),   //
      -a.y(), a.x(), 0.0;
  return m;
}

Quat quat_exp(const Vec3& rotvec) {
  const double angle = rotvec.norm();
  const double half = 0.5 * angle;
  double s;  // sin(half)/angle
  if (angle < 1e-8) {
    s = 0.5 - angle * angle / 48.0;  // Taylor: sin(x/2)/x = 1/2 - x²/48 + ...
  } else {
    s = std::sin(half) / angle;
  }
  return Quat(std::cos(half), s * rotvec.x(), s * rotvec.y(), s * rotvec.z());
}

Vec3 quat_log(const Quat& q_in) {
  Quat q = q_in;
  if (q.w() < 0.0) q.coeffs() = -q.coeffs();  // same rotation, angle in [0, π]
  const Vec3 v = q.vec();
  const double sn = v.norm();
  if (sn < 1e-8) {
    return v * (2.0 / q.w()) * (1.0 - sn * sn / (3.0 * q.w() * q.w()));
  }
  const double angle = 2.0 * std::atan2(sn, q.w());
  return v * (angle / sn);
}

Quat integrate_body_rate(const Quat& q, const Vec3& omega_P, double dt_s) {
  Quat r = q * quat_exp(omega_P * dt_s);
  r.normalize();
  return r;
}

Vec3 lab_direction(double azimuth_rad, double elevation_rad) {
  const double ce = std::cos(elevation_rad);
  return {ce * std::cos(azimuth_rad), -ce * std::sin(azimuth_rad), std::sin(elevation_rad)};
}

Mat3 R_L_P_level(double azimuth_rad) {
  const double c = std::cos(azimuth_rad);
  const double s = std::sin(azimuth_rad);
  Mat3 r;
  // Columns: X_P, Y_P, Z_P in NWU. East is −W, so azimuth ψ is (cos ψ, −sin ψ, 0).
  r << c, s, 0.0,  //
      -s, c, 0.0,  //
      0.0, 0.0, 1.0;
  return r;
}

Mat3 rot_x(double a) { return Eigen::AngleAxisd(a, Vec3::UnitX()).toRotationMatrix(); }
Mat3 rot_y(double a) { return Eigen::AngleAxisd(a, Vec3::UnitY()).toRotationMatrix(); }
Mat3 rot_z(double a) { return Eigen::AngleAxisd(a, Vec3::UnitZ()).toRotationMatrix(); }

}  // namespace fogrig::core
