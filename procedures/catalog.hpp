// The catalogue of built-in procedures: each a template with a parameter schema that expands
// into a concrete Plan. Names are the contract (issue list): noise, multiposition, rate-ladder,
// axes-m1, axes-m2, magnetic, thermal, ground-calibration (templates in library_*.cpp).
#pragma once

#include <functional>
#include <map>
#include <nlohmann/json.hpp>
#include <optional>
#include <string>
#include <vector>

#include "procedures/plan.hpp"

namespace fogrig::procedures {

struct ParamSpec {
  std::string name;
  std::string type;  // number | integer | string | boolean
  std::string unit;  // "s", "deg", "" …
  std::string description;
  nlohmann::json default_value;
  std::optional<double> min;
  std::optional<double> max;
  std::vector<std::string> choices;  // for strings, when restricted

  nlohmann::json to_json() const;
};

// What a template needs to know of the rig it will run on.
struct RigInfo {
  double imu_rate_hz = 200.0;
  double zero_azimuth_deg = 0.0;  // ψ0: azimuth of X_P at table angle θ1 = 0 (ψ = ψ0 − θ1)
  double ambient_c = 22.0;        // the chamber's safe set point (cleanup)
  // The Helmholtz coil's source: its limit, A (0 = the rig has no coil).
  double coil_max_current_a = 0.0;
};

struct ProcedureSpec {
  std::string name;
  std::string title;
  std::string description;
  std::vector<ParamSpec> params;
  std::function<Plan(const nlohmann::json& params, const RigInfo& rig)> expand;

  nlohmann::json to_json() const;  // catalogue entry with its parameter schema
};

class Catalog {
 public:
  // The built-in procedures.
  static const Catalog& builtin();

  const ProcedureSpec* find(const std::string& name) const;
  std::vector<const ProcedureSpec*> all() const;

  // Validates `params` against the schema (unknown names, types, ranges → PlanError naming
  // "params.<name>"), fills defaults, and expands the template.
  Plan expand(const std::string& procedure, const nlohmann::json& params, const RigInfo& rig) const;

  // Parses CLI "k=v" strings into typed JSON using the schema of `procedure`.
  nlohmann::json params_from_strings(const std::string& procedure, const std::vector<std::string>& kv) const;

  void add(ProcedureSpec spec);

 private:
  std::map<std::string, ProcedureSpec> specs_;
};

}  // namespace fogrig::procedures
