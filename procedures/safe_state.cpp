#include "procedures/safe_state.hpp"

#include <spdlog/spdlog.h>

namespace fogrig::procedures::detail {

using nlohmann::json;

std::set<int> plan_axes(const Plan& plan) {
  std::set<int> axes;
  for (const auto& s : plan.steps) {
    if (const auto* table = s.get_if<TurntableStep>()) axes.insert(table->axis);
    if (const auto* a = s.get_if<AcquireStep>()) {
      if (a->motion) axes.insert(a->motion->axis);
      if (!a->motion && s.needs_turntable()) axes.insert(1);  // measured on axis 1
    }
  }
  return axes;
}

bool SafeState::stop_table(storage::RunStore* store, std::int64_t run, RunState& st) const {
  if (opt_.turntable == nullptr) return true;
  rig::Turntable& t = *opt_.turntable;
  bool ok = true;
  for (int axis : st.axes) {
    try {
      if (t.mode(axis) == rig::TableMode::rate) t.set_rate(axis, 0.0);
      t.set_mode(axis, rig::TableMode::position);
      st.table_target.erase(axis);
    } catch (const std::exception& e) {
      const std::string m =
          "safe state: stopping turntable axis " + std::to_string(axis) + " failed: " + e.what();
      spdlog::error("run {}: {}", run, m);
      if (store) events_.event(*store, run, "error", m, {{"axis", axis}}, "turntable");
      ok = false;
    }
  }
  return ok;
}

bool SafeState::chamber_safe(std::int64_t run, std::string* error) const {
  try {
    opt_.chamber->terminate_profile();
    opt_.chamber->set_set_point_c(opt_.ambient_c);
    std::lock_guard lk(ctl_.mu);
    ctl_.chamber_safe_pending.reset();
    return true;
  } catch (const std::exception& e) {
    if (error) *error = e.what();
    std::lock_guard lk(ctl_.mu);
    ctl_.chamber_safe_pending = run;
    return false;
  }
}

bool SafeState::coil_off(storage::RunStore* store, std::int64_t run) const {
  if (opt_.coil == nullptr) return true;
  try {
    opt_.coil->set_current_a(0.0);
    opt_.coil->set_output(false);
    return true;
  } catch (const std::exception& e) {
    const std::string m = std::string("safe state: switching the coil off failed: ") + e.what();
    spdlog::error("run {}: {}", run, m);
    if (store) events_.event(*store, run, "error", m, json::object(), "coil");
    return false;
  }
}

std::string SafeState::chamber_done() const {
  return "profile terminated, set point " + json(opt_.ambient_c).dump() + " °C";
}

void SafeState::bring_to_rest(storage::RunStore& store, std::int64_t run, RunState& st) const {
  json done = json::object();
  if (opt_.turntable != nullptr && !st.axes.empty()) {
    // A faulted axis refuses commands: it is Off and brakes by itself (say so, not "stopped").
    done["turntable"] =
        stop_table(&store, run, st) ? "stopped, position mode" : "not commanded: see the error event";
  }
  if (opt_.coil != nullptr && st.coil_commanded)
    done["coil"] = coil_off(&store, run) ? "current 0 A, output off" : "not commanded: see the error event";
  if (opt_.chamber != nullptr && st.chamber_commanded) {
    std::string error;
    if (chamber_safe(run, &error))
      done["chamber"] = chamber_done();
    else
      events_.event(store, run, "error",
                    "safe state: chamber failed: " + error + " (retried once the chamber answers again)",
                    json::object(), "chamber");
  }
  if (!done.empty()) events_.event(store, run, "info", "safe state", done);
}

}  // namespace fogrig::procedures::detail
