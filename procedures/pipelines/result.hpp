// The pipeline result contract of architecture.md ("Pipeline results").
//
// Every pipeline returns a Result; it is printed by `fogrig analyze --json`, served at
// /api/v1/runs/{id}/results and stored in the `results` table. `truth` and `error`
// appear only for simulated runs (error = estimate - truth, in the parameter's unit).
#pragma once

#include <cstdint>
#include <nlohmann/json.hpp>
#include <optional>
#include <string>
#include <vector>

namespace fogrig::pipelines {

struct Parameter {
  std::string name;  // contract names: bias_g1, d12, Q_g1, drift_x, ...
  std::string unit;  // unit of estimate/std_error/truth/error: "deg/h", "arcsec", "ppm", ...
  double estimate = 0.0;
  std::optional<double> std_error;
  std::optional<double> truth;

  std::optional<double> error() const {
    if (!truth) return std::nullopt;
    return estimate - *truth;
  }
};

struct HypothesisTest {
  std::string name;  // F_T, F_G, F_TG (suffix _g1.. when run per gyro)
  double statistic = 0.0;
  std::vector<double> dof;
  double critical_5 = 0.0;
  double critical_1 = 0.0;
  bool significant_5 = false;
  bool significant_1 = false;
};

struct Result {
  std::string pipeline;
  int version = 1;
  std::optional<std::int64_t> run;
  int stream = 0;           // the run's stream (unit) judged; absent in older JSON = 0
  std::string unit_serial;  // that stream's unit, "" when unknown (JSON null)
  std::vector<Parameter> parameters;
  std::vector<HypothesisTest> tests;
  nlohmann::json diagnostics = nlohmann::json::object();
  std::string verdict;

  // Finds a parameter by name; nullptr when absent.
  const Parameter* find(const std::string& name) const;
  Parameter* find(const std::string& name);
  // Sets the truth of the named parameter; returns false when there is no such parameter.
  bool set_truth(const std::string& name, double truth);

  nlohmann::json to_json() const;
  // Throws std::invalid_argument naming the field when `j` does not follow the contract.
  static Result from_json(const nlohmann::json& j);
};

}  // namespace fogrig::pipelines
