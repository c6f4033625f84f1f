#include "acceptance/record.hpp"

namespace fogrig::acceptance {

using nlohmann::json;

json make_record(const Spec& spec, const UnitIdentity& unit, const std::vector<std::int64_t>& runs,
                 const Assessment& a, const std::string& authorised_by) {
  auto opt = [](const std::optional<std::string>& s) { return s ? json(*s) : json(nullptr); };
  json ms = json::array();
  for (const auto& m : a.measurements) ms.push_back(to_json(m));
  return json{
      {"id", nullptr},
      {"created_at", nullptr},
      {"unit",
       {{"serial", unit.serial}, {"part_number", opt(unit.part_number)}, {"firmware", opt(unit.firmware)}}},
      {"spec",
       {{"name", spec.name},
        {"version", spec.version},
        {"sha256", spec.sha256},
        {"part_numbers", spec.part_numbers},
        {"procedures", spec.procedures}}},
      {"runs", runs},
      {"decision_rule", to_string(spec.decision_rule)},
      {"coverage_factor", spec.coverage_factor},
      {"conditional_pass_counts", spec.conditional_pass_counts},
      {"policy", to_string(spec.policy)},
      {"outcome", to_string(a.outcome)},
      {"errors", a.errors},
      {"not_assessed", a.not_assessed},
      {"measurements", ms},
      {"authorised_by", authorised_by.empty() ? json(nullptr) : json(authorised_by)}};
}

}  // namespace fogrig::acceptance
