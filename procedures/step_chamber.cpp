#include "procedures/step_chamber.hpp"

#include <algorithm>
#include <cmath>
#include <cstdio>

#include "rig/rig_error.hpp"

namespace fogrig::procedures::detail {

using nlohmann::json;

namespace {

// Every phase starts at its planned sample from the step's start, so the time the commands take
// does not add up (rig time, as everywhere).
void run_profile(StepContext& ctx, const ChamberStep& c, bool interruptible) {
  rig::Chamber& ch = *ctx.opt.chamber;
  ImuRecorder& imu = ctx.imu;
  const std::int64_t start = imu.last_index();
  std::int64_t total = 0;
  for (const auto& p : c.phases) total += ctx.samples_of(p.duration_s);
  ctx.set_step_clock(start + 1, total);
  std::int64_t at = start;
  for (const auto& p : c.phases) {
    if (ch.profile_state() != rig::ChamberProfileState::idle) ch.terminate_profile();
    ch.set_set_point_c(p.set_point_c);
    if (p.ramp_to_c) ch.start_ramp(*p.ramp_to_c, *p.rate_c_per_min);
    ctx.chamber_taken_over();
    at += ctx.samples_of(p.duration_s);
    if (at > imu.last_index()) ctx.wait_samples(at, interruptible, false);
  }
}

void wait_temp(StepContext& ctx, const Step& s, const ChamberStep& c, bool interruptible) {
  rig::Chamber& ch = *ctx.opt.chamber;
  ImuRecorder& imu = ctx.imu;
  const std::int64_t start = imu.last_index();
  const std::int64_t stable_n = ctx.samples_of(c.stable_s);
  const std::int64_t timeout_n = c.timeout_s > 0 ? ctx.samples_of(c.timeout_s) : -1;
  ctx.set_step_clock(start + 1, ctx.samples_of(s.expected_s));
  std::int64_t in_band_since = -1;  // sample index; -1 = out of band
  auto last_progress = ctx.wall_now();
  std::int64_t last = start;
  std::int64_t next_read = start;
  double temp = 0;
  for (;;) {
    const std::int64_t now = imu.last_index();
    if (now >= next_read) {
      // Read the temperature at most every 0.1 s of rig time.
      next_read = now + std::max<std::int64_t>(1, ctx.samples_of(0.1));
      if (c.source == TempSource::imu) {
        const auto t = imu.temperature_c();
        if (!t) throw StepFailed("wait_temp: the IMU stream carries no temperature (use source \"air\")");
        temp = *t;
      } else {
        temp = ch.air_temperature_c();
      }
      if (c.cross != Crossing::none) {
        if (c.cross == Crossing::up ? temp >= *c.target_c : temp <= *c.target_c) {
          ctx.state.cross_index = now;  // the sample whose temperature crossed (an acquire may start there)
          break;
        }
      } else if (std::abs(temp - *c.target_c) <= c.band_c) {
        if (in_band_since < 0) in_band_since = std::max<std::int64_t>(now, 0);
        if (now - in_band_since >= stable_n) break;
      } else {
        in_band_since = -1;
      }
    }
    if (timeout_n >= 0 && now - start > timeout_n) {
      char buf[200];
      std::snprintf(buf, sizeof buf,
                    "wait_temp: %s temperature %.3f °C not within %.3f ± %.3f °C after %.0f s",
                    to_string(c.source).c_str(), temp, *c.target_c, c.band_c, c.timeout_s);
      throw StepFailed(buf, "chamber");
    }
    // Hours of waiting for a temperature are watched like a wait step (table, link; the chamber
    // band is not: the air is meant to be away from the set point here).
    if (interruptible) ctx.check_suspenders(false);
    ctx.tick(interruptible, last_progress, last);
  }
  ctx.event("info", "temperature reached",
            {{"step", s.id},
             {"source", to_string(c.source)},
             {"temp_c", temp},
             {"waited_s", ctx.rig_s(imu.last_index() - start)}});
}

}  // namespace

void chamber_step(StepContext& ctx, const Step& s, const ChamberStep& c, bool interruptible) {
  rig::Chamber& ch = *ctx.opt.chamber;
  try {
    switch (c.action) {
      case ChamberAction::set_point:
        if (ch.profile_state() != rig::ChamberProfileState::idle) ch.terminate_profile();
        ch.set_set_point_c(*c.set_point_c);
        ctx.chamber_taken_over();
        break;
      case ChamberAction::ramp:
        if (ch.profile_state() != rig::ChamberProfileState::idle) ch.terminate_profile();
        ch.start_ramp(*c.target_c, *c.rate_c_per_min);
        ctx.chamber_taken_over();
        break;
      case ChamberAction::terminate:
        ch.terminate_profile();
        break;
      case ChamberAction::profile:
        run_profile(ctx, c, interruptible);
        break;
      case ChamberAction::wait_temp:
        wait_temp(ctx, s, c, interruptible);
        break;
    }
  } catch (const rig::RigError& e) {
    throw StepFailed(e.what(), "chamber");
  } catch (const std::invalid_argument& e) {
    throw StepFailed(std::string("chamber refused the step: ") + e.what(), "chamber");
  }
}

}  // namespace fogrig::procedures::detail
