// fogrig accept --db DB --unit SN --spec FILE [--runs ID,…] [--json] [--authorised-by NAME]
//               [--part-number PN] [--firmware FW] [--config DAEMON.json]
// fogrig acceptances --db DB [--unit SN] [--outcome O] [--limit N] [--json]
//
// accept judges the stored results of the given runs (default: the unit's completed runs of the
// procedures the sheet needs, among the runs that recorded it) against a specification sheet
// (acceptance/), stores the acceptance (storage/acceptance_store.hpp) and prints its verdict
// table or, with --json, the record (docs/acceptance.md "The record"). Exit code: 0 pass,
// 1 fail, 3 error (a needed run not completed or a parameter missing: stored, naming it), 2 bad
// input — a malformed sheet, an unknown run, a run still going, a run of a procedure the sheet
// does not name, a procedure of the sheet with no run among --runs, a part number the sheet does
// not cover, a run that recorded another unit, an item of the --config equipment past its
// calibration due date, a database a daemon holds — for which nothing is stored. The unit's part
// number and firmware come from what it reported (the units table). The work is
// service/acceptance_service.hpp's (the daemon's POST /api/v1/acceptances runs the same).
#include <fmt/format.h>
#include <fmt/ranges.h>

#include <filesystem>
#include <fstream>
#include <iostream>
#include <memory>

#include "app/commands/acceptance_steps.hpp"
#include "app/commands/registry.hpp"
#include "certificate/equipment.hpp"
#include "service/acceptance_service.hpp"
#include "storage/acceptance_store.hpp"
#include "storage/database_lock.hpp"

