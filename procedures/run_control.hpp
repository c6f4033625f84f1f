// The engine's state shared between the API threads and the run thread, and the run thread's
// control flow (internal to the engine; not part of its API).
//
// RunControl is guarded by `mu`; `cv` is notified on every change. The API threads (control,
// answer_prompt, start/resume) only set requests here; the run thread honours them at its
// checkpoints (between steps, and during waits and acquisitions) and publishes its progress,
// its open prompt and the final status. RunState is the run thread's own (no lock).
#pragma once

#include <cmath>
#include <condition_variable>
#include <cstdint>
#include <map>
#include <mutex>
#include <nlohmann/json.hpp>
#include <optional>
#include <set>
#include <stdexcept>
#include <string>

#include "storage/run_store.hpp"

namespace fogrig::procedures::detail {

// Why the main sequence ended early.
enum class Ending { none, stop, abort, halt, fail };

// A step that cannot go on; `source` names who failed: engine | turntable | chamber.
struct StepFailed : std::runtime_error {
  StepFailed(const std::string& what, std::string src = "engine")
      : std::runtime_error(what), source(std::move(src)) {}
  std::string source;
};
// An ending the operator requested, seen at a checkpoint.
struct Interrupted {
  Ending how;
};

struct RunControl {
  mutable std::mutex mu;
  std::condition_variable cv;
  std::optional<std::int64_t> active;
  // The run whose chamber safe state failed, retried by Engine::retry_chamber_safe_state().
  std::optional<std::int64_t> chamber_safe_pending;
  bool pause_requested = false;
  bool paused = false;     // the run thread waits at a checkpoint
  bool suspended = false;  // the run thread waits for a suspension to clear
  Ending end_requested = Ending::none;
  nlohmann::json prompt = nullptr;  // the open prompt, or null
  std::optional<std::string> answer;
  nlohmann::json progress = nlohmann::json::object();
  std::map<std::int64_t, bool> pending;  // run → its pipelines are done
  std::map<std::int64_t, storage::RunStatus> finals;

  Ending ending() const {
    std::lock_guard lk(mu);
    return end_requested;
  }
  // Throws Interrupted when an ending was requested.
  void throw_if_ending() const {
    const Ending e = ending();
    if (e != Ending::none) throw Interrupted{e};
  }
  nlohmann::json progress_snapshot() const {
    std::lock_guard lk(mu);
    return progress;
  }
};

// The run thread's state that the steps, the suspenders and the safe state share.
struct RunState {
  std::set<int> axes;                  // table axes the plan uses
  std::map<int, double> table_target;  // last commanded absolute position per axis
  bool chamber_commanded = false;
  bool coil_commanded = false;               // a coil step ran: the safe state switches the coil off
  std::int64_t cross_index = -1;             // sample of the last crossing wait's crossing (−1: none)
  std::map<std::string, double> turn_start;  // step id → table position at the start of its turn
};

// Rig time ↔ samples at `rate_hz`.
inline std::int64_t samples_of(double s, double rate_hz) {
  return static_cast<std::int64_t>(std::llround(s * rate_hz));
}
inline double rig_s(std::int64_t samples, double rate_hz) { return static_cast<double>(samples) / rate_hz; }

}  // namespace fogrig::procedures::detail
