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
#include "core/json_reader.hpp"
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

using core::ObjectReader;

std::string list(const std::vector<std::string>& v) {
  std::string s;
  for (const auto& x : v) s += (s.empty() ? "" : ", ") + x;
  return s;
}

// A string key: required ("is required") or `def` when absent.
std::string string_key(ObjectReader& r, const std::string& key, bool required, const std::string& def = "") {
  std::string s = def;
  if (!r.get(key, s) && required) r.required(key);
  return s;
}

std::string nonempty(ObjectReader& r, const std::string& key) {
  r.required(key);
  std::string s;
  r.get_nonempty(key, s);
  return s;
}

std::optional<double> finite(ObjectReader& r, const std::string& key) {
  const auto d = r.optional<double>(key);
  if (d && !std::isfinite(*d)) r.fail(key, "must be finite");
  return d;
}

// A required, non-empty array of distinct non-empty strings.
std::vector<std::string> strings(ObjectReader& r, const std::string& key) {
  r.required(key);
  std::vector<std::string> v;
  r.get(key, v);
  if (v.empty()) r.fail(key, "must not be empty");
  for (std::size_t i = 0; i < v.size(); ++i) {
    const std::string p = core::index_path(r.path_of(key), i);
    if (v[i].empty()) core::json_fail(p, "must not be empty");
    if (std::find(v.begin(), v.begin() + static_cast<std::ptrdiff_t>(i), v[i]) !=
        v.begin() + static_cast<std::ptrdiff_t>(i))
      core::json_fail(p, "'" + v[i] + "' is listed twice");
  }
  return v;
}

// One of the names of `table` (required when def is empty).
template <class E, std::size_t N>
E one_of(ObjectReader& r, const std::string& key, const core::EnumName<E> (&table)[N], std::optional<E> def) {
  if (!def) r.required(key);
  E v = def.value_or(table[0].value);
  r.get(key, v, table);
  return v;
}

constexpr core::EnumName<RequirementKind> kKinds[] = {
    {"measurement", RequirementKind::measurement},
    {"turn_on_repeatability", RequirementKind::turn_on_repeatability}};
constexpr core::EnumName<DecisionRule> kRules[] = {
    {"simple", DecisionRule::simple}, {"guarded", DecisionRule::guarded}, {"ilac-g8", DecisionRule::ilac_g8}};
constexpr core::EnumName<Policy> kPolicies[] = {{"measure_all", Policy::measure_all},
                                                {"stop_on_first_fail", Policy::stop_on_first_fail}};

// The one place the reader's errors become SpecError: the document is "(sheet)", and a name
// that is not allowed reads "'x' is not one of a, b".
SpecError spec_error(const core::JsonFieldError& e) {
  const std::string path = e.path().empty() ? "(sheet)" : e.path();
  if (e.kind() == core::JsonFieldError::Kind::not_allowed)
    return SpecError(path, "'" + e.value().get<std::string>() + "' is not one of " + list(e.allowed()));
  return SpecError(path, e.problem());
}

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
    throw SpecError(path + ".parameter", "'" + r.parameter + "' names no parameter of " + list(scope) +
                                             " (unknown parameter; docs/acceptance.md lists them)");
  // Search order: the sheet's procedure order, not the catalogue's.
  for (auto& t : r.targets)
    std::sort(t.pipelines.begin(), t.pipelines.end(), [&](const std::string& a, const std::string& b) {
      return std::find(scope.begin(), scope.end(), a) < std::find(scope.begin(), scope.end(), b);
    });
}

