// GET /api/v1/runs, /runs/{id}, /runs/{id}/segments|events|results|streams|report.json|report.csv|export.h5|
// calibration.json.
#include <fmt/format.h>

#include <limits>
#include <stdexcept>

#include "web/api_routes.hpp"
#include "web/hdf5_stream.hpp"
#include "web/report.hpp"
#include "web/run_json.hpp"

namespace fogrig::web::detail {
namespace {

constexpr auto kMaxId = std::numeric_limits<std::int64_t>::max();

}  // namespace

void add_run_routes(Router& r, const ApiEnv& env) {
  r.add("GET", "/api/v1/runs", [env](const Request& req, const PathParams&) {
    req.query.only_keys({"status", "procedure", "q", "limit", "before"});
    storage::RunFilter filter;
    filter.status = run_status_param(req.query);
    filter.procedure = req.query.get("procedure");
    if (auto text = req.query.get("q")) {
      if (text->size() > 200)
        throw BadRequest(fmt::format("q must be at most 200 characters (got {})", text->size()), "q");
      filter.text = std::move(*text);
    }
    filter.limit = static_cast<int>(req.query.integer("limit", 1, 1000, 100));
    filter.before = req.query.opt_integer("before", 1, kMaxId);
    filter.summary = true;
    auto stores = env.stores->lease();
    const auto runs = stores.runs().list_runs(filter);
    nlohmann::json list = nlohmann::json::array();
    for (const auto& run : runs) list.push_back(run_summary_json(run));
    // next_before (pass it as `before` for the next page) only when a run is behind this page: a
    // full page is checked with one more row, so the last page never links to an empty one.
    bool more = false;
    if (static_cast<int>(runs.size()) == filter.limit) {
      storage::RunFilter next = filter;
      next.before = runs.back().id;
      next.limit = 1;
      more = !stores.runs().list_runs(next).empty();
    }
    return Response::json(
        {{"runs", list}, {"next_before", more ? nlohmann::json(runs.back().id) : nlohmann::json()}});
  });

  r.add("GET", "/api/v1/runs/{id}", [env](const Request& req, const PathParams& p) {
    req.query.only_keys({});
    auto stores = env.stores->lease();
    return Response::json(run_json(require_run(stores.runs(), p.id("id"))));
  });

  r.add("GET", "/api/v1/runs/{id}/segments", [env](const Request& req, const PathParams& p) {
    req.query.only_keys({});
    const auto id = p.id("id");
    auto stores = env.stores->lease();
    require_run(stores.runs(), id);
    nlohmann::json list = nlohmann::json::array();
    for (const auto& s : stores.runs().segments(id)) list.push_back(segment_json(s));
    return Response::json({{"run", id}, {"segments", list}});
  });

  r.add("GET", "/api/v1/runs/{id}/events", [env](const Request& req, const PathParams& p) {
    req.query.only_keys({"after", "limit"});
    const auto id = p.id("id");
    const auto after = req.query.integer("after", 0, kMaxId, 0);
    const auto limit = static_cast<int>(req.query.integer("limit", 1, 10000, 1000));
    auto stores = env.stores->lease();
    require_run(stores.runs(), id);
    const auto events = stores.runs().events(id, after, limit);
    nlohmann::json list = nlohmann::json::array();
    for (const auto& e : events) list.push_back(event_json(e));
    // Poll with after=last_id to get only what is new.
    return Response::json(
        {{"run", id}, {"events", list}, {"last_id", events.empty() ? after : events.back().id}});
  });

  r.add("GET", "/api/v1/runs/{id}/report.json", [env](const Request& req, const PathParams& p) {
    req.query.only_keys({});
    const auto id = p.id("id");
    auto stores = env.stores->lease();
    const auto run = require_run(stores.runs(), id);
    Response resp = Response::json(run_export_json(stores.runs(), stores.samples(), run));
    resp.headers["Content-Disposition"] = fmt::format("inline; filename=\"fogrig-run-{}.json\"", id);
    return resp;
  });
  r.add("GET", "/api/v1/runs/{id}/report.html", [env](const Request& req, const PathParams& p) {
    req.query.only_keys({});
    const auto id = p.id("id");
    auto stores = env.stores->lease();
    const auto run = require_run(stores.runs(), id);
    return Response::text(run_report_html(stores.runs(), stores.samples(), run), "text/html; charset=utf-8");
  });
  r.add("GET", "/api/v1/runs/{id}/report.csv", [env](const Request& req, const PathParams& p) {
    req.query.only_keys({"stream"});
    const auto id = p.id("id");
    const auto stream = req.query.opt_integer("stream", 0, 1000);
    auto stores = env.stores->lease();
    require_run(stores.runs(), id);
    Response resp =
        Response::text(results_csv(stores.runs().results(
                           id, stream ? std::optional<int>(static_cast<int>(*stream)) : std::nullopt)),
                       "text/csv; charset=utf-8");
    resp.headers["Content-Disposition"] = fmt::format("inline; filename=\"fogrig-run-{}-results.csv\"", id);
    return resp;
  });
  // The whole run as HDF5 (export/hdf5_export.hpp), written off the I/O threads and streamed.
  r.add("GET", "/api/v1/runs/{id}/export.h5", [env](const Request& req, const PathParams& p) {
    req.query.only_keys({});
    const auto id = p.id("id");
    {
      auto stores = env.stores->lease();
      require_run(stores.runs(), id);
      std::int64_t samples = 0;
      for (const auto& s : stores.samples().streams(id)) samples += s.samples;
      if (samples == 0) throw Conflict(fmt::format("run {} has no stored samples to export", id));
    }
    Response resp;
    resp.content_type = "application/x-hdf5";
    resp.headers["Content-Disposition"] = fmt::format("attachment; filename=\"fogrig-run-{}.h5\"", id);
    resp.stream = hdf5_export_stream(env.stores->path(), id);
    return resp;
  });
  r.add("GET", "/api/v1/runs/{id}/results", [env](const Request& req, const PathParams& p) {
    req.query.only_keys({"stream"});
    const auto id = p.id("id");
    const auto stream = req.query.opt_integer("stream", 0, 1000);
    auto stores = env.stores->lease();
    require_run(stores.runs(), id);
    nlohmann::json list = nlohmann::json::array();
    for (const auto& res :
         stores.runs().results(id, stream ? std::optional<int>(static_cast<int>(*stream)) : std::nullopt))
      list.push_back(result_json(res));
    return Response::json({{"run", id}, {"results", list}});
  });

  // The calibration file (daq/compensation.hpp) that the run's ground-calibration result made for
  // one stream's unit: what `fogrig analyze ground-calibration --calibration-out` writes.
  r.add("GET", "/api/v1/runs/{id}/calibration.json", [env](const Request& req, const PathParams& p) {
    req.query.only_keys({"stream"});
    const auto id = p.id("id");
    const int stream = static_cast<int>(req.query.opt_integer("stream", 0, 1000).value_or(0));
    auto stores = env.stores->lease();
    require_run(stores.runs(), id);
    for (const auto& res : stores.runs().results(id, stream)) {
      const auto* file = calibration_file_of(res);
      if (!file) continue;
      Response resp = Response::json(*file);
      resp.headers["Content-Disposition"] =
          fmt::format("attachment; filename=\"fogrig-run-{}-stream-{}-calibration.json\"", id, stream);
      return resp;
    }
    throw NotFound(
        fmt::format("run {} has no ground-calibration result with a calibration file for stream {}", id,
                    stream),
        "stream");
  });

  r.add("GET", "/api/v1/runs/{id}/streams", [env](const Request& req, const PathParams& p) {
    req.query.only_keys({});
    const auto id = p.id("id");
    auto stores = env.stores->lease();
    require_run(stores.runs(), id);
    nlohmann::json list = nlohmann::json::array();
    for (const auto& s : stores.samples().streams(id)) list.push_back(stream_json(s));
    return Response::json({{"run", id}, {"streams", list}});
  });
}

}  // namespace fogrig::web::detail
