// What a step executor works with (run thread only): the options and devices, the rig clock and
// its waits, the run's store and events, the run-thread state the steps share (RunState), and
// the engine's shared state (for a prompt).
//
// Waits are on the rig clock (the IMU sample index); the stream timeout on the wall clock
// (EngineOptions::clock). An `interruptible` wait ends on stop/abort
// (throws Interrupted) and fails a lost stream by the stream suspender's policy (throws
// Suspended); a `watch`ed one also runs the suspenders' checks (throws Suspended). A wait that is
// not interruptible (cleanup) fails a lost stream as a step failure (StepFailed).
#pragma once

#include <chrono>
#include <cstdint>
#include <nlohmann/json.hpp>
#include <string>

#include "procedures/engine.hpp"
#include "procedures/run_control.hpp"
#include "procedures/run_events.hpp"
#include "procedures/run_progress.hpp"
#include "procedures/suspenders.hpp"

namespace fogrig::procedures::detail {

class StepContext {
 public:
  StepContext(const EngineOptions& o, double zero_azimuth_deg, ImuRecorder& i, RunControl& c,
              const RunEvents& ev, storage::RunStore& st, std::int64_t r, RunState& rs, RunProgress& p,
              Suspenders& su)
      : opt(o),
        psi0(zero_azimuth_deg),
        imu(i),
        ctl(c),
        store(st),
        run(r),
        state(rs),
        events_(ev),
        progress_(p),
        suspenders_(su) {}

  const EngineOptions& opt;
  const double psi0;  // azimuth of X_P at θ1 = 0, deg
  ImuRecorder& imu;
  RunControl& ctl;
  storage::RunStore& store;
  const std::int64_t run;
  RunState& state;

  void event(const std::string& level, const std::string& message,
             const nlohmann::json& data = nlohmann::json::object(), const std::string& source = "engine") {
    events_.event(store, run, level, message, data, source);
  }
  void emit(const nlohmann::json& j) { events_.emit(j); }
  double rig_s(std::int64_t samples) const { return detail::rig_s(samples, imu.rate_hz()); }
  std::int64_t samples_of(double s) const { return detail::samples_of(s, imu.rate_hz()); }
  // The running step's samples, for the progress (n = 0: not timed).
  void set_step_clock(std::int64_t first, std::int64_t n) { progress_.set_step_clock(first, n); }
  // A run's chamber command: the run now owns the chamber, so an earlier run's failed safe state
  // is not retried over it.
  void chamber_taken_over();

  // The suspenders' periodic check (SuspenderOptions::check_interval_s). Throws Suspended.
  void check_suspenders(bool acquiring) { suspenders_.check(acquiring); }
  // Waits until sample `target`; `acquiring`: the chamber band is watched too.
  void wait_samples(std::int64_t target, bool interruptible, bool watch, bool acquiring = false);
  // Waits for one more sample (or a short wall time), watching endings and the stream.
  // `last_progress`: when `last` (the last sample seen) arrived, on opt.clock (wall_now()).
  void tick(bool interruptible, WallClock::time_point& last_progress, std::int64_t& last);
  WallClock::time_point wall_now() const { return opt.clock->now(); }
  // Polls the axis until it is settled, then waits settle_margin_s. A fault is the table
  // suspender's (interruptible) or a step failure; so is a timeout (settle_timeout_s).
  void wait_settled(int axis, bool interruptible);

 private:
  const RunEvents& events_;
  RunProgress& progress_;
  Suspenders& suspenders_;
};

}  // namespace fogrig::procedures::detail
