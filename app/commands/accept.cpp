// fogrig accept --db DB --unit SN --spec FILE [--runs ID,…] [--json] [--authorised-by NAME]
//               [--part-number PN] [--firmware FW]
// fogrig acceptances --db DB [--unit SN] [--outcome O] [--limit N] [--json]
//
// accept judges the stored results of the given runs (default: the unit's completed runs of the
// procedures the sheet needs, among the runs that recorded it) against a specification sheet
// (acceptance/), stores the acceptance (storage/acceptance_store.hpp) and prints its verdict
// table or, with --json, the record (docs/acceptance.md "The record"). Exit code: 0 pass,
// 1 fail, 3 error (a needed run not completed or a parameter missing: stored, naming it), 2 bad
// input — a malformed sheet, an unknown run, a run still going, a run of a procedure the sheet
// does not name, a procedure of the sheet with no run among --runs, a part number the sheet does
// not cover, a run that recorded another unit, a database a daemon holds — for which nothing is
// stored. The unit's part number and firmware come from what it reported (the units table).
#include <fmt/format.h>
#include <fmt/ranges.h>

#include <algorithm>
#include <cmath>
#include <filesystem>
#include <iostream>
#include <memory>
#include <set>

#include "acceptance/assess.hpp"
#include "acceptance/record.hpp"
#include "acceptance/spec.hpp"
#include "app/commands/registry.hpp"
#include "storage/acceptance_store.hpp"
#include "storage/database_lock.hpp"
#include "storage/run_store.hpp"
#include "storage/unit_store.hpp"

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
};

// The runs to judge: --runs as given, or the unit's newest completed run of each procedure the
// sheet needs, from the runs linked to the unit (storage/unit_store.hpp). A given run that
// recorded other units only is refused: the wrong unit's data.
std::vector<std::int64_t> select_runs(const AcceptOptions& o, const acceptance::Spec& spec) {
  storage::UnitStore units(o.db);
  if (!o.runs.empty()) {
    for (const auto id : o.runs) {
      const auto linked = units.units_of_run(id);
      if (linked.empty()) continue;  // a run recorded before units were known: the operator's word
      const bool ours =
          std::any_of(linked.begin(), linked.end(), [&](const auto& u) { return u.serial == o.unit; });
      if (!ours) {
        std::vector<std::string> serials;
        for (const auto& u : linked) serials.push_back(u.serial);
        throw CommandError(
            fmt::format("--runs: run {} recorded unit {}, not {}", id, fmt::join(serials, ", "), o.unit));
      }
    }
    return o.runs;
  }
  const auto linked = units.runs_of_unit(o.unit);  // newest first
  if (linked.empty())
    throw CommandError(
        fmt::format("--unit {}: no run in {} recorded this unit (give --runs ID,…)", o.unit, o.db));
  // Every completed run of the unit of a procedure the sheet needs: assess() reads each
  // measurement from the newest of them, and a turn-on repeatability from all of them.
  std::vector<std::int64_t> chosen;
  for (auto it = linked.rbegin(); it != linked.rend(); ++it) {
    const bool needed =
        std::find(spec.procedures.begin(), spec.procedures.end(), it->procedure) != spec.procedures.end();
    if (needed && it->status == "completed" &&
        std::find(chosen.begin(), chosen.end(), it->run_id) == chosen.end())
      chosen.push_back(it->run_id);
  }
  for (const auto& p : spec.procedures) {
    const bool any = std::any_of(linked.begin(), linked.end(),
                                 [&](const auto& r) { return r.procedure == p && r.status == "completed"; });
    if (!any)
      throw CommandError(
          fmt::format("--unit {}: the sheet {} needs a completed {} run of this unit and {} has none "
                      "(give --runs ID,…)",
                      o.unit, spec.name, p, o.db));
  }
  return chosen;
}

std::vector<acceptance::RunInput> load_runs(const AcceptOptions& o, const std::vector<std::int64_t>& ids,
                                            const acceptance::Spec& spec) {
  storage::RunStore store(o.db);
  std::vector<acceptance::RunInput> runs;
  std::set<std::int64_t> seen;
  for (const auto id : ids) {
    if (!seen.insert(id).second) throw CommandError(fmt::format("--runs: run {} is listed twice", id));
    const auto run = store.get_run(id);
    if (!run) throw CommandError(fmt::format("--runs: run {} not found in {}", id, o.db));
    if (!storage::is_final(run->status))
      throw CommandError(fmt::format("--runs: run {} is {}: judge it once it has ended", id,
                                     storage::to_string(run->status)));
    if (std::find(spec.procedures.begin(), spec.procedures.end(), run->procedure) == spec.procedures.end())
      throw CommandError(fmt::format("--runs: run {} is a {} run; the sheet {} needs {}", id, run->procedure,
                                     spec.name, fmt::join(spec.procedures, ", ")));
    acceptance::RunInput in;
    in.id = id;
    in.procedure = run->procedure;
    in.status = std::string(storage::to_string(run->status));
    for (const auto& r : store.results(id)) {
      try {
        in.results.push_back(pipelines::Result::from_json(r.result));
      } catch (const std::invalid_argument& e) {
        throw CommandError(fmt::format("run {}: stored {} result: {}", id, r.pipeline, e.what()));
      }
    }
    runs.push_back(std::move(in));
  }
  for (const auto& p : spec.procedures) {
    const bool any = std::any_of(runs.begin(), runs.end(), [&](const auto& r) { return r.procedure == p; });
    if (!any)
      throw CommandError(fmt::format("--runs: the sheet {} needs a {} run and none was given", spec.name, p));
  }
  return runs;
}

