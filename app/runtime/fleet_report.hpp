// The fleet report of a part number (docs/acceptance.md "Fleet"): what `fogrig fleet` prints
// and GET /api/v1/fleet serves. Reads the run database's units (storage/unit_store.hpp) and
// their acceptances (storage/acceptance_store.hpp), then computes acceptance/fleet.hpp's
// figures for every requirement target.
//
// Thread-safe (opens its own connections). Errors: std::invalid_argument naming the field
// ("part: no unit of part FOG-X in the database", "requirement: …"), storage::StorageError.
#pragma once

#include <nlohmann/json.hpp>
#include <string>

namespace fogrig::app {

struct FleetQuery {
  std::string part;         // required: the units' reported part number
  std::string requirement;  // optional: only this requirement id
  std::string parameter;    // optional: only this parameter (e.g. sf_g2)
};

// {"part", "units": [serials], "acceptances": n, "targets": [acceptance::to_json(FleetStats)…]}
nlohmann::json fleet_report(const std::string& db_path, const FleetQuery& q);

}  // namespace fogrig::app
