// The turntable step (docs/procedures.md): an axis to a position (at a rate limit), to a rate, or
// stopped (rate 0, position mode), then, when wait_settled, until the axis is settled.
#pragma once

#include "procedures/plan.hpp"
#include "procedures/step_context.hpp"

namespace fogrig::procedures::detail {

// Throws StepFailed (a device error: source "turntable"), Suspended or Interrupted.
void turntable_step(StepContext& ctx, const Step& s, const TurntableStep& m, bool interruptible);

}  // namespace fogrig::procedures::detail
