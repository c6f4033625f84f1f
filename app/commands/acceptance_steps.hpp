// The steps of an acceptance as `fogrig demo --procedure acceptance` runs them for each unit on
// the table: judge given runs against a sheet and store the acceptance, print its verdict table,
// issue its certificate. The same steps as `fogrig accept` (app/commands/accept.cpp) and
// `fogrig certificate` (app/commands/certificate.cpp), as functions — to be folded with them into
// one acceptance service (app/runtime/acceptance_service).
//
// Errors: CommandError naming the run, the unit or the file (a run not found or still going, a
// stored result that does not parse, a part number the sheet does not cover, a key that is not a
// station key, a file that cannot be written). Not thread-safe beyond what the stores are.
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
// json) to `out_path` with the station key at `key_path`; the site from the runs' rig config.
// Returns the certificate id.
std::string issue_certificate(const std::string& db, std::int64_t acceptance, const std::string& key_path,
                              const std::string& format, const std::string& out_path,
                              const std::string& station_id = "fogrig");

}  // namespace fogrig::app
