// Sensor models of the in-orbit calibration (docs/methods/orbital.md): the 4-FOG redundant unit and a
// star tracker (АИС). Seeded: a simulation is reproducible from its seed. One object per
// thread.
//
// FOG unit. The body-level error model of the paper,
//     ω* = ω + Δω + (−δK_ω + δΨ_ω)·ω + ξ_ω,
// is what the in-orbit calibration estimates. We inject it upstream of the four gyros — gyro j
// (axis a_j: X, Y, Z and the skew −(1,1,1)/√3) reads a_j·((I − δK_ω + δΨ_ω)ω + Δω) + n_j with
// its own noise n_j (ARW, optional bias instability) — and map the four readings to body
// rates by least squares, ω* = (AᵀA)⁻¹Aᵀ g. So the error model holds exactly and the noise is
// the LS-combined noise of four gyros (per-axis variance 5/6 of one gyro's).
//
// Star tracker. Λ* = Λ ∘ δΨ_Λ ∘ δΞ: δΨ_Λ = exp(ψ_S) is the fixed mounting error (the star-tracker
// frame S relative to the body B), δΞ = exp(ξ) the random error, ξ drawn in S with σ across the
// boresight and roll_noise_factor·σ about it. Samples at rate_hz; invalid when the body rate
// exceeds max_rate (star smearing) and during random outages (Sun/Earth in the field of view).
#pragma once

#include <array>
#include <cstdint>
#include <optional>
#include <random>

#include "core/frames.hpp"
#include "core/noise.hpp"
#include "procedures/pipelines/orbital_fog_axes.hpp"

namespace fogrig::sim::orbital {

// The simulator works in the calibration's types (Vec3, Mat43, Telemetry, …): the names of the
// pure in-orbit calibration (procedures/pipelines/orbital_*.hpp) are used here unqualified.
using namespace fogrig::pipelines::orbital;  // NOLINT(google-build-using-namespace)

struct FogErrors {
  Vec3 drift_rads = Vec3::Zero();      // Δω
  Vec3 dK = Vec3::Zero();              // diagonal of δK_ω (unitless; ω* ∝ (1 − δK))
  Mat3 dPsi = Mat3::Zero();            // δΨ_ω (skew misalignment of the gyro triad)
  double arw_rad_rts = 0.0;            // per gyro
  double bias_instability_rads = 0.0;  // per gyro
};

class FogUnit {
 public:
  FogUnit(const FogErrors& e, double dt_s, std::uint64_t seed);
  // The four gyro readings (rad/s) for the mean true body rate over the sample interval.
  Vec4 measure(const Vec3& omega_B);
  // Body rates from four readings (the unit's LS output).
  Vec3 body_rate(const Vec4& g) const { return pinv_ * g; }
  // Deterministic part of ω* (no noise).
  Vec3 systematic(const Vec3& omega_B) const;

 private:
  FogErrors e_;
  Mat43 axes_;
  Mat34 pinv_;
  std::array<core::GyroNoise, 4> noise_;
};

struct StarTrackerParams {
  double rate_hz = 5.0;
  Vec3 misalignment_rad = Vec3::Zero();  // ψ_S: q_B_S = exp(ψ_S)
  double noise_rad = 0.0;                // 1σ per cross-boresight axis
  double roll_noise_factor = 1.0;        // σ about the boresight / σ across it
  Vec3 boresight_B = Vec3(1.0, 1.0, 1.0).normalized();
  double max_rate_rads = 0.0349;  // 2 °/s: above it the tracker loses lock
  double outages_per_h = 0.0;     // mean rate of random outages
  double outage_mean_s = 20.0;    // mean outage length (exponential)
};

class StarTracker {
 public:
  StarTracker(const StarTrackerParams& p, std::uint64_t seed);
  // The measured q_I_S at time t for the true attitude and rate, or nullopt when invalid.
  // Call once per tracker sample, in time order.
  std::optional<Quat> measure(double t_s, const Quat& q_I_B, const Vec3& omega_B);
  const StarTrackerParams& params() const { return p_; }

 private:
  StarTrackerParams p_;
  Quat q_B_S_;
  Mat3 R_noise_;  // columns: two cross-boresight axes and the boresight, in S
  std::mt19937_64 rng_;
  std::normal_distribution<double> normal_{0.0, 1.0};
  std::uniform_real_distribution<double> uniform_{0.0, 1.0};
  double outage_until_s_ = -1.0;
  double last_t_s_ = 0.0;
};

}  // namespace fogrig::sim::orbital
