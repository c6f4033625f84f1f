#include "procedures/pipelines/orbital_observer.hpp"

#include <Eigen/Dense>
#include <cmath>
#include <stdexcept>

namespace fogrig::pipelines::orbital {

ObserverGains ObserverGains::from_settling(double settle_s, double zeta) {
  if (!(settle_s > 0.0)) throw std::invalid_argument("observer: settle_s must be > 0");
  if (!(zeta > 0.0)) throw std::invalid_argument("observer: zeta must be > 0");
  ObserverGains g;
  g.zeta = zeta;
  g.omega_n = 4.0 / (zeta * settle_s);
  g.K_B = 4.0 * zeta * g.omega_n;
  g.K_U = 2.0 * g.omega_n * g.omega_n;
  return g;
}

double predicted_drift_sigma(const ObserverGains& g, double arw_rad_rts, double st_sigma_rad,
                             double st_rate_hz) {
  // State (e, b̃): ė = −b̃ − k_b (e + v) + n_g, b̃̇ = k_u (e + v); k_b = K_B/2, k_u = K_U/2.
  const double kb = 0.5 * g.K_B, ku = 0.5 * g.K_U;
  Eigen::Matrix2d A;
  A << -kb, -1.0, ku, 0.0;
  const Eigen::Vector2d g1(1.0, 0.0), g2(-kb, ku);
  const double R = st_rate_hz > 0.0 ? st_sigma_rad * st_sigma_rad / st_rate_hz : 0.0;
  const Eigen::Matrix2d Q = arw_rad_rts * arw_rad_rts * g1 * g1.transpose() + R * g2 * g2.transpose();
  // A P + P Aᵀ + Q = 0  ⇔  (I⊗A + A⊗I) vec(P) = −vec(Q)
  Eigen::Matrix4d K = Eigen::Matrix4d::Zero();
  const Eigen::Matrix2d I = Eigen::Matrix2d::Identity();
  for (int i = 0; i < 2; ++i)
    for (int j = 0; j < 2; ++j) {
      K.block<2, 2>(2 * i, 2 * j) += I(i, j) * A;  // I ⊗ A
      K.block<2, 2>(2 * i, 2 * j) += A(i, j) * I;  // A ⊗ I
    }
  Eigen::Vector4d q;
  q << Q(0, 0), Q(1, 0), Q(0, 1), Q(1, 1);
  const Eigen::Vector4d p = K.fullPivLu().solve(-q);
  return std::sqrt(std::max(0.0, p(3)));
}

DriftObserver::DriftObserver(const ObserverGains& g, const core::Quat& q0, const core::Vec3& drift0)
    : g_(g), q_(q0.normalized()), drift_(drift0) {}

void DriftObserver::propagate(const core::Vec3& omega_meas_rads, double dt_s) {
  q_ = core::integrate_body_rate(q_, omega_meas_rads - drift_, dt_s);
}

core::Vec3 DriftObserver::correct(const core::Quat& q_star, double dt_s, bool update_drift) {
  core::Quat dq = q_.conjugate() * q_star;
  if (dq.w() < 0.0) dq.coeffs() = -dq.coeffs();  // the short way round
  const core::Vec3 v = dq.vec();
  q_ = core::integrate_body_rate(q_, g_.K_B * v, dt_s);
  if (update_drift) drift_ -= g_.K_U * v * dt_s;
  return v;
}

}  // namespace fogrig::pipelines::orbital
