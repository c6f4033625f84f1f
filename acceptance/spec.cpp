#include "acceptance/spec.hpp"

#include <algorithm>
#include <cctype>
#include <cmath>
#include <fstream>
#include <limits>
#include <set>
#include <sstream>

#include "acceptance/catalog.hpp"
#include "acceptance/units.hpp"
#include "core/sha256.hpp"

namespace fogrig::acceptance {

SpecError::SpecError(const std::string& path, const std::string& message)
    : std::invalid_argument("spec: " + path + ": " + message), path_(path) {}

std::string to_string(DecisionRule r) {
  switch (r) {
    case DecisionRule::simple:
      return "simple";
    case DecisionRule::guarded:
      return "guarded";
    case DecisionRule::ilac_g8:
      return "ilac-g8";
  }
  return "?";
}

std::string to_string(Policy p) { return p == Policy::measure_all ? "measure_all" : "stop_on_first_fail"; }

std::string to_string(RequirementKind k) {
  return k == RequirementKind::measurement ? "measurement" : "turn_on_repeatability";
}

double Requirement::lower_limit() const {
  if (max_abs) return -*max_abs;
  return min.value_or(-std::numeric_limits<double>::infinity());
}

double Requirement::upper_limit() const {
  if (max_abs) return *max_abs;
  return max.value_or(std::numeric_limits<double>::infinity());
}

namespace {

using nlohmann::json;

std::string type_name(const json& v) {
  if (v.is_null()) return "null";
  if (v.is_boolean()) return "a boolean";
  if (v.is_number()) return "a number";
  if (v.is_string()) return "a string";
  if (v.is_array()) return "an array";
  return "an object";
}

// A strict reader of one JSON object: every key must be read; finish() rejects the others.
class Reader {
 public:
  Reader(const json& j, std::string path) : j_(j), path_(std::move(path)) {
    if (!j_.is_object()) throw SpecError(where(), "must be an object, got " + type_name(j_));
  }
  std::string at(const std::string& key) const { return path_.empty() ? key : path_ + "." + key; }
  bool has(const std::string& key) {
    seen_.insert(key);
    return j_.contains(key);
  }
  const json& get(const std::string& key) {
    if (!has(key)) throw SpecError(at(key), "is required");
    return j_.at(key);
  }
  std::string string(const std::string& key, bool required, const std::string& def = "") {
    if (!required && !has(key)) return def;
    const json& v = get(key);
    if (!v.is_string()) throw SpecError(at(key), "must be a string, got " + type_name(v));
    return v.get<std::string>();
  }
  std::string nonempty(const std::string& key) {
    std::string s = string(key, true);
    if (s.empty()) throw SpecError(at(key), "must not be empty");
    return s;
  }
  std::optional<double> number(const std::string& key) {
    if (!has(key)) return std::nullopt;
    const json& v = j_.at(key);
    if (!v.is_number()) throw SpecError(at(key), "must be a number, got " + type_name(v));
    const double d = v.get<double>();
    if (!std::isfinite(d)) throw SpecError(at(key), "must be finite");
    return d;
  }
  std::optional<bool> boolean(const std::string& key) {
    if (!has(key)) return std::nullopt;
    const json& v = j_.at(key);
    if (!v.is_boolean()) throw SpecError(at(key), "must be true or false, got " + type_name(v));
    return v.get<bool>();
  }
  std::vector<std::string> strings(const std::string& key) {
    const json& v = get(key);
    if (!v.is_array()) throw SpecError(at(key), "must be an array of strings, got " + type_name(v));
    if (v.empty()) throw SpecError(at(key), "must not be empty");
    std::vector<std::string> out;
    for (std::size_t i = 0; i < v.size(); ++i) {
      const std::string p = at(key) + "[" + std::to_string(i) + "]";
      if (!v[i].is_string()) throw SpecError(p, "must be a string, got " + type_name(v[i]));
      if (v[i].get<std::string>().empty()) throw SpecError(p, "must not be empty");
      if (std::find(out.begin(), out.end(), v[i].get<std::string>()) != out.end())
        throw SpecError(p, "'" + v[i].get<std::string>() + "' is listed twice");
      out.push_back(v[i].get<std::string>());
    }
    return out;
  }
  std::string one_of(const std::string& key, const std::vector<std::string>& allowed,
                     const std::string& def) {
    const std::string s = string(key, def.empty(), def);
    if (std::find(allowed.begin(), allowed.end(), s) == allowed.end())
      throw SpecError(at(key), "'" + s + "' is not one of " + list(allowed));
    return s;
  }
  void finish() const {
    for (const auto& [k, v] : j_.items())
      if (!seen_.count(k)) throw SpecError(at(k), "unknown key");
  }
  std::string where() const { return path_.empty() ? "(sheet)" : path_; }
  static std::string list(const std::vector<std::string>& v) {
    std::string s;
    for (const auto& x : v) s += (s.empty() ? "" : ", ") + x;
    return s;
  }

