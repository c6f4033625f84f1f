// The procedure engine: runs one plan at a time on the rig, persisting as it goes.
//
// Every state change, step start/end and event is written to SQLite when it happens (the run
// thread owns its own RunStore); a storage error fails the run loudly. Control calls (pause,
// resume, stop, abort, answer) come from any thread and only set requests that the run thread
// acts on at its next checkpoint (between steps, and during waits and acquisitions).
// On completion the plan's pipelines run on a worker pool and their results are stored.
//
// Devices: turntable and chamber steps drive the rig::Turntable / rig::Chamber of the options
// (a plan that needs a missing one is refused at start, naming the step); coil steps the
// rig::CoilSupply (the magnetic test's Helmholtz coil). Every wait is on the
// rig clock (the IMU sample counter), so a plan runs the same in real time and at maximum sim
// speed. A device error (rig::RigError) fails the step; stop, abort and failure end with the
// cleanup steps and then the safe state (table stopped in position mode, chamber profile
// terminated and set point ambient_c); halt skips both. Suspenders (SuspenderOptions) watch the
// stream, the chamber, the table and the link during acquisitions and waits and pause (then
// redo the step after a settle time) or abort the run; every interruption is an event.
// A run found `running` at daemon start is `interrupted`; resume() continues it.
// Several units (ImuRecorder::units()): params.unit names the unit a run uses as its stream 0,
// rig clock and data rate (default: the primary, the first configured); the other units are
// recorded beside it (streams 1..). The pipelines run once per stream that recorded samples, so
// they judge every unit (each result stored with its stream).
#pragma once

#include <chrono>
#include <cstdint>
#include <functional>
#include <limits>
#include <memory>
#include <nlohmann/json.hpp>
#include <optional>
#include <stdexcept>
#include <string>

#include "procedures/catalog.hpp"
#include "procedures/imu_recorder.hpp"
#include "procedures/plan.hpp"
#include "procedures/wall_clock.hpp"
#include "rig/chamber.hpp"
#include "rig/coil.hpp"
#include "rig/turntable.hpp"
#include "storage/run_store.hpp"

namespace fogrig::procedures {

// A control request that the run's state does not allow (HTTP 409).
class StateError : public std::runtime_error {
 public:
  using std::runtime_error::runtime_error;
};

enum class Control { pause, resume, stop, abort, halt };
// Throws PlanError("action") for an unknown name.
Control control_from_string(const std::string& s);

// What a suspender does when its condition trips: pause the run (status paused, the interrupted
// step is redone once the condition has cleared for settle_s of rig time) or abort it.
enum class SuspendPolicy { pause, abort };
// Throws PlanError("policy") for an unknown name.
SuspendPolicy suspend_policy_from_string(const std::string& s);

struct SuspenderOptions {
  // IMU stream lost: no sample for EngineOptions::stream_timeout (wall time).
  SuspendPolicy stream_lost = SuspendPolicy::abort;
  // Chamber out of band: |air − set point| > chamber_band_c during an acquisition, once the
  // plan has commanded the chamber (0 = off).
  SuspendPolicy chamber_out_of_band = SuspendPolicy::pause;
  double chamber_band_c = 3.0;
  // Table fault: an axis the plan uses reports a fault (status) or its interlock is not closed.
  SuspendPolicy table_fault = SuspendPolicy::abort;
  // Link errors: the fraction of the unit's frames lost on the line over the last
  // link_window_s of rig time above link_error_rate (0 = off). A frame lost is counted once:
  // max(Δlost_samples, Δcrc_errors) — a frame rejected by its CRC is also a counter gap (and a
  // sync loss), so summing the counters would count one bad frame three times. The fraction is
  // lost / (frames + lost). Before a full window has passed it trips only when the errors
  // already exceed link_error_rate of a full window (a burst trips at once).
  SuspendPolicy link_errors = SuspendPolicy::pause;
  double link_error_rate = 0.01;
  double link_window_s = 10.0;
  double check_interval_s = 1.0;  // rig time between device / link checks
  double settle_s = 10.0;         // rig time the condition must stay clear before the step is redone
  // Wall time (EngineOptions::clock) a paused suspension may last before the run is aborted
  // (0 = no limit).
  std::chrono::milliseconds max_suspension{0};
};

struct EngineOptions {
  std::string db_path;
  RigInfo rig;
  nlohmann::json rig_config = nlohmann::json::object();
  nlohmann::json sim_config;  // null on a real rig
  // Wall time without a single new IMU sample after which an acquisition fails (stream lost).
  std::chrono::milliseconds stream_timeout{5000};
  // The wall clock of the wall-time timeouts (stream_timeout, a prompt's timeout_s,
  // SuspenderOptions::max_suspension, the failure-recording retry) and of the progress speed;
  // not owned, it must outlive the engine. Null = the steady clock. Rig time is the IMU's.
  WallClock* clock = &WallClock::steady();
  int pipeline_threads = 1;
  // The rig's devices (not owned; they must outlive the engine). Null = not on this rig.
  rig::Turntable* turntable = nullptr;
  rig::Chamber* chamber = nullptr;
  rig::CoilSupply* coil = nullptr;  // the Helmholtz coil's current source
  double ambient_c = 22.0;          // the chamber's safe set point
  // ψ0: the surveyed azimuth of X_P at θ1 = 0 (measured azimuth_deg = ψ0 − θ1), the daemon's
  // turntable.zero_azimuth_deg. Required with a turntable (NaN: the constructor throws
  // std::invalid_argument naming the key); never taken from sim_config (the truth).
  double zero_azimuth_deg = std::numeric_limits<double>::quiet_NaN();
  // Turntable waits (settle) fail after this much rig time.
  double settle_timeout_s = 600.0;
  // Rig time waited after the table reports settled, before the next step (a turn segment ends
  // after it). The IMU samples of a moment reach the engine later than the table's state of the
  // same moment: the serial line, the decoder and, on the virtual rig at --speed max, a full
  // pseudo-terminal buffer (~22 KB, up to 2.5 s of samples). Without the margin a static
  // segment would start with the end of the move, and a turn segment end before it.
  double settle_margin_s = 3.0;
  SuspenderOptions suspenders;
  // A file of storage_reserve_bytes kept beside the database (created at each run's start when
  // missing; "" = none): when a run fails because the disk is full, it is deleted so that the
  // failure (status, reason, event) can still be recorded. The daemon uses "<db>.reserve".
  std::string storage_reserve_path;
  std::size_t storage_reserve_bytes = 1 << 20;
  // Called (from the run thread) for every event and progress update, for the live stream.
  std::function<void(const nlohmann::json&)> on_event;
};

class Engine {
 public:
  Engine(EngineOptions options, ImuRecorder& imu);
  ~Engine();  // stops a running run (status stopped) and waits for pipelines
  Engine(const Engine&) = delete;
  Engine& operator=(const Engine&) = delete;

