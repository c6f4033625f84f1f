// fogrig lab push --db PATH --postgres URL --rig-id ID [--json]
// Pushes every run, segment, event, result, unit, acceptance and sample chunk of a rig database
// into the lab store (lab/push.hpp), once; a second push sends only what is new or changed.
#include <fmt/format.h>

#include <filesystem>
#include <iostream>
#include <nlohmann/json.hpp>

#include "app/commands/registry.hpp"
#include "lab/pg.hpp"
#include "lab/push.hpp"
#include "storage/database_lock.hpp"

namespace fogrig::app {
namespace {

static const bool lab_group =
    register_group("lab", "The lab store: every rig's runs in one PostgreSQL database");

struct LabPushOptions {
  std::string db = "fogrig.db";
  std::string postgres;
  std::string rig_id;
  bool json = false;
};

int lab_push(const LabPushOptions& o) {
  if (!std::filesystem::exists(o.db)) throw CommandError("no database at " + o.db + " (give --db PATH)");
  if (o.postgres.empty()) throw CommandError("--postgres: give the lab store's connection string or URL");
  lab::PushOptions opt;
  opt.rig_id = o.rig_id;
  try {
    storage::DatabaseLock lock(o.db, "fogrig lab push");  // a writing command: the upload position
    lab::LabPusher pusher(o.db, o.postgres, opt);
    const auto stats = pusher.push_all();
    const auto left = pusher.backlog();
    if (o.json) {
      nlohmann::json t = nlohmann::json::object();
      for (const auto& [name, c] : stats.tables) t[name] = {{"sent", c.sent}, {"written", c.written}};
      std::cout << nlohmann::json{{"lab_id", pusher.lab_id()},
                                  {"rig_id", o.rig_id},
                                  {"tables", t},
                                  {"chunk_bytes_sent", stats.chunk_bytes_sent},
                                  {"batches", stats.batches},
                                  {"backlog_rows", left.rows},
                                  {"backlog_chunk_bytes", left.chunk_bytes}}
                       .dump()
                << "\n";
      return 0;
    }
    std::cout << fmt::format("pushed {} as rig '{}' to lab {} in {} batch(es)\n", o.db, o.rig_id,
                             pusher.lab_id(), stats.batches);
    std::cout << fmt::format("  {:<14} {:>10} {:>10}\n", "table", "sent", "written");
    for (const auto& [name, c] : stats.tables)
      std::cout << fmt::format("  {:<14} {:>10} {:>10}\n", name, c.sent, c.written);
    std::cout << fmt::format("  chunk bytes sent: {}\n", stats.chunk_bytes_sent);
    std::cout << fmt::format("backlog: {} rows, {} chunk bytes\n", left.rows, left.chunk_bytes);
    return 0;
  } catch (const storage::DatabaseBusyError& e) {
    throw CommandError(e.what());
  } catch (const std::invalid_argument& e) {
    throw CommandError(fmt::format("--rig-id: {}", e.what()));
  } catch (const lab::LabError& e) {
    throw CommandError(e.what());
  }
}

FOGRIG_COMMAND("lab/push", "Push a rig database into the lab store (PostgreSQL), once",
               [](CLI::App& sub) -> CommandAction {
                 auto o = std::make_shared<LabPushOptions>();
                 sub.add_option("--db", o->db, "database file")->capture_default_str();
                 sub.add_option("--postgres", o->postgres,
                                "the lab store: a libpq connection string or postgresql:// URL")
                     ->required();
                 sub.add_option("--rig-id", o->rig_id,
                                "this rig's id in the lab (A-Z a-z 0-9 . _ -, at most 64)")
                     ->required();
                 sub.add_flag("--json", o->json, "print JSON");
                 return [o] { return lab_push(*o); };
               });

}  // namespace
}  // namespace fogrig::app
