// The fogrig HTTP/JSON API v1 as a pure request handler (no sockets): give it an ApiContext,
// call handle(request) or pass handler() to web::Server. The routes and JSON shapes are
// documented in docs/api/openapi.json (served at GET /api/v1/openapi.json) and docs/api.md.
//
// Storage: reads go through storage::RunStore / storage::SampleReader on ctx.db_path; the web
// layer never touches SQL. RunStore is not thread-safe, so each request leases a (RunStore,
// SampleReader) pair from a small pool (web/store_pool.hpp): concurrent requests on several io
// threads each get their own connection, idle pairs are reused.
//
// Hooks: the control endpoints exist only when their hook is set; an unset hook means the
// route is absent (404, or 405 where the path has other methods), never a fake success.
// Hooks are called on an io thread, concurrently across connections; they report bad input by
// throwing web::BadRequest (or std::invalid_argument -> 400), a wrong state by web::Conflict
// (409), a missing thing by web::NotFound; anything else is a 500.
#pragma once

#include <chrono>
#include <cstdint>
#include <functional>
#include <memory>
#include <nlohmann/json.hpp>
#include <optional>
#include <string>
#include <thread>
#include <vector>

#include "web/auth.hpp"
#include "web/live_hub.hpp"
#include "web/metrics.hpp"
#include "web/router.hpp"

namespace fogrig::storage {
class TokenStore;
class AuditStore;
}  // namespace fogrig::storage

namespace fogrig::web {

// The body of POST /api/v1/acceptances as the route checked it (docs/api.md "Acceptances").
// clang-tidy 14 flags the implicit members of an aggregate holding nlohmann::json; they do not throw.
// NOLINTNEXTLINE(bugprone-exception-escape)
struct AcceptanceSubmission {
  std::string unit_serial;         // non-empty
  std::string spec;                // a sheet name of the station; empty when spec_sheet is given
  nlohmann::json spec_sheet;       // an inline sheet (object), or null
  std::vector<std::int64_t> runs;  // empty = the unit's runs
  std::string authorised_by;       // may be empty
  std::string authorised_token;    // the name of the bearer token that posted it (empty: no auth)
};

// A certificate as served: its id (the file name), its media type and its bytes.
struct CertificateFile {
  std::string certificate_id;
  std::string content_type;
  std::string body;
};
// The response serving it: its bytes and media type, and Content-Disposition naming the file
// `<certificate id>.<format>` (attachment for JSON, inline for HTML and PDF).
Response certificate_response(CertificateFile file, const std::string& format);

struct ApiHooks {
  // POST /api/v1/runs {"procedure": name, "params": {...}, "operator": name?} -> 201 {"id"}.
  std::function<std::int64_t(const std::string& procedure, const nlohmann::json& params,
                             const std::string& operator_name)>
      start_run;
  // The same, for a body that may carry "unit_serial" (string) and "unit_serials" ({unit name:
  // serial}): `units` is {"unit_serial"?, "unit_serials"?} as given (the hook checks them against
  // the units on the rig and throws BadRequest naming the field). When set it serves every
  // POST /api/v1/runs; without it a body with either key is a 400.
  std::function<std::int64_t(const std::string& procedure, const nlohmann::json& params,
                             const std::string& operator_name, const nlohmann::json& units)>
      start_run_with_units;
  // GET /api/v1/units and /api/v1/units/{serial} are always served (from the database), and so
  // are GET /api/v1/acceptances and /api/v1/acceptances/{id}.
  // POST /api/v1/acceptances -> 201 with the returned acceptance record (judged and stored by
  // the hook; BadRequest naming the field, nothing stored, for bad input).
  std::function<nlohmann::json(const AcceptanceSubmission& submission)> accept;
  // GET /api/v1/specs -> {"specs": returned array}: the sheets POST /api/v1/acceptances can name
  // by "spec", sorted by name, each {name, sheet_name, version, description, part_numbers,
  // procedures, decision_rule, requirements} — or {name, error} for a file that does not load.
  std::function<nlohmann::json()> list_specs;
  // GET /api/v1/acceptances/{id}/certificate.json|.html|.pdf: the signed certificate issued now
  // in that format ("json", "html", "pdf"); NotFound naming "id" for an unknown acceptance.
  // The certificate is recorded as issued, and served again by the two hooks below.
  std::function<CertificateFile(std::int64_t acceptance, const std::string& format)> certificate;
  // GET /api/v1/acceptances/{id}/certificates -> {"certificates": returned array}: the
  // certificates issued of the acceptance, newest first, each {certificate_id, acceptance_id,
  // issued_at}. The route has checked that the acceptance exists (404 naming "id" otherwise).
  std::function<nlohmann::json(std::int64_t acceptance)> issued_certificates;
  // GET /api/v1/certificates/{certificate_id}.json|.html|.pdf: an issued certificate again, the
  // bytes it was issued as (no key needed); nullopt when none of that id was issued here.
  std::function<std::optional<CertificateFile>(const std::string& certificate_id, const std::string& format)>
      stored_certificate;
  // POST /api/v1/runs/{id}/pause|resume|stop|abort -> 202 {"id", "action"}.
  // GET /api/v1/fleet?part=&requirement=&parameter= -> the fleet report of a part number
  // (docs/acceptance.md "Fleet"); requirement and parameter are "" when not given. The route
  // checks that part is there; the hook throws BadRequest naming the field for nothing to show.
  std::function<nlohmann::json(const std::string& part, const std::string& requirement,
                               const std::string& parameter)>
      fleet;
  std::function<void(std::int64_t run, const std::string& action)> control_run;
  // POST /api/v1/runs/{id}/resume of a run whose stored status is `interrupted` (the daemon died
  // while it was active): continues it from its last completed step -> 202 {"id", "action":
  // "resume", "resumed": true}. Without this hook such a request is a 409. (A paused run is
  // resumed through control_run.)
  std::function<void(std::int64_t run)> resume_interrupted;
  // POST /api/v1/runs/{id}/prompt {"answer": "..."} -> 202 {"id", "answer"}.
  std::function<void(std::int64_t run, const std::string& answer)> answer_prompt;
  // GET /api/v1/rig -> the returned object (devices, link statistics).
  std::function<nlohmann::json()> rig_status;
  // GET /api/v1/procedures -> {"procedures": returned array} (catalogue with parameter schemas).
  std::function<nlohmann::json()> list_procedures;
  // GET /metrics: the daemon's own families in Prometheus text format (frames, CRC errors,
  // lost samples per unit, storage queue, commits), put before the API's (HTTP requests,
  // latency, runs by status, live clients). Unset: only the API's.
  std::function<std::string()> metrics;
};

struct ApiContext {
  std::string db_path;              // the run database (must exist or be creatable)
  std::string version;              // reported by /health; empty = the build's project version
  std::string static_dir;           // files served at GET / (index.html); empty = none
  std::size_t max_idle_stores = 4;  // idle store pairs kept open in the pool
  ApiHooks hooks;
  // Bearer tokens (web/auth.hpp, docs/api.md "Authorisation"); disabled by default. When
  // enabled: GET /api/v1/health and the static files are open; /api/v1/tokens and
  // /api/v1/audit need admin; other GET/HEAD requests need viewer, every other method operator.
  // The configured tokens are the seed; the database's `tokens` table (managed through
  // /api/v1/tokens and `fogrig token`) is consulted on every request as well.
  AuthOptions auth;
  // The audit trail records at most this many refused changing requests (401, 403, 429) per
  // client address in auth.failure_window; the rest are counted in one summary entry per address
  // and window (web/audit_cap.hpp, docs/api.md "Tokens, who am I, audit").
  std::size_t audit_refusals_per_window = 20;
  // GET /api/v1/live (server-sent events) streams what is published here; null = no route.
  std::shared_ptr<LiveHub> live;
};

class StorePool;
class AuditCap;

class Api {
 public:
  // Opens the database once (which migrates it); throws storage::StorageError on failure.
  explicit Api(ApiContext ctx);
  ~Api();
  Api(const Api&) = delete;
  Api& operator=(const Api&) = delete;

