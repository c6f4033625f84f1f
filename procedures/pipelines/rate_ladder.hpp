// Scale factor by the rate test (docs/methods/ground.md §7), IEEE-952 style: per gyro, the segment means of
// the output at a ladder of ± table rates against the input rate (table rate along the gyro's
// nominal axis plus the Earth-rate projection averaged over the segment), by least squares
//   ω̄_out = b + (1 + k)·ω_in + k2·|ω_in|,
// giving the scale-factor error k (sf_gN, ppm), the asymmetry k2 between + and − rates
// (sf_asym_gN, ppm: +k2 for positive rates, −k2 for negative, as core::GyroErrorModel) and
// the non-linearity (sf_nonlin_gN: largest residual in ppm of the full-scale rate).
// Inputs: segments of kind "rate" with setup, rate_dps and azimuth_deg (ψ0); a gyro uses the
// segments whose up axis lies along its prior axis (|a_j·up| > 0.5).
// A gyro that was rotated about three independent axes — the skew gyro 4 in the Z, X and Y
// setups — gets its sensitivity vector s = (1 + k)·a fitted instead, with the input rate as a
// vector ω̄ in P: ω̄_out = b_setup + s·ω̄ + k2·|â·ω̄| (â = s/|s|, one refit with the fitted â; a
// bias per setup, since the unshielded magnetic error differs between them): k = |s| − 1
// needs no prior axis, and the direction â gives d42, d43 (″, parameters; SEs by the delta
// method), also the vector and axis in diagnostics (method "sensitivity vector").
//
// The input rate of a segment (its reference) comes from one of two sources:
//  * the table's encoder, when the conditions carry table_angle_deg with table_angle_start_s /
//    table_angle_end_s: the mean table rate is the measured angle over the readings' interval,
//    and the gyro mean is taken over the samples inside that interval — the table's rate
//    instability cancels. A measured angle that departs from rate_dps × interval by more than
//    encoder_tolerance_ppm of it + encoder_tolerance_arcsec is a jumping reading: the pipeline
//    refuses the run (std::invalid_argument naming the segment), nothing is estimated from it;
//  * else rate_dps (what the table was commanded or read at the segment's start), whose error
//    against the segment's true mean rate (the table's rate instability) is relative.
// Uncertainty (weighted least squares, variances from the run's own data, never from a truth):
// the variance of each segment's output mean is q_g/T (gyro noise per unit time, from 2 s block
// means of the gyro's lower-rate half of the segments, less the Earth rate each block sees) + β²
// (an offset between segments: bias wander) + λ·z, one variance component per reference source,
// all pooled over every gyro and segment: z = (a·up)²·ω_t² with λ = η² for rate_dps (η: the
// table's relative rate error over a segment), z = (a·up)²/T² with λ = 2σ² for the encoder (σ:
// the angle error of one reading). β², λ solve the moment equations of the weighted residuals
// (leverage-corrected, non-negative, iterated); the covariance is then scaled per gyro by
// max(1, χ²/dof). Diagnostics: table_rate_instability_ppm (η), encoder_angle_noise_arcsec (σ),
// segment_offset_dph (β), reference (segments per source).
// Pure; thread-safe.
#pragma once

#include "core/gyro_model.hpp"
#include "procedures/pipelines/result.hpp"
#include "procedures/pipelines/segment_data.hpp"

namespace fogrig::pipelines {

struct RateLadderOptions {
  double full_scale_dps = 10.0;  // range of the unit, for the non-linearity in ppm of full scale
  // Prior axis angles (e.g. from the axes calibration). Gyros 1–3 see them to second order
  // only (δ²); the skew gyro's fit of its sensitivity vector uses them as the starting point only.
  core::Misalignment axes;
  // A measured table angle further from rate_dps × interval than this is a jumping reading.
  double encoder_tolerance_ppm = 50.0;
  double encoder_tolerance_arcsec = 10.0;
  // The rotation axis's direction in the unit's frame (1σ of its tilt, ″): the table's wobble and
  // the fixture faces' error, from the rig's specification (daemon config turntable.wobble_arcsec).
  // It adds ε²|s⊥|²/2 per setup to the variance of the fitted sensitivity vector's component
  // along that setup's axis: the skew gyro's SF and d42/d43 carry it; 0 = not in the budget.
  double rotation_axis_error_arcsec = 0.0;
};

// Throws std::invalid_argument naming the gyro when it has fewer than 4 rates or not both signs,
// and naming the segment for an encoder angle that jumps or readings outside its samples.
Result analyze_rate_ladder(const RunData& data, const RateLadderOptions& options = {});

}  // namespace fogrig::pipelines
