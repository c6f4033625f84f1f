// The units under test in SQLite: `units` (one row per serial number ever seen) and
// `run_units` (which unit each stream of a run recorded). Schema: storage/schema.cpp.
//
// A unit is known by its serial number, as it reports it (the `?ID` identity reply,
// daq::IdentityReply) or as the run request gave it for a unit that reports none (source
// "request"). upsert_unit() keeps first_seen and moves last_seen to now; an empty field of the
// update keeps the stored value (a serial given by an operator does not erase the part number
// the unit reported earlier).
//
// A UnitStore owns one SQLite connection on the database file (migrating it on open, like
// RunStore); its calls serialise on an internal mutex, so one store may be shared between
// threads. Every call commits before it returns. Errors throw storage::StorageError (an unknown
// run in link_run_unit, a SQLite failure); an empty serial throws std::invalid_argument.
#pragma once

#include <cstdint>
#include <memory>
#include <optional>
#include <string>
#include <vector>

#include "storage/run_store.hpp"  // StorageError

namespace fogrig::storage {

struct UnitRecord {
  std::string serial;             // primary key
  std::string part_number;        // "" when never reported
  std::string unit_type;          // the stream layout's unit type: space4 | lv6 ("" unknown)
  std::string hardware_revision;  // "" when never reported
  std::string firmware;           // last firmware id seen, "1.2.3" ("" when never reported)
  std::string first_seen;         // ISO 8601 UTC
  std::string last_seen;          // ISO 8601 UTC
  std::int64_t runs = 0;          // runs that recorded it (list_units, get_unit)
};

// A UnitRecord for upsert_unit (the fields the unit reports; seen times and runs are the store's).
UnitRecord make_unit_record(std::string serial, std::string part_number = {}, std::string unit_type = {},
                            std::string hardware_revision = {}, std::string firmware = {});

struct RunUnitRecord {
  std::int64_t run_id = 0;
  int stream = 0;  // the run's stream that recorded the unit
  std::string serial;
  std::string unit_name;  // the daemon's name of the unit (config `units[].name`)
  std::string source;     // "reported" (the unit's ?ID reply) | "request" (the run request's serial)
  // Of the run (runs_of_unit only): procedure, status, created_at.
  std::string procedure;
  std::string status;
  std::string created_at;
};

class UnitStore {
 public:
  // Opens (creating if needed) the database and migrates it to the current schema.
  explicit UnitStore(const std::string& path);
  ~UnitStore();
  UnitStore(const UnitStore&) = delete;
  UnitStore& operator=(const UnitStore&) = delete;

  // Inserts the unit or updates it (see the header comment); returns the stored row.
  UnitRecord upsert_unit(const UnitRecord& unit);
  // Records that `stream` of `run` recorded unit `serial` (upserted first if unknown, with only
  // its serial); a second link of the same run stream replaces the first.
  void link_run_unit(std::int64_t run, int stream, const std::string& serial, const std::string& unit_name,
                     const std::string& source);

  std::optional<UnitRecord> get_unit(const std::string& serial) const;
  // Every unit, by serial.
  std::vector<UnitRecord> list_units() const;
  // The runs that recorded the unit, newest first (with each run's procedure, status, created_at).
  std::vector<RunUnitRecord> runs_of_unit(const std::string& serial) const;
  // The units of a run, by stream.
  std::vector<RunUnitRecord> units_of_run(std::int64_t run) const;

 private:
  struct Impl;
  std::unique_ptr<Impl> impl_;
};

}  // namespace fogrig::storage
