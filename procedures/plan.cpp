#include "procedures/plan.hpp"

#include <algorithm>
#include <cmath>
#include <initializer_list>
#include <set>

#include "core/json_reader.hpp"

namespace fogrig::procedures {

using nlohmann::json;

namespace {

// One table per enum: the plan's strings (a contract: stored plans, the API) and the values.
template <typename E>
struct Name {
  E value;
  std::string_view name;
};

constexpr Name<StepGroup> kGroups[] = {
    {StepGroup::setup, "setup"}, {StepGroup::main, "main"}, {StepGroup::cleanup, "cleanup"}};
constexpr Name<StepType> kTypes[] = {{StepType::acquire, "acquire"}, {StepType::wait, "wait"},
                                     {StepType::prompt, "prompt"},   {StepType::turntable, "turntable"},
                                     {StepType::chamber, "chamber"}, {StepType::coil, "coil"}};
constexpr Name<MotionMode> kModes[] = {
    {MotionMode::position, "position"}, {MotionMode::rate, "rate"}, {MotionMode::stop, "stop"}};
constexpr Name<ChamberAction> kActions[] = {{ChamberAction::set_point, "set_point"},
                                            {ChamberAction::ramp, "ramp"},
                                            {ChamberAction::wait_temp, "wait_temp"},
                                            {ChamberAction::terminate, "terminate"},
                                            {ChamberAction::profile, "profile"}};
constexpr Name<TempSource> kSources[] = {{TempSource::imu, "imu"}, {TempSource::air, "air"}};
constexpr Name<Crossing> kCrossings[] = {
    {Crossing::none, ""}, {Crossing::up, "up"}, {Crossing::down, "down"}};

template <typename E, std::size_t N>
std::string name_of(const Name<E> (&table)[N], E v) {
  for (const auto& n : table)
    if (n.value == v) return std::string(n.name);
  return std::string(table[0].name);  // unreachable for a value of the enum
}

template <typename E, std::size_t N>
std::optional<E> value_of(const Name<E> (&table)[N], std::string_view s) {
  for (const auto& n : table)
    if (n.name == s) return n.value;
  return std::nullopt;
}

}  // namespace

std::string to_string(StepGroup g) { return name_of(kGroups, g); }
std::string to_string(StepType t) { return name_of(kTypes, t); }
std::string to_string(MotionMode m) { return name_of(kModes, m); }
std::string to_string(ChamberAction a) { return name_of(kActions, a); }
std::string to_string(TempSource s) { return name_of(kSources, s); }
std::string to_string(Crossing c) { return name_of(kCrossings, c); }
std::optional<StepGroup> parse_step_group(std::string_view s) { return value_of(kGroups, s); }
std::optional<StepType> parse_step_type(std::string_view s) { return value_of(kTypes, s); }
std::optional<MotionMode> parse_motion_mode(std::string_view s) { return value_of(kModes, s); }
std::optional<ChamberAction> parse_chamber_action(std::string_view s) { return value_of(kActions, s); }
std::optional<TempSource> parse_temp_source(std::string_view s) { return value_of(kSources, s); }
std::optional<Crossing> parse_crossing(std::string_view s) { return value_of(kCrossings, s); }

namespace {
void put(json& j, const char* key, const std::optional<double>& v) {
  if (v) j[key] = *v;
}
}  // namespace

json TableMotion::to_json() const {
  json j{{"axis", axis}};
  put(j, "position_deg", position_deg);
  put(j, "move_by_deg", move_by_deg);
  put(j, "rate_dps", rate_dps);
  return j;
}

namespace {

// Each kind's fields, written beside the step's common ones (one flat object per step).
void put_fields(json& j, const AcquireStep& a) {
  j["samples"] = a.samples;
  j["label"] = a.label;
  j["kind"] = a.kind;
  j["conditions"] = a.conditions;
  if (a.motion) j["motion"] = a.motion->to_json();
  if (!a.measure.empty()) j["measure"] = a.measure;
  if (a.from_crossing) j["from_crossing"] = true;
}

void put_fields(json& j, const WaitStep& w) { j["duration_s"] = w.duration_s; }

void put_fields(json& j, const PromptStep& p) {
  j["text"] = p.text;
  j["choices"] = p.choices;
  j["timeout_s"] = p.timeout_s;
  if (!p.action.is_null()) j["action"] = p.action;
}

void put_fields(json& j, const TurntableStep& t) {
  j["axis"] = t.axis;
  j["mode"] = to_string(t.mode);
  put(j, "position_deg", t.position_deg);
  put(j, "rate_dps", t.rate_dps);
  j["wait_settled"] = t.wait_settled;
}

void put_fields(json& j, const ChamberStep& c) {
  j["action"] = to_string(c.action);
  put(j, "set_point_c", c.set_point_c);
  put(j, "target_c", c.target_c);
  put(j, "rate_c_per_min", c.rate_c_per_min);
  if (c.action == ChamberAction::profile) {
    json ph = json::array();
    for (const auto& p : c.phases) {
      json x{{"set_point_c", p.set_point_c}, {"duration_s", p.duration_s}};
      put(x, "ramp_to_c", p.ramp_to_c);
      put(x, "rate_c_per_min", p.rate_c_per_min);
      ph.push_back(std::move(x));
    }
    j["phases"] = std::move(ph);
  }
  if (c.action == ChamberAction::wait_temp) {
    if (c.cross != Crossing::none) j["cross"] = to_string(c.cross);
    j["band_c"] = c.band_c;
    j["stable_s"] = c.stable_s;
    j["source"] = to_string(c.source);
    j["timeout_s"] = c.timeout_s;
  }
}

void put_fields(json& j, const CoilStep& c) {
  j["current_a"] = c.current_a;
  j["tolerance_a"] = c.tolerance_a;
  j["timeout_s"] = c.timeout_s;
}

}  // namespace

bool Step::needs_turntable() const {
  if (is<TurntableStep>()) return true;
  const auto* a = get_if<AcquireStep>();
  if (a == nullptr) return false;
  if (a->motion.has_value()) return true;
  return std::any_of(a->measure.begin(), a->measure.end(),
                     [](const std::string& m) { return m != kMeasureCoilCurrent; });
}

bool Step::needs_coil() const {
  if (is<CoilStep>()) return true;
  const auto* a = get_if<AcquireStep>();
  return a != nullptr &&
         std::find(a->measure.begin(), a->measure.end(), kMeasureCoilCurrent) != a->measure.end();
}

json Step::to_json() const {
  json j{{"id", id}, {"group", to_string(group)}, {"type", to_string(type())}, {"title", title}};
  std::visit([&j](const auto& b) { put_fields(j, b); }, body);
  // The kinds whose duration is not their own fields' (docs/procedures.md: expected_s).
  if (expected_s > 0 && (is<TurntableStep>() || is<ChamberStep>() || is<CoilStep>()))
    j["expected_s"] = expected_s;
  return j;
}

double Step::planned_duration_s(double rate_hz) const {
  if (const auto* a = get_if<AcquireStep>()) {
    double t = static_cast<double>(a->samples) / rate_hz;
    if (a->motion && a->motion->rate_dps && a->motion->move_by_deg)
      t += std::abs(*a->motion->move_by_deg) / *a->motion->rate_dps + 1.0;
    return t + expected_s;
  }
  if (const auto* w = get_if<WaitStep>()) return w->duration_s;
  if (const auto* c = get_if<ChamberStep>(); c != nullptr && c->action == ChamberAction::profile) {
    double t = 0;
    for (const auto& p : c->phases) t += p.duration_s;
    return std::max(t, expected_s);
  }
  return expected_s;  // prompt, turntable, coil and the other chamber actions
}

json Plan::to_json() const {
  json steps_json = json::array();
  for (const auto& s : steps) steps_json.push_back(s.to_json());
  return {{"procedure", procedure}, {"version", version},  {"params", params},
          {"rate_hz", rate_hz},     {"steps", steps_json}, {"pipelines", pipelines}};
}

double Plan::duration_s() const {
  double t = 0;
  for (const auto& s : steps) t += s.planned_duration_s(rate_hz);
  return t;
}

bool Plan::needs_turntable() const {
  for (const auto& s : steps)
    if (s.needs_turntable()) return true;
  return false;
}

bool Plan::needs_chamber() const {
  for (const auto& s : steps)
    if (s.needs_chamber()) return true;
  return false;
}

bool Plan::needs_coil() const {
  for (const auto& s : steps)
    if (s.needs_coil()) return true;
  return false;
}

namespace {

constexpr double kMaxSamples = 1e12;  // samples of one acquire step (≈ 3 years at 10 kHz)

// The plan's reading of one object over core's strict reader (core/json_reader.hpp: types,
// paths and unknown keys; its JsonFieldError becomes a PlanError in Plan::from_json), with the
// defaults and the domain checks of a plan.
class Reader {
 public:
  Reader(const json& j, const std::string& where) : r_(j, where) {}
  std::string path(const std::string& key) const { return r_.path_of(key); }
  bool has(const std::string& key) const { return r_.has(key); }
  const json& at(const std::string& key) const { return r_.required(key); }
  std::string str(const std::string& key, std::optional<std::string> def = std::nullopt) const {
    if (!has(key) && def) return *def;
    return core::read_string(at(key), path(key));
  }
  double num(const std::string& key, std::optional<double> def = std::nullopt) const {
    if (!has(key) && def) return *def;
    return core::read_number(at(key), path(key));
  }
  std::optional<double> opt_num(const std::string& key) const {
    if (!has(key)) return std::nullopt;
    const double x = num(key);
    if (!std::isfinite(x)) throw PlanError(path(key), "must be finite");
    return x;
  }
  bool boolean(const std::string& key, bool def) const {
    bool v = def;
    r_.get(key, v);
    return v;
  }
  int axis(const std::string& key) const {
    int a = 1;
    r_.get(key, a, core::IntRange{1, 3});
    return a;
  }
  // The keys a step of this kind may have: any other is named ("unknown key") before a value is read.
  void only(std::initializer_list<const char*> allowed) const { r_.only_keys(allowed); }

