#include "procedures/step_turntable.hpp"

#include "rig/rig_error.hpp"

namespace fogrig::procedures::detail {

void turntable_step(StepContext& ctx, const Step& s, const TurntableStep& m, bool interruptible) {
  rig::Turntable& t = *ctx.opt.turntable;
  std::map<int, double>& table_target = ctx.state.table_target;
  try {
    switch (m.mode) {
      case MotionMode::position:
        if (t.mode(m.axis) == rig::TableMode::rate) t.set_rate(m.axis, 0.0);
        if (t.mode(m.axis) != rig::TableMode::position) t.set_mode(m.axis, rig::TableMode::position);
        if (m.rate_dps) t.set_rate_limit(rig::TableMode::position, m.axis, *m.rate_dps);
        t.move_to(m.axis, *m.position_deg);
        table_target[m.axis] = *m.position_deg;
        break;
      case MotionMode::rate:
        if (t.mode(m.axis) != rig::TableMode::rate) t.set_mode(m.axis, rig::TableMode::rate);
        t.set_rate(m.axis, *m.rate_dps);
        table_target.erase(m.axis);
        break;
      case MotionMode::stop:
        if (t.mode(m.axis) == rig::TableMode::rate) t.set_rate(m.axis, 0.0);
        t.set_mode(m.axis, rig::TableMode::position);
        table_target.erase(m.axis);
        break;
    }
    ctx.set_step_clock(ctx.imu.last_index() + 1, ctx.samples_of(s.expected_s));
    if (m.wait_settled) ctx.wait_settled(m.axis, interruptible);
  } catch (const rig::RigError& e) {
    throw StepFailed(e.what(), "turntable");
  }
}

}  // namespace fogrig::procedures::detail
