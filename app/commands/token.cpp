// fogrig token add|list|revoke --db PATH: the bearer tokens kept in a run database
// (storage::TokenStore; docs/daemon.md "Tokens"). The daemon consults the table on every
// request, so a change works from the next request without a restart.
//
// These commands write beside a running daemon on purpose and take no storage::DatabaseLock:
// tokens are not run data (the lock guards one writer of runs and samples), a token change is
// one small SQLite transaction that SQLite serialises with the daemon's writers (WAL, busy
// timeout), and refusing would leave an operator who lost the only admin token with no way in
// short of stopping the rig.
#include <fmt/format.h>

#include <array>
#include <filesystem>
#include <fstream>
#include <iostream>
#include <memory>

#include "app/commands/registry.hpp"
#include "app/runtime/daemon.hpp"
#include "core/sha256.hpp"
#include "storage/database.hpp"
#include "storage/token_store.hpp"
#include "web/auth.hpp"

namespace fogrig::app {
namespace {

void token_require_db(const std::string& db) {
  if (!std::filesystem::exists(db)) throw CommandError("--db: no database at " + db);
}

int token_add(const std::string& db, const std::string& name, const std::string& role,
              const std::string& expires) {
  try {
    web::role_from_string(role);
  } catch (const std::invalid_argument& e) {
    throw CommandError(std::string("--role: ") + e.what());
  }
  std::string until;
  try {
    until = storage::normalize_expiry(expires);
  } catch (const std::invalid_argument& e) {
    throw CommandError(std::string("--expires: ") + e.what());
  }
  if (!until.empty() && until <= storage::utc_now_iso())
    throw CommandError("--expires: " + expires + " is in the past");
  const std::string secret = web::new_token_secret();
  const auto digest = core::sha256(secret);
  storage::TokenStore store(db);
  try {
    store.add(name, role, core::to_hex(digest.data(), digest.size()), until, "cli");
  } catch (const std::invalid_argument& e) {
    throw CommandError(std::string("--name: ") + e.what());
  } catch (const storage::StorageError& e) {
    if (e.kind() == storage::StorageErrorKind::constraint)
      throw CommandError("--name: a token named '" + name + "' already exists in " + db);
    throw;
  }
  std::cerr << fmt::format("token {} ({}) added to {}{}; its secret, shown only now:\n", name, role, db,
                           until.empty() ? "" : ", expires " + until);
  std::cout << secret << "\n";
  return 0;
}

nlohmann::json token_config_entries(const std::string& config_path) {
  nlohmann::json out = nlohmann::json::array();
  if (config_path.empty()) return out;
  std::ifstream in(config_path);
  if (!in) throw CommandError("--config: cannot read " + config_path);
  nlohmann::json config;
  try {
    config = nlohmann::json::parse(in);
  } catch (const nlohmann::json::exception& e) {
    throw CommandError("--config: " + config_path + " is not valid JSON: " + e.what());
  }
  const auto options = DaemonOptions::from_json(config);
  for (const auto& t : options.auth.tokens)
    out.push_back({{"name", t.name},
                   {"role", web::to_string(t.role)},
                   {"source", "config"},
                   {"state", "active"},
                   {"created_at", ""},
                   {"expires_at", ""},
                   {"revoked_at", ""}});
  return out;
}

int token_list(const std::string& db, const std::string& config_path, bool json) {
  token_require_db(db);
  nlohmann::json list = token_config_entries(config_path);
  storage::TokenStore store(db);
  const std::string now = storage::utc_now_iso();
  for (const auto& t : store.list())
    list.push_back({{"name", t.name},
                    {"role", t.role},
                    {"source", "database"},
                    {"state", storage::token_state(t, now)},
                    {"created_at", t.created_at},
                    {"expires_at", t.expires_at},
                    {"revoked_at", t.revoked_at}});
  if (json) {
    std::cout << nlohmann::json{{"tokens", list}}.dump() << "\n";
    return 0;
  }
  const auto dash = [](const nlohmann::json& v) {
    const auto s = v.get<std::string>();
    return s.empty() ? std::string("-") : s;
  };
  std::cout << fmt::format("{:<24} {:<9} {:<9} {:<8} {:<25} {:<25} {}\n", "name", "role", "source", "state",
                           "created", "expires", "revoked");
  for (const auto& t : list)
    std::cout << fmt::format("{:<24} {:<9} {:<9} {:<8} {:<25} {:<25} {}\n", t["name"].get<std::string>(),
                             t["role"].get<std::string>(), t["source"].get<std::string>(),
                             t["state"].get<std::string>(), dash(t["created_at"]), dash(t["expires_at"]),
                             dash(t["revoked_at"]));
  if (list.empty()) std::cout << "(no tokens)\n";
  if (config_path.empty())
    std::cout << "(tokens of the daemon config are not listed: give --config FILE; they cannot be revoked "
                 "at run time)\n";
  else
    std::cout << "(config tokens are read-only: they cannot be revoked at run time)\n";
  return 0;
}

int token_revoke(const std::string& db, const std::string& name) {
  token_require_db(db);
  storage::TokenStore store(db);
  if (!store.revoke(name))
    throw CommandError("no token named '" + name + "' in " + db +
                       " (a token of the daemon config cannot be revoked here: remove it from the config)");
  std::cout << fmt::format("token {} revoked at {}\n", name, store.find_by_name(name)->revoked_at);
  return 0;
}

const bool kTokenGroup =
    register_group("token", "Bearer tokens kept in the run database (add, list, revoke)");

CommandAction token_setup_add(CLI::App& sub) {
  auto o = std::make_shared<std::array<std::string, 4>>();  // db, name, role, expires
  (*o)[0] = "fogrig.db";
  sub.add_option("--db", (*o)[0], "run database (the daemon's)")->capture_default_str();
  sub.add_option("--name", (*o)[1], "token name (A-Z a-z 0-9 . _ @ -, at most 64)")->required();
  sub.add_option("--role", (*o)[2], "viewer | operator | admin")->required();
  sub.add_option("--expires", (*o)[3],
                 "YYYY-MM-DD (stops working at 00:00 UTC that day) or YYYY-MM-DDTHH:MM:SSZ");
  return [o] { return token_add((*o)[0], (*o)[1], (*o)[2], (*o)[3]); };
}

CommandAction token_setup_list(CLI::App& sub) {
  auto db = std::make_shared<std::string>("fogrig.db");
  auto config = std::make_shared<std::string>();
  auto json = std::make_shared<bool>(false);
  sub.add_option("--db", *db, "run database (the daemon's)")->capture_default_str();
  sub.add_option("--config", *config, "the daemon config, to list its tokens too (source config)");
  sub.add_flag("--json", *json, "one JSON object {tokens: [...]}");
  return [db, config, json] { return token_list(*db, *config, *json); };
}

CommandAction token_setup_revoke(CLI::App& sub) {
  auto db = std::make_shared<std::string>("fogrig.db");
  auto name = std::make_shared<std::string>();
  sub.add_option("--db", *db, "run database (the daemon's)")->capture_default_str();
  sub.add_option("name", *name, "the token's name")->required();
  return [db, name] { return token_revoke(*db, *name); };
}

}  // namespace

FOGRIG_COMMAND("token/add", "Add a token to the database and print its secret once", token_setup_add);
FOGRIG_COMMAND("token/list", "List the tokens (never their secrets or hashes)", token_setup_list);
FOGRIG_COMMAND("token/revoke", "Revoke a database token (from the next request on)", token_setup_revoke);

}  // namespace fogrig::app