std::string num(const json& v) {
  if (v.is_null()) return "-";
  return fmt::format("{:.6g}", v.get<double>());
}

void print_table(const json& rec) {
  std::cout << fmt::format("acceptance {} of unit {} against {} {} ({}, k = {}): {}\n",
                           rec["id"].get<std::int64_t>(), rec["unit"]["serial"].get<std::string>(),
                           rec["spec"]["name"].get<std::string>(), rec["spec"]["version"].get<std::string>(),
                           rec["decision_rule"].get<std::string>(), rec["coverage_factor"].get<double>(),
                           rec["outcome"].get<std::string>());
  std::cout << fmt::format("  {:<28} {:<14} {:>12} {:>11} {:>11} {:>11} {:>11}  {:<14} {:<17} {}\n",
                           "requirement", "parameter", "estimate", "std error", "U", "lower", "upper", "unit",
                           "verdict", "P");
  for (const auto& m : rec["measurements"])
    std::cout << fmt::format("  {:<28} {:<14} {:>12} {:>11} {:>11} {:>11} {:>11}  {:<14} {:<17} {}\n",
                             m["requirement"].get<std::string>(), m["parameter"].get<std::string>(),
                             num(m["estimate"]), num(m["std_error"]), num(m["expanded_uncertainty"]),
                             num(m["lower_limit"]), num(m["upper_limit"]), m["unit"].get<std::string>(),
                             m["verdict"].get<std::string>(),
                             m["probability_of_conformance"].is_null()
                                 ? std::string("-")
                                 : fmt::format("{:.4f}", m["probability_of_conformance"].get<double>()));
  for (const auto& e : rec["errors"]) std::cout << "  error: " << e.get<std::string>() << "\n";
  if (!rec["not_assessed"].empty()) {
    std::cout << "  not assessed (stop_on_first_fail):";
    for (const auto& id : rec["not_assessed"]) std::cout << " " << id.get<std::string>();
    std::cout << "\n";
  }
}

int accept(const AcceptOptions& o) {
  if (!std::filesystem::exists(o.db)) throw CommandError("no database at " + o.db + " (give --db PATH)");
  if (o.unit.empty()) throw CommandError("--unit: the unit's serial number must not be empty");
  acceptance::Spec spec;
  try {
    spec = acceptance::load_spec(o.spec);
  } catch (const acceptance::SpecError& e) {
    throw CommandError("--spec " + o.spec + ": " + e.what());
  }
  std::unique_ptr<storage::DatabaseLock> lock;  // a writing command: not beside a daemon
  try {
    lock = std::make_unique<storage::DatabaseLock>(o.db, "fogrig accept");
  } catch (const storage::DatabaseBusyError& e) {
    throw CommandError(e.what());
  }
  // The unit as the rig knows it (its ?ID replies); the command line may fill what it does not.
  acceptance::UnitIdentity unit{o.unit, std::nullopt, std::nullopt};
  if (const auto known = storage::UnitStore(o.db).get_unit(o.unit)) {
    if (!known->part_number.empty()) unit.part_number = known->part_number;
    if (!known->firmware.empty()) unit.firmware = known->firmware;
  }
  if (!o.part_number.empty()) {
    if (unit.part_number && *unit.part_number != o.part_number)
      throw CommandError(fmt::format("--part-number {}: unit {} reported part number {}", o.part_number,
                                     o.unit, *unit.part_number));
    unit.part_number = o.part_number;
  }
  if (!o.firmware.empty()) unit.firmware = o.firmware;
  if (unit.part_number && std::find(spec.part_numbers.begin(), spec.part_numbers.end(), *unit.part_number) ==
                              spec.part_numbers.end())
    throw CommandError(fmt::format("part number {} of unit {}: the sheet {} applies to {}", *unit.part_number,
                                   o.unit, spec.name, fmt::join(spec.part_numbers, ", ")));
  const auto ids = select_runs(o, spec);
  const auto runs = load_runs(o, ids, spec);
  const acceptance::Assessment a = acceptance::assess(spec, runs);
  storage::NewAcceptance n;
  n.unit_serial = o.unit;
  n.spec_name = spec.name;
  n.spec_version = spec.version;
  n.spec_sha256 = spec.sha256;
  n.spec_text = spec.text;
  n.decision_rule = acceptance::to_string(spec.decision_rule);
  n.outcome = acceptance::to_string(a.outcome);
  n.runs = ids;
  n.record = acceptance::make_record(spec, unit, ids, a, o.authorised_by);
  n.authorised_by = o.authorised_by;
  storage::AcceptanceStore store(o.db);
  const storage::AcceptanceRecord stored = store.add(n);
  if (o.json)
    std::cout << stored.record.dump() << "\n";
  else
    print_table(stored.record);
  return a.outcome == acceptance::Outcome::pass ? 0 : a.outcome == acceptance::Outcome::fail ? 1 : 3;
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
