// Procedures and plans (docs/procedures.md).
//
// A procedure is a template with a parameter schema; expanding it with parameters gives a
// Plan: every step explicit, in setup / main / cleanup groups. The plan is stored with the
// run, so the record shows exactly what ran. Users may also submit their own plan JSON; it
// is validated and errors name the step and field (PlanError::field, e.g. "steps[2].duration_s").
// A Step is typed: its common fields and a std::variant of one struct per kind (AcquireStep,
// WaitStep, PromptStep, TurntableStep, ChamberStep, CoilStep), each with only its own fields;
// the JSON form keeps them in one flat object per step ("type" names the kind).
#pragma once

#include <cstddef>
#include <cstdint>
#include <nlohmann/json.hpp>
#include <optional>
#include <stdexcept>
#include <string>
#include <string_view>
#include <type_traits>
#include <variant>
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
// The kinds of step: the alternatives of Step::Body, in its order (Step::type() is the variant's
// index, so the two cannot disagree; plan.hpp checks the order at compile time).
enum class StepType { acquire, wait, prompt, turntable, chamber, coil };
// The plan's strings of these enums ("mode": "position", "action": "wait_temp", …) are a
// contract (stored plans, the API): to_string() and the parse_*() functions map them through
// one table per enum; a parse_*() gives nullopt for a string that is not one of them.
enum class MotionMode { position, rate, stop };                               // a turntable step's mode
enum class ChamberAction { set_point, ramp, wait_temp, terminate, profile };  // a chamber step's action
enum class TempSource { imu, air };      // wait_temp: the unit's temperature or the chamber's air
enum class Crossing { none, up, down };  // wait_temp: within the band, or crossed rising / falling

// The table motion carried by an acquire step (docs/procedures.md): a position-mode move, by
// move_by_deg or to position_deg, at the rate limit rate_dps. JSON: the step's "motion" object.
struct TableMotion {
  int axis = 1;                          // 1..3
  std::optional<double> position_deg{};  // absolute table angle θ (|θ| ≤ 360)
  std::optional<double> move_by_deg{};   // relative turn from the present position
  std::optional<double> rate_dps{};      // the move's rate limit (> 0)

  nlohmann::json to_json() const;
};

// The fields of each kind of step (docs/procedures.md), one struct per kind: the alternatives
// of Step::Body. In the plan JSON they sit beside the step's common fields, in one object.
// Every member has an initializer, so a designated initializer may leave any out
// (`TurntableStep{.axis = 2, .mode = MotionMode::stop}`).

// acquire: a segment of `samples` on stream 0, static or with a table motion.
struct AcquireStep {
  std::int64_t samples = 0;  // samples to record (with a motion: after the table settled, ≥ 0)
  std::string label{};       // segment label
  // The segment's kind, stored with it as given: static | turn | rate | ramp | hold (the
  // pipelines select segments by it; the engine only records it).
  std::string kind = "static";
  nlohmann::json conditions = nlohmann::json::object();
  // Optional table motion during the segment (position mode, move_by_deg or position_deg at the
  // rate limit rate_dps): the segment starts with the move and ends `samples` after the table
  // settled, so the turn is recorded whole.
  std::optional<TableMotion> motion{};
  // The conditions the engine reads from the turntable and writes into the segment:
  // "azimuth_deg" (ψ0 − θ1 at the first sample), "turn_deg" (θ1 end − start, signed),
  // "rate_dps" (the table rate read at the first sample; with a motion, the move rate signed
  // like the turn); "coil_current_a" (kMeasureCoilCurrent: the coil's current, read at both
  // ends, their mean).
  std::vector<std::string> measure{};
  // Without a motion: true = the segment starts at the sample where the preceding crossing wait
  // (chamber wait_temp with `cross`) saw the IMU temperature cross its target, not at the step's
  // start (a ramp segment centred on its level, whatever the step overhead).
  bool from_crossing = false;
};

// wait: rig time.
struct WaitStep {
  double duration_s = 0.0;
};

// prompt: an operator prompt.
// clang-tidy 14 flags the implicit members of an aggregate holding nlohmann::json; they do not throw.
// NOLINTNEXTLINE(bugprone-exception-escape)
struct PromptStep {
  std::string text{};
  std::vector<std::string> choices{};
  double timeout_s = 0.0;   // wall time; 0 = wait forever
  nlohmann::json action{};  // control-endpoint request of the manual step, or null
};

// turntable: an axis to a position (at a rate limit), to a rate, or stopped.
struct TurntableStep {
  int axis = 1;  // 1..3
  MotionMode mode = MotionMode::position;
  std::optional<double> position_deg{};  // position: absolute table angle θ (|θ| ≤ 360)
  std::optional<double> rate_dps{};      // rate: the demand (signed); position: the move's rate limit (> 0)
  bool wait_settled = true;              // wait until settled (position and rate)
};

