// The run executor: one run of a plan on the run thread, from its start to its final status.
//
// It runs the sequence (the main steps, with a resumed run's replays first), honouring the API
// threads' requests at checkpoints (pause blocks between steps; stop, abort and halt end the
// main sequence) and the suspenders (pause: the step is redone once the condition has been
// clear for settle_s; abort), then the cleanup steps (not interruptible; skipped on halt) and,
// when the main sequence ended early, the safe state. Every step start and end, every
// interruption and the final status are recorded in the run's own RunStore; a storage or
// recording error fails the run (status `failed`, recorded by record_run_failure) after the rig
// is brought to rest.
#pragma once

#include <cstdint>
#include <functional>
#include <map>
#include <string>
#include <vector>

#include "procedures/engine.hpp"
#include "procedures/run_control.hpp"
#include "procedures/run_events.hpp"
#include "procedures/run_progress.hpp"
#include "procedures/safe_state.hpp"
#include "procedures/step_context.hpp"
#include "procedures/storage_reserve.hpp"
#include "procedures/suspenders.hpp"

namespace fogrig::procedures::detail {

// One step of the sequence: its index in the plan, and whether it is a replay (a resumed run's
// state-restoring step: not counted in the progress, marked "replay" in its events).
struct Exec {
  std::size_t index;
  bool replay;
};

// The engine's parts a run uses (owned by the Engine; they outlive its runs).
struct EngineParts {
  const EngineOptions& opt;
  double psi0;  // EngineOptions::zero_azimuth_deg resolved
  ImuRecorder& imu;
  RunControl& ctl;
  const RunEvents& events;
  const SafeState& safe;
  const StorageReserve& reserve;
};

// A resumed run's opening, done in the run's store before anything else: returns the sample
// index its stream continues at. A storage error fails the run like any other.
using RunOpening = std::function<std::int64_t(storage::RunStore&)>;

class RunExecutor {
 public:
  explicit RunExecutor(const EngineParts& parts)
      : p_(parts),
        progress_(parts.ctl, parts.imu.rate_hz(), *parts.opt.clock),
        suspenders_(parts.opt, parts.imu, state_) {}
  RunExecutor(const RunExecutor&) = delete;
  RunExecutor& operator=(const RunExecutor&) = delete;

  // Runs `seq` of `plan` as run `run`, its stream starting at sample `first_index` (or where
  // `opening` says), turns caught mid-way by an interruption starting again from `turn_start`.
  // Returns the final status (recorded).
  storage::RunStatus execute(std::int64_t run, const Plan& plan, const std::vector<Exec>& seq,
                             std::int64_t first_index, std::map<std::string, double> turn_start,
                             const RunOpening& opening = nullptr);

 private:
  // The main sequence; returns how it ended (none: completed), with `reason`.
  Ending main_sequence(StepContext& ctx, const Plan& plan, const std::vector<Exec>& seq, std::string& reason);
  // The cleanup steps; a failure fails a run that had not ended otherwise.
  void cleanup(StepContext& ctx, const Plan& plan, Ending& ended, std::string& reason);
  void run_step(StepContext& ctx, const Step& s, bool interruptible);
  // Honours pause (blocking until resume or an ending) and endings (throws Interrupted).
  void checkpoint(StepContext& ctx);
  void begin_step(StepContext& ctx, const Step& s, std::size_t i, std::size_t n, bool replay);
  void end_step(StepContext& ctx, const Step& s, std::size_t i, const std::string& outcome, bool replay);
  // A paused suspension: waits until the condition has been clear for settle_s of rig time.
  // Returns the ending requested meanwhile (none = redo the step).
  Ending wait_suspension(StepContext& ctx, const Suspended& x);
  // A storage or recording error: the rig to rest, the failure recorded as well as it can be.
  void fail_hard(std::int64_t run, const std::string& reason);

  const EngineParts& p_;
  RunState state_;
  RunProgress progress_;
  Suspenders suspenders_;
};

}  // namespace fogrig::procedures::detail
