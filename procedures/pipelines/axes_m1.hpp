// Sensitive-axis orientation, method 1 of docs/methods/ground.md §6 (direct measurements), and the joint
// drift + scale-factor + misalignment estimate that goes beyond it.
//
// Inputs: turn segments (kind "turn": setup, azimuth_deg = ψ0, turn_deg = measured Θ_T*,
// signed like the table rate; the segment spans the turn, T = samples/rate_hz, ω* = Θ_T*/T)
// and static segments (kind "static": setup, azimuth_deg) for the drift estimates δω_j*
// (the static segments of the same setup as the turn, else all of them).
//
// The reference angles of a turn integrate the Earth rate along the measured table-angle profile
// (taken from the gyro along the turn axis, normalised to turn_deg), so a turn recorded whole —
// acceleration, deceleration and settling inside the segment — keeps the accuracy; for a
// uniform turn they equal turn_reference_angles().
//
// Method 1: per turn and gyro one equation of §6 (12 for the paper's three turns; more turns
// add rows), least squares for d12 d13 d21 d23 d31 d32 d42 d43 with exact trigonometric
// constants. Rows where the gyro's axis lies along the turn axis carry no misalignment
// information: their residual is the scale-factor error k_j·Θ_T (reported). Standard errors
// are a priori, from the noise of each equation (ARW over T and the drift uncertainty × T,
// both measured on the static segments), because the a-posteriori variance is dominated by
// those scale-factor residuals.
//
// Joint (analyze_axes_joint): per gyro, every turn and static segment gives
//   Θ_j − a_j0·Θ_ref = (∂a_j/∂δ · Θ_ref)·δ + k_j·x + k2_j·|x| + b_j·T,   x = a_j0·up·Θ_T,
// solved by weighted least squares for the two angles, scale factor k_j, asymmetry k2_j and
// bias b_j. Needs turns in both directions (k vs k2) and static segments (b); a column that the
// data do not determine is dropped and named in the diagnostics. Pure; thread-safe; bad input
// throws std::invalid_argument naming the problem.
#pragma once

#include "procedures/pipelines/result.hpp"
#include "procedures/pipelines/segment_data.hpp"

namespace fogrig::pipelines {

Result analyze_axes_m1(const RunData& data);
Result analyze_axes_joint(const RunData& data);

// Reference angles (rad) about the P axes over a turn from ψ0 by Θ_T in time T (docs/methods/ground.md §6).
core::Vec3 turn_reference_angles(const core::Site& site, Setup setup, double psi0_rad, double turn_rad,
                                 double T_s);

}  // namespace fogrig::pipelines
