// The acquire step (docs/procedures.md): a segment of `samples` on stream 0, static (from the
// next sample, or from the preceding crossing wait's crossing) or with a table motion recorded
// whole (from the move command to `samples` after the table settled), with its measured
// conditions (azimuth_deg = ψ0 − θ1, turn_deg, rate_dps). A partial static acquisition that a
// suspender interrupted is closed empty (not data); a turn's start position is kept
// (RunState::turn_start) so that a redo or a resume starts it again from there (rewind_turn).
#pragma once

#include <optional>

#include "procedures/plan.hpp"
#include "procedures/step_context.hpp"

namespace fogrig::procedures::detail {

// Runs an acquire step. Throws StepFailed (device error, turn target out of range),
// Suspended, Interrupted or storage::StorageError.
void acquire_step(StepContext& ctx, const Step& s, const AcquireStep& a, bool interruptible);

// Before a turn is redone (suspension) or resumed, the table goes back to where it started:
// `start_deg`, else its RunState::turn_start (none, or `s` is not an acquire step with a
// motion: nothing to do).
void rewind_turn(StepContext& ctx, const Step& s, std::optional<double> start_deg);

// Angles, deg: to (−180, 180] and to [0, 360).
double wrap180(double d);
double wrap360(double d);

}  // namespace fogrig::procedures::detail