namespace fogrig::app {
namespace {

using nlohmann::json;

struct AcceptOptions {
  std::string db = "fogrig.db";
  std::string unit;
  std::string spec;
  std::vector<std::int64_t> runs;
  bool json = false;
  std::string authorised_by;
  std::string part_number;
  std::string firmware;
  std::string config;
};

// The station's equipment from its daemon config (docs/daemon.md "Rig equipment").
std::vector<certificate::Equipment> config_equipment(const std::string& path) {
  std::ifstream in(path);
  if (!in) throw CommandError("--config " + path + ": cannot open");
  json cfg;
  try {
    cfg = json::parse(in);
  } catch (const json::parse_error& e) {
    throw CommandError("--config " + path + ": not valid JSON: " + e.what());
  }
  if (!cfg.is_object()) throw CommandError("--config " + path + ": must be a JSON object");
  if (!cfg.contains("equipment")) return {};
  try {
    return certificate::equipment_from_json(cfg["equipment"]);
  } catch (const std::invalid_argument& e) {
    throw CommandError("--config " + path + ": " + e.what());
  }
}

// The service's field as this command's option.
std::string option_of(const AcceptOptions& o, const service::AcceptanceInputError& e) {
  const std::string& f = e.field();
  if (f == "unit_serial") return "--unit " + o.unit;
  if (f == "runs") return "--runs";
  if (f == "spec") return "--spec " + o.spec;
  if (f == "part_number") return "--part-number " + o.part_number;
  if (f == "equipment") return "--config " + o.config + ": equipment";
  return f;
}

int accept(const AcceptOptions& o) {
  if (!std::filesystem::exists(o.db)) throw CommandError("no database at " + o.db + " (give --db PATH)");
  if (o.unit.empty()) throw CommandError("--unit: the unit's serial number must not be empty");
  service::AcceptanceRequest q;
  q.db_path = o.db;
  q.unit_serial = o.unit;
  q.runs = o.runs;
  q.authorised_by = o.authorised_by;
  if (!o.part_number.empty()) q.part_number = o.part_number;
  if (!o.firmware.empty()) q.firmware = o.firmware;
  if (!o.config.empty()) q.equipment = config_equipment(o.config);
  std::unique_ptr<storage::DatabaseLock> lock;  // a writing command: not beside a daemon
  try {
    q.spec = service::load_sheet_file(o.spec);
    lock = std::make_unique<storage::DatabaseLock>(o.db, "fogrig accept");
    const auto result = service::run_acceptance(q);
    if (o.json)
      std::cout << result.stored.record.dump() << "\n";
    else
      print_acceptance_table(std::cout, result.stored.record);
    return result.outcome == acceptance::Outcome::pass   ? 0
           : result.outcome == acceptance::Outcome::fail ? 1
                                                         : 3;
  } catch (const service::AcceptanceInputError& e) {
    throw CommandError(option_of(o, e) + ": " + e.what());
  } catch (const storage::DatabaseBusyError& e) {
    throw CommandError(e.what());
  }
}

FOGRIG_COMMAND(
    "accept", "Judge a unit's stored runs against a specification sheet and store the acceptance",
    [](CLI::App& sub) -> CommandAction {
      auto o = std::make_shared<AcceptOptions>();
      sub.add_option("--db", o->db, "database file")->capture_default_str();
      sub.add_option("--unit", o->unit, "the unit's serial number")->required();
      sub.add_option("--spec", o->spec, "specification sheet (JSON; specs/ has examples)")->required();
      sub.add_option(
             "--runs", o->runs,
             "the runs to judge, comma-separated ids (default: the unit's newest completed run of each "
             "procedure the sheet needs)")
          ->delimiter(',')
          ->check(CLI::PositiveNumber);
      sub.add_option("--authorised-by", o->authorised_by, "who authorises this acceptance");
      sub.add_option("--part-number", o->part_number, "the unit's part number (checked against the sheet)");
      sub.add_option("--firmware", o->firmware, "the unit's firmware version");
      sub.add_option("--config", o->config,
                     "the station's daemon config: its equipment (an item past its calibration due date "
                     "refuses the acceptance; the items are recorded)");
      sub.add_flag("--json", o->json, "print the acceptance record as JSON");
      return [o] { return accept(*o); };
    });

struct ListOptions {
  std::string db = "fogrig.db";
  std::string unit;
  std::string outcome;
  int limit = 50;
  bool json = false;
};

int list(const ListOptions& o) {
  if (!std::filesystem::exists(o.db)) throw CommandError("no database at " + o.db + " (give --db PATH)");
  storage::AcceptanceStore store(o.db);
  storage::AcceptanceFilter f;
  f.limit = o.limit;
  if (!o.unit.empty()) f.unit_serial = o.unit;
  if (!o.outcome.empty()) f.outcome = o.outcome;
  const auto rows = store.list(f);
  if (o.json) {
    json a = json::array();
    for (const auto& r : rows) a.push_back(r.record);
    std::cout << a.dump() << "\n";
    return 0;
  }
  std::cout << fmt::format("{:>5}  {:<24} {:<16} {:<28} {:<8} {:<12} {}\n", "id", "created", "unit", "spec",
                           "outcome", "runs", "authorised by");
  for (const auto& r : rows)
    std::cout << fmt::format("{:>5}  {:<24} {:<16} {:<28} {:<8} {:<12} {}\n", r.id, r.created_at,
                             r.unit_serial, r.spec_name + " " + r.spec_version, r.outcome,
                             fmt::format("{}", fmt::join(r.runs, ",")), r.authorised_by);
  if (rows.empty()) std::cout << "(no acceptances)\n";
  return 0;
}

FOGRIG_COMMAND("acceptances", "List the acceptances stored in a database",
               [](CLI::App& sub) -> CommandAction {
                 auto o = std::make_shared<ListOptions>();
                 sub.add_option("--db", o->db, "database file")->capture_default_str();
                 sub.add_option("--unit", o->unit, "only this unit's (serial number)");
                 sub.add_option("--outcome", o->outcome, "only this outcome")
                     ->check(CLI::IsMember({"pass", "fail", "error"}));
                 sub.add_option("--limit", o->limit, "at most this many (newest first)")
                     ->check(CLI::Range(1, 1000))
                     ->capture_default_str();
                 sub.add_flag("--json", o->json, "print the records as JSON");
                 return [o] { return list(*o); };
               });

}  // namespace
}  // namespace fogrig::app
