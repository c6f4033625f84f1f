// Spacecraft model for the in-orbit calibration simulation (docs/methods/orbital.md): attitude
// kinematics, rigid-body dynamics with flexible appendages, a PD attitude controller with
// reaction-wheel-like torque limits, and manoeuvre profiles.
//
//   Λ̇ = ½ Λ ∘ ω                       Λ = q_I_B (body B in inertial I), Hamilton, scalar first
//   I ω̇ + ω × (I ω) + L ẍ = M          M control torque (N·m), I inertia (kg·m²)
//   ẍ + K ẋ + C x = Q ω̇                x modal coordinates (√(kg)·m), K = diag(2ζ_j Ω_j),
//                                      C = diag(Ω_j²)
//
// L (3×n) holds the modal coupling columns; we take Q = −Lᵀ, the energy-consistent choice for
// a hub with cantilevered appendages (the hub's own inertia is I − L Lᵀ, which must be
// positive definite). Pure value types, no I/O; safe to use from one thread per object.
#pragma once

#include <string>
#include <vector>

#include "core/frames.hpp"

namespace fogrig::sim::orbital {

using core::Mat3;
using core::Quat;
using core::Vec3;

struct FlexMode {
  double freq_hz = 0.5;          // natural frequency Ω_j / 2π
  double damping = 0.005;        // ζ_j
  Vec3 coupling = Vec3::Zero();  // column j of L, √(kg)·m
};

struct SpacecraftParams {
  Mat3 inertia_kgm2 = Mat3::Identity();
  std::vector<FlexMode> modes;
  double torque_limit_nm = 0.5;  // per axis, as a reaction-wheel assembly

  // A ~500 kg satellite with two solar wings: I = diag(300, 350, 400) kg·m², three modes
  // (0.35 Hz and 0.6 Hz bending, 1.1 Hz torsion).
  static SpacecraftParams typical();
  // Throws std::invalid_argument naming the problem (inertia or hub inertia not positive
  // definite, non-positive frequency, torque limit ≤ 0).
  void validate() const;
};

struct SpacecraftState {
  Quat q_I_B = Quat::Identity();
  Vec3 omega_B = Vec3::Zero();  // rad/s, body axes
  Eigen::VectorXd x;            // modal coordinates
  Eigen::VectorXd xdot;
};

// Rigid-body + flexible dynamics integrated by classical RK4 with the torque held over dt.
class Spacecraft {
 public:
  explicit Spacecraft(SpacecraftParams params);
  SpacecraftState initial_state(const Quat& q_I_B) const;
  // Advances `s` by dt; returns the mean body rate over the step (Simpson's rule on the RK4
  // stages), which is what an integrating rate sensor measures.
  Vec3 step(SpacecraftState& s, const Vec3& torque_nm, double dt_s) const;
  const SpacecraftParams& params() const { return p_; }

 private:
  struct Deriv {
    Eigen::Vector4d dq;
    Vec3 domega;
    Eigen::VectorXd dx, dxdot;
  };
  Deriv derivative(const Eigen::Vector4d& q, const Vec3& w, const Eigen::VectorXd& x,
                   const Eigen::VectorXd& xd, const Vec3& m) const;
  SpacecraftParams p_;
  Eigen::MatrixXd L_;
  Eigen::VectorXd k_, c_;
  Mat3 hub_inertia_inv_;
};

// One piece of a manoeuvre profile.
struct ManoeuvreSegment {
  enum class Kind { hold, slew };
  Kind kind = Kind::hold;
  std::string label;            // "hold", "sf", "slew"
  double duration_s = 0.0;      // hold length; for a slew computed from the profile
  Vec3 axis_B = Vec3::UnitX();  // slew axis, body (unit)
  double angle_rad = 0.0;       // slew angle
  double rate_rads = 0.0;       // cruise rate
  double acc_rads2 = 0.0;       // acceleration
};

struct Reference {
  Quat q_I_R = Quat::Identity();  // reference attitude
  Vec3 omega_R = Vec3::Zero();    // reference rate (rad/s), reference axes
  Vec3 alpha_R = Vec3::Zero();    // reference acceleration (rad/s²)
  int segment = 0;
};

// A timed sequence of holds and single-axis slews with trapezoidal rate profiles.
class ManoeuvreProfile {
 public:
  ManoeuvreProfile(const Quat& q_start, std::vector<ManoeuvreSegment> segments);
  Reference at(double t_s) const;
  double duration_s() const { return starts_.empty() ? 0.0 : starts_.back(); }
  const std::vector<ManoeuvreSegment>& segments() const { return segs_; }
  double segment_start_s(int i) const { return starts_.at(static_cast<std::size_t>(i)); }

  // Duration of a trapezoidal (or triangular) slew profile.
  static double slew_duration_s(double angle_rad, double rate_rads, double acc_rads2);

 private:
  std::vector<ManoeuvreSegment> segs_;
  std::vector<double> starts_;  // size n+1
  std::vector<Quat> q_starts_;
};

// PD on the quaternion error with feed-forward, saturated per axis:
//   M = I (α_ref − K_p·2 vect(q_e) − K_d (ω − ω_ref)) + ω × I ω,   q_e = q_ref⁻¹ ∘ q,
// with K_p = ω_c², K_d = 2 ζ_c ω_c. The controller is fed the true state (an ideal navigation
// solution): it only shapes the trajectory; the calibration sees measurements alone.
struct AttitudeController {
  double bandwidth_rads = 0.15;
  double damping = 0.8;
  Vec3 torque(const SpacecraftParams& sc, const SpacecraftState& s, const Reference& ref) const;
};

}  // namespace fogrig::sim::orbital
