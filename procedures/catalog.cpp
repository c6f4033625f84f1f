#include "procedures/catalog.hpp"

#include <charconv>
#include <cmath>

#include "procedures/library.hpp"

namespace fogrig::procedures {

using nlohmann::json;

json ParamSpec::to_json() const {
  json j{{"name", name},
         {"type", type},
         {"unit", unit},
         {"description", description},
         {"default", default_value}};
  if (min) j["min"] = *min;
  if (max) j["max"] = *max;
  if (!choices.empty()) j["choices"] = choices;
  return j;
}

json ProcedureSpec::to_json() const {
  json ps = json::array();
  for (const auto& p : params) ps.push_back(p.to_json());
  return {{"name", name}, {"title", title}, {"description", description}, {"params", ps}};
}

const ProcedureSpec* Catalog::find(const std::string& name) const {
  auto it = specs_.find(name);
  return it == specs_.end() ? nullptr : &it->second;
}

std::vector<const ProcedureSpec*> Catalog::all() const {
  std::vector<const ProcedureSpec*> v;
  for (const auto& [k, s] : specs_) v.push_back(&s);
  return v;
}

void Catalog::add(ProcedureSpec spec) {
  const std::string name = spec.name;
  specs_.emplace(name, std::move(spec));
}

namespace {

json check_param(const ParamSpec& p, const json& v) {
  const std::string field = "params." + p.name;
  if (p.type == "number" || p.type == "integer") {
    if (!v.is_number()) throw PlanError(field, "must be a number");
    const double x = v.get<double>();
    if (!std::isfinite(x)) throw PlanError(field, "must be finite");
    if (p.type == "integer" && std::floor(x) != x) throw PlanError(field, "must be an integer");
    auto unit = p.unit.empty() ? std::string{} : " " + p.unit;
    if (p.min && x < *p.min)
      throw PlanError(field, "must be ≥ " + json(*p.min).dump() + unit + " (got " + v.dump() + ")");
    if (p.max && x > *p.max)
      throw PlanError(field, "must be ≤ " + json(*p.max).dump() + unit + " (got " + v.dump() + ")");
    return p.type == "integer" ? json(static_cast<std::int64_t>(x)) : json(x);
  }
  if (p.type == "boolean") {
    if (!v.is_boolean()) throw PlanError(field, "must be true or false");
    return v;
  }
  if (!v.is_string()) throw PlanError(field, "must be a string");
  if (!p.choices.empty()) {
    const auto s = v.get<std::string>();
    bool ok = false;
    for (const auto& c : p.choices) ok |= c == s;
    if (!ok) {
      std::string list;
      for (const auto& c : p.choices) list += (list.empty() ? "" : ", ") + c;
      throw PlanError(field, "must be one of " + list + " (got '" + s + "')");
    }
  }
  return v;
}

}  // namespace

Plan Catalog::expand(const std::string& procedure, const json& params, const RigInfo& rig) const {
  const ProcedureSpec* spec = find(procedure);
  if (spec == nullptr) {
    std::string list;
    for (const auto& [k, s] : specs_) list += (list.empty() ? "" : ", ") + k;
    throw PlanError("procedure", "unknown procedure '" + procedure + "' (available: " + list + ")");
  }
  if (!params.is_null() && !params.is_object()) throw PlanError("params", "must be an object");
  json resolved = json::object();
  if (params.is_object()) {
    for (const auto& [k, v] : params.items()) {
      bool known = false;
      for (const auto& p : spec->params) known |= p.name == k;
      if (!known) throw PlanError("params." + k, "unknown parameter of procedure '" + procedure + "'");
    }
  }
  for (const auto& p : spec->params) {
    if (params.is_object() && params.contains(p.name))
      resolved[p.name] = check_param(p, params.at(p.name));
    else
      resolved[p.name] = p.default_value;
  }
  Plan plan = spec->expand(resolved, rig);
  plan.procedure = procedure;
  plan.params = resolved;
  plan.rate_hz = rig.imu_rate_hz;
  // A template's own output must pass the same validation as a user's plan.
  return Plan::from_json(plan.to_json());
}

json Catalog::params_from_strings(const std::string& procedure, const std::vector<std::string>& kv) const {
  const ProcedureSpec* spec = find(procedure);
  if (spec == nullptr) throw PlanError("procedure", "unknown procedure '" + procedure + "'");
  json out = json::object();
  for (const auto& item : kv) {
    const auto eq = item.find('=');
    if (eq == std::string::npos || eq == 0)
      throw PlanError("params", "'" + item + "' is not of the form name=value");
    const std::string name = item.substr(0, eq), value = item.substr(eq + 1);
    const ParamSpec* p = nullptr;
    for (const auto& q : spec->params)
      if (q.name == name) p = &q;
    if (p == nullptr) throw PlanError("params." + name, "unknown parameter of procedure '" + procedure + "'");
    if (p->type == "number" || p->type == "integer") {
      double x = 0;
      auto [ptr, ec] = std::from_chars(value.data(), value.data() + value.size(), x);
      if (ec != std::errc{} || ptr != value.data() + value.size())
        throw PlanError("params." + name, "must be a number (got '" + value + "')");
      out[name] = x;
    } else if (p->type == "boolean") {
      if (value != "true" && value != "false") throw PlanError("params." + name, "must be true or false");
      out[name] = value == "true";
    } else {
      out[name] = value;
    }
  }
  return out;
}

const Catalog& Catalog::builtin() {
  static const Catalog c = [] {
    Catalog cat;
    cat.add(library::noise());
    cat.add(library::multiposition());
    cat.add(library::rate_ladder());
    cat.add(library::axes_m1());
    cat.add(library::axes_m2());
    cat.add(library::magnetic());
    cat.add(library::thermal());
    cat.add(library::ground_calibration());
    return cat;
  }();
  return c;
}

}  // namespace fogrig::procedures
