#include "lab_api/serve_api.hpp"

#include <fmt/format.h>
#include <spdlog/spdlog.h>

#include <chrono>
#include <nlohmann/json.hpp>

#include "lab/change_listener.hpp"
#include "lab/lab_schema.hpp"
#include "lab_api/page_cache.hpp"
#include "lab_api/serve_routes.hpp"
#include "web/http.hpp"
#include "web/metrics.hpp"
#include "web/run_json.hpp"
#include "web/samples_json.hpp"
#include "web/static_files.hpp"

namespace fogrig::lab_api {
namespace detail {
extern const char* const
    kLabOpenApiJson;  // generated from docs/api/lab-openapi.json (lab_api/CMakeLists.txt)
}  // namespace detail
namespace {

using nlohmann::json;
using web::BadRequest;
using web::NotFound;
using web::PathParams;
using web::Request;
using web::Response;

using detail::kMaxId;
using detail::ReaderPool;
using detail::require_run;
using detail::rig_param;
using detail::rig_query;

// The cursor across rigs: "<created_at>,<rig>,<id>" of the last run of the previous page.
lab::LabRunFilter::Cursor cursor_param(const std::string& s) {
  const auto a = s.find(','), b = s.rfind(',');
  lab::LabRunFilter::Cursor c;
  bool ok = a != std::string::npos && b != a;
  if (ok) {
    c.created_at = s.substr(0, a);
    c.rig_id = s.substr(a + 1, b - a - 1);
    try {
      std::size_t used = 0;
      c.id = std::stoll(s.substr(b + 1), &used);
      ok = used == s.size() - b - 1 && c.id >= 1;
      lab::check_rig_id(c.rig_id);
    } catch (const std::exception&) {
      ok = false;
    }
  }
  if (!ok)
    throw BadRequest(
        "before must be the next_before of the previous page: '<created_at>,<rig>,<id>' (or a run id with "
        "rig=)",
        "before");
  return c;
}

// A JSON string as nlohmann's dump() writes it: printable ASCII is copied, anything else (an
// escape, a control or a non-ASCII character) is left to nlohmann itself.
void append_string(std::string& out, const std::string& s) {
  for (const char ch : s) {
    const auto c = static_cast<unsigned char>(ch);
    if (c < 0x20 || c >= 0x80 || c == '"' || c == '\\') {
      out += json(s).dump(-1, ' ', false, json::error_handler_t::replace);  // as Response::json
      return;
    }
  }
  out += '"';
  out += s;
  out += '"';
}

// One page of the run list, written directly: the entries of web::run_summary_json plus "rig"
// with their keys in nlohmann's order (sorted), and each run's progress spliced in as the rig
// stored it (its dump(): a parse and dump give the same bytes; checked to be JSON). The same
// bytes as building the page as a DOM and dumping it, without the DOM's allocations (the DOM
// path took 1.8 ms of CPU per 100-run page, the serve's main cost under load; docs/lab.md
// "Performance").
std::string runs_page(const std::vector<lab::LabRunSummaryRow>& rows, const json& next_before) {
  std::string out = "{\"next_before\":" + next_before.dump() + ",\"runs\":[";
  out.reserve(out.size() + rows.size() * 320);
  auto time_or_null = [&](const std::string& t) {
    if (t.empty())
      out += "null";
    else
      append_string(out, t);
  };
  for (std::size_t i = 0; i < rows.size(); ++i) {
    const auto& r = rows[i];
    if (!json::accept(r.progress_json))
      throw storage::StorageError(
          fmt::format("lab store: stored JSON of column 'runs.progress' is invalid (rig '{}', run {})",
                      r.rig_id, r.id),
          storage::StorageErrorKind::corrupt);
    out += i ? ",{\"created_at\":" : "{\"created_at\":";
    append_string(out, r.created_at);
    out += ",\"ended_at\":";
    time_or_null(r.ended_at);
    out += ",\"id\":" + std::to_string(r.id) + ",\"operator_name\":";
    append_string(out, r.operator_name);
    out += ",\"procedure\":";
    append_string(out, r.procedure);
    out += ",\"progress\":";
    out += r.progress_json;
    out += ",\"reason\":";
    append_string(out, r.reason);
    out += ",\"rig\":";
    append_string(out, r.rig_id);
    out += r.simulated ? ",\"simulated\":true,\"started_at\":" : ",\"simulated\":false,\"started_at\":";
    time_or_null(r.started_at);
    out += ",\"status\":";
    append_string(out, r.status);
    out += '}';
  }
  out += "]}";
  return out;
}

}  // namespace

struct LabApi::Impl {
  explicit Impl(LabServeOptions o) : opt(std::move(o)), pool(opt.conninfo, opt.connections), auth(opt.auth) {
    lab::LabReader first(opt.conninfo);  // connects (and checks the schema) now: a bad URL fails here
    lab::PgConnection pg(opt.conninfo);
    lab_uuid = lab::lab_id(pg);
    if (opt.version.empty()) opt.version = FOGRIG_VERSION;
    if (opt.cache) {
      listener = std::make_unique<lab::LabChangeListener>(opt.conninfo);
      run_pages = std::make_unique<PageCache>(listener.get(), PageCache::Options{});
      // The cache from the first request when the store answers at once (else: when it does).
      listener->wait_listening(std::chrono::seconds(2));
    }
    add_routes();
    if (!opt.static_dir.empty()) router.set_fallback(web::static_files(opt.static_dir));
  }
  void add_routes();
  web::Response answer(const web::Request& req) const;  // LabApi::handle less its metrics
  std::string metrics_text() const;

