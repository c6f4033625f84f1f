#include "procedures/step_wait.hpp"

namespace fogrig::procedures::detail {

void wait_step(StepContext& ctx, const Step& /*s*/, const WaitStep& w, bool interruptible) {
  const auto n = ctx.samples_of(w.duration_s);
  ctx.set_step_clock(ctx.imu.last_index() + 1, n);
  ctx.wait_samples(ctx.imu.last_index() + n, interruptible, interruptible);
}

}  // namespace fogrig::procedures::detail