  // Expands a built-in procedure and starts it. Throws PlanError (bad name or parameter; an
  // unknown params.unit names the rig's units) or StateError (a run is already active).
  std::int64_t start(const std::string& procedure, const nlohmann::json& params,
                     const std::string& operator_name = "");
  // Starts a user plan (already validated by Plan::from_json). Throws PlanError naming the
  // first step that needs a device this rig lacks ("steps[3]").
  std::int64_t start_plan(const Plan& plan, const std::string& operator_name = "");
  // Continues an interrupted run (status interrupted) from the step after its last completed
  // one, recording the interruption as an event; returns `run`. A segment left open by the
  // interruption is closed empty (its samples stay stored); the run's stream continues after
  // its last stored sample. Before the first resumed step the engine replays the state-setting
  // steps before it (the last mount/shield prompt, the last turntable step per axis, the last
  // chamber set point or ramp and the wait_temp after it), and a turn whose acquisition was
  // interrupted starts again from its recorded start position. Throws StateError when the run
  // does not exist, is not interrupted, or another run is active.
  std::int64_t resume(std::int64_t run);

  // Throws StateError when `run` is not the active run or the action does not apply.
  void control(std::int64_t run, Control action);
  // Answers the open prompt of `run`; throws StateError when no prompt is open, PlanError
  // naming "answer" when it is not one of the choices.
  void answer_prompt(std::int64_t run, const std::string& answer);

  std::optional<std::int64_t> active_run() const;
  // The safe state's chamber part (terminate the profile, set point to ambient) when it failed —
  // the chamber's link was down at the end of the run: each call retries it while no run is
  // active, until it succeeds, and records the success as an event of the run whose safe state
  // it completes. A run that commands the chamber takes it over (nothing is retried after).
  // fogrigd's device poller calls it every poll. Returns true when this call completed it.
  bool retry_chamber_safe_state();
  // The safe state for a run the daemon found interrupted (it stopped, e.g. killed, while the run
  // was active, so the rig is as the run left it: a table turning, a chamber at temperature):
  // the axes its plan uses are stopped and, when it has chamber steps, the chamber is set to
  // ambient (retried like a failed safe state), recorded as events of the run. The run stays
  // interrupted and resumable (a resume replays the rig state). Throws StateError when a run is
  // active or the run does not exist.
  void safe_state_after_interruption(std::int64_t run);
  // The run whose chamber safe state failed and is still to be retried, if any.
  std::optional<std::int64_t> chamber_safe_state_pending() const;
  // The open prompt of the active run ({run, step, text, choices, timeout_s, action}) or null;
  // `action` (null when none) is the control request of a manual step.
  nlohmann::json open_prompt() const;
  // Progress of the active run: {run, state, step, step_index, steps, fraction, eta_s, …}.
  nlohmann::json progress() const;

  // Blocks until `run` is final and its pipelines have finished; returns the final status.
  storage::RunStatus wait(std::int64_t run);

 private:
  struct Impl;
  std::unique_ptr<Impl> impl_;
};

}  // namespace fogrig::procedures
