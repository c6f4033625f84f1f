#include "app/runtime/fleet_report.hpp"

#include <stdexcept>

#include "acceptance/fleet.hpp"
#include "storage/acceptance_store.hpp"
#include "storage/unit_store.hpp"

namespace fogrig::app {

nlohmann::json fleet_report(const std::string& db_path, const FleetQuery& q) {
  if (q.part.empty()) throw std::invalid_argument("part: required (the units' part number)");
  storage::UnitStore units(db_path);
  storage::AcceptanceStore store(db_path);
  nlohmann::json serials = nlohmann::json::array();
  std::vector<acceptance::StoredAcceptance> acceptances;
  for (const auto& u : units.list_units()) {
    if (u.part_number != q.part) continue;
    serials.push_back(u.serial);
    storage::AcceptanceFilter f;
    f.unit_serial = u.serial;
    f.limit = 1000;
    for (auto& a : store.list(f))
      acceptances.push_back({a.unit_serial, a.id, a.created_at, std::move(a.record)});
  }
  if (serials.empty()) throw std::invalid_argument("part: no unit of part " + q.part + " in the database");
  nlohmann::json targets = nlohmann::json::array();
  for (const auto& t : acceptance::fleet_targets(acceptances, q.requirement)) {
    if (!q.parameter.empty() && t.parameter != q.parameter) continue;
    targets.push_back(acceptance::to_json(acceptance::fleet_stats(t)));
  }
  if (targets.empty() && !q.requirement.empty())
    throw std::invalid_argument("requirement: no acceptance of part " + q.part + " judged " + q.requirement +
                                (q.parameter.empty() ? "" : " / " + q.parameter));
  if (targets.empty() && !q.parameter.empty())
    throw std::invalid_argument("parameter: no acceptance of part " + q.part + " judged " + q.parameter);
  return {{"part", q.part}, {"units", serials}, {"acceptances", acceptances.size()}, {"targets", targets}};
}

}  // namespace fogrig::app
