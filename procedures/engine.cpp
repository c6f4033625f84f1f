// The engine's public API and thread lifecycle: one run thread at a time (RunExecutor), control
// requests posted into RunControl, the pipelines of a completed run on the worker pool, and the
// safe-state calls made between runs.
#include "procedures/engine.hpp"

#include <fmt/format.h>
#include <spdlog/spdlog.h>

#include <algorithm>
#include <atomic>
#include <boost/asio/post.hpp>
#include <boost/asio/thread_pool.hpp>
#include <cmath>
#include <memory>
#include <mutex>
#include <thread>

#include "procedures/resume_run.hpp"
#include "procedures/run_analysis.hpp"
#include "procedures/run_control.hpp"
#include "procedures/run_events.hpp"
#include "procedures/run_executor.hpp"
#include "procedures/safe_state.hpp"
#include "procedures/storage_reserve.hpp"

namespace fogrig::procedures {

using detail::Ending;
using nlohmann::json;
using storage::RunStatus;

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
                      "step " + s.id + " (" + to_string(s.type()) + ") needs a turntable; this rig has none");
    if (s.needs_chamber() && o.chamber == nullptr)
      throw PlanError(where, "step " + s.id + " (" + to_string(s.type()) +
                                 ") needs a thermal chamber; this rig has none");
    if (s.needs_coil() && o.coil == nullptr)
      throw PlanError(
          where, "step " + s.id + " (" + to_string(s.type()) +
                     ") needs the Helmholtz coil's current source; this rig has none (daemon config coil)");
  }
}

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

EngineOptions with_clock(EngineOptions o) {
  if (o.clock == nullptr) o.clock = &WallClock::steady();
  return o;
}

std::string fmt_seconds(double s) {
  char buf[32];
  std::snprintf(buf, sizeof buf, "%.2f s", s);
  return buf;
}

}  // namespace

struct Engine::Impl {
  EngineOptions opt;
  ImuRecorder& imu;
  boost::asio::thread_pool pool;
  const double psi0;
  detail::RunControl ctl;
  detail::RunEvents events;
  detail::SafeState safe;
  detail::StorageReserve reserve;
  detail::EngineParts parts;
  // retry_chamber_safe_state() holds safe_mu while it commands the chamber; a run's start (and
  // the safe state after an interruption) takes it before the run becomes active, so a retry
  // never overrides a new run's set point, and starts are serialised.
  std::mutex safe_mu;
  std::thread runner;

  Impl(EngineOptions o, ImuRecorder& i)
      : opt(with_clock(std::move(o))),
        imu(i),
        pool(static_cast<std::size_t>(std::max(1, opt.pipeline_threads))),
        psi0(zero_azimuth(opt)),
        events(opt.on_event, imu),
        safe(opt, ctl, events),
        reserve(opt.storage_reserve_path, opt.storage_reserve_bytes),
        parts{opt, psi0, imu, ctl, events, safe, reserve} {}

  // Under ctl.mu and safe_mu with no run active: the run thread of `run` starts.
  void launch(std::int64_t run, const Plan& plan, std::vector<detail::Exec> seq, std::int64_t first_index,
              std::map<std::string, double> turn_start, detail::RunOpening opening = nullptr) {
    ctl.active = run;
    ctl.pause_requested = false;
    ctl.paused = false;
    ctl.end_requested = Ending::none;
    ctl.prompt = nullptr;
    ctl.pending[run] = false;
    ctl.finals.erase(run);
    ctl.progress = {
        {"run", run}, {"state", "starting"}, {"fraction", 0.0}, {"plan_duration_s", plan.duration_s()}};
    runner = std::thread([this, run, plan, seq = std::move(seq), first_index, ts = std::move(turn_start),
                          opening = std::move(opening)]() mutable {
      RunStatus status = RunStatus::failed;
      {
        detail::RunExecutor x(parts);
        status = x.execute(run, plan, seq, first_index, std::move(ts), opening);
      }
      finish(run, plan, status);
    });
  }

