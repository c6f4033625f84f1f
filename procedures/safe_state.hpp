// The safe state (docs/procedures.md): the table axes a plan uses stopped (rate 0, position
// mode) and, when the run commanded the chamber, its profile terminated and its set point
// ambient_c, and when it commanded the Helmholtz coil, its current 0 and output off. Device errors are
// reported (events, log), never thrown. A chamber part that failed is remembered
// (RunControl::chamber_safe_pending) for Engine::retry_chamber_safe_state().
#pragma once

#include <cstdint>
#include <set>
#include <string>

#include "procedures/engine.hpp"
#include "procedures/plan.hpp"
#include "procedures/run_control.hpp"
#include "procedures/run_events.hpp"

namespace fogrig::procedures::detail {

// The axes a plan moves (for the safe state and the table suspender).
std::set<int> plan_axes(const Plan& plan);

class SafeState {
 public:
  SafeState(const EngineOptions& opt, RunControl& ctl, const RunEvents& events)
      : opt_(opt), ctl_(ctl), events_(events) {}
  // Rate → 0 and position mode on every axis of `st`; false when an axis refused (recorded as
  // an error event in `store` when given). Forgets the axes' commanded positions.
  bool stop_table(storage::RunStore* store, std::int64_t run, RunState& st) const;
  // The coil's part: current 0, output off; false when the source refused or did not answer
  // (recorded as an error event in `store` when given).
  bool coil_off(storage::RunStore* store, std::int64_t run) const;
  // The chamber's part; false (and `error` set) when it failed: then `run` is pending a retry.
  bool chamber_safe(std::int64_t run, std::string* error) const;
  // What the chamber's part does, for the events: "profile terminated, set point 22 °C".
  std::string chamber_done() const;
  // The whole safe state for `st`, recorded as the event "safe state" (and error events).
  void bring_to_rest(storage::RunStore& store, std::int64_t run, RunState& st) const;

 private:
  const EngineOptions& opt_;
  RunControl& ctl_;
  const RunEvents& events_;
};

}  // namespace fogrig::procedures::detail
