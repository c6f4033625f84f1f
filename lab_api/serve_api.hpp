// The read API over the lab store (docs/lab.md "One API over the lab"): a web::Router over
// lab::LabReader, served by web::Server (`fogrig lab serve`). A library of its own so that
// fogrig::lab (the push and the daemon's uploader) does not link the HTTP stack.
//
// Routes (all GET; docs/api/lab-openapi.json, served at /api/v1/openapi.json): /api/v1/health,
// /api/v1/rigs, /api/v1/runs?rig=&status=&procedure=&limit=&before=,
// /api/v1/rigs/{rig}/runs/{id}[/segments|/events|/results|/streams|/samples],
// /api/v1/rigs/{rig}/runs/{id}/report.json|report.html|report.csv?stream=, /api/v1/units?rig=,
// /api/v1/units/{serial}, /api/v1/acceptances?rig=&unit=&outcome=&limit=,
// /api/v1/rigs/{rig}/acceptances/{id}, /api/v1/fleet?part=&requirement=&parameter=&rig=.
// A run's JSON, its segments, events, results, streams and decimated samples, a unit's entries,
// its runs, an acceptance's summary and its stored record are the rig's own (web/run_json.hpp,
// web/samples_json.hpp: the same serialisers, the same query checks) with "rig" added; the fleet
// is acceptance/fleet.hpp over the lab's acceptances (serve_units.cpp). A run's reports are
// web/report.hpp over the lab's copy (serve_reports.cpp): the rig's bytes, the rig in the
// filename (fogrig-<rig>-run-<id>.json, fogrig-<rig>-run-<id>-results.csv). The certificates a
// rig issued are its recorded bytes (serve_certificates.cpp: the lab never signs); a run's HDF5
// export is the rig's writer over the lab's copy (serve_export.cpp). The run list's pages are
// kept in memory until the store's runs change (options.cache: page_cache.hpp over
// lab/change_listener.hpp).
// Bad queries are 400 naming the field; an unknown rig, run, acceptance or unit 404 naming
// "rig", "id" or "serial"; the lab store unreachable 503 "lab_unavailable".
//
// With options.static_dir, every other path (not under /api/) is the operator page's files
// (web/static_files.hpp), whose JS learns from health's "mode": "lab" to use these routes and to
// show no control that changes anything.
//
// GET /metrics: the HTTP requests by route and status and their latency (web/metrics.hpp, as
// the daemon's), each rig's runs by status and its last upload, the run-list cache's hits and
// misses, the change listener's state and the store connections (docs/lab.md "Metrics").
//
// Auth: with options.auth.enabled every route under /api/ but health, and /metrics, need a viewer token
// (web/auth.hpp: 401 / 403 / 429 as the daemon's); health and the page's files are open, as the
// daemon's. Thread-safe: requests lease one of a few LabReader
// connections (opened on demand, at most options.connections; a broken one is dropped).
#pragma once

#include <cstddef>
#include <memory>
#include <string>
#include <vector>

#include "web/auth.hpp"
#include "web/router.hpp"

namespace fogrig::lab_api {

struct LabServeOptions {
  std::string conninfo;         // libpq connection string or URL of the lab store
  web::AuthOptions auth;        // disabled: every route open (loopback only: the CLI enforces it)
  std::size_t connections = 4;  // lab-store connections at most
  std::string version;          // reported by /health; empty = the build's
  // The operator page's files, served at / in read-only lab mode (GET /api/v1/health says
  // "mode": "lab"; docs/operator-page.md "Lab mode"); empty = no page.
  std::string static_dir;
  // The run list's pages kept in memory between changes of the store's runs (a LISTEN on the
  // store: lab/change_listener.hpp, lab_api/page_cache.hpp); false: every request reads the store.
  bool cache = true;
};

// A token file: {"tokens": [{"name": "...", "role": "viewer|operator|admin", "sha256": "<64 hex>"}]}
// (the daemon config's auth.tokens). Returns enabled options with those tokens. Throws
// std::invalid_argument naming the file and the field (e.g. "tokens[1].sha256").
web::AuthOptions load_token_file(const std::string& path);

class LabApi {
 public:
  // Connects once (a bad URL or a newer lab schema fails here: lab::LabError).
  explicit LabApi(LabServeOptions options);
  ~LabApi();
  LabApi(const LabApi&) = delete;
  LabApi& operator=(const LabApi&) = delete;

  // Never throws: errors are JSON error responses.
  web::Response handle(const web::Request& req) const;
  // For web::Server; the LabApi must outlive the server.
  web::Handler handler() const;
  std::vector<web::RouteInfo> routes() const;
  // docs/api/lab-openapi.json as compiled in (served at /api/v1/openapi.json).
  static const std::string& openapi_document();
  const std::string& lab_id() const;

 private:
  struct Impl;
  std::unique_ptr<Impl> impl_;
};

}  // namespace fogrig::lab_api
