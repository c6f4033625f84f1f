// Specification sheets (docs/acceptance.md "Sheets"): what a unit under test must meet.
//
// A sheet is a JSON object; parse_spec checks it strictly — an unknown key, a wrong type, a
// unit that is unknown or of another quantity than the parameters it judges, a pattern that
// names no parameter of the sheet's procedures (acceptance/catalog.hpp) — and throws SpecError
// naming the JSON path ("requirements[2].unit"). The SHA-256 of the sheet's exact bytes is kept
// (stored with every acceptance). Pure but for load_spec, which reads the file.
#pragma once

#include <nlohmann/json.hpp>
#include <optional>
#include <stdexcept>
#include <string>
#include <string_view>
#include <vector>

namespace fogrig::acceptance {

class SpecError : public std::invalid_argument {
 public:
  SpecError(const std::string& path, const std::string& message);
  const std::string& path() const { return path_; }

 private:
  std::string path_;
};

enum class DecisionRule { simple, guarded, ilac_g8 };
enum class Policy { measure_all, stop_on_first_fail };
enum class RequirementKind { measurement, turn_on_repeatability };

std::string to_string(DecisionRule r);  // "simple", "guarded", "ilac-g8"
std::string to_string(Policy p);        // "measure_all", "stop_on_first_fail"
std::string to_string(RequirementKind k);

struct Target {
  std::string parameter;               // an expanded name: "sf_g1"
  std::vector<std::string> pipelines;  // where to look, in order (the catalogue's, within scope)
  std::string catalog_unit;            // the unit the catalogue judges it in
  std::string emitted_unit;            // the unit the pipeline labels it with
};

struct Requirement {
  std::string id;
  std::string description;
  RequirementKind kind = RequirementKind::measurement;
  std::string parameter;                 // the pattern as written: "sf_g*"
  std::optional<std::string> procedure;  // restricts the scope to one of the sheet's procedures
  std::string unit;                      // as written (a known unit or alias)
  std::optional<double> min, max, max_abs;
  int min_runs = 2;             // turn_on_repeatability: runs needed
  std::vector<Target> targets;  // the pattern expanded over the catalogue, in catalogue order

  double lower_limit() const;  // -inf when none
  double upper_limit() const;  // +inf when none
};

// clang-tidy 14 flags the implicit members of an aggregate holding nlohmann::json; they do not throw.
// NOLINTNEXTLINE(bugprone-exception-escape)
struct Spec {
  std::string name;
  std::string version;
  std::string description;
  std::vector<std::string> part_numbers;
  std::vector<std::string> procedures;
  DecisionRule decision_rule = DecisionRule::simple;
  double coverage_factor = 2.0;
  bool conditional_pass_counts = false;
  Policy policy = Policy::measure_all;
  int gyros = 4;
  std::vector<Requirement> requirements;
  std::string sha256;    // hex, of the text given to parse_spec
  std::string text;      // that text, exactly
  nlohmann::json sheet;  // the sheet as parsed
};

// Parses and validates sheet text. Throws SpecError naming the field.
Spec parse_spec(std::string_view text);
// Reads the file and parses it; an unreadable file throws SpecError with path "file".
Spec load_spec(const std::string& path);

}  // namespace fogrig::acceptance
