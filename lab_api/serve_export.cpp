// The HDF5 export of `fogrig lab serve` (docs/lab.md "Exports"): a rig's run as the rig's
// GET /api/v1/runs/{id}/export.h5 writes it (export/hdf5_export.hpp), over the lab's copy of the
// run — its record, streams, results, segments, events and every raw sample decoded from the
// pushed chunks — so the file holds the rig's values exactly; the filename names the rig. The
// file is written by a worker thread on a connection of its own and streamed (web/hdf5_stream).
#include <fmt/format.h>

#include <optional>
#include <string>
#include <utility>

#include "export/hdf5_export.hpp"
#include "lab_api/serve_routes.hpp"
#include "web/hdf5_stream.hpp"

namespace fogrig::lab_api::detail {
namespace {

// One rig's run in the lab store, read as the export reads a rig's SQLite stores.
class LabExportSource final : public exports::Hdf5RunSource {
 public:
  LabExportSource(const lab::LabReader& reader, std::string rig) : reader_(reader), rig_(std::move(rig)) {}
  std::optional<storage::RunRecord> run(std::int64_t id) const override { return reader_.get_run(rig_, id); }
  std::vector<storage::StreamInfo> streams(std::int64_t run) const override {
    return reader_.streams(rig_, run);
  }
  std::vector<storage::ResultRecord> results(std::int64_t run) const override {
    return reader_.results(rig_, run, std::nullopt);
  }
  std::vector<storage::SegmentRecord> segments(std::int64_t run) const override {
    return reader_.segments(rig_, run);
  }
  std::vector<storage::EventRecord> events(std::int64_t run, std::int64_t after_id,
                                           int limit) const override {
    return reader_.events(rig_, run, after_id, limit);
  }
  std::vector<core::RawSample> read(std::int64_t run, int stream, std::int64_t from,
                                    std::int64_t to) const override {
    return reader_.read(rig_, run, stream, from, to);
  }

 private:
  const lab::LabReader& reader_;
  std::string rig_;
};

}  // namespace

void add_export_routes(web::Router& router, ReaderPool& pool, const std::string& conninfo) {
  router.add(
      "GET", "/api/v1/rigs/{rig}/runs/{id}/export.h5",
      [&pool, conninfo](const web::Request& req, const web::PathParams& p) {
        req.query.only_keys({});
        const auto rig = rig_param(p);
        const auto id = p.id("id");
        pool.with([&](const lab::LabReader& r) {
          require_run(r, rig, id);
          std::int64_t samples = 0;
          for (const auto& s : r.streams(rig, id)) samples += s.samples;
          if (samples == 0)
            throw web::Conflict(fmt::format("run {} of rig '{}' has no stored samples to export", id, rig));
          return 0;
        });
        web::Response resp;
        resp.content_type = "application/x-hdf5";
        resp.headers["Content-Disposition"] =
            fmt::format("attachment; filename=\"fogrig-{}-run-{}.h5\"", rig, id);
        resp.stream = web::file_export_stream(
            [conninfo, rig, id](const std::string& path) {
              const lab::LabReader reader(conninfo);  // the worker's own connection
              exports::write_run_hdf5(LabExportSource(reader, rig), id, path);
            },
            fmt::format("export.h5 of run {} of rig '{}'", id, rig));
        return resp;
      });
}

}  // namespace fogrig::lab_api::detail