Requirement parse_requirement(const json& j, const std::string& path, const Spec& s,
                              const std::vector<CatalogEntry>& catalog) {
  ObjectReader rd(j, path);
  Requirement r;
  r.id = nonempty(rd, "id");
  for (char c : r.id)
    if (!(std::isalnum(static_cast<unsigned char>(c)) || c == '_' || c == '-' || c == '.'))
      rd.fail("id", "'" + r.id + "': use letters, digits, '_', '-' and '.' only");
  r.description = string_key(rd, "description", false);
  r.kind = one_of(rd, "kind", kKinds, std::optional(RequirementKind::measurement));
  r.parameter = nonempty(rd, "parameter");
  if (rd.has("procedure")) {
    r.procedure = string_key(rd, "procedure", true);
    if (std::find(s.procedures.begin(), s.procedures.end(), *r.procedure) == s.procedures.end())
      rd.fail("procedure",
              "'" + *r.procedure + "' is not one of the sheet's procedures (" + list(s.procedures) + ")");
  }
  r.unit = nonempty(rd, "unit");
  if (!find_unit(r.unit)) rd.fail("unit", "unknown unit '" + r.unit + "' (docs/acceptance.md lists them)");
  r.min = finite(rd, "min");
  r.max = finite(rd, "max");
  r.max_abs = finite(rd, "max_abs");
  if (!r.min && !r.max && !r.max_abs) core::json_fail(path, "needs a limit: min, max or max_abs");
  if (r.max_abs && (r.min || r.max)) rd.fail("max_abs", "cannot be combined with min or max");
  if (r.max_abs && *r.max_abs < 0) rd.fail("max_abs", "must be ≥ 0");
  if (r.min && r.max && *r.min > *r.max) rd.fail("min", "is greater than max");
  if (const json* v = rd.child("min_runs")) {
    if (r.kind != RequirementKind::turn_on_repeatability)
      rd.fail("min_runs", "applies to kind turn_on_repeatability only");
    if (!v->is_number_integer() || v->get<std::int64_t>() < 2 || v->get<std::int64_t>() > 1000)
      rd.fail("min_runs", "must be an integer in 2..1000");
    r.min_runs = v->get<int>();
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
  try {
    ObjectReader rd(j, "");
    s.name = nonempty(rd, "name");
    s.version = nonempty(rd, "version");
    s.description = string_key(rd, "description", false);
    s.part_numbers = strings(rd, "part_numbers");
    s.procedures = strings(rd, "procedures");
    const auto known = catalog_pipelines();
    for (std::size_t i = 0; i < s.procedures.size(); ++i)
      if (std::find(known.begin(), known.end(), s.procedures[i]) == known.end())
        core::json_fail(core::index_path("procedures", i),
                        "unknown procedure '" + s.procedures[i] + "' (known: " + list(known) + ")");
    s.decision_rule = one_of(rd, "decision_rule", kRules, std::optional<DecisionRule>());
    if (auto k = finite(rd, "coverage_factor")) {
      if (!(*k > 0.0 && *k <= 10.0)) rd.fail("coverage_factor", "must be in (0, 10]");
      s.coverage_factor = *k;
    }
    rd.get("conditional_pass_counts", s.conditional_pass_counts);
    if (s.conditional_pass_counts && s.decision_rule != DecisionRule::ilac_g8)
      rd.fail("conditional_pass_counts", "applies to decision_rule ilac-g8 only (the others are binary)");
    s.policy = one_of(rd, "policy", kPolicies, std::optional(Policy::measure_all));
    if (const json* g = rd.child("gyros")) {
      if (!g->is_number_integer() || g->get<std::int64_t>() < 1 || g->get<std::int64_t>() > 4)
        rd.fail("gyros", "must be an integer in 1..4");
      s.gyros = g->get<int>();
    }
    rd.required("requirements");
    const json& reqs = *rd.array("requirements");
    if (reqs.empty()) rd.fail("requirements", "must not be empty");
    rd.finish();
    const auto catalog = parameter_catalog(s.gyros);
    std::set<std::string> ids;
    for (std::size_t i = 0; i < reqs.size(); ++i) {
      const std::string path = core::index_path("requirements", i);
      Requirement r = parse_requirement(reqs[i], path, s, catalog);
      if (!ids.insert(r.id).second) core::json_fail(path + ".id", "'" + r.id + "' is used twice");
      s.requirements.push_back(std::move(r));
    }
  } catch (const core::JsonFieldError& e) {
    throw spec_error(e);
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
