#include "procedures/pipelines/result.hpp"

#include <stdexcept>

namespace fogrig::pipelines {

using nlohmann::json;

const Parameter* Result::find(const std::string& name) const {
  for (const auto& p : parameters)
    if (p.name == name) return &p;
  return nullptr;
}

Parameter* Result::find(const std::string& name) {
  for (auto& p : parameters)
    if (p.name == name) return &p;
  return nullptr;
}

bool Result::set_truth(const std::string& name, double truth) {
  Parameter* p = find(name);
  if (p == nullptr) return false;
  p->truth = truth;
  return true;
}

json Result::to_json() const {
  json j;
  j["pipeline"] = pipeline;
  j["version"] = version;
  j["run"] = run ? json(*run) : json(nullptr);
  j["stream"] = stream;
  j["unit_serial"] = unit_serial.empty() ? json(nullptr) : json(unit_serial);
  json ps = json::array();
  for (const auto& p : parameters) {
    json o{{"name", p.name}, {"unit", p.unit}, {"estimate", p.estimate}};
    o["std_error"] = p.std_error ? json(*p.std_error) : json(nullptr);
    if (p.truth) {
      o["truth"] = *p.truth;
      o["error"] = *p.error();
    }
    ps.push_back(std::move(o));
  }
  j["parameters"] = std::move(ps);
  json ts = json::array();
  for (const auto& t : tests) {
    ts.push_back({{"name", t.name},
                  {"statistic", t.statistic},
                  {"dof", t.dof},
                  {"critical_5", t.critical_5},
                  {"critical_1", t.critical_1},
                  {"significant_5", t.significant_5},
                  {"significant_1", t.significant_1}});
  }
  j["tests"] = std::move(ts);
  j["diagnostics"] = diagnostics;
  j["verdict"] = verdict;
  return j;
}

namespace {
const json& field(const json& j, const char* name, const std::string& where) {
  if (!j.is_object() || !j.contains(name))
    throw std::invalid_argument("result: missing field '" + where + name + "'");
  return j.at(name);
}
}  // namespace

Result Result::from_json(const json& j) {
  Result r;
  try {
    r.pipeline = field(j, "pipeline", "").get<std::string>();
    r.version = field(j, "version", "").get<int>();
    if (j.contains("run") && !j["run"].is_null()) r.run = j["run"].get<std::int64_t>();
    if (j.contains("stream") && !j["stream"].is_null()) r.stream = j["stream"].get<int>();
    if (r.stream < 0) throw std::invalid_argument("result: field 'stream' must be >= 0");
    if (j.contains("unit_serial") && !j["unit_serial"].is_null())
      r.unit_serial = j["unit_serial"].get<std::string>();
    for (const auto& p : field(j, "parameters", "")) {
      Parameter q;
      q.name = field(p, "name", "parameters[].").get<std::string>();
      q.unit = field(p, "unit", "parameters[].").get<std::string>();
      q.estimate = field(p, "estimate", "parameters[].").get<double>();
      if (p.contains("std_error") && !p["std_error"].is_null()) q.std_error = p["std_error"].get<double>();
      if (p.contains("truth") && !p["truth"].is_null()) q.truth = p["truth"].get<double>();
      r.parameters.push_back(std::move(q));
    }
    if (j.contains("tests")) {
      for (const auto& t : j["tests"]) {
        HypothesisTest h;
        h.name = field(t, "name", "tests[].").get<std::string>();
        h.statistic = field(t, "statistic", "tests[].").get<double>();
        h.dof = field(t, "dof", "tests[].").get<std::vector<double>>();
        h.critical_5 = field(t, "critical_5", "tests[].").get<double>();
        h.critical_1 = field(t, "critical_1", "tests[].").get<double>();
        h.significant_5 = field(t, "significant_5", "tests[].").get<bool>();
        h.significant_1 = field(t, "significant_1", "tests[].").get<bool>();
        r.tests.push_back(std::move(h));
      }
    }
    if (j.contains("diagnostics")) r.diagnostics = j["diagnostics"];
    if (j.contains("verdict")) r.verdict = j["verdict"].get<std::string>();
  } catch (const json::exception& e) {
    throw std::invalid_argument(std::string("result: wrong type: ") + e.what());
  }
  return r;
}

}  // namespace fogrig::pipelines
