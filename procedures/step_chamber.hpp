// The chamber step (docs/procedures.md): set_point, ramp, terminate, profile (phases timed from
// the step's first sample on the rig clock) and wait_temp (the IMU or air temperature within a
// band for stable_s, or crossing its target; the crossing's sample is kept in
// RunState::cross_index for an acquire `from_crossing`). A set point or ramp takes the chamber
// over from an earlier run's pending safe state.
#pragma once

#include "procedures/plan.hpp"
#include "procedures/step_context.hpp"

namespace fogrig::procedures::detail {

// Throws StepFailed (a device error or refusal, a wait_temp timeout: source "chamber"),
// Suspended or Interrupted.
void chamber_step(StepContext& ctx, const Step& s, const ChamberStep& c, bool interruptible);

}  // namespace fogrig::procedures::detail
