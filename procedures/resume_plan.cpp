#include "procedures/resume_plan.hpp"

#include <set>

namespace fogrig::procedures {

using nlohmann::json;

void ResumeScanner::add(const json& d) {
  if (!d.is_object()) return;
  if (d.contains("ending")) throw ResumeRefused(d["ending"].get<std::string>());
  if (!d.contains("outcome") || !d.contains("index") || d.value("replay", false)) return;
  const std::string id = d.value("step", "");
  if (d["outcome"] == "completed") {
    last_completed_ = d["index"].get<std::size_t>();
    turn_start_deg_.erase(id);
  } else if (d.contains("turn_start_deg")) {
    turn_start_deg_[id] = d["turn_start_deg"].get<double>();
  }
}

ResumePoint ResumeScanner::plan(const Plan& plan) const {
  ResumePoint p;
  p.from = last_completed_ ? *last_completed_ + 1 : 0;
  p.turn_start_deg = turn_start_deg_;
  std::map<std::string, std::size_t> last_prompt;  // op → index
  std::map<int, std::size_t> last_table;           // axis → index
  constexpr std::size_t none = static_cast<std::size_t>(-1);
  std::size_t last_chamber = none, last_wait = none, last_coil = none;
  for (std::size_t i = 0; i < p.from && i < plan.steps.size(); ++i) {
    const Step& s = plan.steps[i];
    if (s.group != StepGroup::main && s.group != StepGroup::setup) continue;
    if (const auto* prompt = s.get_if<PromptStep>(); prompt != nullptr && prompt->action.is_object()) {
      const std::string op = prompt->action.value("op", "");
      if (op == "mount" || op == "shield") last_prompt[op] = i;
    }
    if (const auto* table = s.get_if<TurntableStep>()) last_table[table->axis] = i;
    if (s.is<CoilStep>()) last_coil = i;
    if (const auto* chamber = s.get_if<ChamberStep>()) {
      if (chamber->action == ChamberAction::wait_temp) {
        last_wait = i;
      } else {  // set_point, ramp, terminate, profile
        last_chamber = i;
        last_wait = none;
      }
    }
  }
  std::set<std::size_t> replay;
  for (const auto& [op, i] : last_prompt) replay.insert(i);
  for (const auto& [axis, i] : last_table) replay.insert(i);
  if (last_chamber != none) replay.insert(last_chamber);
  if (last_wait != none) replay.insert(last_wait);
  if (last_coil != none) replay.insert(last_coil);
  p.replays.assign(replay.begin(), replay.end());
  return p;
}

ResumePoint plan_resume(const std::vector<json>& event_data, const Plan& plan) {
  ResumeScanner scan;
  for (const auto& d : event_data) scan.add(d);
  return scan.plan(plan);
}

}  // namespace fogrig::procedures
