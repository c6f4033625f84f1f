// What the acceptance commands share (`fogrig accept`, `fogrig demo --procedure acceptance`):
// judging a unit's runs and storing the acceptance through the acceptance service
// (service/acceptance_service.hpp), printing an acceptance's verdict table, and writing its
// certificate through the certificate service (service/certificate_service.hpp).
//
// Errors: CommandError with the service's message naming the field, the run, the unit or the
// file. The caller holds the database lock (storage/database_lock.hpp).
#pragma once

#include <cstdint>
#include <nlohmann/json.hpp>
#include <ostream>
#include <string>
#include <vector>

#include "acceptance/assess.hpp"
#include "acceptance/spec.hpp"

namespace fogrig::app {

struct StoredAcceptance {
  std::int64_t id = 0;
  acceptance::Outcome outcome = acceptance::Outcome::error;
  nlohmann::json record;  // docs/acceptance.md "The record"
};

// Judges the runs `ids` of database `db` for the unit `serial` (its part number and firmware as
// the units table knows them), stores the acceptance and returns it. Every run must have ended
// and be of a procedure of the sheet, and the sheet's procedures must all be among them.
StoredAcceptance judge_and_store(const std::string& db, const acceptance::Spec& spec,
                                 const std::string& serial, const std::vector<std::int64_t>& ids,
                                 const std::string& authorised_by);

// The verdict table of an acceptance record, as `fogrig accept` prints it.
void print_acceptance_table(std::ostream& out, const nlohmann::json& record);

// Issues the signed certificate of stored acceptance `acceptance` in `format` (pdf | html |
// json) to `out_path` with the station key at `key_path`; the site the daemon recorded with the
// runs. Returns the certificate id.
std::string issue_certificate(const std::string& db, std::int64_t acceptance, const std::string& key_path,
                              const std::string& format, const std::string& out_path,
                              const std::string& station_id = "fogrig");

}  // namespace fogrig::app
