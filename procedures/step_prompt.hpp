// The prompt step (docs/procedures.md): an operator prompt opened in RunControl::prompt (with
// the control request of a manual step, `action`) until Engine::answer_prompt answers it, an
// ending is requested (interruptible) or timeout_s of wall time (EngineOptions::clock) passes.
#pragma once

#include "procedures/plan.hpp"
#include "procedures/step_context.hpp"

namespace fogrig::procedures::detail {

// Throws StepFailed (timed out) or Interrupted.
void prompt_step(StepContext& ctx, const Step& s, const PromptStep& p, bool interruptible);

}  // namespace fogrig::procedures::detail
