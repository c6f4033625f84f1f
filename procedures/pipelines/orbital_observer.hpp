// Luenberger observer with extended state for the FOG drift (docs/methods/orbital.md):
//
//     Λ̂̇ = ½ Λ̂ ∘ (ω* + K_B·vect(ΔΛ) − Δω̂),   Δω̂̇ = −K_U·vect(ΔΛ),   ΔΛ = Λ̂⁻¹ ∘ Λ*
//
// Error dynamics (docs/methods/orbital.md): with e the small rotation from Λ̂ to the truth,
// vect(ΔΛ) ≈ e/2 and b̃ = Δω − Δω̂, per axis
//     ė = −b̃ − (K_B/2) e,   b̃̇ = (K_U/2) e   ⇒   s² + (K_B/2) s + K_U/2 = 0,
// so the paper's signs converge for K_B, K_U > 0 (scalar gains, the same on every axis), and
// a natural frequency ω_n and damping ζ give K_B = 4ζω_n, K_U = 2ω_n² (the factor 2 is
// vect(ΔΛ) = e/2). The 2 % settling time is T_s ≈ 4/(ζω_n).
//
// Discrete form: the gyro propagates Λ̂ every sample; each star-tracker sample applies the
// correction over the tracker interval T (Λ̂ ← Λ̂ ∘ exp(K_B·vect(ΔΛ)·T), Δω̂ ← Δω̂ − K_U·vect(ΔΛ)·T).
// Stable while K_B·T ≪ 1. Value type, no I/O.
#pragma once

#include "core/frames.hpp"

namespace fogrig::pipelines::orbital {

struct ObserverGains {
  double K_B = 0.0;      // 1/s
  double K_U = 0.0;      // 1/s²
  double omega_n = 0.0;  // rad/s
  double zeta = 0.0;

  // From the 2 % settling time (s) and damping. Throws std::invalid_argument when either is ≤ 0.
  static ObserverGains from_settling(double settle_s, double zeta);
  double settling_s() const { return 4.0 / (zeta * omega_n); }
};

// Predicted steady-state 1σ of one axis of the drift estimate Δω̂ (rad/s), instantaneous, for
// gyro white rate noise N (rad/√s) and star-tracker noise σ (rad) at rate f (Hz), from the
// Lyapunov equation of the linear error dynamics. The average over T_avg seconds of settled
// estimates has 1σ ≈ N/√T_avg (the star-tracker term vanishes at low frequency).
double predicted_drift_sigma(const ObserverGains& g, double arw_rad_rts, double st_sigma_rad,
                             double st_rate_hz);

class DriftObserver {
 public:
  DriftObserver(const ObserverGains& g, const core::Quat& q0, const core::Vec3& drift0 = core::Vec3::Zero());
  // Gyro step: Λ̂ ← Λ̂ ∘ exp((ω* − Δω̂)·dt).
  void propagate(const core::Vec3& omega_meas_rads, double dt_s);
  // Star-tracker correction over the tracker interval dt (s). With update_drift false the drift
  // state is frozen (used during manoeuvres, where unmodelled scale-factor errors would leak
  // into it). Returns vect(ΔΛ) before the correction.
  core::Vec3 correct(const core::Quat& q_star, double dt_s, bool update_drift = true);

  const core::Quat& attitude() const { return q_; }
  const core::Vec3& drift() const { return drift_; }
  const ObserverGains& gains() const { return g_; }

 private:
  ObserverGains g_;
  core::Quat q_;
  core::Vec3 drift_;
};

}  // namespace fogrig::pipelines::orbital
