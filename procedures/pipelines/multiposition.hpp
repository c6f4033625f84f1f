// Biases by the multi-position static test (docs/methods/ground.md §7): each static segment (kind
// "static", with setup and azimuth_deg) gives, per gyro, e = mean(ω̃_j) − a_j·Ω_P (the Earth
// rate is the reference); the bias bias_gN (°/h) is their duration-weighted mean.
//
// Its standard error against the constant bias has two parts, reported separately per gyro in
// diagnostics.gyros.gN:
//  * std_error_white_dph — the white noise of the means, from the sample scatter;
//  * std_error_instability_dph — the bias instability: under the flicker model of
//    bias_instability.hpp the duration-weighted mean carries B·√(wᵀCw) of flicker (C the
//    flicker covariance of the segment means for B = 1, w the weights). Its slow terms (τ up to
//    tau_max_s) are an offset no test shorter than τ can tell from the constant bias. B is
//    estimated from the static data themselves by REML on block means (blocks of ≲ block_s),
//    with a free bias and the three Earth-rate projections as fixed effects (so axis and
//    scale-factor errors, which differ between positions, are not taken for instability), plus
//    the blocks of instability_segments, each with its own mean. The term uses B² at its
//    estimate plus one standard error (bias_instability_used_dph): with short statics B̂ is
//    poorly determined, often 0, and the plug-in B̂ would understate the offset.
// std_error = max(√(white² + instability²), scatter), where the scatter term s/√n between
// positions (std_error_scatter_dph) is a floor against position-dependent errors the model does
// not know. Run it after magnetic shielding and thermal compensation where those apply.
// Pure; thread-safe.
#pragma once

#include <vector>

#include "core/parallel.hpp"
#include "procedures/pipelines/bias_instability.hpp"
#include "procedures/pipelines/result.hpp"
#include "procedures/pipelines/segment_data.hpp"

namespace fogrig::pipelines {

struct MultipositionOptions {
  FlickerModel flicker;  // the virtual rig's by default
  double block_s = 60.0;
  // Further static segments of the run (e.g. a noise acquisition; same gyros, start_s on the
  // same clock) that inform the B estimate only, each with its own mean. Not owned; must
  // outlive the call.
  std::vector<const SegmentData*> instability_segments;
  // Runs the gyros side by side when given (not owned); the result is the same either way.
  core::Executor* executor = nullptr;
};

// Throws std::invalid_argument when there is no static segment or one lacks azimuth_deg.
Result analyze_multiposition(const RunData& data, const MultipositionOptions& options = {});

}  // namespace fogrig::pipelines
