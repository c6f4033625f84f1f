#include "sim/orbital/orbital_spacecraft.hpp"

#include <Eigen/Dense>
#include <algorithm>
#include <cmath>
#include <numbers>
#include <stdexcept>

namespace fogrig::sim::orbital {

namespace {
constexpr double kTwoPi = 2.0 * std::numbers::pi;

Eigen::Vector4d qdot(const Eigen::Vector4d& q, const Vec3& w) {
  // ½ q ∘ (0, ω) with q = (w, v): (−v·ω, w ω + v × ω) / 2
  const Vec3 v = q.tail<3>();
  Eigen::Vector4d d;
  d(0) = -0.5 * v.dot(w);
  d.tail<3>() = 0.5 * (q(0) * w + v.cross(w));
  return d;
}
}  // namespace

SpacecraftParams SpacecraftParams::typical() {
  SpacecraftParams p;
  p.inertia_kgm2 = Vec3(300.0, 350.0, 400.0).asDiagonal();
  p.modes = {{0.35, 0.005, Vec3(0.0, 6.0, 1.0)},
             {0.60, 0.005, Vec3(5.0, 0.0, 2.0)},
             {1.10, 0.010, Vec3(1.0, 2.0, 4.0)}};
  p.torque_limit_nm = 0.5;
  return p;
}

void SpacecraftParams::validate() const {
  Eigen::SelfAdjointEigenSolver<Mat3> es(0.5 * (inertia_kgm2 + inertia_kgm2.transpose()));
  if (es.eigenvalues().minCoeff() <= 0.0)
    throw std::invalid_argument("spacecraft: inertia_kgm2 is not positive definite");
  Mat3 hub = inertia_kgm2;
  for (const auto& m : modes) {
    if (!(m.freq_hz > 0.0)) throw std::invalid_argument("spacecraft: flex mode freq_hz must be > 0");
    if (m.damping < 0.0) throw std::invalid_argument("spacecraft: flex mode damping must be >= 0");
    hub -= m.coupling * m.coupling.transpose();
  }
  Eigen::SelfAdjointEigenSolver<Mat3> eh(0.5 * (hub + hub.transpose()));
  if (eh.eigenvalues().minCoeff() <= 0.0)
    throw std::invalid_argument(
        "spacecraft: flex coupling too large (hub inertia I - L*L^T not positive definite)");
  if (!(torque_limit_nm > 0.0)) throw std::invalid_argument("spacecraft: torque_limit_nm must be > 0");
}

Spacecraft::Spacecraft(SpacecraftParams params) : p_(std::move(params)) {
  p_.validate();
  const auto n = static_cast<Eigen::Index>(p_.modes.size());
  L_.resize(3, n);
  k_.resize(n);
  c_.resize(n);
  for (Eigen::Index j = 0; j < n; ++j) {
    const auto& m = p_.modes[static_cast<std::size_t>(j)];
    const double om = kTwoPi * m.freq_hz;
    L_.col(j) = m.coupling;
    k_(j) = 2.0 * m.damping * om;
    c_(j) = om * om;
  }
  const Mat3 hub = p_.inertia_kgm2 - L_ * L_.transpose();
  hub_inertia_inv_ = hub.inverse();
}

SpacecraftState Spacecraft::initial_state(const Quat& q_I_B) const {
  SpacecraftState s;
  s.q_I_B = q_I_B.normalized();
  s.x = Eigen::VectorXd::Zero(static_cast<Eigen::Index>(p_.modes.size()));
  s.xdot = s.x;
  return s;
}

Spacecraft::Deriv Spacecraft::derivative(const Eigen::Vector4d& q, const Vec3& w, const Eigen::VectorXd& x,
                                         const Eigen::VectorXd& xd, const Vec3& m) const {
  Deriv d;
  d.dq = qdot(q, w);
  // (I − L Lᵀ) ω̇ = M − ω × I ω + L (K ẋ + C x)
  const Eigen::VectorXd modal = k_.cwiseProduct(xd) + c_.cwiseProduct(x);
  Vec3 rhs = m - w.cross(p_.inertia_kgm2 * w);
  if (modal.size() > 0) rhs += L_ * modal;
  d.domega = hub_inertia_inv_ * rhs;
  d.dx = xd;
  // ẍ = Q ω̇ − K ẋ − C x with Q = −Lᵀ
  if (modal.size() > 0)
    d.dxdot = -(L_.transpose() * d.domega) - modal;
  else
    d.dxdot = Eigen::VectorXd();
  return d;
}

Vec3 Spacecraft::step(SpacecraftState& s, const Vec3& torque_nm, double dt_s) const {
  const Eigen::Vector4d q0(s.q_I_B.w(), s.q_I_B.x(), s.q_I_B.y(), s.q_I_B.z());
  const Deriv k1 = derivative(q0, s.omega_B, s.x, s.xdot, torque_nm);
  const double h = 0.5 * dt_s;
  const Vec3 w2 = s.omega_B + h * k1.domega;
  const Deriv k2 = derivative(q0 + h * k1.dq, w2, s.x + h * k1.dx, s.xdot + h * k1.dxdot, torque_nm);
  const Vec3 w3 = s.omega_B + h * k2.domega;
  const Deriv k3 = derivative(q0 + h * k2.dq, w3, s.x + h * k2.dx, s.xdot + h * k2.dxdot, torque_nm);
  const Vec3 w4 = s.omega_B + dt_s * k3.domega;
  const Deriv k4 = derivative(q0 + dt_s * k3.dq, w4, s.x + dt_s * k3.dx, s.xdot + dt_s * k3.dxdot, torque_nm);
  const double c = dt_s / 6.0;
  const Vec3 w_start = s.omega_B;
  Eigen::Vector4d q = q0 + c * (k1.dq + 2.0 * k2.dq + 2.0 * k3.dq + k4.dq);
  q.normalize();
  s.q_I_B = Quat(q(0), q(1), q(2), q(3));
  s.omega_B += c * (k1.domega + 2.0 * k2.domega + 2.0 * k3.domega + k4.domega);
  if (s.x.size() > 0) {
    s.x += c * (k1.dx + 2.0 * k2.dx + 2.0 * k3.dx + k4.dx);
    s.xdot += c * (k1.dxdot + 2.0 * k2.dxdot + 2.0 * k3.dxdot + k4.dxdot);
  }
  // Simpson: (ω0 + 4 ω_mid + ω1) / 6, ω_mid from the two midpoint stages.
  return (w_start + 2.0 * (w2 + w3) + s.omega_B) / 6.0;
}

double ManoeuvreProfile::slew_duration_s(double angle_rad, double rate_rads, double acc_rads2) {
  if (!(rate_rads > 0.0) || !(acc_rads2 > 0.0))
    throw std::invalid_argument("manoeuvre: rate and acceleration must be > 0");
  const double a = std::abs(angle_rad);
  const double t_acc = rate_rads / acc_rads2;
  if (a <= rate_rads * t_acc) return 2.0 * std::sqrt(a / acc_rads2);  // triangular
  return a / rate_rads + t_acc;
}

ManoeuvreProfile::ManoeuvreProfile(const Quat& q_start, std::vector<ManoeuvreSegment> segments)
    : segs_(std::move(segments)) {
  double t = 0.0;
  Quat q = q_start.normalized();
  for (auto& s : segs_) {
    if (s.kind == ManoeuvreSegment::Kind::slew) {
      if (s.axis_B.norm() < 1e-9) throw std::invalid_argument("manoeuvre: slew axis is zero");
      s.axis_B.normalize();
      s.duration_s = slew_duration_s(s.angle_rad, s.rate_rads, s.acc_rads2);
    } else if (s.duration_s < 0.0) {
      throw std::invalid_argument("manoeuvre: hold duration must be >= 0");
    }
    starts_.push_back(t);
    q_starts_.push_back(q);
    t += s.duration_s;
    if (s.kind == ManoeuvreSegment::Kind::slew) q = (q * core::quat_exp(s.axis_B * s.angle_rad)).normalized();
  }
  starts_.push_back(t);
  q_starts_.push_back(q);
}

Reference ManoeuvreProfile::at(double t_s) const {
  Reference r;
  if (segs_.empty()) return r;
  const auto it = std::upper_bound(starts_.begin(), starts_.end() - 1, t_s);
  int i = static_cast<int>(it - starts_.begin()) - 1;
  if (i < 0) i = 0;
  if (t_s >= starts_.back()) {
    r.q_I_R = q_starts_.back();
    r.segment = static_cast<int>(segs_.size()) - 1;
    return r;
  }
  const auto ui = static_cast<std::size_t>(i);
  const auto& s = segs_[ui];
  r.segment = i;
  r.q_I_R = q_starts_[ui];
  if (s.kind == ManoeuvreSegment::Kind::hold) return r;
  const double tau = t_s - starts_[ui];
  const double sign = s.angle_rad < 0.0 ? -1.0 : 1.0;
  const double a = std::abs(s.angle_rad);
  double t_acc = s.rate_rads / s.acc_rads2;
  double w_peak = s.rate_rads;
  if (a <= s.rate_rads * t_acc) {
    t_acc = std::sqrt(a / s.acc_rads2);
    w_peak = s.acc_rads2 * t_acc;
  }
  const double T = s.duration_s;
  double theta = 0.0, w = 0.0, alpha = 0.0;
  if (tau < t_acc) {
    alpha = s.acc_rads2;
    w = alpha * tau;
    theta = 0.5 * alpha * tau * tau;
  } else if (tau < T - t_acc) {
    w = w_peak;
    theta = 0.5 * w_peak * t_acc + w_peak * (tau - t_acc);
  } else {
    const double rem = std::max(0.0, T - tau);
    alpha = -s.acc_rads2;
    w = s.acc_rads2 * rem;
    theta = a - 0.5 * s.acc_rads2 * rem * rem;
  }
  r.q_I_R = (q_starts_[ui] * core::quat_exp(s.axis_B * (sign * theta))).normalized();
  r.omega_R = s.axis_B * (sign * w);
  r.alpha_R = s.axis_B * (sign * alpha);
  return r;
}

Vec3 AttitudeController::torque(const SpacecraftParams& sc, const SpacecraftState& s,
                                const Reference& ref) const {
  Quat qe = ref.q_I_R.conjugate() * s.q_I_B;
  if (qe.w() < 0.0) qe.coeffs() = -qe.coeffs();
  const Mat3 R_B_R = qe.conjugate().toRotationMatrix();
  const Vec3 w_ref_B = R_B_R * ref.omega_R;
  const Vec3 a_ref_B = R_B_R * ref.alpha_R;
  const double kp = bandwidth_rads * bandwidth_rads;
  const double kd = 2.0 * damping * bandwidth_rads;
  const Vec3 acc = a_ref_B - kp * 2.0 * qe.vec() - kd * (s.omega_B - w_ref_B);
  Vec3 m = sc.inertia_kgm2 * acc + s.omega_B.cross(sc.inertia_kgm2 * s.omega_B);
  for (int k = 0; k < 3; ++k) m(k) = std::clamp(m(k), -sc.torque_limit_nm, sc.torque_limit_nm);
  return m;
}

}  // namespace fogrig::sim::orbital
