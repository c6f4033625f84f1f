// GET /api/v1/units and /api/v1/units/{serial}: the units under test (storage::UnitStore), each
// with its acceptances (storage::AcceptanceStore, api_acceptances.cpp).
#include <fmt/format.h>

#include "web/api_routes.hpp"
#include "web/run_json.hpp"

namespace fogrig::web {

nlohmann::json unit_json(const storage::UnitRecord& u) {
  return {{"serial", u.serial},       {"part_number", u.part_number},
          {"unit_type", u.unit_type}, {"hardware_revision", u.hardware_revision},
          {"firmware", u.firmware},   {"first_seen", u.first_seen},
          {"last_seen", u.last_seen}, {"run_count", u.runs}};
}

nlohmann::json unit_run_json(const storage::RunUnitRecord& l) {
  return {{"run_id", l.run_id},       {"stream", l.stream}, {"unit_name", l.unit_name},  {"source", l.source},
          {"procedure", l.procedure}, {"status", l.status}, {"created_at", l.created_at}};
}

namespace detail {

void add_unit_routes(Router& r, const ApiEnv& env) {
  r.add("GET", "/api/v1/units", [env](const Request& req, const PathParams&) {
    req.query.only_keys({});
    auto stores = env.stores->lease();
    nlohmann::json list = nlohmann::json::array();
    for (const auto& u : stores.units().list_units()) list.push_back(unit_json(u));
    return Response::json({{"units", std::move(list)}});
  });
  r.add("GET", "/api/v1/units/{serial}", [env](const Request& req, const PathParams& p) {
    req.query.only_keys({});
    const std::string& serial = p.str("serial");
    auto stores = env.stores->lease();
    const auto unit = stores.units().get_unit(serial);
    if (!unit)
      throw NotFound(fmt::format("unit {} is not known (no run or identity reply named it)", serial),
                     "serial");
    nlohmann::json j = unit_json(*unit);
    nlohmann::json runs = nlohmann::json::array();
    for (const auto& l : stores.units().runs_of_unit(serial)) runs.push_back(unit_run_json(l));
    j["runs"] = std::move(runs);
    // The calibration files its ground calibrations made (newest first), each from the result
    // of the unit's stream of that run.
    nlohmann::json files = nlohmann::json::array();
    for (const auto& l : stores.units().runs_of_unit(serial))
      for (const auto& res : stores.runs().results(l.run_id, l.stream))
        if (calibration_file_of(res))
          files.push_back(
              {{"run_id", l.run_id},
               {"stream", l.stream},
               {"result_id", res.id},
               {"created_at", res.created_at},
               {"href", fmt::format("/api/v1/runs/{}/calibration.json?stream={}", l.run_id, l.stream)}});
    j["calibration_files"] = std::move(files);
    // Its acceptances (newest first) and each requirement's history (oldest first).
    nlohmann::json acc = unit_acceptances_json(stores.acceptances(), serial);
    j["acceptances"] = std::move(acc["acceptances"]);
    j["requirements"] = std::move(acc["requirements"]);
    return Response::json(j);
  });
}

}  // namespace detail
}  // namespace fogrig::web
