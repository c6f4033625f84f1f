#include "procedures/engine.hpp"

#include <spdlog/spdlog.h>

#include <algorithm>
#include <atomic>
#include <boost/asio/post.hpp>
#include <boost/asio/thread_pool.hpp>
#include <cmath>
#include <condition_variable>
#include <deque>
#include <filesystem>
#include <fstream>
#include <map>
#include <mutex>
#include <set>
#include <thread>

#include "procedures/run_analysis.hpp"
#include "rig/rig_error.hpp"
#include "storage/sample_store.hpp"

namespace fogrig::procedures {

using nlohmann::json;
using storage::RunStatus;
using Clock = std::chrono::steady_clock;

Control control_from_string(const std::string& s) {
  if (s == "pause") return Control::pause;
  if (s == "resume") return Control::resume;
  if (s == "stop") return Control::stop;
  if (s == "abort") return Control::abort;
  if (s == "halt") return Control::halt;
  throw PlanError("action", "unknown action '" + s + "' (pause, resume, stop, abort, halt)");
}

SuspendPolicy suspend_policy_from_string(const std::string& s) {
  if (s == "pause") return SuspendPolicy::pause;
  if (s == "abort") return SuspendPolicy::abort;
  throw PlanError("policy", "unknown suspender policy '" + s + "' (pause, abort)");
}

namespace {
// How long a run's failure is retried into a database another connection keeps locked.
constexpr auto kRecordFailureFor = std::chrono::seconds(60);

// Why the main sequence ended early.
enum class Ending { none, stop, abort, halt, fail };

struct StepFailed : std::runtime_error {
  StepFailed(const std::string& what, std::string src = "engine")
      : std::runtime_error(what), source(std::move(src)) {}
  std::string source;  // engine | turntable | chamber
};
struct Interrupted {
  Ending how;
};
// A suspender tripped.
struct Suspended {
  std::string kind;  // stream | chamber | table | link
  std::string what;
  SuspendPolicy policy;
};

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

const char* policy_name(SuspendPolicy p) { return p == SuspendPolicy::pause ? "pause" : "abort"; }

// ψ0 from the options only (the daemon's turntable.zero_azimuth_deg, the rig's survey): never
// from the sim config (the truth) nor a default on a rig with a turntable.
double zero_azimuth(const EngineOptions& o) {
  if (std::isfinite(o.zero_azimuth_deg)) return o.zero_azimuth_deg;
  if (o.turntable != nullptr)
    throw std::invalid_argument(
        "turntable.zero_azimuth_deg: is required with a turntable (ψ0, the surveyed azimuth of X_P at table "
        "angle 0)");
  return 0.0;  // no table: no azimuth is planned or measured
}

// Refuses a plan whose steps need a device this rig lacks, naming the first such step.
void check_devices(const Plan& plan, const EngineOptions& o) {
  for (std::size_t i = 0; i < plan.steps.size(); ++i) {
    const Step& s = plan.steps[i];
    const std::string where = "steps[" + std::to_string(i) + "]";
    if (s.needs_turntable() && o.turntable == nullptr)
      throw PlanError(where,
                      "step " + s.id + " (" + to_string(s.type) + ") needs a turntable; this rig has none");
    if (s.needs_chamber() && o.chamber == nullptr)
      throw PlanError(
          where, "step " + s.id + " (" + to_string(s.type) + ") needs a thermal chamber; this rig has none");
  }
}

// The axes a plan moves (for the safe state and the table suspender).
std::set<int> plan_axes(const Plan& plan) {
  std::set<int> axes;
  for (const auto& s : plan.steps) {
    if (s.type == StepType::turntable) axes.insert(s.table.axis);
    if (s.motion) axes.insert(s.motion->axis);
    if (!s.measure.empty()) axes.insert(s.motion ? s.motion->axis : 1);
  }
  return axes;
}

std::int64_t counter_of(const json& st, const char* key) {
  return st.contains(key) && st[key].is_number() ? st[key].get<std::int64_t>() : 0;
}

// One reading of the link counters at a rig-time sample (the link-error suspender's window).
struct LinkSnapshot {
  std::int64_t index;  // rig clock (sample index) of the reading
  std::int64_t frames, crc_errors, lost_samples;
};
}  // namespace

struct Engine::Impl {
  EngineOptions opt;
  ImuRecorder& imu;
  boost::asio::thread_pool pool;
  const double psi0;

  mutable std::mutex mu;
  std::condition_variable cv;
  std::optional<std::int64_t> active;
  // The run whose chamber safe state failed (guarded by mu); retry_chamber_safe_state() holds
  // safe_mu while it commands the chamber, and a run's start takes safe_mu before it becomes
  // active, so a retry never overrides a new run's set point.
  std::optional<std::int64_t> chamber_safe_pending;
  std::mutex safe_mu;
  std::thread runner;
  bool pause_requested = false;
  bool paused = false;
  bool suspended = false;
  Ending end_requested = Ending::none;
  // open prompt
  json prompt = nullptr;
  std::optional<std::string> answer;
  // progress
  json progress = json::object();
  // runs whose pipelines are still running
  std::map<std::int64_t, bool> pending;  // run -> done
  std::map<std::int64_t, RunStatus> finals;

  // Run-thread state.
  std::set<int> axes;                  // table axes the plan uses
  std::map<int, double> table_target;  // last commanded absolute position per axis
  bool chamber_commanded = false;
  std::int64_t cross_index = -1;             // sample of the last crossing wait's crossing (−1: none)
  std::int64_t next_check = 0;               // sample index of the next suspender check
  std::deque<LinkSnapshot> link_window;      // readings over the last link_window_s (oldest first)
  std::map<std::string, double> turn_start;  // step id → table position at the start of its turn

  Impl(EngineOptions o, ImuRecorder& i)
      : opt(std::move(o)),
        imu(i),
        pool(static_cast<std::size_t>(std::max(1, opt.pipeline_threads))),
        psi0(zero_azimuth(opt)) {}

  void emit(const json& j) {
    if (opt.on_event) {
      try {
        opt.on_event(j);
      } catch (const std::exception& e) {
        spdlog::warn("engine: live subscriber failed: {}", e.what());
      }
    }
  }

  void event(storage::RunStore& store, std::int64_t run, const std::string& level, const std::string& message,
             const json& data = json::object(), const std::string& source = "engine") {
    const std::int64_t sample = imu.last_index();
    const std::int64_t id = store.add_event(run, level, source, message, data, sample);
    emit({{"type", "event"},
          {"run", run},
          {"id", id},
          {"level", level},
          {"source", source},
          {"message", message},
          {"sample", sample},
          {"data", data}});
  }

  // Checkpoint: honours pause (blocking until resume or an ending) and endings (throws).
  void checkpoint(storage::RunStore& store, std::int64_t run) {
    std::unique_lock lk(mu);
    if (end_requested != Ending::none) throw Interrupted{end_requested};
    if (!pause_requested) return;
    paused = true;
    lk.unlock();
    store.set_status(run, RunStatus::paused, "paused by operator");
    event(store, run, "info", "run paused");
    lk.lock();
    cv.wait(lk, [&] { return !pause_requested || end_requested != Ending::none; });
    paused = false;
    const Ending e = end_requested;
    lk.unlock();
    if (e != Ending::none) throw Interrupted{e};
    store.set_status(run, RunStatus::running);
    event(store, run, "info", "run resumed");
  }

