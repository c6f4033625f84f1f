// Procedures and plans (docs/procedures.md).
//
// A procedure is a template with a parameter schema; expanding it with parameters gives a
// Plan: every step explicit, in setup / main / cleanup groups. The plan is stored with the
// run, so the record shows exactly what ran. Users may also submit their own plan JSON; it
// is validated and errors name the step and field (PlanError::field, e.g. "steps[2].duration_s").
#pragma once

#include <cstdint>
#include <nlohmann/json.hpp>
#include <optional>
#include <stdexcept>
#include <string>
#include <string_view>
#include <vector>

namespace fogrig::procedures {

// Bad procedure name, parameter or plan; `field` names what is wrong ("params.duration_s").
class PlanError : public std::invalid_argument {
 public:
  PlanError(std::string field, const std::string& message)
      : std::invalid_argument(field + ": " + message), field_(std::move(field)) {}
  const std::string& field() const { return field_; }

 private:
  std::string field_;
};

enum class StepGroup { setup, main, cleanup };
enum class StepType { acquire, wait, prompt, turntable, chamber, coil };
// The plan's strings of these enums ("mode": "position", "action": "wait_temp", …) are a
// contract (stored plans, the API): to_string() and the parse_*() functions map them through
// one table per enum; a parse_*() gives nullopt for a string that is not one of them.
enum class MotionMode { position, rate, stop };                               // a turntable step's mode
enum class ChamberAction { set_point, ramp, wait_temp, terminate, profile };  // a chamber step's action
enum class TempSource { imu, air };      // wait_temp: the unit's temperature or the chamber's air
enum class Crossing { none, up, down };  // wait_temp: within the band, or crossed rising / falling

// The table motion of a `turntable` step, or carried by an `acquire` step (docs/procedures.md).
struct TableMotion {
  int axis = 1;                            // 1..3
  MotionMode mode = MotionMode::position;  // turntable step
  std::optional<double> position_deg;      // position: absolute table angle θ (|θ| ≤ 360)
  std::optional<double> move_by_deg;       // acquire only: relative turn from the present position
  std::optional<double> rate_dps;          // rate demand (signed), or the position-move rate limit (> 0)
  bool wait_settled = true;                // turntable step: wait until settled (position and rate)

  nlohmann::json to_json() const;
};

// A chamber step (docs/procedures.md).
// One phase of a chamber profile step: the set point (and optionally a ramp from it), held
// for duration_s of rig time.
struct ChamberPhase {
  double set_point_c = 0.0;
  double duration_s = 0.0;
  std::optional<double> ramp_to_c;       // start a ramp from set_point_c to here …
  std::optional<double> rate_c_per_min;  // … at this rate (> 0)
};

struct ChamberCommand {
  ChamberAction action = ChamberAction::set_point;
  std::optional<double> set_point_c;     // set_point
  std::optional<double> target_c;        // ramp: the ramp's end; wait_temp: the temperature waited for
  std::optional<double> rate_c_per_min;  // ramp (> 0)
  double band_c = 0.5;                   // wait_temp: |T − target_c| ≤ band_c …
  double stable_s = 0.0;                 // … continuously for stable_s of rig time
  TempSource source = TempSource::imu;   // wait_temp: the unit's temperature or the chamber's air
  // wait_temp: none = within the band; up / down = the temperature has crossed target_c
  // rising / falling (≥ / ≤ target_c; band and stable_s do not apply). JSON: "cross": "up" |
  // "down", absent for none.
  Crossing cross = Crossing::none;
  double timeout_s = 0.0;  // wait_temp: rig time; 0 = none
  // profile: phases run back to back inside one step, each timed from the step's first sample
  // on the IMU clock (no step overhead between them: the time-optimal chamber moves of the
  // thermal cyclogram switch at exact moments even at --speed max).
  std::vector<ChamberPhase> phases;

  nlohmann::json to_json() const;
};

// A coil step (docs/procedures.md): the Helmholtz coil's current set (0 = no applied field: the
// output is switched off once the current has decayed), then waited for on the rig clock until
// the source's read-back is within tolerance_a of it for the first time (timeout_s of rig time,
// else the step fails).
struct CoilCommand {
  double current_a = 0.0;
  double tolerance_a = 0.005;
  double timeout_s = 10.0;