  LabServeOptions opt;
  mutable ReaderPool pool;
  mutable web::Authenticator auth;
  web::Router router;
  std::string lab_uuid;
  std::unique_ptr<lab::LabChangeListener> listener;  // with opt.cache
  std::unique_ptr<PageCache> run_pages;              // with opt.cache: the run list's
  mutable web::HttpMetrics http_metrics;
  std::chrono::steady_clock::time_point started = std::chrono::steady_clock::now();
};

void LabApi::Impl::add_routes() {
  router.add("GET", "/api/v1/health", [this](const Request& req, const PathParams&) {
    req.query.only_keys({});
    const auto up = std::chrono::duration<double>(std::chrono::steady_clock::now() - started).count();
    return Response::json({{"status", "ok"},
                           {"version", opt.version},
                           {"uptime_s", up},
                           {"lab_id", lab_uuid},
                           {"mode", "lab"}});
  });
  router.add("GET", "/api/v1/rigs", [this](const Request& req, const PathParams&) {
    req.query.only_keys({});
    const auto rigs = pool.with([](const lab::LabReader& r) { return r.rigs(); });
    json list = json::array();
    for (const auto& g : rigs)
      list.push_back({{"rig", g.rig_id},
                      {"runs", g.runs},
                      {"last_upload", g.last_upload.empty() ? json() : json(g.last_upload)}});
    return Response::json({{"rigs", list}});
  });
  router.add("GET", "/api/v1/runs", [this](const Request& req, const PathParams&) {
    const auto& q = req.query;
    q.only_keys({"rig", "status", "procedure", "q", "limit", "before"});
    lab::LabRunFilter f;
    if (auto rig = rig_query(q)) {
      f.rig = std::move(*rig);
      f.before_id = q.opt_integer("before", 1, kMaxId);
    } else if (auto before = q.get("before")) {
      f.before = cursor_param(*before);
    }
    f.status = web::run_status_param(q);
    f.procedure = q.get("procedure");
    if (auto text = q.get("q")) {
      if (text->size() > 200)
        throw BadRequest(fmt::format("q must be at most 200 characters (got {})", text->size()), "q");
      f.text = std::move(*text);
    }
    f.limit = static_cast<int>(q.integer("limit", 1, 1000, 100));
    const auto page = [&] {
      return pool.with([&](const lab::LabReader& r) {
        if (f.rig) detail::require_rig(r, *f.rig);
        const auto runs = r.list_run_summaries(f);
        // As the rig's: next_before only when a run is behind this page.
        json next;
        if (runs.more) {
          const auto& last = runs.rows.back();
          next = f.rig ? json(last.id) : json(fmt::format("{},{},{}", last.created_at, last.rig_id, last.id));
        }
        return runs_page(runs.rows, next);
      });
    };
    // The filter, each field length-prefixed: unambiguous whatever bytes the texts hold.
    std::string key;
    const auto field = [&](const std::optional<std::string>& v) {
      key += v ? fmt::format("{}:{};", v->size(), *v) : std::string("~;");
    };
    field(f.rig);
    field(f.status ? std::optional<std::string>(storage::to_string(*f.status)) : std::nullopt);
    field(f.procedure);
    field(f.text);
    field(std::to_string(f.limit));
    field(f.before ? std::optional<std::string>(f.before->created_at) : std::nullopt);
    field(f.before ? std::optional<std::string>(f.before->rig_id) : std::nullopt);
    field(f.before ? std::optional<std::string>(std::to_string(f.before->id)) : std::nullopt);
    field(f.before_id ? std::optional<std::string>(std::to_string(*f.before_id)) : std::nullopt);
    return Response::text(run_pages ? run_pages->get(key, page) : page(), std::string(web::kJsonContentType));
  });

  router.add("GET", "/api/v1/units", [this](const Request& req, const PathParams&) {
    req.query.only_keys({"rig"});
    const std::optional<std::string> rig = rig_query(req.query);
    const auto units = pool.with([&](const lab::LabReader& r) {
      if (rig) detail::require_rig(r, *rig);
      return r.units(rig);
    });
    json list = json::array();
    for (const auto& u : units) {
      json j = web::unit_json(u.unit);
      j["rig"] = u.rig_id;
      list.push_back(std::move(j));
    }
    return Response::json({{"units", list}});
  });
  detail::add_unit_routes(router, pool);
  detail::add_report_routes(router, pool);
  detail::add_certificate_routes(router, pool);
  detail::add_export_routes(router, pool, opt.conninfo);
  router.add("GET", "/metrics", [this](const Request& req, const PathParams&) {
    req.query.only_keys({});
    return Response::text(metrics_text(), "text/plain; version=0.0.4; charset=utf-8");
  });
  router.add("GET", "/api/v1/openapi.json", [](const Request& req, const PathParams&) {
    req.query.only_keys({});
    return Response::text(openapi_document(), std::string(web::kJsonContentType));
  });

  const std::string base = "/api/v1/rigs/{rig}/runs/{id}";
  router.add("GET", base, [this](const Request& req, const PathParams& p) {
    req.query.only_keys({});
    const auto rig = rig_param(p);
    const auto id = p.id("id");
    json j = web::run_json(pool.with([&](const lab::LabReader& r) { return require_run(r, rig, id); }));
    j["rig"] = rig;
    return Response::json(j);
  });
  router.add("GET", base + "/segments", [this](const Request& req, const PathParams& p) {
    req.query.only_keys({});
    const auto rig = rig_param(p);
    const auto id = p.id("id");
    const auto segs = pool.with([&](const lab::LabReader& r) {
      require_run(r, rig, id);
      return r.segments(rig, id);
    });
    json list = json::array();
    for (const auto& s : segs) list.push_back(web::segment_json(s));
    return Response::json({{"run", id}, {"segments", list}, {"rig", rig}});
  });
  router.add("GET", base + "/events", [this](const Request& req, const PathParams& p) {
    req.query.only_keys({"after", "limit"});
    const auto rig = rig_param(p);
    const auto id = p.id("id");
    const auto after = req.query.integer("after", 0, kMaxId, 0);
    const auto limit = static_cast<int>(req.query.integer("limit", 1, 10000, 1000));
    const auto events = pool.with([&](const lab::LabReader& r) {
      require_run(r, rig, id);
      return r.events(rig, id, after, limit);
    });
    json list = json::array();
    for (const auto& e : events) list.push_back(web::event_json(e));
    return Response::json({{"run", id},
                           {"events", list},
                           {"last_id", events.empty() ? after : events.back().id},
                           {"rig", rig}});
  });
  router.add("GET", base + "/results", [this](const Request& req, const PathParams& p) {
    req.query.only_keys({"stream"});
    const auto rig = rig_param(p);
    const auto id = p.id("id");
    const auto stream = req.query.opt_integer("stream", 0, 1000);
    const auto results = pool.with([&](const lab::LabReader& r) {
      require_run(r, rig, id);
      return r.results(rig, id, stream ? std::optional<int>(static_cast<int>(*stream)) : std::nullopt);
    });
    json list = json::array();
    for (const auto& res : results) list.push_back(web::result_json(res));
    return Response::json({{"run", id}, {"results", list}, {"rig", rig}});
  });
  router.add("GET", base + "/streams", [this](const Request& req, const PathParams& p) {
    req.query.only_keys({});
    const auto rig = rig_param(p);
    const auto id = p.id("id");
    const auto streams = pool.with([&](const lab::LabReader& r) {
      require_run(r, rig, id);
      return r.streams(rig, id);
    });
    json list = json::array();
    for (const auto& s : streams) list.push_back(web::stream_json(s));
    return Response::json({{"run", id}, {"streams", list}, {"rig", rig}});
  });
  router.add("GET", base + "/samples", [this](const Request& req, const PathParams& p) {
    const auto sq = web::parse_samples_query(req.query);
    const auto rig = rig_param(p);
    const auto id = p.id("id");
    json j = pool.with([&](const lab::LabReader& r) {
      require_run(r, rig, id);
      const auto info = r.stream(rig, id, sq.stream);
      if (!info)
        throw NotFound(fmt::format("run {} of rig '{}' has no stream {}", id, rig, sq.stream), "stream");
      return web::samples_json(id, req.query, sq, *info,
                               [&](const std::string& channel, std::int64_t from, std::int64_t to, int n) {
                                 return r.decimate(rig, id, sq.stream, channel, from, to, n);
                               });
    });
    j["rig"] = rig;
    return Response::json(j);
  });
}

LabApi::LabApi(LabServeOptions options) : impl_(std::make_unique<Impl>(std::move(options))) {}
LabApi::~LabApi() = default;

std::string LabApi::Impl::metrics_text() const {
  using web::prometheus_family;
  using web::PromLabels;
  std::string out;
  const auto one = [&](const char* name, const char* type, const char* help, double v) {
    prometheus_family(out, name, type, help, {{{}, v}});
  };
  std::vector<lab::RigMetrics> rigs;
  bool store_up = true;
  try {
    rigs = pool.with([](const lab::LabReader& r) { return r.rig_metrics(); });
  } catch (const detail::Unavailable&) {
    store_up = false;  // the serve's own families still tell what it saw
  }
  one("fogrig_lab_store_up", "gauge", "1 when the lab store answered this scrape", store_up ? 1 : 0);
  std::vector<std::pair<PromLabels, double>> runs, uploads;
  for (const auto& m : rigs) {
    for (std::size_t i = 0; i < m.runs.size(); ++i)
      runs.push_back({{{"rig", m.rig_id},
                       {"status", std::string(storage::to_string(static_cast<storage::RunStatus>(i)))}},
                      static_cast<double>(m.runs[i])});
    if (m.last_upload_unix_s)
      uploads.push_back({{{"rig", m.rig_id}}, static_cast<double>(*m.last_upload_unix_s)});
  }
  prometheus_family(out, "fogrig_lab_runs", "gauge", "Runs in the lab store by rig and status", runs);
  prometheus_family(out, "fogrig_lab_rig_last_upload_timestamp_seconds", "gauge",
                    "Unix time of the rig's last upload batch the lab store committed", uploads);
  const auto [open, idle] = pool.counts();
  one("fogrig_lab_serve_store_connections", "gauge", "Lab-store connections open (leased or idle)",
      static_cast<double>(open));
  one("fogrig_lab_serve_store_connections_idle", "gauge", "Lab-store connections idle",
      static_cast<double>(idle));
  const auto ls = listener ? listener->status() : lab::LabChangeListener::Status{};
  const auto cs = run_pages ? run_pages->stats() : PageCache::Stats{};
  one("fogrig_lab_serve_change_listener_up", "gauge",
      "1 while lab serve listens for changes of the runs (the run-list cache works only then)",
      ls.listening ? 1 : 0);
  one("fogrig_lab_serve_change_notifications_total", "counter", "Notifications of changed runs received",
      static_cast<double>(ls.notifications));
  one("fogrig_lab_serve_change_listener_connections_total", "counter",
      "Connections of the change listener put in place (the first and every reconnection)",
      static_cast<double>(ls.connections));
  one("fogrig_lab_serve_run_list_cache_hits_total", "counter", "Run-list pages served from memory",
      static_cast<double>(cs.hits));
  one("fogrig_lab_serve_run_list_cache_misses_total", "counter", "Run-list pages read from the lab store",
      static_cast<double>(cs.misses));
  one("fogrig_lab_serve_run_list_cache_pages", "gauge", "Run-list pages kept in memory",
      static_cast<double>(cs.pages));
  http_metrics.write(out);
  return out;
}

web::Response LabApi::handle(const web::Request& req) const {
  const auto t0 = std::chrono::steady_clock::now();
  Response resp = impl_->answer(req);
  const auto route = impl_->router.route_of(req);
  impl_->http_metrics.observe(req.method, route.empty() ? "other" : route, resp.status,
                              std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count());
  return resp;
}

web::Response LabApi::Impl::answer(const web::Request& req) const {
  // As the daemon's (web::Api::required_role): health and the page's files are open.
  const bool api = req.path.rfind("/api/", 0) == 0 || req.path == "/metrics";
  if (auth.enabled() && api && req.path != "/api/v1/health") {
    const bool read = req.method == "GET" || req.method == "HEAD";
    const auto d = auth.check(req.header("Authorization"), req.remote_address, web::Role::viewer, read);
    switch (d.kind) {
      case web::AuthDecision::allowed:
        break;
      case web::AuthDecision::unauthorized: {
        Response r = web::error_response(401, "unauthorized", d.message);
        r.headers["WWW-Authenticate"] = req.header("Authorization").empty()
                                            ? std::string(R"(Bearer realm="fogrig")")
                                            : std::string(R"(Bearer realm="fogrig", error="invalid_token")");
        return r;
      }
      case web::AuthDecision::forbidden: {
        Response r = web::error_response(403, "forbidden", d.message);
        r.headers["WWW-Authenticate"] = R"(Bearer realm="fogrig", error="insufficient_scope")";
        return r;
      }
      case web::AuthDecision::rate_limited: {
        Response r = web::error_response(429, "too_many_requests", d.message);
        r.headers["Retry-After"] = std::to_string(d.retry_after.count());
        return r;
      }
    }
  }
  return router.handle(req);
}

web::Handler LabApi::handler() const {
  return [this](const web::Request& req) { return handle(req); };
}
const std::string& LabApi::openapi_document() {
  static const std::string doc(detail::kLabOpenApiJson);
  return doc;
}
std::vector<web::RouteInfo> LabApi::routes() const { return impl_->router.routes(); }
const std::string& LabApi::lab_id() const { return impl_->lab_uuid; }

}  // namespace fogrig::lab_api
