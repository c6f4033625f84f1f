// The acceptance of a unit as one call (docs/acceptance.md): select the unit's runs (or check
// the given ones), load their stored results, check the sheet's part numbers against the unit
// and the station's equipment against the acceptance date, assess, store. Used by `fogrig
// accept`, the daemon's POST /api/v1/acceptances and `fogrig demo`.
//
// Storage: opens its own connections on `db_path` (RunStore, UnitStore, AcceptanceStore) and
// takes no database lock: the caller holds it (the CLI takes storage::DatabaseLock first; the
// daemon already holds it for its whole life). Thread-safe across calls (no shared state).
//
// Errors: bad input throws AcceptanceInputError naming the field (as the HTTP body names it:
// "unit_serial", "spec", "runs", "part_number", "equipment") and stores nothing; an overdue
// item is OverdueEquipmentError (field "equipment"). An acceptance that could be judged is
// stored and returned whatever its outcome (`error` included: a needed run that did not
// complete, a parameter missing). Database failures throw storage::StorageError.
#pragma once

#include <cstdint>
#include <optional>
#include <stdexcept>
#include <string>
#include <vector>

#include "acceptance/assess.hpp"
#include "acceptance/spec.hpp"
#include "certificate/equipment.hpp"
#include "storage/acceptance_store.hpp"

namespace fogrig::service {

// Bad input: nothing was stored. what() is the message without the field; field() names it.
class AcceptanceInputError : public std::invalid_argument {
 public:
  AcceptanceInputError(std::string field, const std::string& message)
      : std::invalid_argument(message), field_(std::move(field)) {}
  const std::string& field() const { return field_; }

 private:
  std::string field_;
};

// An item of the station's equipment is past its calibration due date on the acceptance date.
class OverdueEquipmentError : public AcceptanceInputError {
 public:
  OverdueEquipmentError(std::vector<certificate::Equipment> items, const std::string& date);
  const std::vector<certificate::Equipment>& items() const { return items_; }

 private:
  std::vector<certificate::Equipment> items_;
};

// clang-tidy 14 flags the implicit members of an aggregate holding nlohmann::json; they do not throw.
// NOLINTNEXTLINE(bugprone-exception-escape)
struct AcceptanceRequest {
  std::string db_path;
  std::string unit_serial;  // non-empty
  acceptance::Spec spec;    // parsed (load_sheet_file, load_sheet_by_name, parse_sheet_json)
  // The runs to judge; empty: the unit's completed runs of the sheet's procedures among the runs
  // that recorded it, on any stream (a run on a fixture of several units records them all, and
  // its pipelines judge each stream: storage/unit_store.hpp, procedures/run_analysis.hpp). Each
  // run is judged by the results of the unit's stream. A given run where the unit is on no
  // stream is refused (field "runs", naming the units it recorded); a run linked to no unit is
  // taken as given and judged by its stream 0. The record's "run_streams" lists the streams.
  std::vector<std::int64_t> runs;
  std::string authorised_by;
  // The bearer token the request came with (its name; empty without auth): the record's and the
  // certificate's "authorised_token", beside the free-text authorised_by.
  std::string authorised_token;
  // What the caller knows of the unit beyond what it reported (units table); a part number that
  // disagrees with the reported one is refused (field "part_number").
  std::optional<std::string> part_number;
  std::optional<std::string> firmware;
  // The station's equipment: every listed item is needed (docs/acceptance.md "Equipment"), so
  // any item overdue on `date` refuses the acceptance; the items are recorded in the record's
  // "equipment" and listed on its certificate.
  std::vector<certificate::Equipment> equipment;
  std::string date;  // YYYY-MM-DD (UTC): the acceptance date; empty = today
};

struct AcceptanceResult {
  storage::AcceptanceRecord stored;  // with id and created_at
  acceptance::Outcome outcome = acceptance::Outcome::error;
};

AcceptanceResult run_acceptance(const AcceptanceRequest& request);

// Sheets. Each throws AcceptanceInputError: load_sheet_file naming "spec" (an unreadable or
// malformed file: "cannot read …", "requirements[2].unit: …"); load_sheet_by_name naming "spec"
// (a name that is not [A-Za-z0-9_.-]{1,128}, or no <dir>/<name>.json); parse_sheet_json naming
// "spec_sheet.<path>" for inline sheet JSON.
acceptance::Spec load_sheet_file(const std::string& path);
acceptance::Spec load_sheet_by_name(const std::string& specs_dir, const std::string& name);
acceptance::Spec parse_sheet_json(const nlohmann::json& sheet);
// The sheets a directory offers: the names of its *.json files, sorted.
std::vector<std::string> sheet_names(const std::string& specs_dir);
// The shipped specs/ directory of this build (the daemon's default acceptance.specs_dir), or
// empty when it is not there.
std::string shipped_specs_dir();

// Today's date in UTC as YYYY-MM-DD.
std::string utc_today();

}  // namespace fogrig::service