  Ending ending() {
    std::lock_guard lk(mu);
    return end_requested;
  }

  double rig_s(std::int64_t samples) const { return static_cast<double>(samples) / imu.rate_hz(); }
  std::int64_t samples_of(double s) const {
    return static_cast<std::int64_t>(std::llround(s * imu.rate_hz()));
  }

  // ---- suspenders -------------------------------------------------------------------------
  // The first tripped condition of `kind` ("" = any), or none. Device errors while checking
  // are step failures (thrown).
  std::optional<Suspended> probe(const std::string& kind) {
    const SuspenderOptions& so = opt.suspenders;
    try {
      if ((kind.empty() || kind == "table") && opt.turntable != nullptr) {
        for (int axis : axes) {
          const rig::TableAxisStatus st = opt.turntable->status(axis);
          if (st.state == rig::TableAxisState::fault)
            return Suspended{"table",
                             "table fault on axis " + std::to_string(axis) + " (code " +
                                 std::to_string(st.fault_code) + ")",
                             so.table_fault};
          const rig::TableInterlock il = opt.turntable->interlock(axis);
          if (il != rig::TableInterlock::closed)
            return Suspended{"table",
                             std::string("table interlock ") +
                                 (il == rig::TableInterlock::open ? "open" : "fault") + " on axis " +
                                 std::to_string(axis),
                             so.table_fault};
        }
      }
    } catch (const rig::RigError& e) {
      throw StepFailed(std::string("turntable check failed: ") + e.what(), "turntable");
    }
    try {
      if ((kind.empty() || kind == "chamber") && opt.chamber != nullptr && chamber_commanded &&
          so.chamber_band_c > 0) {
        const double air = opt.chamber->air_temperature_c();
        const double sp = opt.chamber->set_point_c();
        if (std::abs(air - sp) > so.chamber_band_c) {
          char buf[160];
          std::snprintf(buf, sizeof buf,
                        "chamber out of band: air %.2f °C, set point %.2f °C (band ±%.2f °C)", air, sp,
                        so.chamber_band_c);
          return Suspended{"chamber", buf, so.chamber_out_of_band};
        }
      }
    } catch (const rig::RigError& e) {
      throw StepFailed(std::string("chamber check failed: ") + e.what(), "chamber");
    }
    if ((kind.empty() || kind == "link") && so.link_error_rate > 0) {
      const json st = imu.stats();
      if (st.contains("frames") && st["frames"].is_number()) {
        if (auto trip = link_check(st)) return trip;
      }
    }
    return std::nullopt;
  }

  // The link-error suspender: the fraction of frames lost over the last link_window_s of rig
  // time (SuspenderOptions::link_errors).
  std::optional<Suspended> link_check(const json& st) {
    const SuspenderOptions& so = opt.suspenders;
    const LinkSnapshot now{imu.last_index(), counter_of(st, "frames"), counter_of(st, "crc_errors"),
                           counter_of(st, "lost_samples")};
    if (!link_window.empty() &&
        (now.frames < link_window.back().frames || now.index < link_window.back().index))
      link_window.clear();  // counters or clock restarted (a resumed run, a new link): a new window
    link_window.push_back(now);
    const std::int64_t window_n = std::max<std::int64_t>(1, samples_of(so.link_window_s));
    // Keep one reading at least a full window old (the base), drop older ones.
    while (link_window.size() > 2 && link_window[1].index <= now.index - window_n) link_window.pop_front();
    const LinkSnapshot& base = link_window.front();
    const std::int64_t frames = now.frames - base.frames;
    const std::int64_t lost =
        std::max(now.lost_samples - base.lost_samples, now.crc_errors - base.crc_errors);
    if (lost <= 0 || frames + lost <= 0) return std::nullopt;
    const double rate = static_cast<double>(lost) / static_cast<double>(frames + lost);
    const bool full = base.index <= now.index - window_n;
    const bool trips = full ? rate > so.link_error_rate
                            : static_cast<double>(lost) > so.link_error_rate * static_cast<double>(window_n);
    if (!trips) return std::nullopt;
    char buf[200];
    std::snprintf(buf, sizeof buf,
                  "link error rate %.4f above %.4f (%lld frames lost of %lld in %.1f s of rig time)", rate,
                  so.link_error_rate, static_cast<long long>(lost), static_cast<long long>(frames + lost),
                  rig_s(now.index - base.index));
    return Suspended{"link", buf, so.link_errors};
  }

  // The chamber band is watched during acquisitions only (a set-point change or a boost between
  // them is meant to leave the air far from the set point).
  void check_suspenders(bool acquiring) {
    const std::int64_t now = imu.last_index();
    if (now < next_check) return;
    next_check = now + std::max<std::int64_t>(1, samples_of(opt.suspenders.check_interval_s));
    for (const char* kind : {"table", "link"})
      if (auto s = probe(kind)) throw *s;
    if (acquiring)
      if (auto s = probe("chamber")) throw *s;
  }

  // Waits on the rig clock until sample `target`. `interruptible` steps end on stop/abort and
  // are watched by the suspenders (`watch`, `acquiring`: the chamber band too); cleanup steps
  // fail when the stream is lost.
  void wait_samples(std::int64_t target, bool interruptible, bool watch, bool acquiring = false) {
    auto last_progress = Clock::now();
    std::int64_t last = imu.last_index();
    while (imu.last_index() < target) {
      if (interruptible) {
        const Ending e = ending();
        if (e != Ending::none) throw Interrupted{e};
        if (watch) check_suspenders(acquiring);
      }
      imu.wait_for_index(target, std::chrono::milliseconds(100));
      const std::int64_t now = imu.last_index();
      if (now != last) {
        last = now;
        last_progress = Clock::now();
      } else if (Clock::now() - last_progress > opt.stream_timeout) {
        const std::string what = "IMU stream lost: no sample for " +
                                 std::to_string(opt.stream_timeout.count()) + " ms (last index " +
                                 std::to_string(now) + ")";
        if (interruptible) throw Suspended{"stream", what, opt.suspenders.stream_lost};
        throw StepFailed(what);
      }
      update_progress_sample(now);
    }
  }

  // Waits for one more sample (or a short wall time), watching endings and the stream.
  void tick(bool interruptible, Clock::time_point& last_progress, std::int64_t& last) {
    if (interruptible) {
      const Ending e = ending();
      if (e != Ending::none) throw Interrupted{e};
    }
    imu.wait_for_index(last + 1, std::chrono::milliseconds(50));
    const std::int64_t now = imu.last_index();
    if (now != last) {
      last = now;
      last_progress = Clock::now();
      update_progress_sample(now);
    } else if (Clock::now() - last_progress > opt.stream_timeout) {
      const std::string what =
          "IMU stream lost: no sample for " + std::to_string(opt.stream_timeout.count()) + " ms";
      if (interruptible) throw Suspended{"stream", what, opt.suspenders.stream_lost};
      throw StepFailed(what);
    }
  }