  // The run thread's end: the final state published, the pipelines of a completed run posted.
  void finish(std::int64_t run, const Plan& plan, RunStatus final_status) {
    events.emit({{"type", "state"}, {"run", run}, {"status", storage::to_string(final_status)}});
    const bool analyse = final_status == RunStatus::completed && !plan.pipelines.empty();
    {
      std::lock_guard lk(ctl.mu);
      ctl.active.reset();
      ctl.pending[run] = !analyse;
      ctl.finals[run] = final_status;
      ctl.progress = json::object();
    }
    ctl.cv.notify_all();
    if (analyse)
      boost::asio::post(pool, [this, run, pipelines = plan.pipelines] { analyse_run(run, pipelines); });
  }

  // Every pipeline once per stream that recorded samples (each unit on the fixture), one task per
  // stream on the pool; the run's pipelines are done (pending) once the last stream's are.
  void analyse_run(std::int64_t run, const std::vector<std::string>& pipelines) {
    std::vector<int> streams;
    try {
      streams = recorded_streams(opt.db_path, run);
    } catch (const std::exception& e) {
      spdlog::error("run {}: pipelines: {}", run, e.what());
    }
    if (streams.empty()) streams.push_back(0);  // the pipelines then say what is missing
    auto left = std::make_shared<std::atomic<std::size_t>>(streams.size());
    const bool several = streams.size() > 1;
    for (const int stream : streams)
      boost::asio::post(pool, [this, run, pipelines, stream, several, left] {
        analyse_stream(run, stream, several, pipelines);
        if (left->fetch_sub(1) == 1) {
          {
            std::lock_guard lk(ctl.mu);
            ctl.pending[run] = true;
          }
          ctl.cv.notify_all();
        }
      });
  }

  void analyse_stream(std::int64_t run, int stream, bool several, const std::vector<std::string>& pipelines) {
    try {
      storage::RunStore store(opt.db_path);
      const std::string unit = several ? stream_unit_serial(opt.db_path, run, stream) : std::string();
      const std::string of = several
                                 ? fmt::format(" (stream {}{})", stream, unit.empty() ? "" : ", unit " + unit)
                                 : std::string();
      for (const auto& name : pipelines) {
        try {
          const auto t0 = opt.clock->now();
          pipelines::Result r = analyze_run(name, run, opt.db_path, nullptr, stream);
          store.put_result(run, name, r.version, r.to_json(), stream);
          const double s = std::chrono::duration<double>(opt.clock->now() - t0).count();
          store.add_event(run, "info", "pipeline",
                          fmt::format("pipeline {}{} done in {}", name, of, fmt_seconds(s)),
                          {{"pipeline", name}, {"stream", stream}, {"verdict", r.verdict}});
          events.emit({{"type", "result"}, {"run", run}, {"pipeline", name}, {"stream", stream}});
        } catch (const std::exception& e) {
          const std::string message = fmt::format("pipeline {}{} failed: {}", name, of, e.what());
          store.add_event(run, "error", "pipeline", message, {{"pipeline", name}, {"stream", stream}});
          events.emit({{"type", "event"},
                       {"run", run},
                       {"level", "error"},
                       {"source", "pipeline"},
                       {"message", message}});
        }
      }
    } catch (const std::exception& e) {
      spdlog::error("run {} stream {}: pipelines: {}", run, stream, e.what());
    }
  }

  // Under ctl.mu: throws StateError when a run is active; joins the thread of the last one.
  void require_idle() {
    if (ctl.active) throw StateError("run " + std::to_string(*ctl.active) + " is active; stop it first");
    if (runner.joinable()) runner.join();
  }
};

Engine::Engine(EngineOptions options, ImuRecorder& imu)
    : impl_(std::make_unique<Impl>(std::move(options), imu)) {}

