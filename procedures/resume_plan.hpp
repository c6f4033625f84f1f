// Where an interrupted run restarts (docs/procedures.md, "Persistence and resume"): a pure
// function of the run's recorded step events and its plan — no I/O, no engine state.
//
// The step to restart is the one after the last completed step (replays do not count); a turn
// caught mid-way (a step event with `turn_start_deg` and no completion after it) restarts from
// its recorded start position; the state-setting steps before the restart point (the last
// mount and shield prompts, the last turntable step per axis, the last chamber set point /
// ramp / terminate and the wait_temp after it, the last coil step) are replayed first, in plan order.
#pragma once

#include <cstddef>
#include <map>
#include <nlohmann/json.hpp>
#include <optional>
#include <stdexcept>
#include <string>
#include <vector>

#include "procedures/plan.hpp"

namespace fogrig::procedures {

// The run's main sequence had ended (an event with `ending`): it cannot be resumed.
class ResumeRefused : public std::runtime_error {
 public:
  explicit ResumeRefused(std::string ending_)
      : std::runtime_error("the main sequence had ended (" + ending_ + ")"), ending(std::move(ending_)) {}
  std::string ending;  // the recorded ending ("stopped by operator", …)
};

struct ResumePoint {
  std::size_t from = 0;              // first step run again; plan.steps.size() = none (cleanup only)
  std::vector<std::size_t> replays;  // state-setting steps before `from`, in plan order
  std::map<std::string, double> turn_start_deg;  // step id → table angle at the start of its turn
};

// Reads the events of a run one by one (their `data`, in id order), so a long run's events need
// not be held at once; plan() then gives the restart point. add() throws ResumeRefused.
class ResumeScanner {
 public:
  void add(const nlohmann::json& event_data);
  ResumePoint plan(const Plan& plan) const;

 private:
  std::optional<std::size_t> last_completed_;
  std::map<std::string, double> turn_start_deg_;
};

// The restart point of a run from all its events' data at once. Throws ResumeRefused.
ResumePoint plan_resume(const std::vector<nlohmann::json>& event_data, const Plan& plan);

}  // namespace fogrig::procedures
