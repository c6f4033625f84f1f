#include "web/api.hpp"

#include <fmt/format.h>

#include <algorithm>
#include <cctype>
#include <filesystem>

#include "storage/token_store.hpp"
#include "web/api_routes.hpp"
#include "web/static_files.hpp"
#include "web/store_pool.hpp"

#ifndef FOGRIG_VERSION
#define FOGRIG_VERSION "unknown"
#endif

namespace fogrig::web {

namespace detail {

storage::RunRecord require_run(storage::RunStore& runs, std::int64_t id) {
  auto run = runs.get_run(id);
  if (!run) throw NotFound(fmt::format("run {} does not exist", id), "id");
  return std::move(*run);
}

extern const char* const kOpenApiJson;  // generated from docs/api/openapi.json (web/CMakeLists.txt)

}  // namespace detail

const std::string& Api::openapi_document() {
  static const std::string doc(detail::kOpenApiJson);
  return doc;
}

Api::Api(ApiContext ctx)
    : ctx_(std::move(ctx)),
      started_(std::chrono::steady_clock::now()),
      stores_(std::make_unique<StorePool>(ctx_.db_path, ctx_.max_idle_stores)),
      tokens_(std::make_unique<storage::TokenStore>(ctx_.db_path)),
      audit_(std::make_unique<storage::AuditStore>(ctx_.db_path)),
      audit_cap_(std::make_unique<AuditCap>(
          AuditCap::Options{ctx_.audit_refusals_per_window,
                            std::max(ctx_.auth.failure_window, std::chrono::seconds(1)), 4096})),
      auth_(std::make_unique<Authenticator>(ctx_.auth, tokens_.get())),
      http_metrics_(std::make_unique<HttpMetrics>()) {
  if (ctx_.version.empty()) ctx_.version = FOGRIG_VERSION;
  { auto first = stores_->lease(); }  // open (and migrate) now: a bad path fails here, not per request

  const detail::ApiEnv env{&ctx_, stores_.get(), tokens_.get(), audit_.get(), started_};
  router_.add("GET", "/api/v1/health", [env](const Request& req, const PathParams&) {
    req.query.only_keys({});
    const auto up = std::chrono::duration<double>(std::chrono::steady_clock::now() - env.started).count();
    // The database file's name only: health is open to everyone, its directory is nobody's business.
    return Response::json({{"status", "ok"},
                           {"version", env.ctx->version},
                           {"uptime_s", up},
                           {"db", std::filesystem::path(env.ctx->db_path).filename().string()}});
  });
  router_.add("GET", "/api/v1/openapi.json", [](const Request&, const PathParams&) {
    return Response::text(openapi_document(), std::string(kJsonContentType));
  });
  if (ctx_.live) {
    router_.add("GET", "/api/v1/live", [hub = ctx_.live](const Request& req, const PathParams&) {
      req.query.only_keys({});
      Response r;
      r.content_type = "text/event-stream; charset=utf-8";
      r.headers["X-Accel-Buffering"] = "no";  // a reverse proxy must not buffer the stream
      r.stream = hub->subscribe();
      return r;
    });
  }
  router_.add("GET", "/metrics", [this](const Request& req, const PathParams&) {
    req.query.only_keys({});
    return Response::text(metrics_text(), "text/plain; version=0.0.4; charset=utf-8");
  });
  detail::add_run_routes(router_, env);
  detail::add_sample_routes(router_, env);
  detail::add_unit_routes(router_, env);
  detail::add_acceptance_routes(router_, env);
  detail::add_control_routes(router_, env);
  detail::add_token_routes(router_, env);
  if (!ctx_.static_dir.empty()) router_.set_fallback(static_files(ctx_.static_dir));
  warmer_ = std::jthread([pool = stores_.get()](const std::stop_token& stop) {
    try {
      auto stores = pool->lease();
      storage::RunFilter newest;
      newest.limit = 20;
      newest.summary = true;
      for (const auto& run : stores.runs().list_runs(newest))
        for (const auto& s : stores.samples().streams(run.id)) {
          if (stop.stop_requested()) return;
          stores.samples().stream(run.id, s.stream);  // reads its summaries into the cache
        }
    } catch (const std::exception&) {
      // Only a head start: a request reads what it needs itself and reports any error.
    }
  });
}

Api::~Api() {
  // The refusals still counted in open windows: their summaries, so none goes unaccounted.
  for (const auto& s : audit_cap_->take_all()) detail::record_suppressed(*audit_, s, audit_cap_->options());
}

std::optional<Role> Api::required_role(const Request& req) {
  const bool api = req.path.rfind("/api/", 0) == 0 || req.path == "/metrics";
  if (!api || req.path == "/api/v1/health") return std::nullopt;
  const auto under = [&](std::string_view prefix) {
    return req.path.rfind(prefix, 0) == 0 &&
           (req.path.size() == prefix.size() || req.path[prefix.size()] == '/');
  };
  if (under("/api/v1/tokens") || under("/api/v1/audit")) return Role::admin;
  const bool read = req.method == "GET" || req.method == "HEAD";
  return read ? Role::viewer : Role::operator_;
}

std::string Api::metrics_text() const {
  std::string out = ctx_.hooks.metrics ? ctx_.hooks.metrics() : std::string{};
  {
    std::vector<std::pair<PromLabels, double>> runs;
    auto stores = stores_->lease();
    const auto counts = stores.runs().count_by_status();
    for (std::size_t i = 0; i < counts.size(); ++i)
      runs.push_back({{{"status", std::string(storage::to_string(static_cast<storage::RunStatus>(i)))}},
                      static_cast<double>(counts[i])});
    prometheus_family(out, "fogrig_runs", "gauge", "Runs in the database by status", runs);
  }
  if (ctx_.live) {
    const auto ls = ctx_.live->stats();
    prometheus_family(out, "fogrig_live_clients", "gauge", "Clients of GET /api/v1/live",
                      {{{}, double(ls.subscribers)}});
    prometheus_family(out, "fogrig_live_events_total", "counter", "Events published to the live stream",
                      {{{}, double(ls.published)}});
    prometheus_family(out, "fogrig_live_dropped_total", "counter",
                      "Live events dropped from the queues of slow clients", {{{}, double(ls.dropped)}});
  }
  prometheus_family(out, "fogrig_auth_failures_total", "counter", "Requests with an invalid bearer token",
                    {{{}, double(auth_->failures())}});
  prometheus_family(
      out, "fogrig_uptime_seconds", "gauge", "Seconds since the API started",
      {{{}, std::chrono::duration<double>(std::chrono::steady_clock::now() - started_).count()}});
  http_metrics_->write(out);
  return out;
}

Response Api::handle(const Request& req) const {
  const auto t0 = std::chrono::steady_clock::now();
  AuthDecision d;
  Response resp;
  bool refused_by_auth = false;
  if (auto refused = authorise(req, d)) {
    resp = std::move(*refused);
    refused_by_auth = true;
  } else if (d.who.empty()) {
    resp = dispatch(req);
  } else {
    Request named = req;  // the handlers see who the token names (run operator, whoami, audit)
    named.auth_name = d.who;
    named.auth_role = d.role ? to_string(*d.role) : "";
    named.auth_source = d.source;
    resp = dispatch(named);
  }
  // The summaries of refusal windows that have ended go in first (cheap when none is pending).
  const auto now = AuditCap::Clock::now();
  for (const auto& s : audit_cap_->take_ended(now))
    detail::record_suppressed(*audit_, s, audit_cap_->options());
  if (detail::is_mutating(req.method) && req.path.rfind("/api/", 0) == 0) {
    std::vector<AuditCap::Suppressed> ended;
    if (!refused_by_auth || audit_cap_->admit(req.remote_address, now, ended))
      detail::record_audit(*audit_, req, d, resp);
    for (const auto& s : ended) detail::record_suppressed(*audit_, s, audit_cap_->options());
  }
  const auto route = router_.route_of(req);
  http_metrics_->observe(req.method, route.empty() ? "other" : route, resp.status,
                         std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count());
  return resp;
}

std::optional<Response> Api::authorise(const Request& req, AuthDecision& d) const {
  if (auth_->enabled()) {
    if (const auto role = required_role(req)) {
      const bool read = req.method == "GET" || req.method == "HEAD";
      d = auth_->check(req.header("Authorization"), req.remote_address, *role, read);
      switch (d.kind) {
        case AuthDecision::allowed:
          break;
        case AuthDecision::unauthorized: {
          Response r = error_response(401, "unauthorized", d.message);
          r.headers["WWW-Authenticate"] =
              req.header("Authorization").empty()
                  ? std::string(R"(Bearer realm="fogrig")")
                  : std::string(R"(Bearer realm="fogrig", error="invalid_token")");
          return r;
        }
        case AuthDecision::forbidden: {
          Response r = error_response(403, "forbidden", d.message);
          r.headers["WWW-Authenticate"] = R"(Bearer realm="fogrig", error="insufficient_scope")";
          return r;
        }
        case AuthDecision::rate_limited: {
          Response r = error_response(429, "too_many_requests", d.message);
          r.headers["Retry-After"] = std::to_string(d.retry_after.count());
          return r;
        }
      }
    }
  }
  return std::nullopt;
}

Response Api::dispatch(const Request& req) const {
  // A POST that a route takes must carry JSON (docs/api.md "Conventions"): a body needs
  // Content-Type: application/json, and any other declared type is refused even without a body.
  // Besides clear errors this keeps browsers' cross-site "simple requests" (forms, text/plain)
  // away from the control endpoints of a daemon without tokens.
  if (req.method == "POST" && !router_.route_of(req).empty()) {
    const auto it = req.headers.find("Content-Type");
    if (it != req.headers.end() || !req.body.empty()) {
      std::string type = it == req.headers.end() ? std::string{} : it->second.substr(0, it->second.find(';'));
      type.erase(std::remove_if(type.begin(), type.end(), [](unsigned char c) { return std::isspace(c); }),
                 type.end());
      std::transform(type.begin(), type.end(), type.begin(), [](unsigned char c) { return std::tolower(c); });
      const bool json =
          type == "application/json" || (type.rfind("application/", 0) == 0 && type.size() > 5 &&
                                         type.compare(type.size() - 5, 5, "+json") == 0);
      if (!json) {
        return error_response(
            415, "unsupported_media_type",
            it == req.headers.end()
                ? std::string("a request body needs Content-Type: application/json")
                : fmt::format("Content-Type must be application/json (got '{}')", it->second.substr(0, 100)),
            "Content-Type");
      }
    }
  }
  return router_.handle(req);
}

Handler Api::handler() const {
  return [this](const Request& req) { return handle(req); };
}

std::vector<RouteInfo> Api::routes() const { return router_.routes(); }

}  // namespace fogrig::web
