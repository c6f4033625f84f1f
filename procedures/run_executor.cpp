#include "procedures/run_executor.hpp"

#include <spdlog/spdlog.h>

#include "core/overloaded.hpp"
#include "procedures/run_failure.hpp"
#include "procedures/step_acquire.hpp"
#include "procedures/step_chamber.hpp"
#include "procedures/step_coil.hpp"
#include "procedures/step_prompt.hpp"
#include "procedures/step_turntable.hpp"
#include "procedures/step_wait.hpp"

namespace fogrig::procedures::detail {

using nlohmann::json;
using storage::RunStatus;

namespace {
RunStatus status_of(Ending e) {
  switch (e) {
    case Ending::none:
      return RunStatus::completed;
    case Ending::stop:
      return RunStatus::stopped;
    case Ending::abort:
      return RunStatus::aborted;
    case Ending::halt:
      return RunStatus::halted;
    case Ending::fail:
      return RunStatus::failed;
  }
  return RunStatus::failed;
}
}  // namespace

RunStatus RunExecutor::execute(std::int64_t run, const Plan& plan, const std::vector<Exec>& seq,
                               std::int64_t first_index, std::map<std::string, double> turn_start,
                               const RunOpening& opening) {
  p_.reserve.ensure();
  RunStatus final_status = RunStatus::completed;
  std::string reason;
  state_.axes = plan_axes(plan);
  state_.turn_start = std::move(turn_start);
  try {
    storage::RunStore store(p_.opt.db_path);
    if (opening) first_index = opening(store);
    suspenders_.start(first_index);
    double done_before_s = 0;
    if (!seq.empty())
      for (std::size_t k = 0; k < seq.front().index && !seq.front().replay; ++k)
        done_before_s += plan.steps[k].planned_duration_s(plan.rate_hz);
    progress_.start(plan.duration_s(), done_before_s, first_index);
    p_.imu.start_recording(run, first_index);
    store.set_status(run, RunStatus::running);
    StepContext ctx(p_.opt, p_.psi0, p_.imu, p_.ctl, p_.events, store, run, state_, progress_, suspenders_);
    ctx.event("info", first_index == 0 ? "run started" : "run continued",
              {{"procedure", plan.procedure}, {"steps", plan.steps.size()}, {"first_sample", first_index}});
    Ending ended = main_sequence(ctx, plan, seq, reason);
    if (ended == Ending::stop) reason = "stopped by operator";
    if (ended == Ending::abort && reason.empty()) reason = "aborted by operator";
    if (ended == Ending::halt) reason = "halted by operator (emergency: cleanup skipped)";
    if (ended != Ending::none) ctx.event("warning", "main sequence ended: " + reason, {{"ending", reason}});
    if (ended != Ending::halt) {
      // Cleanup always runs (TestStand-style), and cannot be interrupted except by halt.
      cleanup(ctx, plan, ended, reason);
      if (ended != Ending::none) p_.safe.bring_to_rest(store, run, state_);
    }
    const std::int64_t last_sample = p_.imu.last_index();
    p_.imu.stop_recording();
    final_status = status_of(ended);
    store.set_progress(run, p_.ctl.progress_snapshot());
    store.set_status(run, final_status, reason);
    ctx.event(final_status == RunStatus::completed ? "info" : "warning",
              "run " + std::string(storage::to_string(final_status)) + (reason.empty() ? "" : ": " + reason),
              {{"rig_duration_s", rig_s(last_sample - first_index + 1, p_.imu.rate_hz())},
               {"last_sample", last_sample}});
  } catch (const std::exception& e) {
    // Storage or recording error: fail loudly, and record it if the database still works.
    final_status = RunStatus::failed;
    reason = std::string("run failed: ") + e.what();
    fail_hard(run, reason);
  }
  return final_status;
}

Ending RunExecutor::main_sequence(StepContext& ctx, const Plan& plan, const std::vector<Exec>& seq,
                                  std::string& reason) {
  for (std::size_t q = 0; q < seq.size();) {
    const std::size_t i = seq[q].index;
    const bool replay = seq[q].replay;
    const Step& s = plan.steps[i];
    if (s.group == StepGroup::cleanup) break;
    try {
      checkpoint(ctx);
      begin_step(ctx, s, i, plan.steps.size(), replay);
      if (state_.turn_start.count(s.id)) rewind_turn(ctx, s, std::nullopt);
      run_step(ctx, s, true);
      end_step(ctx, s, i, "completed", replay);
      ++q;
    } catch (const Interrupted& x) {
      end_step(ctx, s, i, "interrupted", replay);
      return x.how;
    } catch (const StepFailed& e) {
      reason = "step " + s.id + " failed: " + e.what();
      ctx.event("error", reason, {{"step", s.id}}, e.source);
      end_step(ctx, s, i, "failed", replay);
      return Ending::fail;
    } catch (const Suspended& x) {
      end_step(ctx, s, i, "suspended", replay);
      ctx.event("warning", "suspended: " + x.what,
                {{"step", s.id}, {"kind", to_string(x.kind)}, {"policy", to_string(x.policy)}});
      if (x.policy == SuspendPolicy::abort) {
        reason = "aborted by suspender: " + x.what;
        return Ending::abort;
      }
      const Ending e = wait_suspension(ctx, x);
      if (e != Ending::none) return e;
      ctx.store.set_status(ctx.run, RunStatus::running);
      ctx.event("info", "suspension cleared: redoing step " + s.id,
                {{"step", s.id}, {"kind", to_string(x.kind)}, {"settle_s", p_.opt.suspenders.settle_s}});
    }
  }
  return Ending::none;
}

void RunExecutor::cleanup(StepContext& ctx, const Plan& plan, Ending& ended, std::string& reason) {
  for (std::size_t k = 0; k < plan.steps.size(); ++k) {
    const Step& s = plan.steps[k];
    if (s.group != StepGroup::cleanup) continue;
    try {
      begin_step(ctx, s, k, plan.steps.size(), false);
      run_step(ctx, s, false);
      end_step(ctx, s, k, "completed", false);
    } catch (const StepFailed& e) {
      ctx.event("error", "cleanup step " + s.id + " failed: " + e.what(), {{"step", s.id}}, e.source);
      end_step(ctx, s, k, "failed", false);
      if (ended == Ending::none) {
        ended = Ending::fail;
        reason = "cleanup step " + s.id + " failed: " + e.what();
      }
    } catch (const Interrupted&) {
      end_step(ctx, s, k, "interrupted", false);
      break;
    } catch (const Suspended& x) {  // not thrown by cleanup steps; kept for completeness
      end_step(ctx, s, k, "failed", false);
      if (ended == Ending::none) {
        ended = Ending::fail;
        reason = "cleanup step " + s.id + " failed: " + x.what;
      }
    }
  }
}

void RunExecutor::run_step(StepContext& ctx, const Step& s, bool interruptible) {
  // One executor per kind, given its own fields (a kind without one does not compile).
  std::visit(core::Overloaded{
                 [&](const AcquireStep& a) { acquire_step(ctx, s, a, interruptible); },
                 [&](const WaitStep& w) { wait_step(ctx, s, w, interruptible); },
                 [&](const PromptStep& p) { prompt_step(ctx, s, p, interruptible); },
                 [&](const TurntableStep& t) { turntable_step(ctx, s, t, interruptible); },
                 [&](const ChamberStep& c) { chamber_step(ctx, s, c, interruptible); },
                 [&](const CoilStep& c) { coil_step(ctx, s, c, interruptible); },
             },
             s.body);
}

void RunExecutor::checkpoint(StepContext& ctx) {
  RunControl& ctl = p_.ctl;
  std::unique_lock lk(ctl.mu);
  if (ctl.end_requested != Ending::none) throw Interrupted{ctl.end_requested};
  if (!ctl.pause_requested) return;
  ctl.paused = true;
  lk.unlock();
  ctx.store.set_status(ctx.run, RunStatus::paused, "paused by operator");
  ctx.event("info", "run paused");
  lk.lock();
  ctl.cv.wait(lk, [&] { return !ctl.pause_requested || ctl.end_requested != Ending::none; });
  ctl.paused = false;
  const Ending e = ctl.end_requested;
  lk.unlock();
  if (e != Ending::none) throw Interrupted{e};
  ctx.store.set_status(ctx.run, RunStatus::running);
  ctx.event("info", "run resumed");
}

void RunExecutor::begin_step(StepContext& ctx, const Step& s, std::size_t i, std::size_t n, bool replay) {
  {
    std::lock_guard lk(p_.ctl.mu);
    json& progress = p_.ctl.progress;
    progress["run"] = ctx.run;
    progress["step"] = s.id;
    progress["step_title"] = s.title;
    progress["step_index"] = i;
    progress["steps"] = n;
    progress["state"] = "running";
  }
  json data{{"step", s.id}, {"type", to_string(s.type())}, {"group", to_string(s.group)}, {"index", i}};
  if (replay) data["replay"] = true;
  ctx.event("info",
            std::string(replay ? "replaying step " : "step ") + s.id +
                " started: " + (s.title.empty() ? to_string(s.type()) : s.title),
            data);
  ctx.emit({{"type", "progress"}, {"progress", p_.ctl.progress_snapshot()}});
}

void RunExecutor::end_step(StepContext& ctx, const Step& s, std::size_t i, const std::string& outcome,
                           bool replay) {
  if (outcome == "completed" && !replay) progress_.step_done(s.planned_duration_s(p_.imu.rate_hz()));
  progress_.set_step_clock(0, 0);
  json data{{"step", s.id}, {"outcome", outcome}, {"index", i}};
  if (replay) data["replay"] = true;
  auto it = state_.turn_start.find(s.id);
  if (it != state_.turn_start.end()) data["turn_start_deg"] = it->second;
  ctx.event(outcome == "completed" ? "info" : "warning", "step " + s.id + " " + outcome, data);
  ctx.store.set_progress(ctx.run, p_.ctl.progress_snapshot());
}

Ending RunExecutor::wait_suspension(StepContext& ctx, const Suspended& x) {
  RunControl& ctl = p_.ctl;
  ImuRecorder& imu = p_.imu;
  const SuspenderOptions& so = p_.opt.suspenders;
  ctx.store.set_status(ctx.run, RunStatus::paused, "suspended: " + x.what);
  {
    std::lock_guard lk(ctl.mu);
    ctl.suspended = true;
  }
  WallClock& clock = *p_.opt.clock;
  const auto wall0 = clock.now();
  const std::int64_t settle_n = ctx.samples_of(so.settle_s);
  std::optional<std::int64_t> clear_since;
  std::int64_t last = imu.last_index();
  Ending result = Ending::none;
  for (;;) {
    const Ending e = ctl.ending();
    if (e != Ending::none) {
      result = e;
      break;
    }
    if (so.max_suspension.count() > 0 && clock.now() - wall0 > so.max_suspension) {
      result = Ending::abort;
      ctx.event(
          "error",
          "suspension did not clear within " + std::to_string(so.max_suspension.count()) + " ms: aborting",
          {{"kind", to_string(x.kind)}});
      break;
    }
    imu.wait_for_index(last + 1, std::chrono::milliseconds(50));
    const std::int64_t now = imu.last_index();
    const bool moved = now != last;
    last = now;
    bool clear = moved;  // a stream suspension clears when samples flow again
    if (moved && x.kind != SuspenderKind::stream) {
      std::optional<Suspended> s;
      try {
        s = suspenders_.probe(x.kind);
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
    std::lock_guard lk(ctl.mu);
    ctl.suspended = false;
  }
  return result;
}

void RunExecutor::fail_hard(std::int64_t run, const std::string& reason) {
  spdlog::error("run {}: {}", run, reason);
  p_.safe.stop_table(nullptr, run, state_);
  if (p_.opt.chamber != nullptr && state_.chamber_commanded) {
    std::string error;
    if (!p_.safe.chamber_safe(run, &error))
      spdlog::error("run {}: chamber safe state failed: {} (retried once the chamber answers again)", run,
                    error);
  }
  try {
    p_.imu.stop_recording();
  } catch (const std::exception& e) {
    spdlog::error("run {}: stopping the recording failed too: {}", run, e.what());
  }
  // A database still locked by another connection is waited for, so the run does not stay
  // `running` in the record.
  record_run_failure(p_.opt.db_path, run, reason, p_.reserve, *p_.opt.clock);
  p_.events.emit(
      {{"type", "event"}, {"run", run}, {"level", "error"}, {"source", "engine"}, {"message", reason}});
}

}  // namespace fogrig::procedures::detail
