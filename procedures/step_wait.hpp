// The wait step (docs/procedures.md): duration_s of rig time, watched by the suspenders when
// interruptible.
#pragma once

#include "procedures/plan.hpp"
#include "procedures/step_context.hpp"

namespace fogrig::procedures::detail {

// Throws Suspended, Interrupted, or StepFailed (the stream lost in cleanup).
void wait_step(StepContext& ctx, const Step& s, const WaitStep& w, bool interruptible);

}  // namespace fogrig::procedures::detail