 private:
  mutable core::ObjectReader r_;
};

// An acquire step; a duration_s instead of samples becomes samples at the plan's rate.
AcquireStep parse_acquire(const Reader& r, double rate_hz) {
  // No expected_s (docs/procedures.md: turntable and chamber steps only): an acquire step's
  // duration is its samples and motion, and to_json() never wrote an estimate back (a plan
  // that had one changed its duration in the round trip).
  r.only({"id", "group", "type", "title", "samples", "duration_s", "label", "kind", "conditions", "motion",
          "measure", "from_crossing"});
  AcquireStep s;
  s.from_crossing = r.boolean("from_crossing", false);
  s.label = r.str("label");
  s.kind = r.str("kind", "static");
  if (r.has("conditions")) {
    if (!r.at("conditions").is_object()) throw PlanError(r.path("conditions"), "must be an object");
    s.conditions = r.at("conditions");
  }
  if (r.has("motion")) {
    Reader m(r.at("motion"), r.path("motion"));
    m.only({"axis", "position_deg", "move_by_deg", "rate_dps"});
    TableMotion t;
    t.axis = m.axis("axis");
    t.position_deg = m.opt_num("position_deg");
    t.move_by_deg = m.opt_num("move_by_deg");
    t.rate_dps = m.opt_num("rate_dps");
    if (t.position_deg.has_value() == t.move_by_deg.has_value())
      throw PlanError(m.path("move_by_deg"), "a motion needs exactly one of move_by_deg and position_deg");
    if (t.position_deg && std::abs(*t.position_deg) > 360)
      throw PlanError(m.path("position_deg"), "must be within ±360°");
    if (t.move_by_deg && (*t.move_by_deg == 0 || std::abs(*t.move_by_deg) > 720))
      throw PlanError(m.path("move_by_deg"), "must be non-zero and within ±720°");
    if (!t.rate_dps || !(*t.rate_dps > 0))
      throw PlanError(m.path("rate_dps"), "the move rate must be > 0 °/s");
    s.motion = t;
  }
  if (r.has("measure")) {
    const json& m = r.at("measure");
    if (!m.is_array())
      throw PlanError(r.path("measure"),
                      "must be an array of azimuth_deg, turn_deg, rate_dps, coil_current_a");
    for (const auto& x : m) {
      const std::string name = x.is_string() ? x.get<std::string>() : "";
      if (name != "azimuth_deg" && name != "turn_deg" && name != "rate_dps" && name != kMeasureCoilCurrent)
        throw PlanError(r.path("measure"), "unknown measured condition " + x.dump() +
                                               " (azimuth_deg, turn_deg, rate_dps, coil_current_a)");
      if (name == "turn_deg" && !s.motion) throw PlanError(r.path("measure"), "turn_deg needs a motion");
      if (name == kMeasureCoilCurrent && s.motion)
        throw PlanError(r.path("measure"), "coil_current_a is read on static segments only");
      s.measure.push_back(name);
    }
  }
  if (r.has("samples")) {
    const json& v = r.at("samples");
    const std::int64_t min = s.motion ? 0 : 1;
    if (!v.is_number_integer() || v.get<std::int64_t>() < min)
      throw PlanError(r.path("samples"), s.motion ? "must be an integer ≥ 0" : "must be an integer ≥ 1");
    s.samples = v.get<std::int64_t>();
  } else if (r.has("duration_s")) {
    const double duration_s = r.num("duration_s");
    if (!(duration_s > 0)) throw PlanError(r.path("duration_s"), "must be > 0 s");
    // At least one sample, and few enough for an int64 (the cast of a larger double is undefined).
    const double n = std::round(duration_s * rate_hz);
    if (!(n >= 1) || n > kMaxSamples)
      throw PlanError(r.path("duration_s"), "gives " + json(n).dump() + " samples at rate_hz " +
                                                json(rate_hz).dump() + "; must be 1.." +
                                                json(kMaxSamples).dump());
    s.samples = static_cast<std::int64_t>(n);
  } else if (!s.motion) {
    throw PlanError(r.path("samples"), "an acquire step needs samples or duration_s");
  }
  return s;
}

PromptStep parse_prompt(const Reader& r) {
  r.only({"id", "group", "type", "title", "text", "choices", "timeout_s", "action"});
  PromptStep s;
  s.text = r.str("text");
  if (r.has("choices")) {
    const json& c = r.at("choices");
    if (!c.is_array() || c.empty())
      throw PlanError(r.path("choices"), "must be a non-empty array of strings");
    for (const auto& x : c) {
      if (!x.is_string()) throw PlanError(r.path("choices"), "must be a non-empty array of strings");
      s.choices.push_back(x.get<std::string>());
    }
  } else {
    s.choices = {"done"};
  }
  s.timeout_s = r.num("timeout_s", 0.0);
  if (s.timeout_s < 0) throw PlanError(r.path("timeout_s"), "must be ≥ 0 s");
  if (r.has("action")) {
    const json& a = r.at("action");
    if (!a.is_object() || !a.contains("op") || !a["op"].is_string())
      throw PlanError(r.path("action"), "must be a control request object with a string \"op\"");
    s.action = a;
  }
  return s;
}

TurntableStep parse_turntable(const Reader& r, Step& step) {
  r.only({"id", "group", "type", "title", "axis", "mode", "position_deg", "rate_dps", "wait_settled",
          "expected_s"});
  TurntableStep t;
  t.axis = r.axis("axis");
  const std::string mode = r.str("mode");
  const auto m = parse_motion_mode(mode);
  t.position_deg = r.opt_num("position_deg");
  t.rate_dps = r.opt_num("rate_dps");
  t.wait_settled = r.boolean("wait_settled", true);
  step.expected_s = r.num("expected_s", 0.0);
  if (!m) throw PlanError(r.path("mode"), "must be position, rate or stop (got '" + mode + "')");
  t.mode = *m;
  switch (t.mode) {
    case MotionMode::position:
      if (!t.position_deg) throw PlanError(r.path("position_deg"), "is required in position mode");
      if (std::abs(*t.position_deg) > 360) throw PlanError(r.path("position_deg"), "must be within ±360°");
      if (t.rate_dps && !(*t.rate_dps > 0))
        throw PlanError(r.path("rate_dps"), "the move rate limit must be > 0 °/s");
      break;
    case MotionMode::rate:
      if (!t.rate_dps) throw PlanError(r.path("rate_dps"), "is required in rate mode");
      if (t.position_deg) throw PlanError(r.path("position_deg"), "does not apply in rate mode");
      break;
    case MotionMode::stop:
      if (t.position_deg || t.rate_dps)
        throw PlanError(r.path(t.position_deg ? "position_deg" : "rate_dps"), "does not apply to stop");
      break;
  }
  return t;
}

ChamberStep parse_chamber(const Reader& r, Step& step) {
  ChamberStep c;
  const std::string action = r.str("action");
  step.expected_s = r.num("expected_s", 0.0);
  const auto a = parse_chamber_action(action);
  if (!a)
    throw PlanError(r.path("action"),
                    "must be set_point, ramp, wait_temp, terminate or profile (got '" + action + "')");
  c.action = *a;
  if (c.action == ChamberAction::set_point) {
    r.only({"id", "group", "type", "title", "action", "set_point_c", "expected_s"});
    c.set_point_c = r.opt_num("set_point_c");
    if (!c.set_point_c) throw PlanError(r.path("set_point_c"), "is required");
  } else if (c.action == ChamberAction::ramp) {
    r.only({"id", "group", "type", "title", "action", "target_c", "rate_c_per_min", "expected_s"});
    c.target_c = r.opt_num("target_c");
    if (!c.target_c) throw PlanError(r.path("target_c"), "is required");
    c.rate_c_per_min = r.opt_num("rate_c_per_min");
    if (!c.rate_c_per_min || !(*c.rate_c_per_min > 0))
      throw PlanError(r.path("rate_c_per_min"), "must be > 0 °C/min");
  } else if (c.action == ChamberAction::wait_temp) {
    r.only({"id", "group", "type", "title", "action", "target_c", "band_c", "stable_s", "source", "timeout_s",
            "cross", "expected_s"});
    c.target_c = r.opt_num("target_c");
    if (!c.target_c) throw PlanError(r.path("target_c"), "is required");
    c.band_c = r.num("band_c", 0.5);
    if (!(c.band_c > 0)) throw PlanError(r.path("band_c"), "must be > 0 °C");
    c.stable_s = r.num("stable_s", 0.0);
    if (!(c.stable_s >= 0)) throw PlanError(r.path("stable_s"), "must be ≥ 0 s");
    const std::string cross = r.str("cross", "");
    const auto x = parse_crossing(cross);
    if (!x) throw PlanError(r.path("cross"), "must be up or down (got '" + cross + "')");
    c.cross = *x;
    const auto source = parse_temp_source(r.str("source", "imu"));
    if (!source) throw PlanError(r.path("source"), "must be imu or air");
    c.source = *source;
    c.timeout_s = r.num("timeout_s", 0.0);
    if (!(c.timeout_s >= 0)) throw PlanError(r.path("timeout_s"), "must be ≥ 0 s");
  } else if (c.action == ChamberAction::terminate) {
    r.only({"id", "group", "type", "title", "action", "expected_s"});
  } else {  // profile
    r.only({"id", "group", "type", "title", "action", "phases", "expected_s"});
    const json& ph = r.at("phases");
    if (!ph.is_array() || ph.empty()) throw PlanError(r.path("phases"), "must be a non-empty array");
    for (std::size_t k = 0; k < ph.size(); ++k) {
      Reader q(ph[k], r.path("phases") + "[" + std::to_string(k) + "]");
      q.only({"set_point_c", "duration_s", "ramp_to_c", "rate_c_per_min"});
      ChamberPhase p;
      const auto sp = q.opt_num("set_point_c");
      if (!sp) throw PlanError(q.path("set_point_c"), "is required");
      p.set_point_c = *sp;
      p.duration_s = q.num("duration_s");
      if (!(p.duration_s >= 0) || !std::isfinite(p.duration_s))
        throw PlanError(q.path("duration_s"), "must be ≥ 0 s");
      p.ramp_to_c = q.opt_num("ramp_to_c");
      p.rate_c_per_min = q.opt_num("rate_c_per_min");
      if (p.ramp_to_c.has_value() != p.rate_c_per_min.has_value())
        throw PlanError(q.path(p.ramp_to_c ? "rate_c_per_min" : "ramp_to_c"),
                        "a ramp needs both ramp_to_c and rate_c_per_min");
      if (p.rate_c_per_min && !(*p.rate_c_per_min > 0))
        throw PlanError(q.path("rate_c_per_min"), "must be > 0 °C/min");
      c.phases.push_back(p);
    }
  }
  return c;
}

CoilStep parse_coil(const Reader& r, Step& step) {
  r.only({"id", "group", "type", "title", "current_a", "tolerance_a", "timeout_s", "expected_s"});
  CoilStep c;
  const auto a = r.opt_num("current_a");
  if (!a) throw PlanError(r.path("current_a"), "is required (A, signed; 0 = no applied field)");
  if (std::abs(*a) > 1000.0) throw PlanError(r.path("current_a"), "must be within ±1000 A");
  c.current_a = *a;
  c.tolerance_a = r.num("tolerance_a", 0.005);
  if (!(c.tolerance_a > 0)) throw PlanError(r.path("tolerance_a"), "must be > 0 A");
  c.timeout_s = r.num("timeout_s", 10.0);
  if (!(c.timeout_s > 0)) throw PlanError(r.path("timeout_s"), "must be > 0 s");
  step.expected_s = r.num("expected_s", 0.0);
  return c;
}

Step parse_step(const json& j, const std::string& where, double rate_hz) {
  Reader r(j, where);
  Step s;
  s.id = r.str("id");
  const std::string group = r.str("group", "main");
  const auto g = parse_step_group(group);
  if (!g) throw PlanError(r.path("group"), "must be setup, main or cleanup (got '" + group + "')");
  s.group = *g;
  const std::string type = r.str("type");
  s.title = r.str("title", "");
  const auto t = parse_step_type(type);
  if (!t)
    throw PlanError(r.path("type"),
                    "unknown step type '" + type + "' (acquire, wait, prompt, turntable, chamber, coil)");
  switch (*t) {
    case StepType::acquire:
      s.body = parse_acquire(r, rate_hz);
      break;
    case StepType::wait: {
      r.only({"id", "group", "type", "title", "duration_s"});
      WaitStep w;
      w.duration_s = r.num("duration_s");
      if (!(w.duration_s >= 0)) throw PlanError(r.path("duration_s"), "must be ≥ 0 s");
      s.body = w;
      break;
    }
    case StepType::prompt:
      s.body = parse_prompt(r);
      break;
    case StepType::turntable:
      s.body = parse_turntable(r, s);
      break;
    case StepType::chamber:
      s.body = parse_chamber(r, s);
      break;
    case StepType::coil:
      s.body = parse_coil(r, s);
      break;
  }
  if (!(s.expected_s >= 0)) throw PlanError(r.path("expected_s"), "must be ≥ 0 s");
  return s;
}

}  // namespace

namespace {

Plan plan_from_json(const json& j) {
  Reader r(j, "");
  r.only({"procedure", "version", "params", "rate_hz", "steps", "pipelines"});
  Plan p;
  p.procedure = r.str("procedure", "custom");
  const double version = r.num("version", 1);
  if (!(version >= 1 && version <= 1e6) || std::floor(version) != version)
    throw PlanError("version", "must be an integer 1..1000000");
  p.version = static_cast<int>(version);
  if (r.has("params")) {
    if (!r.at("params").is_object()) throw PlanError("params", "must be an object");
    p.params = r.at("params");
  }
  p.rate_hz = r.num("rate_hz", 200.0);
  if (!(p.rate_hz > 0) || p.rate_hz > 100000) throw PlanError("rate_hz", "must be > 0 and ≤ 100000 Hz");
  const json& steps = r.at("steps");
  if (!steps.is_array() || steps.empty()) throw PlanError("steps", "must be a non-empty array");
  std::set<std::string> ids;
  for (std::size_t i = 0; i < steps.size(); ++i) {
    const std::string where = "steps[" + std::to_string(i) + "]";
    Step s = parse_step(steps[i], where, p.rate_hz);
    if (!ids.insert(s.id).second) throw PlanError(where + ".id", "duplicate step id '" + s.id + "'");
    p.steps.push_back(std::move(s));
  }
  // Groups must come in order: setup, then main, then cleanup.
  for (std::size_t i = 1; i < p.steps.size(); ++i)
    if (p.steps[i].group < p.steps[i - 1].group)
      throw PlanError("steps[" + std::to_string(i) + "].group",
                      "groups must be ordered setup, main, cleanup");
  if (!std::isfinite(p.duration_s()))
    throw PlanError("steps", "the planned duration is not finite (durations or move rates out of range)");
  if (r.has("pipelines")) {
    const json& pl = r.at("pipelines");
    if (!pl.is_array()) throw PlanError("pipelines", "must be an array of pipeline names");
    for (const auto& x : pl) {
      if (!x.is_string()) throw PlanError("pipelines", "must be an array of pipeline names");
      p.pipelines.push_back(x.get<std::string>());
    }
  }
  return p;
}

}  // namespace

Plan Plan::from_json(const json& j) {
  try {
    return plan_from_json(j);
  } catch (const core::JsonFieldError& e) {
    throw PlanError(e.path().empty() ? std::string("plan") : e.path(), e.problem());
  }
}

}  // namespace fogrig::procedures