  nlohmann::json to_json() const;
};

// The measure name of an acquire step that reads the coil's current at both ends of its segment
// and stores their mean as the condition coil_current_a (needs a coil, not a turntable).
inline constexpr const char* kMeasureCoilCurrent = "coil_current_a";

struct Step {
  std::string id;  // unique in the plan: "s1", "s2", …
  StepGroup group = StepGroup::main;
  StepType type = StepType::acquire;
  std::string title;  // what a person reads in the run record
  // acquire
  std::int64_t samples = 0;  // samples to record (with a motion: after the table settled, ≥ 0)
  std::string label;         // segment label
  // The segment's kind, stored with it as given: static | turn | rate | ramp | hold (the
  // pipelines select segments by it; the engine only records it).
  std::string kind = "static";
  nlohmann::json conditions = nlohmann::json::object();
  // wait
  double duration_s = 0.0;  // rig time
  // prompt
  std::string text;
  std::vector<std::string> choices;
  double timeout_s = 0.0;  // prompt: wall time; 0 = wait forever
  nlohmann::json action;   // prompt: control-endpoint request of the manual step, or null
  // acquire: optional table motion during the segment (position mode, move_by_deg or
  // position_deg at the rate limit rate_dps): the segment starts with the move and ends
  // `samples` after the table settled, so the turn is recorded whole. `measure` names the
  // conditions the engine reads from the turntable and writes into the segment:
  // "azimuth_deg" (ψ0 − θ1 at the first sample), "turn_deg" (θ1 end − start, signed),
  // "rate_dps" (the table rate read at the first sample; with a motion, the move rate signed
  // like the turn); "coil_current_a" (kMeasureCoilCurrent: the coil's current, read at both
  // ends, their mean).
  std::optional<TableMotion> motion;
  std::vector<std::string> measure;
  // acquire without a motion: true = the segment starts at the sample where the preceding
  // crossing wait (chamber wait_temp with `cross`) saw the IMU temperature cross its target,
  // not at the step's start (a ramp segment centred on its level, whatever the step overhead).
  bool from_crossing = false;
  // turntable
  TableMotion table;
  // chamber
  ChamberCommand chamber;
  // coil
  CoilCommand coil;
  // Optional planner estimate of the step's rig time (turntable and chamber steps), s; used
  // only for progress and the plan duration.
  double expected_s = 0.0;

  bool needs_turntable() const;
  bool needs_chamber() const { return type == StepType::chamber; }
  bool needs_coil() const;
  // Rig-time duration of the step as planned, s: exact for acquire (samples) and wait, an
  // estimate for turns (|move_by| / rate + 1 s settling) and expected_s for the rest.
  double planned_duration_s(double rate_hz) const;

  nlohmann::json to_json() const;
};

struct Plan {
  std::string procedure;
  int version = 1;
  nlohmann::json params = nlohmann::json::object();
  double rate_hz = 200.0;  // the IMU rate the plan was expanded for
  std::vector<Step> steps;
  std::vector<std::string> pipelines;  // run on completion, in order

  nlohmann::json to_json() const;
  // Validates and parses a plan document; throws PlanError naming the field.
  static Plan from_json(const nlohmann::json& j);
  // Rig-time duration of the plan, s: Σ Step::planned_duration_s (prompts count as 0).
  double duration_s() const;
  bool needs_turntable() const;
  bool needs_chamber() const;
  bool needs_coil() const;
};

std::string to_string(StepGroup g);
std::string to_string(StepType t);
std::optional<StepGroup> parse_step_group(std::string_view s);
std::optional<StepType> parse_step_type(std::string_view s);
std::string to_string(MotionMode m);
std::string to_string(ChamberAction a);
std::string to_string(TempSource s);
std::string to_string(Crossing c);  // "" for none
std::optional<MotionMode> parse_motion_mode(std::string_view s);
std::optional<ChamberAction> parse_chamber_action(std::string_view s);
std::optional<TempSource> parse_temp_source(std::string_view s);
std::optional<Crossing> parse_crossing(std::string_view s);  // "" | "up" | "down"

}  // namespace fogrig::procedures
