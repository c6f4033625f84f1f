#include "procedures/step_acquire.hpp"

#include <spdlog/spdlog.h>

#include <algorithm>
#include <cmath>

#include "procedures/step_coil.hpp"
#include "procedures/table_encoder.hpp"
#include "rig/rig_error.hpp"

namespace fogrig::procedures::detail {

using nlohmann::json;

double wrap180(double d) {
  d = std::fmod(d, 360.0);
  if (d > 180.0) d -= 360.0;
  if (d <= -180.0) d += 360.0;
  return d;
}

double wrap360(double d) {
  d = std::fmod(d, 360.0);
  if (d < 0) d += 360.0;
  return d;
}

namespace {

json measured_conditions(StepContext& ctx, const Step& s, const AcquireStep& a,
                         std::optional<double> theta0) {
  json c = a.conditions;
  if (!s.needs_turntable() || ctx.opt.turntable == nullptr) return c;  // coil_current_a: read apart
  rig::Turntable& t = *ctx.opt.turntable;
  const int axis = a.motion ? a.motion->axis : 1;
  for (const auto& m : a.measure) {
    if (m == "azimuth_deg") c["azimuth_deg"] = wrap360(ctx.psi0 - (theta0 ? *theta0 : t.position_deg(axis)));
    if (m == "rate_dps" && !a.motion) {
      // A rate segment of the catalogue carries the commanded rate: that is its rate, and the
      // table's reading at the start is kept beside it (rate_read_dps) as a check.
      const double read = t.rate_dps(axis);
      if (c.contains("rate_cmd_dps") && c["rate_cmd_dps"].is_number()) {
        c["rate_dps"] = c["rate_cmd_dps"];
        c["rate_read_dps"] = read;
      } else {
        c["rate_dps"] = read;
      }
    }
  }
  return c;
}

// A tagged reading of the table's encoder on the run's sample clock.
struct EncoderReading {
  double deg = 0;
  double run_s = 0;
};

// A rate segment on a rig with a turntable reads the encoder at both ends (the rate ladder's
// reference: the measured angle over the readings' interval). A controller that refuses the
// tagged reading leaves the segment on its commanded rate (a warning event); a timeout or a lost
// link fails the step.
bool reads_encoder(const StepContext& ctx, const AcquireStep& a, const json& conditions) {
  return a.kind == "rate" && ctx.opt.turntable != nullptr && conditions.contains("rate_dps") &&
         conditions["rate_dps"].is_number();
}

std::optional<EncoderReading> read_encoder(StepContext& ctx, const Step& s, const AcquireStep& a,
                                           const char* end) {
  try {
    const rig::TaggedPosition p = ctx.opt.turntable->position_tagged(1);
    const std::optional<ClockPoint> at = ctx.imu.last_clock_point();
    if (!at) {
      ctx.event("warning",
                "segment " + a.label + ": no IMU sample with a time tag at its " + end +
                    ", so no encoder angle (the commanded rate is its reference)",
                {{"step", s.id}});
      return std::nullopt;
    }
    return EncoderReading{p.position_deg, run_clock_s(p.time_s, *at, ctx.imu.rate_hz())};
  } catch (const rig::DeviceError& e) {
    ctx.event("warning",
              "segment " + a.label + ": the table refused the tagged position reading (" + e.what() +
                  "), so no encoder angle (the commanded rate is its reference)",
              {{"step", s.id}});
    return std::nullopt;
  } catch (const rig::RigError& e) {
    throw StepFailed(e.what(), "turntable");
  }
}

// A static or rate segment. With the encoder (reads_encoder) the segment starts at the first
// sample after the start reading and ends at the last sample before the end reading, so the
// readings bracket its samples however long a reading took on the rig clock (at maximum speed a
// reading can take seconds of it); the end reading comes after the planned samples, and the
// samples up to it, still at the same rate, are the segment's too.
void acquire_static(StepContext& ctx, const Step& s, const AcquireStep& a, bool interruptible) {
  ImuRecorder& imu = ctx.imu;
  json conditions = measured_conditions(ctx, s, a, std::nullopt);
  // The coil's current at both ends (their mean is the segment's): read before the first sample
  // and after the last, like the encoder.
  // (Plain doubles and a flag: GCC 12 takes optionals here for maybe-uninitialized.)
  const bool reads_coil = s.needs_coil();
  const double coil0 = reads_coil ? read_coil_current(ctx) : 0.0;
  double coil1 = 0.0;
  if (reads_coil) conditions[kMeasureCoilCurrent] = coil0;
  std::int64_t first = imu.last_index() + 1;  // before the start reading: it comes after
  const std::optional<EncoderReading> enc0 =
      reads_encoder(ctx, a, conditions) ? read_encoder(ctx, s, a, "start") : std::nullopt;
  // The azimuth at the segment's first sample: the start reading's, less than a sample before it
  // (a position read before it is up to a reading's time older: 20° at 10 °/s when a reading
  // takes 2 s of rig time, and the Earth rate's horizontal part seen by a skew gyro with it).
  if (enc0 && conditions.contains("azimuth_deg")) conditions["azimuth_deg"] = wrap360(ctx.psi0 - enc0->deg);
  if (enc0) first = std::max(first, static_cast<std::int64_t>(std::ceil(enc0->run_s * imu.rate_hz() - 1e-6)));
  if (a.from_crossing && ctx.state.cross_index >= 0 && ctx.state.cross_index < first)
    first = ctx.state.cross_index;
  ctx.state.cross_index = -1;
  ctx.set_step_clock(first, a.samples);
  const std::int64_t seg = ctx.store.begin_segment(ctx.run, 0, a.label, a.kind, first, conditions);
  std::int64_t last = first + a.samples - 1;
  std::optional<EncoderReading> enc1;
  try {
    ctx.wait_samples(last, interruptible, interruptible, true);
    if (reads_coil) coil1 = read_coil_current(ctx);  // a StepFailed closes the segment whole below
    if (enc0) {
      enc1 = read_encoder(ctx, s, a, "end");  // a StepFailed closes the segment whole below
      if (enc1) {
        last = std::max(last, static_cast<std::int64_t>(std::floor(enc1->run_s * imu.rate_hz() + 1e-6)) - 1);
        ctx.wait_samples(last, interruptible, interruptible, true);
      }
    }
  } catch (const Suspended&) {
    // The step is redone (or the run aborted): this partial acquisition is not data.
    ctx.store.end_segment(seg, first - 1);
    ctx.event("warning", "segment " + a.label + " discarded (interrupted)",
              {{"step", s.id}, {"first_sample", first}, {"last_sample", imu.last_index()}});
    throw;
  } catch (...) {
    // A storage error is the cause; closing the segment may fail the same way (a locked
    // database, a full disk): then it stays open (closed empty on resume) and the cause is
    // what the run records.
    try {
      ctx.store.end_segment(seg, std::max(first - 1, std::min(imu.last_index(), last)));
    } catch (const storage::StorageError& e) {
      spdlog::error("run {}: closing segment {} failed: {}", ctx.run, a.label, e.what());
    }
    throw;
  }
  json measured = conditions;
  if (reads_coil) {
    measured[kMeasureCoilCurrent] = 0.5 * (coil0 + coil1);
    measured["coil_current_start_a"] = coil0;
    measured["coil_current_end_a"] = coil1;
  }
  if (!enc0.has_value() || !enc1.has_value()) {
    if (reads_coil)
      ctx.store.end_segment(seg, last, measured);
    else
      ctx.store.end_segment(seg, last);
    return;
  }
  const EncoderReading r0 = enc0.value(), r1 = enc1.value();
  measured["table_angle_deg"] =
      turned_deg(r0.deg, r1.deg, conditions["rate_dps"].get<double>() * (r1.run_s - r0.run_s));
  measured["table_angle_start_s"] = r0.run_s;
  measured["table_angle_end_s"] = r1.run_s;
  ctx.store.end_segment(seg, last, measured);
}

// A turn recorded whole: the segment starts with the move command and ends `samples` after the
// table settled; it is written once the turn is measured.
void acquire_turn(StepContext& ctx, const Step& s, const AcquireStep& a, bool interruptible) {
  ImuRecorder& imu = ctx.imu;
  rig::Turntable& t = *ctx.opt.turntable;
  const TableMotion& m = *a.motion;
  const int axis = m.axis;
  std::map<int, double>& table_target = ctx.state.table_target;
  if (t.mode(axis) != rig::TableMode::position) t.set_mode(axis, rig::TableMode::position);
  const double theta0 = t.position_deg(axis);
  ctx.state.turn_start.emplace(s.id, theta0);  // kept for a retry
  const double from = table_target.count(axis) ? table_target[axis] : theta0;
  const double target = m.position_deg ? *m.position_deg : from + *m.move_by_deg;
  if (std::abs(target) > 360.0)
    throw StepFailed("turn target " + json(target).dump() + "° of axis " + std::to_string(axis) +
                     " is outside ±360° (position the table first)");
  const double planned = target - from;
  t.set_rate_limit(rig::TableMode::position, axis, *m.rate_dps);
  json conditions = measured_conditions(ctx, s, a, theta0);
  const std::int64_t first = imu.last_index() + 1;
  ctx.set_step_clock(first, a.samples + ctx.samples_of(std::abs(planned) / *m.rate_dps));
  t.move_to(axis, target);
  table_target[axis] = target;
  ctx.wait_settled(axis, interruptible);
  const std::int64_t last = imu.last_index() + a.samples;
  if (a.samples > 0) ctx.wait_samples(last, interruptible, false);
  const double theta1 = t.position_deg(axis);
  const double turn = planned + wrap180(theta1 - theta0 - planned);
  for (const auto& k : a.measure) {
    if (k == "turn_deg") conditions["turn_deg"] = turn;
    if (k == "rate_dps") conditions["rate_dps"] = (turn < 0 ? -1.0 : 1.0) * *m.rate_dps;
  }
  const std::int64_t seg = ctx.store.begin_segment(ctx.run, 0, a.label, a.kind, first, conditions);
  ctx.store.end_segment(seg, last);
  ctx.state.turn_start.erase(s.id);
}

}  // namespace

void acquire_step(StepContext& ctx, const Step& s, const AcquireStep& a, bool interruptible) {
  if (!a.motion) return acquire_static(ctx, s, a, interruptible);
  try {
    acquire_turn(ctx, s, a, interruptible);
  } catch (const rig::RigError& e) {
    throw StepFailed(e.what(), "turntable");
  }
}

void rewind_turn(StepContext& ctx, const Step& s, std::optional<double> start_deg) {
  const auto* a = s.get_if<AcquireStep>();
  if (a == nullptr || !a->motion || ctx.opt.turntable == nullptr) return;
  if (!start_deg) {
    auto it = ctx.state.turn_start.find(s.id);
    if (it == ctx.state.turn_start.end()) return;
    start_deg = it->second;
  }
  try {
    rig::Turntable& t = *ctx.opt.turntable;
    const int axis = a->motion->axis;
    if (t.mode(axis) != rig::TableMode::position) t.set_mode(axis, rig::TableMode::position);
    t.move_to(axis, *start_deg);
    ctx.state.table_target[axis] = *start_deg;
    ctx.wait_settled(axis, true);
    ctx.event("info", "table back at the start of the turn of step " + s.id,
              {{"step", s.id}, {"axis", axis}, {"position_deg", *start_deg}});
  } catch (const rig::RigError& e) {
    throw StepFailed(e.what(), "turntable");
  }
}

}  // namespace fogrig::procedures::detail