// One phase of a chamber profile step: the set point (and optionally a ramp from it), held
// for duration_s of rig time.
struct ChamberPhase {
  double set_point_c = 0.0;
  double duration_s = 0.0;
  std::optional<double> ramp_to_c{};       // start a ramp from set_point_c to here …
  std::optional<double> rate_c_per_min{};  // … at this rate (> 0)
};

// chamber: a command to the thermal chamber, or a wait for a temperature.
struct ChamberStep {
  ChamberAction action = ChamberAction::set_point;
  std::optional<double> set_point_c{};     // set_point
  std::optional<double> target_c{};        // ramp: the ramp's end; wait_temp: the temperature waited for
  std::optional<double> rate_c_per_min{};  // ramp (> 0)
  double band_c = 0.5;                     // wait_temp: |T − target_c| ≤ band_c …
  double stable_s = 0.0;                   // … continuously for stable_s of rig time
  TempSource source = TempSource::imu;     // wait_temp: the unit's temperature or the chamber's air
  // wait_temp: none = within the band; up / down = the temperature has crossed target_c
  // rising / falling (≥ / ≤ target_c; band and stable_s do not apply). JSON: "cross": "up" |
  // "down", absent for none.
  Crossing cross = Crossing::none;
  double timeout_s = 0.0;  // wait_temp: rig time; 0 = none
  // profile: phases run back to back inside one step, each timed from the step's first sample
  // on the IMU clock (no step overhead between them: the time-optimal chamber moves of the
  // thermal cyclogram switch at exact moments even at --speed max).
  std::vector<ChamberPhase> phases{};
};

// coil: the Helmholtz coil's current set (0 = no applied field: the output is switched off once
// the current has decayed), then waited for on the rig clock until the source's read-back is
// within tolerance_a of it for the first time (timeout_s of rig time, else the step fails).
struct CoilStep {
  double current_a = 0.0;
  double tolerance_a = 0.005;
  double timeout_s = 10.0;
};

// The measure name of an acquire step that reads the coil's current at both ends of its segment
// and stores their mean as the condition coil_current_a (needs a coil, not a turntable).
inline constexpr const char* kMeasureCoilCurrent = "coil_current_a";

// A step of a plan: the fields every step has and its kind's own (`body`). Read the kind with
// type(), is<T>(), get_if<T>() (nullptr for another kind), as<T>() (throws
// std::bad_variant_access for another kind) or std::visit on body.
struct Step {
  using Body = std::variant<AcquireStep, WaitStep, PromptStep, TurntableStep, ChamberStep, CoilStep>;

  std::string id;  // unique in the plan: "s1", "s2", …
  StepGroup group = StepGroup::main;
  std::string title;  // what a person reads in the run record
  // Optional planner estimate of the step's rig time (turntable, chamber and coil steps; the
  // library's turns carry one too), s; used only for progress and the plan duration.
  double expected_s = 0.0;
  Body body;

  StepType type() const { return static_cast<StepType>(body.index()); }
  template <typename T>
  bool is() const {
    return std::holds_alternative<T>(body);
  }
  template <typename T>
  const T* get_if() const {
    return std::get_if<T>(&body);
  }
  template <typename T>
  T* get_if() {
    return std::get_if<T>(&body);
  }
  template <typename T>
  const T& as() const {
    return std::get<T>(body);
  }
  template <typename T>
  T& as() {
    return std::get<T>(body);
  }

  bool needs_turntable() const;
  bool needs_chamber() const { return is<ChamberStep>(); }
  bool needs_coil() const;
  // Rig-time duration of the step as planned, s: exact for acquire (samples) and wait, an
  // estimate for turns (|move_by| / rate + 1 s settling) and expected_s for the rest.
  double planned_duration_s(double rate_hz) const;

  nlohmann::json to_json() const;
};

// StepType names Step::Body's alternatives in order.
template <StepType T>
using StepBodyOf = std::variant_alternative_t<static_cast<std::size_t>(T), Step::Body>;
static_assert(std::is_same_v<StepBodyOf<StepType::acquire>, AcquireStep>);
static_assert(std::is_same_v<StepBodyOf<StepType::wait>, WaitStep>);
static_assert(std::is_same_v<StepBodyOf<StepType::prompt>, PromptStep>);
static_assert(std::is_same_v<StepBodyOf<StepType::turntable>, TurntableStep>);
static_assert(std::is_same_v<StepBodyOf<StepType::chamber>, ChamberStep>);
static_assert(std::is_same_v<StepBodyOf<StepType::coil>, CoilStep>);
static_assert(std::variant_size_v<Step::Body> == 6);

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
