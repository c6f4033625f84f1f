// Internal to web/: the route groups of web::Api, one file each.
#pragma once

#include <chrono>
#include <string>

#include "storage/token_store.hpp"
#include "web/api.hpp"
#include "web/audit_cap.hpp"
#include "web/router.hpp"
#include "web/store_pool.hpp"

namespace fogrig::web::detail {

struct ApiEnv {
  const ApiContext* ctx = nullptr;
  StorePool* stores = nullptr;
  storage::TokenStore* tokens = nullptr;  // the database's managed tokens
  storage::AuditStore* audit = nullptr;   // the audit trail
  std::chrono::steady_clock::time_point started;
};

// The run as stored, or NotFound naming "id".
storage::RunRecord require_run(storage::RunStore& runs, std::int64_t id);

void add_run_routes(Router& r, const ApiEnv& env);     // api_runs.cpp
void add_sample_routes(Router& r, const ApiEnv& env);  // api_samples.cpp
void add_unit_routes(Router& r, const ApiEnv& env);    // api_units.cpp
// GET /api/v1/acceptances[/{id}] always; POST, /specs, /fleet and the certificates only with
// their hooks.
void add_acceptance_routes(Router& r, const ApiEnv& env);  // api_acceptances.cpp
// A unit's acceptances and the history of each requirement, for GET /api/v1/units/{serial}.
nlohmann::json unit_acceptances_json(storage::AcceptanceStore& store, const std::string& serial);
// GET /api/v1/whoami, GET|POST /api/v1/tokens, DELETE /api/v1/tokens/{name}, GET /api/v1/audit.
void add_token_routes(Router& r, const ApiEnv& env);  // api_tokens.cpp
// Appends one audit entry for a request that changes something (never throws: a failure is
// logged). `d` is the bearer check's decision (empty when auth is off).
void record_audit(storage::AuditStore& audit, const Request& req, const AuthDecision& d,
                  const Response& resp);
// Appends the summary entry of refusals the audit cap counted instead of recording (web/audit_cap.hpp;
// never throws).
void record_suppressed(storage::AuditStore& audit, const AuditCap::Suppressed& s, const AuditCap::Options& o);
// True for a method that may change something (anything but GET, HEAD and OPTIONS).
bool is_mutating(const std::string& method);
void add_control_routes(Router& r, const ApiEnv& env);  // api_control.cpp (only hooks that are set)

}  // namespace fogrig::web::detail