Engine::~Engine() {
  {
    std::lock_guard lk(impl_->ctl.mu);
    if (impl_->ctl.active) impl_->ctl.end_requested = Ending::stop;
  }
  impl_->ctl.cv.notify_all();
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

std::int64_t Engine::start_plan(const Plan& plan, const std::string& operator_name) {
  Impl& m = *impl_;
  check_devices(plan, m.opt);
  std::lock_guard safe(m.safe_mu);  // no other start, no chamber safe-state retry while it starts
  {
    std::unique_lock lk(m.ctl.mu);
    m.require_idle();
  }
  select_plan_unit(m.imu, plan);
  // The run's record, made here to return its id (safe_mu keeps the engine idle meanwhile).
  storage::RunStore store(m.opt.db_path);
  const std::int64_t run = store.create_run(plan.procedure, plan.params, plan.to_json(), m.opt.rig_config,
                                            m.opt.sim_config, operator_name);
  std::vector<detail::Exec> seq;
  for (std::size_t i = 0; i < plan.steps.size(); ++i) seq.push_back({i, false});
  std::unique_lock lk(m.ctl.mu);
  m.launch(run, plan, std::move(seq), 0, {});
  return run;
}

std::int64_t Engine::resume(std::int64_t run) {
  Impl& m = *impl_;
  std::lock_guard safe(m.safe_mu);  // no other start, no chamber safe-state retry while it starts
  {
    std::unique_lock lk(m.ctl.mu);
    m.require_idle();
  }
  // Reads only, without the lock the API's other calls take (safe_mu keeps every other start
  // out, so the engine stays idle); the run's writes are its run thread's (open_resumed_run).
  storage::RunStore store(m.opt.db_path);
  const auto rec = store.get_run(run);
  if (!rec) throw StateError("run " + std::to_string(run) + " does not exist");
  if (rec->status != RunStatus::interrupted)
    throw StateError("run " + std::to_string(run) + " is " + std::string(storage::to_string(rec->status)) +
                     ", not interrupted: only an interrupted run can be resumed");
  const Plan plan = Plan::from_json(rec->plan);
  check_devices(plan, m.opt);
  select_plan_unit(m.imu, plan);                                 // the unit it ran on stays its stream 0
  ResumePoint at = detail::read_resume_point(store, run, plan);  // where it stopped, what to replay
  std::vector<detail::Exec> seq;
  for (std::size_t i : at.replays) seq.push_back({i, true});
  for (std::size_t i = at.from; i < plan.steps.size(); ++i) seq.push_back({i, false});
  auto turn_start = at.turn_start_deg;
  detail::RunOpening opening = [db = m.opt.db_path, run, plan, at = std::move(at),
                                interruption = rec->reason](storage::RunStore& st) {
    return detail::open_resumed_run(st, db, run, plan, at, interruption);
  };
  std::unique_lock lk(m.ctl.mu);
  m.launch(run, plan, std::move(seq), 0, std::move(turn_start), std::move(opening));
  return run;
}

void Engine::control(std::int64_t run, Control action) {
  detail::RunControl& c = impl_->ctl;
  std::lock_guard lk(c.mu);
  if (!c.active || *c.active != run) throw StateError("run " + std::to_string(run) + " is not active");
  switch (action) {
    case Control::pause:
      if (c.pause_requested) throw StateError("run " + std::to_string(run) + " is already paused or pausing");
      c.pause_requested = true;
      break;
    case Control::resume:
      if (!c.pause_requested) throw StateError("run " + std::to_string(run) + " is not paused");
      c.pause_requested = false;
      break;
    case Control::stop:
      c.end_requested = Ending::stop;
      break;
    case Control::abort:
      c.end_requested = Ending::abort;
      break;
    case Control::halt:
      c.end_requested = Ending::halt;
      break;
  }
  c.cv.notify_all();
}

void Engine::answer_prompt(std::int64_t run, const std::string& answer) {
  detail::RunControl& c = impl_->ctl;
  std::lock_guard lk(c.mu);
  if (!c.active || *c.active != run) throw StateError("run " + std::to_string(run) + " is not active");
  if (c.prompt.is_null()) throw StateError("run " + std::to_string(run) + " has no open prompt");
  bool ok = false;
  for (const auto& choice : c.prompt["choices"]) ok |= choice.get<std::string>() == answer;
  if (!ok) throw PlanError("answer", "'" + answer + "' is not one of " + c.prompt["choices"].dump());
  c.answer = answer;
  c.cv.notify_all();
}

std::optional<std::int64_t> Engine::active_run() const {
  std::lock_guard lk(impl_->ctl.mu);
  return impl_->ctl.active;
}

std::optional<std::int64_t> Engine::chamber_safe_state_pending() const {
  std::lock_guard lk(impl_->ctl.mu);
  return impl_->ctl.chamber_safe_pending;
}

void Engine::safe_state_after_interruption(std::int64_t run) {
  Impl& m = *impl_;
  std::lock_guard safe(m.safe_mu);
  {
    std::unique_lock lk(m.ctl.mu);
    if (m.ctl.active) throw StateError("run " + std::to_string(*m.ctl.active) + " is active");
    if (m.runner.joinable()) m.runner.join();
  }
  storage::RunStore store(m.opt.db_path);
  const auto rec = store.get_run(run);
  if (!rec) throw StateError("run " + std::to_string(run) + " does not exist");
  const Plan plan = Plan::from_json(rec->plan);
  // The run-thread state the safe state reads; no run thread runs now.
  detail::RunState st;
  st.axes = detail::plan_axes(plan);
  st.chamber_commanded =
      std::any_of(plan.steps.begin(), plan.steps.end(), [](const Step& s) { return s.is<ChamberStep>(); });
  st.coil_commanded =
      std::any_of(plan.steps.begin(), plan.steps.end(), [](const Step& s) { return s.is<CoilStep>(); });
  if ((m.opt.turntable == nullptr || st.axes.empty()) &&
      (m.opt.chamber == nullptr || !st.chamber_commanded) && (m.opt.coil == nullptr || !st.coil_commanded))
    return;
  m.events.event(store, run, "warning",
                 "safe state after the interruption: the rig is brought to rest until the run is resumed",
                 {{"interruption", rec->reason}});
  m.safe.bring_to_rest(store, run, st);
}

bool Engine::retry_chamber_safe_state() {
  Impl& m = *impl_;
  if (m.opt.chamber == nullptr) return false;
  std::lock_guard sg(m.safe_mu);
  std::int64_t run = 0;
  {
    std::lock_guard lk(m.ctl.mu);
    if (!m.ctl.chamber_safe_pending || m.ctl.active) return false;
    run = *m.ctl.chamber_safe_pending;
  }
  if (!m.safe.chamber_safe(run, nullptr)) return false;  // still no answer: the next call tries again
  spdlog::info("run {}: chamber safe state completed on a retry: {}", run, m.safe.chamber_done());
  try {
    storage::RunStore store(m.opt.db_path);
    m.events.event(store, run, "info", "safe state (retried): chamber " + m.safe.chamber_done(),
                   {{"chamber", m.safe.chamber_done()}, {"retried", true}}, "chamber");
  } catch (const std::exception& e) {
    spdlog::error("run {}: could not record the retried safe state: {}", run, e.what());
  }
  return true;
}

json Engine::open_prompt() const {
  std::lock_guard lk(impl_->ctl.mu);
  return impl_->ctl.prompt;
}

json Engine::progress() const {
  const detail::RunControl& c = impl_->ctl;
  std::lock_guard lk(c.mu);
  json p = c.progress;
  if (c.paused) p["state"] = "paused";
  if (c.suspended) p["state"] = "suspended";
  return p;
}

storage::RunStatus Engine::wait(std::int64_t run) {
  detail::RunControl& c = impl_->ctl;
  std::unique_lock lk(c.mu);
  if (!c.pending.count(run))
    throw StateError("run " + std::to_string(run) + " was not started by this engine");
  c.cv.wait(lk, [&] { return c.pending[run] && c.finals.count(run); });
  return c.finals[run];
}

}  // namespace fogrig::procedures
