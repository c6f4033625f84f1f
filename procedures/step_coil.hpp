// The coil step (docs/procedures.md): the Helmholtz coil's current set on its source, the output
// switched on (off for 0 A, once the current has decayed), then the read-back polled on the rig
// clock until it is within the step's tolerance; the settled reading is an event. The run then
// owns the coil: its safe state switches it off.
#pragma once

#include "procedures/plan.hpp"
#include "procedures/step_context.hpp"

namespace fogrig::procedures::detail {

// Throws StepFailed (source "coil": a refused current, a timeout of the source, a current that
// does not settle within timeout_s of rig time), Interrupted or Suspended.
void coil_step(StepContext& ctx, const Step& s, const CoilStep& c, bool interruptible);

// The coil's current read at both ends of an acquisition (AcquireStep::measure coil_current_a): one
// reading. Throws StepFailed (source "coil").
double read_coil_current(StepContext& ctx);

}  // namespace fogrig::procedures::detail
