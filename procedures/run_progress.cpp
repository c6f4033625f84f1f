#include "procedures/run_progress.hpp"

#include <algorithm>

namespace fogrig::procedures::detail {

using nlohmann::json;

void put_progress(json& progress, const ProgressClock& c, std::int64_t now, double wall_s) {
  const double rate = c.rate_hz;
  const double step_done = c.step_samples > 0 ? std::min<double>(static_cast<double>(now - c.step_first + 1),
                                                                 static_cast<double>(c.step_samples)) /
                                                    rate
                                              : 0.0;
  const double done = c.done_before_step_s + std::max(0.0, step_done);
  const double rig_elapsed = static_cast<double>(now - c.run_first_index + 1) / rate;
  const double speed = wall_s > 0.5 && rig_elapsed > 0 ? rig_elapsed / wall_s : 0.0;
  progress["fraction"] = c.plan_duration_s > 0 ? std::min(1.0, done / c.plan_duration_s) : 0.0;
  progress["rig_elapsed_s"] = rig_elapsed;
  progress["rig_remaining_s"] = std::max(0.0, c.plan_duration_s - done);
  progress["speed"] = speed;
  progress["eta_s"] = speed > 0 ? json(std::max(0.0, c.plan_duration_s - done) / speed) : json(nullptr);
  progress["step_fraction"] =
      c.step_samples > 0 ? std::min(1.0, step_done * rate / static_cast<double>(c.step_samples)) : 0.0;
  progress["sample"] = now;
}

void RunProgress::start(double plan_duration_s, double done_before_s, std::int64_t first_index) {
  wall_start_ = wall_.now();
  clock_.plan_duration_s = plan_duration_s;
  clock_.done_before_step_s = done_before_s;
  clock_.run_first_index = first_index;
  clock_.step_first = 0;
  clock_.step_samples = 0;
}

void RunProgress::sample(std::int64_t now) {
  const double wall = std::chrono::duration<double>(wall_.now() - wall_start_).count();
  std::lock_guard lk(ctl_.mu);
  put_progress(ctl_.progress, clock_, now, wall);
}

}  // namespace fogrig::procedures::detail
