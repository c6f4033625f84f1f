// Sensitive-axis orientation, method 2 of docs/methods/ground.md §6: through the strapdown (SINS) algorithm.
//
// Inputs: turn segments (kind "turn": setup, azimuth_deg = ψ0 at the first sample, turn_deg =
// measured turn angle Θ_T*, signed like the table rate; the segment may include still parts
// before and after the motion) — ideally 180° "flat turns" in both directions in each of the
// three setups — and static segments (kind "static": setup, azimuth_deg) for the bias
// estimates (the static segments of the turn's setup, else all of them).
//
// Per turn: the strapdown attitude algorithm (quaternion q_L_P, scalar first, q̇ = ½ q∘ω with
// the gyro triad 1–3 in body axes, the Earth rate of L removed each step, the classical
// one-sample + previous coning correction φ_k = Δθ_k + (1/12) Δθ_{k−1} × Δθ_k) runs from the
// known initial attitude R_L_P_setup(setup, ψ0) and gives the computed attitude at the end; its
// horizontal tilt against the reference attitude R_L_P_setup(setup, ψ0 − Θ_T*) is the
// observation. A non-orthogonality δ that leans a horizontal gyro towards the up axis adds
// v·ω_t to the body rate; over a turn by θ its image in L is ∫₀^θ R_z(ϑ) dϑ · R_L_P(0) v, i.e.
// a tilt of 2|δ| for θ = 180° — the model is linear in the six angles d12 d21 (Z up),
// d23 d32 (X up), d13 d31 (Y up), solved by weighted least squares over all turns. The
// vertical gyro's scale factor and asymmetry only change the heading (not used); a constant
// bias error integrates with the opposite sign in turns of opposite direction, so ± turns
// cancel residual drift. The estimate is iterated (Gauss–Newton): the next pass compensates
// the axes found so far, which removes the second-order terms and gives the validity check of
// the paper — the final tilt error with and without the estimated parameters (it must drop).
//
// Standard errors are a priori: per turn, the ARW of the horizontal gyros over the segment
// (√T) and the bias uncertainty × T, both from the static segments. Pure; thread-safe; bad
// input throws std::invalid_argument naming the problem.
#pragma once

#include "core/gyro_model.hpp"
#include "procedures/pipelines/result.hpp"
#include "procedures/pipelines/segment_data.hpp"

namespace fogrig::pipelines {

struct AxesM2Options {
  // Axes known beforehand (e.g. method 1): the strapdown starts from them and the result is the
  // prior plus the correction. Only d12 d13 d21 d23 d31 d32 are used.
  core::Misalignment prior;
  int iterations = 2;  // strapdown passes (≥ 1)
};

Result analyze_axes_m2(const RunData& data, const AxesM2Options& options = {});

// The strapdown attitude algorithm on one segment's gyro triad (rates in rad/s, one per T0,
// gyros 1–3 already in body axes), from q0 (R_L_P), with the Earth rate of L removed. Returns
// the attitude after the last sample.
core::Quat strapdown_attitude(const core::Quat& q0, const std::vector<core::Vec3>& omega_P, double rate_hz,
                              const core::Vec3& earth_rate_L);

}  // namespace fogrig::pipelines