  // Polls the axis on the rig clock until it is settled (fault → DeviceError from the status,
  // or a step failure; timeout on the rig clock → step failure), then waits settle_margin_s.
  void wait_settled(int axis, bool interruptible) {
    rig::Turntable& t = *opt.turntable;
    const std::int64_t start = imu.last_index();
    const std::int64_t limit = start + samples_of(opt.settle_timeout_s);
    auto last_progress = Clock::now();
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
        // The table-fault suspender's policy holds during a move as during an acquisition
        // (it used to be a plain step failure here: `failed`, whatever the policy said).
        if (interruptible)
          throw Suspended{"table",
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

  // Rate → 0 and position mode on every axis the plan used (errors are reported, not thrown);
  // false when an axis refused.
  bool stop_table(storage::RunStore* store, std::int64_t run) {
    if (opt.turntable == nullptr) return true;
    rig::Turntable& t = *opt.turntable;
    bool ok = true;
    for (int axis : axes) {
      try {
        if (t.mode(axis) == rig::TableMode::rate) t.set_rate(axis, 0.0);
        t.set_mode(axis, rig::TableMode::position);
        table_target.erase(axis);
      } catch (const std::exception& e) {
        const std::string m =
            "safe state: stopping turntable axis " + std::to_string(axis) + " failed: " + e.what();
        spdlog::error("run {}: {}", run, m);
        if (store) event(*store, run, "error", m, {{"axis", axis}}, "turntable");
        ok = false;
      }
    }
    return ok;
  }

  // The chamber's part of the safe state; on failure the run is remembered, and
  // retry_chamber_safe_state() tries again once the chamber answers.
  bool chamber_safe(std::int64_t run, std::string* error) {
    try {
      opt.chamber->terminate_profile();
      opt.chamber->set_set_point_c(opt.ambient_c);
      std::lock_guard lk(mu);
      chamber_safe_pending.reset();
      return true;
    } catch (const std::exception& e) {
      if (error) *error = e.what();
      std::lock_guard lk(mu);
      chamber_safe_pending = run;
      return false;
    }
  }
  std::string chamber_safe_done() const {
    return "profile terminated, set point " + json(opt.ambient_c).dump() + " °C";
  }
  // A run's chamber command: the run now owns the chamber, so an earlier run's failed safe
  // state is not retried over it.
  void chamber_taken_over() {
    chamber_commanded = true;
    std::lock_guard lk(mu);
    chamber_safe_pending.reset();
  }

  void safe_state(storage::RunStore& store, std::int64_t run) {
    json done = json::object();
    if (opt.turntable != nullptr && !axes.empty()) {
      // A faulted axis refuses commands: it is Off and brakes by itself (say so, not "stopped").
      done["turntable"] =
          stop_table(&store, run) ? "stopped, position mode" : "not commanded: see the error event";
    }
    if (opt.chamber != nullptr && chamber_commanded) {
      std::string error;
      if (chamber_safe(run, &error))
        done["chamber"] = chamber_safe_done();
      else
        event(store, run, "error",
              "safe state: chamber failed: " + error + " (retried once the chamber answers again)",
              json::object(), "chamber");
    }
    if (!done.empty()) event(store, run, "info", "safe state", done);
  }

  // ---- progress -----------------------------------------------------------------------------
  std::int64_t run_id = 0;
  double plan_duration_s = 0;
  double done_before_step_s = 0;
  std::int64_t step_first = 0;
  std::int64_t step_samples = 0;
  Clock::time_point run_wall_start;
  std::int64_t run_first_index = 0;

  void update_progress_sample(std::int64_t now) {
    std::lock_guard lk(mu);
    const double rate = imu.rate_hz();
    const double step_done = step_samples > 0 ? std::min<double>(static_cast<double>(now - step_first + 1),
                                                                 static_cast<double>(step_samples)) /
                                                    rate
                                              : 0.0;
    const double done = done_before_step_s + std::max(0.0, step_done);
    const double wall = std::chrono::duration<double>(Clock::now() - run_wall_start).count();
    const double rig_elapsed = static_cast<double>(now - run_first_index + 1) / rate;
    const double speed = wall > 0.5 && rig_elapsed > 0 ? rig_elapsed / wall : 0.0;
    progress["fraction"] = plan_duration_s > 0 ? std::min(1.0, done / plan_duration_s) : 0.0;
    progress["rig_elapsed_s"] = rig_elapsed;
    progress["rig_remaining_s"] = std::max(0.0, plan_duration_s - done);
    progress["speed"] = speed;
    progress["eta_s"] = speed > 0 ? json(std::max(0.0, plan_duration_s - done) / speed) : json(nullptr);
    progress["step_fraction"] =
        step_samples > 0 ? std::min(1.0, step_done * rate / static_cast<double>(step_samples)) : 0.0;
    progress["sample"] = now;
  }

  void set_step_clock(std::int64_t first, std::int64_t n) {
    std::lock_guard lk(mu);
    step_first = first;
    step_samples = n;
  }

  // ---- steps --------------------------------------------------------------------------------
  // Records an acquisition's segment [first, last] with its conditions.
  void record_segment(storage::RunStore& store, std::int64_t run, const Step& s, std::int64_t first,
                      std::int64_t last, const json& conditions) {
    const std::int64_t seg = store.begin_segment(run, 0, s.label, s.kind, first, conditions);
    store.end_segment(seg, last);
  }

  json measured_conditions(const Step& s, std::optional<double> theta0) {
    json c = s.conditions;
    if (s.measure.empty()) return c;
    rig::Turntable& t = *opt.turntable;
    const int axis = s.motion ? s.motion->axis : 1;
    for (const auto& m : s.measure) {
      if (m == "azimuth_deg") c["azimuth_deg"] = wrap360(psi0 - (theta0 ? *theta0 : t.position_deg(axis)));
      if (m == "rate_dps" && !s.motion) c["rate_dps"] = t.rate_dps(axis);
    }
    return c;
  }

  void acquire(storage::RunStore& store, std::int64_t run, const Step& s, bool interruptible) {
    if (!s.motion) {
      const json conditions = measured_conditions(s, std::nullopt);
      std::int64_t first = imu.last_index() + 1;
      if (s.from_crossing && cross_index >= 0 && cross_index < first) first = cross_index;
      cross_index = -1;
      set_step_clock(first, s.samples);
      const std::int64_t seg = store.begin_segment(run, 0, s.label, s.kind, first, conditions);
      try {
        wait_samples(first + s.samples - 1, interruptible, interruptible, true);
      } catch (const Suspended&) {
        // The step is redone (or the run aborted): this partial acquisition is not data.
        store.end_segment(seg, first - 1);
        event(store, run, "warning", "segment " + s.label + " discarded (interrupted)",
              {{"step", s.id}, {"first_sample", first}, {"last_sample", imu.last_index()}});
        throw;
      } catch (...) {
        // A storage error is the cause; closing the segment may fail the same way (a locked
        // database, a full disk): then it stays open (closed empty on resume) and the cause is
        // what the run records.
        try {
          store.end_segment(seg, std::max(first - 1, std::min(imu.last_index(), first + s.samples - 1)));
        } catch (const storage::StorageError& e) {
          spdlog::error("run {}: closing segment {} failed: {}", run, s.label, e.what());
        }
        throw;
      }
      store.end_segment(seg, first + s.samples - 1);
      return;
    }
    // A turn recorded whole: the segment starts with the move command and ends `samples`
    // after the table settled; it is written once the turn is measured.
    rig::Turntable& t = *opt.turntable;
    const TableMotion& m = *s.motion;
    const int axis = m.axis;
    try {
      if (t.mode(axis) != rig::TableMode::position) t.set_mode(axis, rig::TableMode::position);
      const double theta0 = t.position_deg(axis);
      turn_start.emplace(s.id, theta0);  // kept for a retry
      const double from = table_target.count(axis) ? table_target[axis] : theta0;
      const double target = m.position_deg ? *m.position_deg : from + *m.move_by_deg;
      if (std::abs(target) > 360.0)
        throw StepFailed("turn target " + json(target).dump() + "° of axis " + std::to_string(axis) +
                         " is outside ±360° (position the table first)");
      const double planned = target - from;
      t.set_rate_limit(rig::TableMode::position, axis, *m.rate_dps);
      json conditions = measured_conditions(s, theta0);
      const std::int64_t first = imu.last_index() + 1;
      set_step_clock(first, s.samples + samples_of(std::abs(planned) / *m.rate_dps));
      t.move_to(axis, target);
      table_target[axis] = target;
      wait_settled(axis, interruptible);
      const std::int64_t last = imu.last_index() + s.samples;
      if (s.samples > 0) wait_samples(last, interruptible, false);
      const double theta1 = t.position_deg(axis);
      const double turn = planned + wrap180(theta1 - theta0 - planned);
      for (const auto& k : s.measure) {
        if (k == "turn_deg") conditions["turn_deg"] = turn;
        if (k == "rate_dps") conditions["rate_dps"] = (turn < 0 ? -1.0 : 1.0) * *m.rate_dps;
      }
      record_segment(store, run, s, first, last, conditions);
      turn_start.erase(s.id);
    } catch (const rig::RigError& e) {
      throw StepFailed(e.what(), "turntable");
    }
  }

  void turntable_step(const Step& s, bool interruptible) {
    rig::Turntable& t = *opt.turntable;
    const TableMotion& m = s.table;
    try {
      if (m.mode == "position") {
        if (t.mode(m.axis) == rig::TableMode::rate) t.set_rate(m.axis, 0.0);
        if (t.mode(m.axis) != rig::TableMode::position) t.set_mode(m.axis, rig::TableMode::position);
        if (m.rate_dps) t.set_rate_limit(rig::TableMode::position, m.axis, *m.rate_dps);
        t.move_to(m.axis, *m.position_deg);
        table_target[m.axis] = *m.position_deg;
      } else if (m.mode == "rate") {
        if (t.mode(m.axis) != rig::TableMode::rate) t.set_mode(m.axis, rig::TableMode::rate);
        t.set_rate(m.axis, *m.rate_dps);
        table_target.erase(m.axis);
      } else {  // stop
        if (t.mode(m.axis) == rig::TableMode::rate) t.set_rate(m.axis, 0.0);
        t.set_mode(m.axis, rig::TableMode::position);
        table_target.erase(m.axis);
      }
      set_step_clock(imu.last_index() + 1, samples_of(s.expected_s));
      if (m.wait_settled) wait_settled(m.axis, interruptible);
    } catch (const rig::RigError& e) {
      throw StepFailed(e.what(), "turntable");
    }
  }

  void chamber_step(storage::RunStore& store, std::int64_t run, const Step& s, bool interruptible) {
    rig::Chamber& ch = *opt.chamber;
    const ChamberCommand& c = s.chamber;
    try {
      if (c.action == "set_point") {
        if (ch.profile_state() != rig::ChamberProfileState::idle) ch.terminate_profile();
        ch.set_set_point_c(*c.set_point_c);
        chamber_taken_over();
      } else if (c.action == "ramp") {
        if (ch.profile_state() != rig::ChamberProfileState::idle) ch.terminate_profile();
        ch.start_ramp(*c.target_c, *c.rate_c_per_min);
        chamber_taken_over();
      } else if (c.action == "terminate") {
        ch.terminate_profile();
      } else if (c.action == "profile") {
        // Every phase starts at its planned sample from the step's start, so the time the
        // commands take does not add up (rig time, as everywhere).
        const std::int64_t start = imu.last_index();
        std::int64_t total = 0;
        for (const auto& p : c.phases) total += samples_of(p.duration_s);
        set_step_clock(start + 1, total);
        std::int64_t at = start;
        for (const auto& p : c.phases) {
          if (ch.profile_state() != rig::ChamberProfileState::idle) ch.terminate_profile();
          ch.set_set_point_c(p.set_point_c);
          if (p.ramp_to_c) ch.start_ramp(*p.ramp_to_c, *p.rate_c_per_min);
          chamber_taken_over();
          at += samples_of(p.duration_s);
          if (at > imu.last_index()) wait_samples(at, interruptible, false);
        }
      } else {  // wait_temp
        const std::int64_t start = imu.last_index();
        const std::int64_t stable_n = samples_of(c.stable_s);
        const std::int64_t timeout_n = c.timeout_s > 0 ? samples_of(c.timeout_s) : -1;
        set_step_clock(start + 1, samples_of(s.expected_s));
        std::int64_t in_band_since = -1;  // sample index; -1 = out of band
        auto last_progress = Clock::now();
        std::int64_t last = start;
        std::int64_t next_read = start;
        double temp = 0;
        for (;;) {
          const std::int64_t now = imu.last_index();
          if (now >= next_read) {
            // Read the temperature at most every 0.1 s of rig time.
            next_read = now + std::max<std::int64_t>(1, samples_of(0.1));
            if (c.source == "imu") {
              const auto t = imu.temperature_c();
              if (!t)
                throw StepFailed("wait_temp: the IMU stream carries no temperature (use source \"air\")");
              temp = *t;
            } else {
              temp = ch.air_temperature_c();
            }
            if (!c.cross.empty()) {
              if (c.cross == "up" ? temp >= *c.target_c : temp <= *c.target_c) {
                cross_index = now;  // the sample whose temperature crossed (an acquire may start there)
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
                          c.source.c_str(), temp, *c.target_c, c.band_c, c.timeout_s);
            throw StepFailed(buf, "chamber");
          }
          // Hours of waiting for a temperature are watched like a wait step (table, link; the
          // chamber band is not: the air is meant to be away from the set point here).
          if (interruptible) check_suspenders(false);
          tick(interruptible, last_progress, last);
        }
        event(store, run, "info", "temperature reached",
              {{"step", s.id},
               {"source", c.source},
               {"temp_c", temp},
               {"waited_s", rig_s(imu.last_index() - start)}});
      }
    } catch (const rig::RigError& e) {
      throw StepFailed(e.what(), "chamber");
    } catch (const std::invalid_argument& e) {
      throw StepFailed(std::string("chamber refused the step: ") + e.what(), "chamber");
    }
  }

  void prompt_step(storage::RunStore& store, std::int64_t run, const Step& s, bool interruptible) {
    {
      std::lock_guard lk(mu);
      prompt = {{"run", run},
                {"step", s.id},
                {"text", s.text},
                {"choices", s.choices},
                {"timeout_s", s.timeout_s},
                {"action", s.action}};
      answer.reset();
      step_samples = 0;
    }
    event(store, run, "info", "operator prompt: " + s.text,
          {{"step", s.id}, {"choices", s.choices}, {"action", s.action}});
    emit({{"type", "prompt"},
          {"run", run},
          {"step", s.id},
          {"text", s.text},
          {"choices", s.choices},
          {"action", s.action}});
    std::unique_lock lk(mu);
    auto done = [&] { return answer.has_value() || (interruptible && end_requested != Ending::none); };
    if (s.timeout_s > 0) {
      if (!cv.wait_for(lk, std::chrono::duration<double>(s.timeout_s), done)) {
        prompt = nullptr;
        throw StepFailed("operator prompt timed out after " + json(s.timeout_s).dump() + " s");
      }
    } else {
      cv.wait(lk, done);
    }
    const auto a = answer;
    const Ending e = end_requested;
    prompt = nullptr;
    lk.unlock();
    if (!a) throw Interrupted{e};
    event(store, run, "info", "operator answered: " + *a, {{"step", s.id}, {"answer", *a}}, "operator");
  }

  void run_step(storage::RunStore& store, std::int64_t run, const Step& s, bool interruptible) {
    switch (s.type) {
      case StepType::acquire:
        acquire(store, run, s, interruptible);
        break;
      case StepType::wait: {
        const auto n = samples_of(s.duration_s);
        set_step_clock(imu.last_index() + 1, n);
        wait_samples(imu.last_index() + n, interruptible, interruptible);
        break;
      }
      case StepType::prompt:
        prompt_step(store, run, s, interruptible);
        break;
      case StepType::turntable:
        turntable_step(s, interruptible);
        break;
      case StepType::chamber:
        chamber_step(store, run, s, interruptible);
        break;
    }
  }

  // Before a turn is redone (suspension) or resumed, the table goes back to where it started.
  void rewind_turn(storage::RunStore& store, std::int64_t run, const Step& s,
                   std::optional<double> start_deg) {
    if (!s.motion || opt.turntable == nullptr) return;
    if (!start_deg) {
      auto it = turn_start.find(s.id);
      if (it == turn_start.end()) return;
      start_deg = it->second;
    }
    try {
      rig::Turntable& t = *opt.turntable;
      const int axis = s.motion->axis;
      if (t.mode(axis) != rig::TableMode::position) t.set_mode(axis, rig::TableMode::position);
      t.move_to(axis, *start_deg);
      table_target[axis] = *start_deg;
      wait_settled(axis, true);
      event(store, run, "info", "table back at the start of the turn of step " + s.id,
            {{"step", s.id}, {"axis", axis}, {"position_deg", *start_deg}});
    } catch (const rig::RigError& e) {
      throw StepFailed(e.what(), "turntable");
    }
  }

  // A paused suspension: waits until the condition has been clear for settle_s of rig time.
  // Returns the ending requested meanwhile (none = redo the step).
  Ending wait_suspension(storage::RunStore& store, std::int64_t run, const Suspended& x) {
    store.set_status(run, RunStatus::paused, "suspended: " + x.what);
    {
      std::lock_guard lk(mu);
      suspended = true;
    }
    const auto wall0 = Clock::now();
    const std::int64_t settle_n = samples_of(opt.suspenders.settle_s);
    std::optional<std::int64_t> clear_since;
    std::int64_t last = imu.last_index();
    Ending result = Ending::none;
    for (;;) {
      const Ending e = ending();
      if (e != Ending::none) {
        result = e;
        break;
      }
      if (opt.suspenders.max_suspension.count() > 0 && Clock::now() - wall0 > opt.suspenders.max_suspension) {
        result = Ending::abort;
        event(store, run, "error",
              "suspension did not clear within " + std::to_string(opt.suspenders.max_suspension.count()) +
                  " ms: aborting",
              {{"kind", x.kind}});
        break;
      }
      imu.wait_for_index(last + 1, std::chrono::milliseconds(50));
      const std::int64_t now = imu.last_index();
      const bool moved = now != last;
      last = now;
      bool clear = moved;  // a stream suspension clears when samples flow again
      if (moved && x.kind != "stream") {
        std::optional<Suspended> s;
        try {
          s = probe(x.kind);
        } catch (const StepFailed&) {
          clear = false;  // the device does not answer yet
        }
        if (s) clear = false;
      }
      if (!clear) {
        if (moved) clear_since.reset();
        continue;
      }
      if (!clear_since) clear_since = now;
      if (now - *clear_since >= settle_n) break;
    }
    {
      std::lock_guard lk(mu);
      suspended = false;
    }
    return result;
  }

  // ---- the run ------------------------------------------------------------------------------
  struct Exec {
    std::size_t index;  // in the plan
    bool replay;        // a state-restoring replay of a resumed run
  };

  // The disk-full reserve (EngineOptions::storage_reserve_path): made when missing (a full disk
  // makes it later), deleted to record a disk-full failure.
  void ensure_reserve() const {
    if (opt.storage_reserve_path.empty()) return;
    std::error_code ec;
    if (std::filesystem::file_size(opt.storage_reserve_path, ec) >= opt.storage_reserve_bytes && !ec) return;
    std::ofstream f(opt.storage_reserve_path, std::ios::binary | std::ios::trunc);
    const std::vector<char> block(64 * 1024, 0);
    for (std::size_t n = 0; f && n < opt.storage_reserve_bytes; n += block.size())
      f.write(block.data(), block.size());
    f.close();
    if (!f) {
      std::filesystem::remove(opt.storage_reserve_path, ec);
      spdlog::warn("engine: cannot make the storage reserve {} (disk full?)", opt.storage_reserve_path);
    }
  }
  bool release_reserve() const {
    std::error_code ec;
    return !opt.storage_reserve_path.empty() && std::filesystem::remove(opt.storage_reserve_path, ec);
  }

  void execute(std::int64_t run, Plan plan, std::vector<Exec> seq, std::int64_t first_index,
               std::map<std::string, double> resume_turn_start) {
    ensure_reserve();
    RunStatus final_status = RunStatus::completed;
    std::string reason;
    axes = plan_axes(plan);
    table_target.clear();
    turn_start = std::move(resume_turn_start);
    chamber_commanded = false;
    next_check = first_index;
    link_window.clear();
    try {
      storage::RunStore store(opt.db_path);
      run_wall_start = Clock::now();
      plan_duration_s = plan.duration_s();
      done_before_step_s = 0;
      if (!seq.empty())
        for (std::size_t k = 0; k < seq.front().index && !seq.front().replay; ++k)
          done_before_step_s += plan.steps[k].planned_duration_s(plan.rate_hz);
      imu.start_recording(run, first_index);
      run_first_index = first_index;
      store.set_status(run, RunStatus::running);
      event(store, run, "info", first_index == 0 ? "run started" : "run continued",
            {{"procedure", plan.procedure}, {"steps", plan.steps.size()}, {"first_sample", first_index}});
      Ending ended = Ending::none;
      for (std::size_t q = 0; q < seq.size();) {
        const std::size_t i = seq[q].index;
        const Step& s = plan.steps[i];
        if (s.group == StepGroup::cleanup) break;
        try {
          checkpoint(store, run);
          begin_step(store, run, s, i, plan.steps.size(), seq[q].replay);
          if (turn_start.count(s.id)) rewind_turn(store, run, s, std::nullopt);
          run_step(store, run, s, true);
          end_step(store, run, s, i, "completed", seq[q].replay);
          ++q;
        } catch (const Interrupted& x) {
          ended = x.how;
          end_step(store, run, s, i, "interrupted", seq[q].replay);
          break;
        } catch (const StepFailed& e) {
          ended = Ending::fail;
          reason = "step " + s.id + " failed: " + e.what();
          event(store, run, "error", reason, {{"step", s.id}}, e.source);
          end_step(store, run, s, i, "failed", seq[q].replay);
          break;
        } catch (const Suspended& x) {
          end_step(store, run, s, i, "suspended", seq[q].replay);
          event(store, run, "warning", "suspended: " + x.what,
                {{"step", s.id}, {"kind", x.kind}, {"policy", policy_name(x.policy)}});
          if (x.policy == SuspendPolicy::abort) {
            ended = Ending::abort;
            reason = "aborted by suspender: " + x.what;
            break;
          }
          const Ending e = wait_suspension(store, run, x);
          if (e != Ending::none) {
            ended = e;
            break;
          }
          store.set_status(run, RunStatus::running);
          event(store, run, "info", "suspension cleared: redoing step " + s.id,
                {{"step", s.id}, {"kind", x.kind}, {"settle_s", opt.suspenders.settle_s}});
        }
      }
      if (ended == Ending::stop) reason = "stopped by operator";
      if (ended == Ending::abort && reason.empty()) reason = "aborted by operator";
      if (ended == Ending::halt) reason = "halted by operator (emergency: cleanup skipped)";
      if (ended != Ending::none)
        event(store, run, "warning", "main sequence ended: " + reason, {{"ending", reason}});
      if (ended != Ending::halt) {
        // Cleanup always runs (TestStand-style), and cannot be interrupted except by halt.
        for (std::size_t k = 0; k < plan.steps.size(); ++k) {
          const Step& s = plan.steps[k];
          if (s.group != StepGroup::cleanup) continue;
          try {
            begin_step(store, run, s, k, plan.steps.size(), false);
            run_step(store, run, s, false);
            end_step(store, run, s, k, "completed", false);
          } catch (const StepFailed& e) {
            event(store, run, "error", "cleanup step " + s.id + " failed: " + e.what(), {{"step", s.id}},
                  e.source);
            end_step(store, run, s, k, "failed", false);
            if (ended == Ending::none) {
              ended = Ending::fail;
              reason = "cleanup step " + s.id + " failed: " + e.what();
            }
          } catch (const Interrupted&) {
            end_step(store, run, s, k, "interrupted", false);
            break;
          } catch (const Suspended& x) {  // not thrown by cleanup steps; kept for completeness
            end_step(store, run, s, k, "failed", false);
            if (ended == Ending::none) {
              ended = Ending::fail;
              reason = "cleanup step " + s.id + " failed: " + x.what;
            }
          }
        }
        if (ended != Ending::none) safe_state(store, run);
      }
      const std::int64_t last_sample = imu.last_index();
      imu.stop_recording();
      switch (ended) {
        case Ending::none:
          final_status = RunStatus::completed;
          break;
        case Ending::stop:
          final_status = RunStatus::stopped;
          break;
        case Ending::abort:
          final_status = RunStatus::aborted;
          break;
        case Ending::halt:
          final_status = RunStatus::halted;
          break;
        case Ending::fail:
          final_status = RunStatus::failed;
          break;
      }
      store.set_progress(run, progress_snapshot());
      store.set_status(run, final_status, reason);
      event(store, run, final_status == RunStatus::completed ? "info" : "warning",
            "run " + std::string(storage::to_string(final_status)) + (reason.empty() ? "" : ": " + reason),
            {{"rig_duration_s", rig_s(last_sample - first_index + 1)}, {"last_sample", last_sample}});
    } catch (const std::exception& e) {
      // Storage or recording error: fail loudly, and record it if the database still works.
      final_status = RunStatus::failed;
      reason = std::string("run failed: ") + e.what();
      spdlog::error("run {}: {}", run, reason);
      stop_table(nullptr, run);
      if (opt.chamber != nullptr && chamber_commanded) {
        std::string error;
        if (!chamber_safe(run, &error))
          spdlog::error("run {}: chamber safe state failed: {} (retried once the chamber answers again)", run,
                        error);
      }
      try {
        imu.stop_recording();
      } catch (const std::exception& e2) {
        spdlog::error("run {}: stopping the recording failed too: {}", run, e2.what());
      }
      // Record the failure; a database still locked by another connection is waited for (up to
      // kRecordFailureFor), so the run does not stay `running` in the record.
      const auto give_up = Clock::now() + kRecordFailureFor;
      for (;;) {
        try {
          storage::RunStore store(opt.db_path);
          store.set_status(run, RunStatus::failed, reason);
          store.add_event(run, "error", "engine", reason);
          break;
        } catch (const std::exception& e2) {
          const std::string what2 = e2.what();
          if (what2.find("disk full") != std::string::npos && release_reserve()) {
            spdlog::warn("run {}: disk full: the storage reserve {} is released to record the failure", run,
                         opt.storage_reserve_path);
            continue;
          }
          const bool locked = what2.find("locked by another connection") != std::string::npos;
          if (!locked || Clock::now() > give_up) {
            spdlog::error("run {}: could not record the failure: {}", run, e2.what());
            break;
          }
          spdlog::warn("run {}: recording the failure: {}; retrying", run, e2.what());
          std::this_thread::sleep_for(std::chrono::milliseconds(200));
        }
      }
      emit({{"type", "event"}, {"run", run}, {"level", "error"}, {"source", "engine"}, {"message", reason}});
    }
    emit({{"type", "state"}, {"run", run}, {"status", storage::to_string(final_status)}});
    const bool analyse = final_status == RunStatus::completed && !plan.pipelines.empty();
    {
      std::lock_guard lk(mu);
      active.reset();
      pending[run] = !analyse;
      finals[run] = final_status;
      progress = json::object();
    }
    cv.notify_all();
    if (analyse) {
      boost::asio::post(pool, [this, run, pipelines = plan.pipelines] { analyse_run(run, pipelines); });
    }
  }

  void analyse_run(std::int64_t run, const std::vector<std::string>& pipelines) {
    try {
      storage::RunStore store(opt.db_path);
      for (const auto& name : pipelines) {
        try {
          const auto t0 = Clock::now();
          pipelines::Result r = analyze_run(name, run, opt.db_path);
          store.put_result(run, name, r.version, r.to_json());
          const double s = std::chrono::duration<double>(Clock::now() - t0).count();
          store.add_event(run, "info", "pipeline", "pipeline " + name + " done in " + fmt_seconds(s),
                          {{"pipeline", name}, {"verdict", r.verdict}});
          emit({{"type", "result"}, {"run", run}, {"pipeline", name}});
        } catch (const std::exception& e) {
          store.add_event(run, "error", "pipeline", "pipeline " + name + " failed: " + e.what(),
                          {{"pipeline", name}});
          emit({{"type", "event"},
                {"run", run},
                {"level", "error"},
                {"source", "pipeline"},
                {"message", "pipeline " + name + " failed: " + e.what()}});
        }
      }
    } catch (const std::exception& e) {
      spdlog::error("run {}: pipelines: {}", run, e.what());
    }
    {
      std::lock_guard lk(mu);
      pending[run] = true;
    }
    cv.notify_all();
  }

  static std::string fmt_seconds(double s) {
    char buf[32];
    std::snprintf(buf, sizeof buf, "%.2f s", s);
    return buf;
  }

  json progress_snapshot() {
    std::lock_guard lk(mu);
    return progress;
  }

  void begin_step(storage::RunStore& store, std::int64_t run, const Step& s, std::size_t i, std::size_t n,
                  bool replay) {
    {
      std::lock_guard lk(mu);
      progress["run"] = run;
      progress["step"] = s.id;
      progress["step_title"] = s.title;
      progress["step_index"] = i;
      progress["steps"] = n;
      progress["state"] = "running";
    }
    json data{{"step", s.id}, {"type", to_string(s.type)}, {"group", to_string(s.group)}, {"index", i}};
    if (replay) data["replay"] = true;
    event(store, run, "info",
          std::string(replay ? "replaying step " : "step ") + s.id +
              " started: " + (s.title.empty() ? to_string(s.type) : s.title),
          data);
    emit({{"type", "progress"}, {"progress", progress_snapshot()}});
  }

  void end_step(storage::RunStore& store, std::int64_t run, const Step& s, std::size_t i,
                const std::string& outcome, bool replay) {
    if (outcome == "completed" && !replay) done_before_step_s += s.planned_duration_s(imu.rate_hz());
    {
      std::lock_guard lk(mu);
      step_samples = 0;
    }
    json data{{"step", s.id}, {"outcome", outcome}, {"index", i}};
    if (replay) data["replay"] = true;
    auto it = turn_start.find(s.id);
    if (it != turn_start.end()) data["turn_start_deg"] = it->second;
    event(store, run, outcome == "completed" ? "info" : "warning", "step " + s.id + " " + outcome, data);
    store.set_progress(run, progress_snapshot());
  }
};

Engine::Engine(EngineOptions options, ImuRecorder& imu)
    : impl_(std::make_unique<Impl>(std::move(options), imu)) {}

Engine::~Engine() {
  {
    std::lock_guard lk(impl_->mu);
    if (impl_->active) impl_->end_requested = Ending::stop;
  }
  impl_->cv.notify_all();
  if (impl_->runner.joinable()) impl_->runner.join();
  impl_->pool.join();
}

std::int64_t Engine::start(const std::string& procedure, const json& params,
                           const std::string& operator_name) {
  RigInfo rig = impl_->opt.rig;
  rig.zero_azimuth_deg = impl_->psi0;
  rig.ambient_c = impl_->opt.ambient_c;
  // `unit` (a rig with several units): which unit the plan runs on — its stream 0, clock and
  // data rate. Not a parameter of the procedure's template; kept in the plan's params.
  json p = params;
  std::string unit;
  if (p.is_object() && p.contains("unit")) {
    if (!p["unit"].is_string()) throw PlanError("params.unit", "must be the name of one of the rig's units");
    unit = p["unit"].get<std::string>();
    p.erase("unit");
    if (impl_->imu.units().empty()) throw PlanError("params.unit", "this rig has one IMU unit");
    try {
      rig.imu_rate_hz = impl_->imu.unit_rate_hz(unit);
    } catch (const std::invalid_argument& e) {
      throw PlanError("params.unit", e.what());
    }
  }
  Plan plan = Catalog::builtin().expand(procedure, p, rig);
  if (!unit.empty()) plan.params["unit"] = unit;
  return start_plan(plan, operator_name);
}

namespace {
// The plan's unit (params.unit), "" = the rig's primary unit.
std::string plan_unit(const Plan& plan) {
  if (!plan.params.is_object() || !plan.params.contains("unit")) return "";
  if (!plan.params["unit"].is_string())
    throw PlanError("params.unit", "must be the name of one of the rig's units");
  return plan.params["unit"].get<std::string>();
}

void select_plan_unit(ImuRecorder& imu, const Plan& plan) {
  try {
    imu.select_unit(plan_unit(plan));
  } catch (const PlanError&) {
    throw;
  } catch (const std::invalid_argument& e) {
    throw PlanError("params.unit", e.what());
  }
}
}  // namespace

std::int64_t Engine::start_plan(const Plan& plan, const std::string& operator_name) {
  check_devices(plan, impl_->opt);
  std::lock_guard safe(impl_->safe_mu);  // no chamber safe-state retry while the run starts
  std::unique_lock lk(impl_->mu);
  if (impl_->active) throw StateError("run " + std::to_string(*impl_->active) + " is active; stop it first");
  if (impl_->runner.joinable()) impl_->runner.join();
  select_plan_unit(impl_->imu, plan);
  storage::RunStore store(impl_->opt.db_path);
  const std::int64_t run = store.create_run(plan.procedure, plan.params, plan.to_json(),
                                            impl_->opt.rig_config, impl_->opt.sim_config, operator_name);
  std::vector<Impl::Exec> seq;
  for (std::size_t i = 0; i < plan.steps.size(); ++i) seq.push_back({i, false});
  impl_->active = run;
  impl_->run_id = run;
  impl_->pause_requested = false;
  impl_->paused = false;
  impl_->end_requested = Ending::none;
  impl_->prompt = nullptr;
  impl_->pending[run] = false;
  impl_->progress = {
      {"run", run}, {"state", "starting"}, {"fraction", 0.0}, {"plan_duration_s", plan.duration_s()}};
  impl_->runner =
      std::thread([this, run, plan, seq = std::move(seq)] { impl_->execute(run, plan, seq, 0, {}); });
  return run;
}

std::int64_t Engine::resume(std::int64_t run) {
  std::lock_guard safe(impl_->safe_mu);  // no chamber safe-state retry while the run starts
  std::unique_lock lk(impl_->mu);
  if (impl_->active) throw StateError("run " + std::to_string(*impl_->active) + " is active; stop it first");
  if (impl_->runner.joinable()) impl_->runner.join();
  storage::RunStore store(impl_->opt.db_path);
  const auto rec = store.get_run(run);
  if (!rec) throw StateError("run " + std::to_string(run) + " does not exist");
  if (rec->status != RunStatus::interrupted)
    throw StateError("run " + std::to_string(run) + " is " + std::string(storage::to_string(rec->status)) +
                     ", not interrupted: only an interrupted run can be resumed");
  const Plan plan = Plan::from_json(rec->plan);
  check_devices(plan, impl_->opt);
  select_plan_unit(impl_->imu, plan);  // the unit it ran on stays its stream 0

  // Where it stopped: the last completed step (not a replay), and turns caught mid-way.
  std::optional<std::size_t> last_completed;
  std::map<std::string, double> turn_start;
  for (std::int64_t after = 0;;) {
    const auto evs = store.events(run, after, 10000);
    if (evs.empty()) break;
    for (const auto& e : evs) {
      after = e.id;
      const json& d = e.data;
      if (d.contains("ending"))
        throw StateError("run " + std::to_string(run) +
                         " was interrupted after its main sequence had ended (" +
                         d["ending"].get<std::string>() + "); it cannot be resumed");
      if (!d.contains("outcome") || !d.contains("index") || d.value("replay", false)) continue;
      const std::string id = d.value("step", "");
      if (d["outcome"] == "completed") {
        last_completed = d["index"].get<std::size_t>();
        turn_start.erase(id);
      } else if (d.contains("turn_start_deg")) {
        turn_start[id] = d["turn_start_deg"].get<double>();
      }
    }
  }
  const std::size_t from = last_completed ? *last_completed + 1 : 0;

  // Segments left open by the interruption are closed empty: the step is redone.
  json discarded = json::array();
  for (const auto& seg : store.segments(run)) {
    if (seg.last_sample != -1) continue;  // closed (an empty one at sample 0 is re-closed: harmless)
    store.end_segment(seg.id, seg.first_sample - 1);
    discarded.push_back({{"segment", seg.id}, {"label", seg.label}, {"first_sample", seg.first_sample}});
  }
  // The stream continues after the last stored sample.
  std::int64_t first_index = 0;
  {
    storage::SampleReader reader(impl_->opt.db_path);
    for (const auto& si : reader.streams(run))
      if (si.stream == 0 && si.samples > 0) first_index = si.last_index + 1;
  }
  // Replays of the state-setting steps before `from`, in plan order.
  std::set<std::size_t> replay;
  {
    std::map<std::string, std::size_t> last_prompt;  // op → index
    std::map<int, std::size_t> last_table;           // axis → index
    constexpr std::size_t none = static_cast<std::size_t>(-1);
    std::size_t last_chamber = none, last_wait = none;
    for (std::size_t i = 0; i < from && i < plan.steps.size(); ++i) {
      const Step& s = plan.steps[i];
      if (s.group != StepGroup::main && s.group != StepGroup::setup) continue;
      if (s.type == StepType::prompt && s.action.is_object()) {
        const std::string op = s.action.value("op", "");
        if (op == "mount" || op == "shield") last_prompt[op] = i;
      }
      if (s.type == StepType::turntable) last_table[s.table.axis] = i;
      if (s.type == StepType::chamber) {
        if (s.chamber.action == "wait_temp") {
          last_wait = i;
        } else {  // set_point, ramp, terminate
          last_chamber = i;
          last_wait = none;
        }
      }
    }
    for (const auto& [op, i] : last_prompt) replay.insert(i);
    for (const auto& [axis, i] : last_table) replay.insert(i);
    if (last_chamber != none) replay.insert(last_chamber);
    if (last_wait != none) replay.insert(last_wait);
  }
  std::vector<Impl::Exec> seq;
  json replay_ids = json::array();
  for (std::size_t i : replay) {
    seq.push_back({i, true});
    replay_ids.push_back(plan.steps[i].id);
  }
  for (std::size_t i = from; i < plan.steps.size(); ++i) seq.push_back({i, false});
  const std::string from_id = from < plan.steps.size() ? plan.steps[from].id : "(cleanup)";
  store.add_event(run, "warning", "engine", "run resumed after interruption: continuing from step " + from_id,
                  {{"interruption", rec->reason},
                   {"from_step", from_id},
                   {"from_index", from},
                   {"replays", replay_ids},
                   {"discarded_segments", discarded},
                   {"first_sample", first_index}},
                  first_index - 1);
  impl_->active = run;
  impl_->run_id = run;
  impl_->pause_requested = false;
  impl_->paused = false;
  impl_->end_requested = Ending::none;
  impl_->prompt = nullptr;
  impl_->pending[run] = false;
  impl_->finals.erase(run);
  impl_->progress = {
      {"run", run}, {"state", "starting"}, {"fraction", 0.0}, {"plan_duration_s", plan.duration_s()}};
  impl_->runner =
      std::thread([this, run, plan, seq = std::move(seq), first_index, ts = std::move(turn_start)] {
        impl_->execute(run, plan, seq, first_index, ts);
      });
  return run;
}

void Engine::control(std::int64_t run, Control action) {
  std::lock_guard lk(impl_->mu);
  if (!impl_->active || *impl_->active != run)
    throw StateError("run " + std::to_string(run) + " is not active");
  switch (action) {
    case Control::pause:
      if (impl_->pause_requested)
        throw StateError("run " + std::to_string(run) + " is already paused or pausing");
      impl_->pause_requested = true;
      break;
    case Control::resume:
      if (!impl_->pause_requested) throw StateError("run " + std::to_string(run) + " is not paused");
      impl_->pause_requested = false;
      break;
    case Control::stop:
      impl_->end_requested = Ending::stop;
      break;
    case Control::abort:
      impl_->end_requested = Ending::abort;
      break;
    case Control::halt:
      impl_->end_requested = Ending::halt;
      break;
  }
  impl_->cv.notify_all();
}

void Engine::answer_prompt(std::int64_t run, const std::string& answer) {
  std::lock_guard lk(impl_->mu);
  if (!impl_->active || *impl_->active != run)
    throw StateError("run " + std::to_string(run) + " is not active");
  if (impl_->prompt.is_null()) throw StateError("run " + std::to_string(run) + " has no open prompt");
  bool ok = false;
  for (const auto& c : impl_->prompt["choices"]) ok |= c.get<std::string>() == answer;
  if (!ok) throw PlanError("answer", "'" + answer + "' is not one of " + impl_->prompt["choices"].dump());
  impl_->answer = answer;
  impl_->cv.notify_all();
}

std::optional<std::int64_t> Engine::active_run() const {
  std::lock_guard lk(impl_->mu);
  return impl_->active;
}

std::optional<std::int64_t> Engine::chamber_safe_state_pending() const {
  std::lock_guard lk(impl_->mu);
  return impl_->chamber_safe_pending;
}

void Engine::safe_state_after_interruption(std::int64_t run) {
  Impl& m = *impl_;
  std::lock_guard safe(m.safe_mu);
  std::unique_lock lk(m.mu);
  if (m.active) throw StateError("run " + std::to_string(*m.active) + " is active");
  if (m.runner.joinable()) m.runner.join();
  lk.unlock();
  storage::RunStore store(m.opt.db_path);
  const auto rec = store.get_run(run);
  if (!rec) throw StateError("run " + std::to_string(run) + " does not exist");
  const Plan plan = Plan::from_json(rec->plan);
  // The run-thread state the safe state reads; no run thread runs now.
  m.axes = plan_axes(plan);
  m.chamber_commanded = std::any_of(plan.steps.begin(), plan.steps.end(),
                                    [](const Step& st) { return st.type == StepType::chamber; });
  if ((m.opt.turntable == nullptr || m.axes.empty()) && (m.opt.chamber == nullptr || !m.chamber_commanded))
    return;
  m.event(store, run, "warning",
          "safe state after the interruption: the rig is brought to rest until the run is resumed",
          {{"interruption", rec->reason}});
  m.safe_state(store, run);
  m.axes.clear();
  m.chamber_commanded = false;
}

bool Engine::retry_chamber_safe_state() {
  Impl& m = *impl_;
  if (m.opt.chamber == nullptr) return false;
  std::lock_guard sg(m.safe_mu);
  std::int64_t run = 0;
  {
    std::lock_guard lk(m.mu);
    if (!m.chamber_safe_pending || m.active) return false;
    run = *m.chamber_safe_pending;
  }
  if (!m.chamber_safe(run, nullptr)) return false;  // still no answer: the next call tries again
  spdlog::info("run {}: chamber safe state completed on a retry: {}", run, m.chamber_safe_done());
  try {
    storage::RunStore store(m.opt.db_path);
    m.event(store, run, "info", "safe state (retried): chamber " + m.chamber_safe_done(),
            {{"chamber", m.chamber_safe_done()}, {"retried", true}}, "chamber");
  } catch (const std::exception& e) {
    spdlog::error("run {}: could not record the retried safe state: {}", run, e.what());
  }
  return true;
}

json Engine::open_prompt() const {
  std::lock_guard lk(impl_->mu);
  return impl_->prompt;
}

json Engine::progress() const {
  std::lock_guard lk(impl_->mu);
  json p = impl_->progress;
  if (impl_->paused) p["state"] = "paused";
  if (impl_->suspended) p["state"] = "suspended";
  return p;
}

storage::RunStatus Engine::wait(std::int64_t run) {
  std::unique_lock lk(impl_->mu);
  if (!impl_->pending.count(run))
    throw StateError("run " + std::to_string(run) + " was not started by this engine");
  impl_->cv.wait(lk, [&] { return impl_->pending[run] && impl_->finals.count(run); });
  return impl_->finals[run];
}

}  // namespace fogrig::procedures
