#include "procedures/step_coil.hpp"

#include <cmath>
#include <cstdio>

#include "rig/rig_error.hpp"

namespace fogrig::procedures::detail {

using nlohmann::json;

namespace {

// Polls the read-back every 0.05 s of rig time until |I − target| ≤ tolerance; returns it.
double wait_current(StepContext& ctx, const Step& s, const CoilStep& c, bool interruptible) {
  const double target = c.current_a;
  rig::CoilSupply& coil = *ctx.opt.coil;
  ImuRecorder& imu = ctx.imu;
  const std::int64_t start = imu.last_index();
  const std::int64_t timeout_n = ctx.samples_of(c.timeout_s);
  ctx.set_step_clock(start + 1, ctx.samples_of(s.expected_s));
  auto last_progress = ctx.wall_now();
  std::int64_t last = start;
  std::int64_t next_read = start;
  double i = 0;
  for (;;) {
    const std::int64_t now = imu.last_index();
    if (now >= next_read) {
      next_read = now + std::max<std::int64_t>(1, ctx.samples_of(0.05));
      i = coil.measured_current_a();
      if (std::abs(i - target) <= c.tolerance_a) return i;
    }
    if (now - start > timeout_n) {
      char buf[200];
      std::snprintf(buf, sizeof buf, "coil current %.4f A not within %.4f ± %.4f A after %.1f s", i, target,
                    c.tolerance_a, c.timeout_s);
      throw StepFailed(buf, "coil");
    }
    ctx.tick(interruptible, last_progress, last);
  }
}

}  // namespace

void coil_step(StepContext& ctx, const Step& s, const CoilStep& c, bool interruptible) {
  rig::CoilSupply& coil = *ctx.opt.coil;
  try {
    ctx.state.coil_commanded = true;
    coil.set_current_a(c.current_a);
    if (c.current_a != 0.0) coil.set_output(true);
    const double settled = wait_current(ctx, s, c, interruptible);
    if (c.current_a == 0.0) coil.set_output(false);
    ctx.event("info", "coil current set",
              {{"step", s.id}, {"current_a", c.current_a}, {"measured_a", settled}}, "coil");
  } catch (const rig::RigError& e) {
    throw StepFailed(e.what(), "coil");
  } catch (const std::invalid_argument& e) {
    throw StepFailed(std::string("coil refused the step: ") + e.what(), "coil");
  }
}

double read_coil_current(StepContext& ctx) {
  try {
    return ctx.opt.coil->measured_current_a();
  } catch (const rig::RigError& e) {
    throw StepFailed(e.what(), "coil");
  }
}

}  // namespace fogrig::procedures::detail
