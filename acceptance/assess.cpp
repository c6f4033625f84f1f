#include "acceptance/assess.hpp"

#include <algorithm>
#include <cmath>

#include "acceptance/units.hpp"

namespace fogrig::acceptance {

using nlohmann::json;

std::string to_string(Outcome o) {
  switch (o) {
    case Outcome::pass:
      return "pass";
    case Outcome::fail:
      return "fail";
    case Outcome::error:
      return "error";
  }
  return "error";
}

bool counts_as_pass(const Spec& spec, Verdict v) {
  return v == Verdict::pass || (v == Verdict::conditional_pass && spec.conditional_pass_counts);
}

Repeatability turn_on_repeatability(const std::vector<double>& values,
                                    const std::vector<std::optional<double>>& ses) {
  const double n = static_cast<double>(values.size());
  Repeatability r;
  if (values.size() < 2) {
    r.s = r.s_std_error = std::nan("");
    return r;
  }
  double mean = 0;
  for (double v : values) mean += v;
  mean /= n;
  double ss = 0;
  for (double v : values) ss += (v - mean) * (v - mean);
  const double var = ss / (n - 1.0);
  r.s = std::sqrt(var);
  r.s_std_error = r.s / std::sqrt(2.0 * (n - 1.0));
  double u2 = 0;
  bool all = ses.size() == values.size();
  for (const auto& u : ses) {
    if (!u) {
      all = false;
      break;
    }
    u2 += *u * *u;
  }
  if (all) r.net = std::sqrt(std::max(0.0, var - u2 / n));
  return r;
}

namespace {

struct Found {
  const RunInput* run = nullptr;
  const pipelines::Result* result = nullptr;
  const pipelines::Parameter* parameter = nullptr;
};

// The parameter in the run's results, by the target's pipeline order.
Found find_in(const RunInput& run, const Target& t) {
  for (const auto& pipeline : t.pipelines)
    for (const auto& res : run.results)
      if (res.pipeline == pipeline)
        if (const auto* p = res.find(t.parameter)) return {&run, &res, p};
  return {};
}

bool runs_pipeline(const RunInput& run, const Target& t) {
  return std::find(t.pipelines.begin(), t.pipelines.end(), run.procedure) != t.pipelines.end();
}

// The parameter's value in the requirement's unit; the catalogue tells how the pipeline labels it.
std::optional<std::string> to_unit(const pipelines::Parameter& p, const Target& t, const std::string& unit,
                                   double& value, std::optional<double>& se) {
  const std::string from = p.unit == t.emitted_unit ? t.catalog_unit : p.unit;
  try {
    value = convert(p.estimate, from, unit);
    if (p.std_error) se = std::abs(convert(*p.std_error, from, unit));
  } catch (const UnitError& e) {
    return "parameter " + p.name + " is stored in '" + p.unit + "': " + e.what();
  }
  return std::nullopt;
}

void error(Measurement& m, const std::string& why) {
  m.decision = Decision{};
  m.decision.note = why;
}

std::string missing_note(const Target& t, const std::vector<RunInput>& runs) {
  std::string where;
  for (const auto& p : t.pipelines) where += (where.empty() ? "" : " or ") + p;
  std::string bad;
  for (const auto& r : runs)
    if (runs_pipeline(r, t) && r.status != "completed")
      bad += (bad.empty() ? "" : ", ") + std::string("run ") + std::to_string(r.id) + " is " + r.status;
  return "parameter " + t.parameter + " missing: no completed run has it in a result of " + where +
         (bad.empty() ? "" : " (" + bad + ")");
}

Measurement measure(const Spec& spec, const Requirement& req, const Target& t,
                    const std::vector<RunInput>& runs) {
  Measurement m;
  m.requirement = req.id;
  m.parameter = t.parameter;
  m.kind = req.kind;
  m.unit = req.unit;
  m.lower_limit = req.lower_limit();
  m.upper_limit = req.upper_limit();
  const Limits lim{m.lower_limit, m.upper_limit};
  std::vector<Found> found;
  for (const auto& r : runs) {
    if (r.status != "completed") continue;
    Found f = find_in(r, t);
    if (f.parameter) found.push_back(f);
  }
  std::sort(found.begin(), found.end(), [](const Found& a, const Found& b) { return a.run->id > b.run->id; });
  if (found.empty()) {
    error(m, missing_note(t, runs));
    return m;
  }
  if (req.kind == RequirementKind::measurement) {
    const Found& f = found.front();
    m.pipeline = f.result->pipeline;
    m.runs = {f.run->id};
    if (auto why = to_unit(*f.parameter, t, req.unit, m.estimate, m.std_error)) {
      error(m, *why);
      return m;
    }
    m.decision = decide(spec.decision_rule, m.estimate, m.std_error, spec.coverage_factor, lim);
    if (m.decision.verdict == Verdict::error)
      m.decision.note = "parameter " + t.parameter + ": " + m.decision.note;
    return m;
  }
  // Turn-on to turn-on repeatability: one value per run, oldest first.
  std::reverse(found.begin(), found.end());
  std::vector<double> values;
  std::vector<std::optional<double>> ses;
  json per_run = json::array();
  m.pipeline = found.front().result->pipeline;
  for (const auto& f : found) {
    double v = 0;
    std::optional<double> se;
    if (auto why = to_unit(*f.parameter, t, req.unit, v, se)) {
      error(m, *why);
      return m;
    }
    if (!std::isfinite(v)) {
      error(m, "parameter " + t.parameter + " of run " + std::to_string(f.run->id) + " is not finite");
      return m;
    }
    m.runs.push_back(f.run->id);
    values.push_back(v);
    ses.push_back(se);
    per_run.push_back({{"run", f.run->id},
                       {"pipeline", f.result->pipeline},
                       {"estimate", v},
                       {"std_error", se ? json(*se) : json(nullptr)}});
  }
  m.detail["turn_ons"] = per_run;
  if (static_cast<int>(values.size()) < req.min_runs) {
    error(m, "turn-on repeatability of " + t.parameter + " needs " + std::to_string(req.min_runs) +
                 " completed runs that have it, found " + std::to_string(values.size()));
    return m;
  }
  const Repeatability rep = turn_on_repeatability(values, ses);
  m.estimate = rep.s;
  m.std_error = rep.s_std_error;
  m.detail["method"] =
      "sample standard deviation of the turn-on estimates (N − 1); standard error s/√(2(N − 1))";
  m.detail["net_of_measurement_error"] = rep.net ? json(*rep.net) : json(nullptr);
  m.decision = decide(spec.decision_rule, m.estimate, m.std_error, spec.coverage_factor, lim);
  if (m.decision.verdict == Verdict::error)
    m.decision.note = "parameter " + t.parameter + ": " + m.decision.note;
  return m;
}

json number_or_null(double v) { return std::isfinite(v) ? json(v) : json(nullptr); }
json number_or_null(const std::optional<double>& v) { return v ? number_or_null(*v) : json(nullptr); }

}  // namespace

Assessment assess(const Spec& spec, const std::vector<RunInput>& runs) {
  Assessment a;
  bool failed = false, errored = false, stopped = false;
  for (const auto& req : spec.requirements) {
    if (stopped) {
      a.not_assessed.push_back(req.id);
      continue;
    }
    bool req_failed = false;
    for (const auto& t : req.targets) {
      Measurement m = measure(spec, req, t, runs);
      const Verdict v = m.decision.verdict;
      if (v == Verdict::error) {
        errored = true;
        a.errors.push_back(req.id + ": " + m.decision.note);
      } else if (!counts_as_pass(spec, v)) {
        req_failed = true;
      }
      a.measurements.push_back(std::move(m));
    }
    failed = failed || req_failed;
    if (req_failed && spec.policy == Policy::stop_on_first_fail) stopped = true;
  }
  a.outcome = failed ? Outcome::fail : errored ? Outcome::error : Outcome::pass;
  return a;
}

json to_json(const Measurement& m) {
  json j{{"requirement", m.requirement},
         {"parameter", m.parameter},
         {"kind", to_string(m.kind)},
         {"pipeline", m.pipeline.empty() ? json(nullptr) : json(m.pipeline)},
         {"runs", m.runs},
         {"estimate", number_or_null(m.estimate)},
         {"std_error", number_or_null(m.std_error)},
         {"expanded_uncertainty", number_or_null(m.decision.expanded_uncertainty)},
         {"unit", m.unit},
         {"lower_limit", number_or_null(m.lower_limit)},
         {"upper_limit", number_or_null(m.upper_limit)},
         {"verdict", to_string(m.decision.verdict)},
         {"probability_of_conformance", number_or_null(m.decision.probability_of_conformance)}};
  if (!m.decision.note.empty()) j["note"] = m.decision.note;
  if (!m.detail.empty()) j["detail"] = m.detail;
  return j;
}

}  // namespace fogrig::acceptance
