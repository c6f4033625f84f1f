// fogrig runs [--db PATH] [--status S] [--procedure P] [--limit N] [--json]
#include <fmt/format.h>

#include <cstdio>
#include <filesystem>
#include <iostream>

#include "app/commands/registry.hpp"
#include "storage/run_store.hpp"

namespace fogrig::app {
namespace {

struct RunsOptions {
  std::string db = "fogrig.db";
  std::string status;
  std::string procedure;
  int limit = 50;
  bool json = false;
};

int list_runs(const RunsOptions& o) {
  if (!std::filesystem::exists(o.db)) throw CommandError("no database at " + o.db + " (give --db PATH)");
  storage::RunStore store(o.db);
  storage::RunFilter f;
  f.limit = o.limit;
  if (!o.procedure.empty()) f.procedure = o.procedure;
  if (!o.status.empty()) {
    try {
      f.status = storage::run_status_from_string(o.status);
    } catch (const std::invalid_argument& e) {
      throw CommandError(std::string("--status: ") + e.what());
    }
  }
  const auto runs = store.list_runs(f);
  if (o.json) {
    nlohmann::json a = nlohmann::json::array();
    for (const auto& r : runs)
      a.push_back({{"id", r.id},
                   {"procedure", r.procedure},
                   {"status", storage::to_string(r.status)},
                   {"created_at", r.created_at},
                   {"started_at", r.started_at},
                   {"ended_at", r.ended_at},
                   {"operator", r.operator_name},
                   {"reason", r.reason},
                   {"params", r.params}});
    std::cout << a.dump() << "\n";
    return 0;
  }
  std::cout << fmt::format("{:>5}  {:<20} {:<12} {:<24} {}\n", "id", "procedure", "status", "started",
                           "reason");
  for (const auto& r : runs)
    std::cout << fmt::format("{:>5}  {:<20} {:<12} {:<24} {}\n", r.id, r.procedure,
                             storage::to_string(r.status), r.started_at.empty() ? r.created_at : r.started_at,
                             r.reason);
  if (runs.empty()) std::cout << "(no runs)\n";
  return 0;
}

FOGRIG_COMMAND("runs", "List the runs stored in a database", [](CLI::App& sub) -> CommandAction {
  auto o = std::make_shared<RunsOptions>();
  sub.add_option("--db", o->db, "database file")->capture_default_str();
  sub.add_option("--status", o->status, "only runs with this status (running, completed, ...)");
  sub.add_option("--procedure", o->procedure, "only runs of this procedure");
  sub.add_option("--limit", o->limit, "at most this many (newest first)")
      ->check(CLI::Range(1, 1000))
      ->capture_default_str();
  sub.add_flag("--json", o->json, "print JSON");
  return [o] { return list_runs(*o); };
});

}  // namespace
}  // namespace fogrig::app
