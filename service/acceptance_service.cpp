#include "service/acceptance_service.hpp"

#include <fmt/format.h>
#include <fmt/ranges.h>

#include <algorithm>
#include <chrono>
#include <ctime>
#include <filesystem>
#include <set>

#include "acceptance/record.hpp"
#include "storage/run_store.hpp"
#include "storage/sample_store.hpp"
#include "storage/unit_store.hpp"

namespace fogrig::service {
namespace {

using nlohmann::json;

[[noreturn]] void bad(const std::string& field, const std::string& message) {
  throw AcceptanceInputError(field, message);
}

bool sheet_needs(const acceptance::Spec& spec, const std::string& procedure) {
  return std::find(spec.procedures.begin(), spec.procedures.end(), procedure) != spec.procedures.end();
}

// A run judged for the unit: the results of the run's stream that recorded it (the engine runs
// every pipeline once per recorded stream, procedures/run_analysis.hpp).
struct JudgedRun {
  std::int64_t id = 0;
  int stream = 0;
};

// The daemon writes which unit a stream holds twice at a run's start: the run_units link (by
// serial and unit name) and the stored stream's layout (by unit name). A link whose name the
// stored samples contradict is refused (naming `field`), not guessed between.
void check_link(const storage::RunUnitRecord& link, const storage::SampleReader& samples,
                const std::string& field) {
  if (link.unit_name.empty()) return;
  const auto stored = samples.stream(link.run_id, link.stream);
  if (!stored || stored->layout.unit_name.empty() || stored->layout.unit_name == link.unit_name) return;
  bad(field, fmt::format("run {}: the units table links stream {} to unit {} (named {}), but the samples "
                         "stored on that stream were recorded by the unit named {}: the record contradicts "
                         "itself, so it is not judged",
                         link.run_id, link.stream, link.serial, link.unit_name, stored->layout.unit_name));
}

// The given runs, each checked to hold the unit on one of its streams; or the unit's completed
// runs of the sheet's procedures, on whichever stream recorded it, oldest first (assess() reads
// each measurement from the newest). Each run is judged by the results of the unit's stream.
std::vector<JudgedRun> select_runs(const AcceptanceRequest& q, storage::UnitStore& units) {
  const acceptance::Spec& spec = q.spec;
  const storage::SampleReader samples(q.db_path);
  std::vector<JudgedRun> chosen;
  if (!q.runs.empty()) {
    for (const auto id : q.runs) {
      const auto linked = units.units_of_run(id);
      if (linked.empty()) {  // a run recorded before units were known: the operator's word, stream 0
        chosen.push_back({id, 0});
        continue;
      }
      const auto ours = std::find_if(linked.begin(), linked.end(),
                                     [&](const auto& u) { return u.serial == q.unit_serial; });
      if (ours == linked.end()) {
        std::vector<std::string> serials;
        serials.reserve(linked.size());
        for (const auto& u : linked) serials.push_back(u.serial);
        bad("runs",
            fmt::format("run {} recorded unit {}, not {}", id, fmt::join(serials, ", "), q.unit_serial));
      }
      check_link(*ours, samples, "runs");
      chosen.push_back({id, ours->stream});
    }
    return chosen;
  }
  const auto linked = units.runs_of_unit(q.unit_serial);  // newest first
  if (linked.empty())
    bad("unit_serial", fmt::format("no run in {} recorded this unit (name the runs)", q.db_path));
  for (auto it = linked.rbegin(); it != linked.rend(); ++it)
    if (sheet_needs(spec, it->procedure) && it->status == "completed" &&
        std::none_of(chosen.begin(), chosen.end(), [&](const auto& c) { return c.id == it->run_id; })) {
      check_link(*it, samples, "unit_serial");
      chosen.push_back({it->run_id, it->stream});
    }
  for (const auto& p : spec.procedures) {
    const bool any = std::any_of(linked.begin(), linked.end(),
                                 [&](const auto& r) { return r.procedure == p && r.status == "completed"; });
    if (!any)
      bad("unit_serial", fmt::format("the sheet {} needs a completed {} run of this unit and {} has none "
                                     "(name the runs)",
                                     spec.name, p, q.db_path));
  }
  return chosen;
}

std::vector<acceptance::RunInput> load_runs(const AcceptanceRequest& q,
                                            const std::vector<JudgedRun>& judged) {
  const acceptance::Spec& spec = q.spec;
  storage::RunStore store(q.db_path);
  std::vector<acceptance::RunInput> runs;
  std::set<std::int64_t> seen;
  for (const auto& [id, stream] : judged) {
    if (!seen.insert(id).second) bad("runs", fmt::format("run {} is listed twice", id));
    const auto run = store.get_run(id);
    if (!run) bad("runs", fmt::format("run {} not found in {}", id, q.db_path));
    if (!storage::is_final(run->status))
      bad("runs",
          fmt::format("run {} is {}: judge it once it has ended", id, storage::to_string(run->status)));
    if (!sheet_needs(spec, run->procedure))
      bad("runs", fmt::format("run {} is a {} run; the sheet {} needs {}", id, run->procedure, spec.name,
                              fmt::join(spec.procedures, ", ")));
    acceptance::RunInput in;
    in.id = id;
    in.procedure = run->procedure;
    in.status = std::string(storage::to_string(run->status));
    for (const auto& r : store.results(id, stream)) {
      try {
        in.results.push_back(pipelines::Result::from_json(r.result));
      } catch (const std::invalid_argument& e) {
        bad("runs",
            fmt::format("run {}: stored {} result (stream {}): {}", id, r.pipeline, stream, e.what()));
      }
    }
    runs.push_back(std::move(in));
  }
  for (const auto& p : spec.procedures) {
    const bool any = std::any_of(runs.begin(), runs.end(), [&](const auto& r) { return r.procedure == p; });
    if (!any) bad("runs", fmt::format("the sheet {} needs a {} run and none was given", spec.name, p));
  }
  return runs;
}

// The unit as the rig knows it (its ?ID replies, the units table), completed by the request.
acceptance::UnitIdentity unit_identity(const AcceptanceRequest& q, storage::UnitStore& units) {
  acceptance::UnitIdentity unit{q.unit_serial, std::nullopt, std::nullopt};
  if (const auto known = units.get_unit(q.unit_serial)) {
    if (!known->part_number.empty()) unit.part_number = known->part_number;
    if (!known->firmware.empty()) unit.firmware = known->firmware;
  }
  if (q.part_number && !q.part_number->empty()) {
    if (unit.part_number && *unit.part_number != *q.part_number)
      bad("part_number", fmt::format("unit {} reported part number {}, not {}", q.unit_serial,
                                     *unit.part_number, *q.part_number));
    unit.part_number = q.part_number;
  }
  if (q.firmware && !q.firmware->empty()) unit.firmware = q.firmware;
  const auto& pns = q.spec.part_numbers;
  if (unit.part_number && std::find(pns.begin(), pns.end(), *unit.part_number) == pns.end())
    bad("spec", fmt::format("part number {} of unit {}: the sheet {} applies to {}", *unit.part_number,
                            q.unit_serial, q.spec.name, fmt::join(pns, ", ")));
  return unit;
}

// A SpecError's message without its "spec: " prefix.
std::string without_prefix(const acceptance::SpecError& e) {
  const std::string w = e.what();
  return w.rfind("spec: ", 0) == 0 ? w.substr(6) : w;
}

bool is_sheet_name(const std::string& name) {
  if (name.empty() || name.size() > 128 || name.front() == '.') return false;
  return std::all_of(name.begin(), name.end(), [](char c) {
    return (c >= 'a' && c <= 'z') || (c >= 'A' && c <= 'Z') || (c >= '0' && c <= '9') || c == '_' ||
           c == '-' || c == '.';
  });
}

}  // namespace

OverdueEquipmentError::OverdueEquipmentError(std::vector<certificate::Equipment> items,
                                             const std::string& date)
    : AcceptanceInputError("equipment", fmt::format("calibration overdue on {}: {}; recalibrate it (or "
                                                    "correct the station's equipment list) before accepting",
                                                    date, certificate::describe_equipment(items))),
      items_(std::move(items)) {}

std::string utc_today() {
  const auto t = std::chrono::system_clock::to_time_t(std::chrono::system_clock::now());
  std::tm tm{};
  gmtime_r(&t, &tm);
  char buf[16];
  std::strftime(buf, sizeof buf, "%Y-%m-%d", &tm);
  return buf;
}

AcceptanceResult run_acceptance(const AcceptanceRequest& q) {
  if (q.unit_serial.empty()) bad("unit_serial", "the unit's serial number must not be empty");
  if (!std::filesystem::exists(q.db_path)) bad("db", "no database at " + q.db_path);
  const std::string date = q.date.empty() ? utc_today() : q.date;
  if (!certificate::is_iso_date(date)) bad("date", "must be a date YYYY-MM-DD (got '" + date + "')");
  // Every listed item is needed: one overdue refuses before anything is read or written.
  if (auto overdue = certificate::overdue_equipment(q.equipment, date); !overdue.empty())
    throw OverdueEquipmentError(std::move(overdue), date);
  storage::UnitStore units(q.db_path);
  const acceptance::UnitIdentity unit = unit_identity(q, units);
  const auto judged = select_runs(q, units);
  const auto runs = load_runs(q, judged);
  std::vector<std::int64_t> ids;
  json run_streams = json::array();  // which stream (unit) of each run the acceptance judged
  for (const auto& j : judged) {
    ids.push_back(j.id);
    run_streams.push_back({{"run", j.id}, {"stream", j.stream}});
  }
  const acceptance::Assessment a = acceptance::assess(q.spec, runs);
  json record = acceptance::make_record(q.spec, unit, ids, a, q.authorised_by);
  record["run_streams"] = std::move(run_streams);
  if (!q.authorised_token.empty()) record["authorised_token"] = q.authorised_token;
  json equipment = json::array();
  for (const auto& e : q.equipment) equipment.push_back(e.to_json());
  record["equipment"] = std::move(equipment);
  // Aggregate-initialised: every field is named here, none left to a default.
  const storage::NewAcceptance n{q.unit_serial,
                                 q.spec.name,
                                 q.spec.version,
                                 q.spec.sha256,
                                 q.spec.text,
                                 acceptance::to_string(q.spec.decision_rule),
                                 acceptance::to_string(a.outcome),
                                 ids,
                                 std::move(record),
                                 q.authorised_by};
  storage::AcceptanceStore store(q.db_path);
  return {store.add(n), a.outcome};
}

acceptance::Spec load_sheet_file(const std::string& path) {
  try {
    return acceptance::load_spec(path);
  } catch (const acceptance::SpecError& e) {
    bad("spec", e.what());
  }
}

acceptance::Spec load_sheet_by_name(const std::string& specs_dir, const std::string& name) {
  if (!is_sheet_name(name))
    bad("spec",
        fmt::format("'{}' is not a sheet name (1..128 of A-Z a-z 0-9 _ - ., not starting with .)", name));
  if (specs_dir.empty()) bad("spec", "this station has no specs directory (acceptance.specs_dir)");
  const auto path = std::filesystem::path(specs_dir) / (name + ".json");
  std::error_code ec;
  if (!std::filesystem::is_regular_file(path, ec)) {
    const auto names = sheet_names(specs_dir);
    bad("spec", fmt::format("no sheet '{}' in {} (it has: {})", name, specs_dir,
                            names.empty() ? std::string("none") : fmt::format("{}", fmt::join(names, ", "))));
  }
  try {
    return acceptance::load_spec(path.string());
  } catch (const acceptance::SpecError& e) {
    bad("spec", fmt::format("sheet {}: {}", name, without_prefix(e)));
  }
}

acceptance::Spec parse_sheet_json(const json& sheet) {
  if (!sheet.is_object()) bad("spec_sheet", "must be a JSON object (a specification sheet)");
  try {
    return acceptance::parse_spec(sheet.dump(2));
  } catch (const acceptance::SpecError& e) {
    // "spec: <path>: <message>" -> field spec_sheet.<path>, message <message>.
    std::string message = without_prefix(e);
    if (!e.path().empty() && message.rfind(e.path() + ": ", 0) == 0)
      message = message.substr(e.path().size() + 2);
    bad(e.path().empty() ? std::string("spec_sheet") : "spec_sheet." + e.path(), message);
  }
}

std::vector<std::string> sheet_names(const std::string& specs_dir) {
  std::vector<std::string> names;
  std::error_code ec;
  for (const auto& entry : std::filesystem::directory_iterator(specs_dir, ec))
    if (entry.is_regular_file() && entry.path().extension() == ".json")
      names.push_back(entry.path().stem().string());
  std::sort(names.begin(), names.end());
  return names;
}

}  // namespace fogrig::service
