// The report routes of `fogrig lab serve` (docs/lab.md "One API over the lab"): a run's
// report.json, report.html and report.csv?stream=K, made by web/report.hpp over the lab's copy of
// the run, so the bodies are the rig's own GET /api/v1/runs/{id}/report.* byte for byte (no "rig"
// member: the export is the rig's document); the filenames name the rig. And a unit's calibration
// file (calibration.json?stream=K), the one its ground-calibration result carries, as the rig
// serves it.
#include <fmt/format.h>

#include <optional>
#include <string>
#include <utility>

#include "lab_api/serve_routes.hpp"
#include "web/report.hpp"
#include "web/run_json.hpp"

namespace fogrig::lab_api::detail {
namespace {

using web::PathParams;
using web::Request;
using web::Response;

// One rig's runs in the lab store, read as web/report.hpp reads a rig's SQLite stores.
class LabReportSource final : public web::ReportSource {
 public:
  LabReportSource(const lab::LabReader& reader, std::string rig) : reader_(reader), rig_(std::move(rig)) {}

  std::vector<storage::SegmentRecord> segments(std::int64_t run) const override {
    return reader_.segments(rig_, run);
  }
  std::vector<storage::EventRecord> events(std::int64_t run, std::int64_t after_id,
                                           int limit) const override {
    return reader_.events(rig_, run, after_id, limit);
  }
  std::vector<storage::ResultRecord> results(std::int64_t run, std::optional<int> stream) const override {
    return reader_.results(rig_, run, stream);
  }
  std::vector<storage::StreamInfo> streams(std::int64_t run) const override {
    return reader_.streams(rig_, run);
  }
  std::vector<storage::DecimatedPoint> decimate(std::int64_t run, int stream, const std::string& channel,
                                                std::int64_t from, std::int64_t to,
                                                int max_points) const override {
    return reader_.decimate(rig_, run, stream, channel, from, to, max_points);
  }

 private:
  const lab::LabReader& reader_;
  std::string rig_;
};

}  // namespace

void add_report_routes(web::Router& router, ReaderPool& pool) {
  const std::string base = "/api/v1/rigs/{rig}/runs/{id}";
  router.add("GET", base + "/report.json", [&pool](const Request& req, const PathParams& p) {
    req.query.only_keys({});
    const auto rig = rig_param(p);
    const auto id = p.id("id");
    Response resp = Response::json(pool.with([&](const lab::LabReader& r) {
      return web::run_export_json(LabReportSource(r, rig), require_run(r, rig, id));
    }));
    resp.headers["Content-Disposition"] = fmt::format("inline; filename=\"fogrig-{}-run-{}.json\"", rig, id);
    return resp;
  });
  router.add("GET", base + "/report.html", [&pool](const Request& req, const PathParams& p) {
    req.query.only_keys({});
    const auto rig = rig_param(p);
    const auto id = p.id("id");
    auto html = pool.with([&](const lab::LabReader& r) {
      return web::run_report_html(LabReportSource(r, rig), require_run(r, rig, id));
    });
    return Response::text(std::move(html), "text/html; charset=utf-8");
  });
  router.add("GET", base + "/report.csv", [&pool](const Request& req, const PathParams& p) {
    req.query.only_keys({"stream"});
    const auto rig = rig_param(p);
    const auto id = p.id("id");
    const auto stream = req.query.opt_integer("stream", 0, 1000);
    auto csv = pool.with([&](const lab::LabReader& r) {
      require_run(r, rig, id);
      return web::results_csv(
          r.results(rig, id, stream ? std::optional<int>(static_cast<int>(*stream)) : std::nullopt));
    });
    Response resp = Response::text(std::move(csv), "text/csv; charset=utf-8");
    resp.headers["Content-Disposition"] =
        fmt::format("inline; filename=\"fogrig-{}-run-{}-results.csv\"", rig, id);
    return resp;
  });
  router.add("GET", base + "/calibration.json", [&pool](const Request& req, const PathParams& p) {
    req.query.only_keys({"stream"});
    const auto rig = rig_param(p);
    const auto id = p.id("id");
    const int stream = static_cast<int>(req.query.opt_integer("stream", 0, 1000).value_or(0));
    auto file = pool.with([&](const lab::LabReader& r) -> nlohmann::json {
      require_run(r, rig, id);
      for (const auto& res : r.results(rig, id, stream))
        if (const auto* f = web::calibration_file_of(res)) return *f;
      throw web::NotFound(
          fmt::format("run {} of rig '{}' has no ground-calibration result with a calibration "
                      "file for stream {}",
                      id, rig, stream),
          "stream");
    });
    Response resp = Response::json(file);
    resp.headers["Content-Disposition"] =
        fmt::format("attachment; filename=\"fogrig-{}-run-{}-stream-{}-calibration.json\"", rig, id, stream);
    return resp;
  });
}

}  // namespace fogrig::lab_api::detail
