// Assessing a unit's runs against a sheet (docs/acceptance.md "Outcome", "Policies").
//
// Each requirement is expanded over its targets (spec.hpp); a measurement target reads the
// parameter from the newest completed run (highest id) whose latest result of one of the
// target's pipelines holds it (the sheet's procedure order decides between pipelines); a
// turn_on_repeatability target takes the parameter from every completed run that holds it (each
// run one turn-on) and judges their sample standard deviation. Values are converted to the
// requirement's unit and judged by rules.hpp.
//
// Outcome: `fail` when any measurement fails (fail, conditional_fail, or a conditional_pass
// the sheet does not count), else `error` when any measurement is `error` (a needed run not
// completed, a parameter missing, no standard error for a rule that needs one, a non-finite
// value), else `pass`. Policy stop_on_first_fail ends after the first requirement with a
// failed measurement; the requirements after it are listed in not_assessed. Pure.
#pragma once

#include <cmath>
#include <cstdint>
#include <nlohmann/json.hpp>
#include <optional>
#include <string>
#include <vector>

#include "acceptance/rules.hpp"
#include "acceptance/spec.hpp"
#include "procedures/pipelines/result.hpp"

namespace fogrig::acceptance {

struct RunInput {
  std::int64_t id = 0;
  std::string procedure;
  std::string status;                      // the stored run status: "completed", "failed", ...
  std::vector<pipelines::Result> results;  // the latest result of each pipeline of the run
};

struct Measurement {
  std::string requirement;
  std::string parameter;
  RequirementKind kind = RequirementKind::measurement;
  std::string pipeline;                         // where it was read ("" when missing)
  std::vector<std::int64_t> runs;               // the run read (one), or the turn-on runs
  double estimate = std::nan("");               // in `unit`
  std::optional<double> std_error;              // in `unit`
  std::string unit;                             // the requirement's unit, as written
  double lower_limit = 0.0, upper_limit = 0.0;  // may be ∓inf
  Decision decision;
  nlohmann::json detail = nlohmann::json::object();  // repeatability: per-run values, net scatter
};

enum class Outcome { pass, fail, error };
std::string to_string(Outcome o);

struct Assessment {
  Outcome outcome = Outcome::error;
  std::vector<Measurement> measurements;
  std::vector<std::string> not_assessed;  // requirement ids skipped by stop_on_first_fail
  std::vector<std::string> errors;        // one line per `error` measurement, naming it
};

// True when the verdict counts as a pass for the sheet.
bool counts_as_pass(const Spec& spec, Verdict v);

Assessment assess(const Spec& spec, const std::vector<RunInput>& runs);

// Turn-on repeatability of N ≥ 2 values: the sample standard deviation s (N − 1) with standard
// error s/√(2(N − 1)) (normal model), and the scatter net of the measurement errors
// √max(0, s² − mean uᵢ²) (null when a uᵢ is missing).
struct Repeatability {
  double s = 0.0;
  double s_std_error = 0.0;
  std::optional<double> net;
};
Repeatability turn_on_repeatability(const std::vector<double>& values,
                                    const std::vector<std::optional<double>>& ses);

// The measurement as the acceptance record shows it (docs/acceptance.md "The record").
nlohmann::json to_json(const Measurement& m);

}  // namespace fogrig::acceptance