  // Thread-safe. Never throws: errors are JSON error responses. Checks the bearer token first
  // (401 with WWW-Authenticate: Bearer, 403 for a role too low, 429 with Retry-After).
  Response handle(const Request& req) const;
  // The text of GET /metrics.
  std::string metrics_text() const;
  // The role a request needs (nullopt: open).
  static std::optional<Role> required_role(const Request& req);
  // A Handler for web::Server that calls handle(); the Api must outlive the server.
  Handler handler() const;
  // Every (method, pattern) this Api serves (depends on the hooks set).
  std::vector<RouteInfo> routes() const;
  // The embedded OpenAPI 3.0 document (docs/api/openapi.json at build time).
  static const std::string& openapi_document();

 private:
  // The bearer check: a refusal (401/403/429), or nullopt with `d` naming who is allowed.
  std::optional<Response> authorise(const Request& req, AuthDecision& d) const;
  Response dispatch(const Request& req) const;

  ApiContext ctx_;
  std::chrono::steady_clock::time_point started_;
  std::unique_ptr<StorePool> stores_;
  std::unique_ptr<storage::TokenStore> tokens_;  // managed tokens (web/auth.hpp)
  std::unique_ptr<storage::AuditStore> audit_;   // every changing request (docs/api.md "Audit")
  std::unique_ptr<AuditCap> audit_cap_;          // bounds what a flood of refusals writes there
  std::unique_ptr<Authenticator> auth_;
  std::unique_ptr<HttpMetrics> http_metrics_;
  Router router_;
  // Reads the chunk summaries of the newest runs into the pool's cache in the background, so
  // their plots answer fast from the first request; last member: stopped and joined first.
  std::jthread warmer_;
};

}  // namespace fogrig::web
