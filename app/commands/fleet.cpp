// fogrig fleet --db DB --part P [--requirement R] [--parameter X] [--json]
//
// How a part's units spread, per requirement target, over each unit's latest acceptance
// (app/runtime/fleet_report.hpp, docs/acceptance.md "Fleet"): count, mean ± its standard error,
// standard deviation, the deviation net of the measurements' uncertainty, Cpk on it, and the
// units an individuals control chart flags. Exit 2 for a missing database or a part, requirement
// or parameter with nothing to show.
#include <fmt/format.h>

#include <filesystem>
#include <iostream>
#include <memory>

#include "app/commands/registry.hpp"
#include "app/runtime/fleet_report.hpp"

namespace fogrig::app {
namespace {

using nlohmann::json;

struct FleetOptions {
  std::string db = "fogrig.db";
  FleetQuery query;
  bool json = false;
};

std::string estimate_text(const json& e) {
  if (e.is_null()) return "—";
  return fmt::format("{:.4g} ± {:.2g}", e["value"].get<double>(), e["std_error"].get<double>());
}

std::string flagged_units(const json& t) {
  if (t["chart"].is_null()) return "";
  std::string out;
  for (const auto& i : t["chart"]["out_of_control"]) {
    if (!out.empty()) out += ", ";
    out += t["points"][i.get<std::size_t>()]["serial"].get<std::string>();
  }
  return out;
}

int show_fleet(const FleetOptions& o) {
  if (!std::filesystem::exists(o.db)) throw CommandError("no database at " + o.db + " (give --db PATH)");
  json report;
  try {
    report = fleet_report(o.db, o.query);
  } catch (const std::invalid_argument& e) {
    throw CommandError(std::string("--") + e.what());
  }
  if (o.json) {
    std::cout << report.dump() << "\n";
    return 0;
  }
  std::cout << fmt::format("part {}: {} units, {} acceptances\n", o.query.part, report["units"].size(),
                           report["acceptances"].get<std::size_t>());
  std::cout << fmt::format("{:<24} {:<12} {:<14} {:>3}  {:<22} {:<22} {:<22} {:<18} {}\n", "requirement",
                           "parameter", "unit", "n", "mean", "std dev", "net std dev", "Cpk",
                           "out of control");
  for (const auto& t : report["targets"]) {
    std::cout << fmt::format("{:<24} {:<12} {:<14} {:>3}  {:<22} {:<22} {:<22} {:<18} {}\n",
                             t["requirement"].get<std::string>(), t["parameter"].get<std::string>(),
                             t["unit"].get<std::string>(), t["count"].get<std::size_t>(),
                             estimate_text(t["mean"]), estimate_text(t["std_dev"]),
                             estimate_text(t["net_std_dev"]), estimate_text(t["cpk"]), flagged_units(t));
    for (const auto& n : t["notes"]) std::cout << "    note: " << n.get<std::string>() << "\n";
  }
  if (report["targets"].empty()) std::cout << "(no acceptance of these units yet)\n";
  return 0;
}

FOGRIG_COMMAND("fleet", "Fleet statistics of a part's units over their latest acceptances",
               [](CLI::App& sub) -> CommandAction {
                 auto o = std::make_shared<FleetOptions>();
                 sub.add_option("--db", o->db, "database file")->capture_default_str();
                 sub.add_option("--part", o->query.part, "the units' part number")->required();
                 sub.add_option("--requirement", o->query.requirement, "only this requirement id");
                 sub.add_option("--parameter", o->query.parameter, "only this parameter (e.g. sf_g2)");
                 sub.add_flag("--json", o->json, "print JSON");
                 return [o] { return show_fleet(*o); };
               });

}  // namespace
}  // namespace fogrig::app