 private:
  const json& j_;
  std::string path_;
  std::set<std::string> seen_;
};

void expand(Requirement& r, const Spec& s, const std::vector<CatalogEntry>& catalog,
            const std::string& path) {
  std::vector<std::string> scope = r.procedure ? std::vector<std::string>{*r.procedure} : s.procedures;
  const UnitInfo* unit = find_unit(r.unit);
  for (const auto& e : catalog) {
    if (std::find(scope.begin(), scope.end(), e.pipeline) == scope.end()) continue;
    if (!glob_match(r.parameter, e.name)) continue;
    const UnitInfo* have = find_unit(e.unit);
    if (std::string_view(have->quantity) != unit->quantity)
      throw SpecError(path + ".unit", "'" + r.unit + "' (" + unit->quantity + ") cannot judge " + e.name +
                                          " of " + e.pipeline + ", which is in '" + e.unit + "' (" +
                                          have->quantity + ")");
    auto it = std::find_if(r.targets.begin(), r.targets.end(),
                           [&](const Target& t) { return t.parameter == e.name; });
    if (it == r.targets.end()) {
      r.targets.push_back({e.name, {}, e.unit, e.emitted_unit});
      it = r.targets.end() - 1;
    }
    it->pipelines.push_back(e.pipeline);
  }
  if (r.targets.empty())
    throw SpecError(path + ".parameter", "'" + r.parameter + "' names no parameter of " +
                                             Reader::list(scope) +
                                             " (unknown parameter; docs/acceptance.md lists them)");
  // Search order: the sheet's procedure order, not the catalogue's.
  for (auto& t : r.targets)
    std::sort(t.pipelines.begin(), t.pipelines.end(), [&](const std::string& a, const std::string& b) {
      return std::find(scope.begin(), scope.end(), a) < std::find(scope.begin(), scope.end(), b);
    });
}

Requirement parse_requirement(const json& j, const std::string& path, const Spec& s,
                              const std::vector<CatalogEntry>& catalog) {
  Reader rd(j, path);
  Requirement r;
  r.id = rd.nonempty("id");
  for (char c : r.id)
    if (!(std::isalnum(static_cast<unsigned char>(c)) || c == '_' || c == '-' || c == '.'))
      throw SpecError(rd.at("id"), "'" + r.id + "': use letters, digits, '_', '-' and '.' only");
  r.description = rd.string("description", false);
  r.kind = rd.one_of("kind", {"measurement", "turn_on_repeatability"}, "measurement") == "measurement"
               ? RequirementKind::measurement
               : RequirementKind::turn_on_repeatability;
  r.parameter = rd.nonempty("parameter");
  if (rd.has("procedure")) {
    r.procedure = rd.string("procedure", true);
    if (std::find(s.procedures.begin(), s.procedures.end(), *r.procedure) == s.procedures.end())
      throw SpecError(rd.at("procedure"), "'" + *r.procedure + "' is not one of the sheet's procedures (" +
                                              Reader::list(s.procedures) + ")");
  }
  r.unit = rd.nonempty("unit");
  if (!find_unit(r.unit))
    throw SpecError(rd.at("unit"), "unknown unit '" + r.unit + "' (docs/acceptance.md lists them)");
  r.min = rd.number("min");
  r.max = rd.number("max");
  r.max_abs = rd.number("max_abs");
  if (!r.min && !r.max && !r.max_abs) throw SpecError(path, "needs a limit: min, max or max_abs");
  if (r.max_abs && (r.min || r.max)) throw SpecError(rd.at("max_abs"), "cannot be combined with min or max");
  if (r.max_abs && *r.max_abs < 0) throw SpecError(rd.at("max_abs"), "must be ≥ 0");
  if (r.min && r.max && *r.min > *r.max) throw SpecError(rd.at("min"), "is greater than max");
  if (rd.has("min_runs")) {
    const json& v = j.at("min_runs");
    if (r.kind != RequirementKind::turn_on_repeatability)
      throw SpecError(rd.at("min_runs"), "applies to kind turn_on_repeatability only");
    if (!v.is_number_integer() || v.get<std::int64_t>() < 2 || v.get<std::int64_t>() > 1000)
      throw SpecError(rd.at("min_runs"), "must be an integer in 2..1000");
    r.min_runs = v.get<int>();
  }
  rd.finish();
  expand(r, s, catalog, path);
  return r;
}

}  // namespace

Spec parse_spec(std::string_view text) {
  json j;
  try {
    j = json::parse(text);
  } catch (const json::parse_error& e) {
    throw SpecError("(sheet)", std::string("not valid JSON: ") + e.what());
  }
  Spec s;
  Reader rd(j, "");
  s.name = rd.nonempty("name");
  s.version = rd.nonempty("version");
  s.description = rd.string("description", false);
  s.part_numbers = rd.strings("part_numbers");
  s.procedures = rd.strings("procedures");
  const auto known = catalog_pipelines();
  for (std::size_t i = 0; i < s.procedures.size(); ++i)
    if (std::find(known.begin(), known.end(), s.procedures[i]) == known.end())
      throw SpecError("procedures[" + std::to_string(i) + "]",
                      "unknown procedure '" + s.procedures[i] + "' (known: " + Reader::list(known) + ")");
  const std::string rule = rd.one_of("decision_rule", {"simple", "guarded", "ilac-g8"}, "");
  s.decision_rule = rule == "simple"    ? DecisionRule::simple
                    : rule == "guarded" ? DecisionRule::guarded
                                        : DecisionRule::ilac_g8;
  if (auto k = rd.number("coverage_factor")) {
    if (!(*k > 0.0 && *k <= 10.0)) throw SpecError("coverage_factor", "must be in (0, 10]");
    s.coverage_factor = *k;
  }
  s.conditional_pass_counts = rd.boolean("conditional_pass_counts").value_or(false);
  if (s.conditional_pass_counts && s.decision_rule != DecisionRule::ilac_g8)
    throw SpecError("conditional_pass_counts",
                    "applies to decision_rule ilac-g8 only (the others are binary)");
  s.policy = rd.one_of("policy", {"measure_all", "stop_on_first_fail"}, "measure_all") == "measure_all"
                 ? Policy::measure_all
                 : Policy::stop_on_first_fail;
  if (rd.has("gyros")) {
    const json& g = j.at("gyros");
    if (!g.is_number_integer() || g.get<std::int64_t>() < 1 || g.get<std::int64_t>() > 4)
      throw SpecError("gyros", "must be an integer in 1..4");
    s.gyros = g.get<int>();
  }
  const json& reqs = rd.get("requirements");
  if (!reqs.is_array()) throw SpecError("requirements", "must be an array, got " + type_name(reqs));
  if (reqs.empty()) throw SpecError("requirements", "must not be empty");
  rd.finish();
  const auto catalog = parameter_catalog(s.gyros);
  std::set<std::string> ids;
  for (std::size_t i = 0; i < reqs.size(); ++i) {
    const std::string path = "requirements[" + std::to_string(i) + "]";
    Requirement r = parse_requirement(reqs[i], path, s, catalog);
    if (!ids.insert(r.id).second) throw SpecError(path + ".id", "'" + r.id + "' is used twice");
    s.requirements.push_back(std::move(r));
  }
  s.sha256 = core::sha256_hex(text);
  s.text = std::string(text);
  s.sheet = std::move(j);
  return s;
}

Spec load_spec(const std::string& path) {
  std::ifstream in(path, std::ios::binary);
  if (!in) throw SpecError("file", "cannot read '" + path + "'");
  std::ostringstream ss;
  ss << in.rdbuf();
  return parse_spec(ss.str());
}

}  // namespace fogrig::acceptance
