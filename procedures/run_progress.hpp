// A run's progress on the rig clock: the pure maths (put_progress) and the run thread's
// keeper of it (RunProgress), which publishes into RunControl::progress under its lock.
//
// fraction = planned rig time done / the plan's; the running step counts by its samples
// (set_step_clock). speed = rig time / wall time since the run (re)started, known after 0.5 s
// of wall time; eta_s = the rig time left / speed (null until the speed is known).
#pragma once

#include <chrono>
#include <cstdint>
#include <nlohmann/json.hpp>

#include "procedures/run_control.hpp"
#include "procedures/wall_clock.hpp"

namespace fogrig::procedures::detail {

struct ProgressClock {
  double rate_hz = 200.0;
  double plan_duration_s = 0;        // Plan::duration_s()
  double done_before_step_s = 0;     // planned rig time of the steps done (replays excluded)
  std::int64_t step_first = 0;       // first sample of the running step
  std::int64_t step_samples = 0;     // its planned samples (0 = not timed: a prompt)
  std::int64_t run_first_index = 0;  // first sample of this (resumed) run
};

// Writes fraction, rig_elapsed_s, rig_remaining_s, speed, eta_s, step_fraction and sample at
// rig sample `now`, `wall_s` of wall time after the run (re)started.
void put_progress(nlohmann::json& progress, const ProgressClock& c, std::int64_t now, double wall_s);

class RunProgress {
 public:
  // `wall`: the engine's wall clock (EngineOptions::clock), for the speed.
  RunProgress(RunControl& ctl, double rate_hz, WallClock& wall) : ctl_(ctl), wall_(wall) {
    clock_.rate_hz = rate_hz;
  }
  void start(double plan_duration_s, double done_before_s, std::int64_t first_index);
  void set_step_clock(std::int64_t first, std::int64_t n) {
    clock_.step_first = first;
    clock_.step_samples = n;
  }
  void step_done(double planned_s) { clock_.done_before_step_s += planned_s; }
  // Publishes the progress at rig sample `now`.
  void sample(std::int64_t now);

 private:
  RunControl& ctl_;
  ProgressClock clock_;
  WallClock& wall_;
  WallClock::time_point wall_start_ = wall_.now();
};

}  // namespace fogrig::procedures::detail
