#include "procedures/step_context.hpp"

namespace fogrig::procedures::detail {

using nlohmann::json;

void StepContext::chamber_taken_over() {
  state.chamber_commanded = true;
  std::lock_guard lk(ctl.mu);
  ctl.chamber_safe_pending.reset();
}

void StepContext::wait_samples(std::int64_t target, bool interruptible, bool watch, bool acquiring) {
  auto last_progress = wall_now();
  std::int64_t last = imu.last_index();
  while (imu.last_index() < target) {
    if (interruptible) {
      ctl.throw_if_ending();
      if (watch) check_suspenders(acquiring);
    }
    imu.wait_for_index(target, std::chrono::milliseconds(100));
    const std::int64_t now = imu.last_index();
    if (now != last) {
      last = now;
      last_progress = wall_now();
    } else if (wall_now() - last_progress > opt.stream_timeout) {
      const std::string what = "IMU stream lost: no sample for " +
                               std::to_string(opt.stream_timeout.count()) + " ms (last index " +
                               std::to_string(now) + ")";
      if (interruptible) throw Suspended{SuspenderKind::stream, what, opt.suspenders.stream_lost};
      throw StepFailed(what);
    }
    progress_.sample(now);
  }
}

void StepContext::tick(bool interruptible, WallClock::time_point& last_progress, std::int64_t& last) {
  if (interruptible) ctl.throw_if_ending();
  imu.wait_for_index(last + 1, std::chrono::milliseconds(50));
  const std::int64_t now = imu.last_index();
  if (now != last) {
    last = now;
    last_progress = wall_now();
    progress_.sample(now);
  } else if (wall_now() - last_progress > opt.stream_timeout) {
    const std::string what =
        "IMU stream lost: no sample for " + std::to_string(opt.stream_timeout.count()) + " ms";
    if (interruptible) throw Suspended{SuspenderKind::stream, what, opt.suspenders.stream_lost};
    throw StepFailed(what);
  }
}

void StepContext::wait_settled(int axis, bool interruptible) {
  rig::Turntable& t = *opt.turntable;
  const std::int64_t start = imu.last_index();
  const std::int64_t limit = start + samples_of(opt.settle_timeout_s);
  auto last_progress = wall_now();
  std::int64_t last = start;
  for (;;) {
    const rig::TableAxisStatus st = t.status(axis);
    if (st.state == rig::TableAxisState::settled) {
      // The samples of the motion still in flight (EngineOptions::settle_margin_s).
      if (opt.settle_margin_s > 0)
        wait_samples(imu.last_index() + samples_of(opt.settle_margin_s), interruptible, false);
      return;
    }
    if (st.state == rig::TableAxisState::fault) {
      // The table-fault suspender's policy holds during a move as during an acquisition.
      if (interruptible)
        throw Suspended{SuspenderKind::table,
                        "table fault on axis " + std::to_string(axis) + " (code " +
                            std::to_string(st.fault_code) + ") while moving",
                        opt.suspenders.table_fault};
      throw StepFailed("turntable axis " + std::to_string(axis) + " fault (code " +
                           std::to_string(st.fault_code) + ") while moving",
                       "turntable");
    }
    if (imu.last_index() > limit)
      throw StepFailed("turntable axis " + std::to_string(axis) + " not settled after " +
                           json(opt.settle_timeout_s).dump() + " s of rig time",
                       "turntable");
    tick(interruptible, last_progress, last);
  }
}

}  // namespace fogrig::procedures::detail
