// fogrig units --db PATH [--serial S] [--json]: the units under test stored in a database
// (storage::UnitStore), or one unit with the runs that recorded it.
#include <fmt/format.h>

#include <filesystem>
#include <iostream>

#include "app/commands/registry.hpp"
#include "storage/unit_store.hpp"

namespace fogrig::app {
namespace {

struct UnitsOptions {
  std::string db = "fogrig.db";
  std::string serial;
  bool json = false;
};

nlohmann::json unit_json(const storage::UnitRecord& u) {
  return {{"serial", u.serial},       {"part_number", u.part_number},
          {"unit_type", u.unit_type}, {"hardware_revision", u.hardware_revision},
          {"firmware", u.firmware},   {"first_seen", u.first_seen},
          {"last_seen", u.last_seen}, {"run_count", u.runs}};
}

int show_unit(const storage::UnitStore& store, const UnitsOptions& o) {
  const auto u = store.get_unit(o.serial);
  if (!u) throw CommandError("--serial: unit " + o.serial + " is not in " + o.db);
  const auto runs = store.runs_of_unit(o.serial);
  if (o.json) {
    nlohmann::json j = unit_json(*u);
    j["runs"] = nlohmann::json::array();
    for (const auto& r : runs)
      j["runs"].push_back({{"run_id", r.run_id},
                           {"stream", r.stream},
                           {"unit_name", r.unit_name},
                           {"source", r.source},
                           {"procedure", r.procedure},
                           {"status", r.status},
                           {"created_at", r.created_at}});
    std::cout << j.dump() << "\n";
    return 0;
  }
  std::cout << fmt::format("unit {}: part {}, {} rev {}, firmware {}; first seen {}, last seen {}\n",
                           u->serial, u->part_number.empty() ? "?" : u->part_number,
                           u->unit_type.empty() ? "?" : u->unit_type,
                           u->hardware_revision.empty() ? "?" : u->hardware_revision,
                           u->firmware.empty() ? "?" : u->firmware, u->first_seen, u->last_seen);
  std::cout << fmt::format("{:>5}  {:>6}  {:<12} {:<20} {:<12} {}\n", "run", "stream", "unit", "procedure",
                           "status", "serial from");
  for (const auto& r : runs)
    std::cout << fmt::format("{:>5}  {:>6}  {:<12} {:<20} {:<12} {}\n", r.run_id, r.stream, r.unit_name,
                             r.procedure, r.status, r.source);
  if (runs.empty()) std::cout << "(no runs)\n";
  return 0;
}

int list_units(const UnitsOptions& o) {
  if (!std::filesystem::exists(o.db)) throw CommandError("no database at " + o.db + " (give --db PATH)");
  storage::UnitStore store(o.db);
  if (!o.serial.empty()) return show_unit(store, o);
  const auto units = store.list_units();
  if (o.json) {
    nlohmann::json a = nlohmann::json::array();
    for (const auto& u : units) a.push_back(unit_json(u));
    std::cout << a.dump() << "\n";
    return 0;
  }
  std::cout << fmt::format("{:<14} {:<14} {:<7} {:<5} {:<9} {:>5}  {}\n", "serial", "part", "type", "rev",
                           "firmware", "runs", "last seen");
  for (const auto& u : units)
    std::cout << fmt::format("{:<14} {:<14} {:<7} {:<5} {:<9} {:>5}  {}\n", u.serial, u.part_number,
                             u.unit_type, u.hardware_revision, u.firmware, u.runs, u.last_seen);
  if (units.empty()) std::cout << "(no units)\n";
  return 0;
}

FOGRIG_COMMAND("units", "List the units under test stored in a database", [](CLI::App& sub) -> CommandAction {
  auto o = std::make_shared<UnitsOptions>();
  sub.add_option("--db", o->db, "database file")->capture_default_str();
  sub.add_option("--serial", o->serial, "show this unit and the runs that recorded it");
  sub.add_flag("--json", o->json, "print JSON");
  return [o] { return list_units(*o); };
});

}  // namespace
}  // namespace fogrig::app
