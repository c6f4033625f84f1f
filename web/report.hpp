// Run reports shared by the API (GET /api/v1/runs/{id}/report.json|csv), `fogrig export`
// (app/commands/export.cpp) and the lab's read API (lab_api/serve_reports.cpp): one
// implementation, so the file a person exports offline, the one the daemon serves and the one the
// lab serves from its copy of the run are the same.
#pragma once

#include <cstdint>
#include <nlohmann/json.hpp>
#include <optional>
#include <string>
#include <vector>

#include "storage/run_store.hpp"
#include "storage/sample_store.hpp"

namespace fogrig::web {

// What the reports read of a run besides its record: the rig's SQLite stores (StoreReportSource)
// or the lab's copy of the run in PostgreSQL (lab_api/), which returns the same record types.
// Each method is the storage::RunStore / storage::SampleReader call of the same name.
class ReportSource {
 public:
  virtual ~ReportSource() = default;
  virtual std::vector<storage::SegmentRecord> segments(std::int64_t run) const = 0;
  virtual std::vector<storage::EventRecord> events(std::int64_t run, std::int64_t after_id,
                                                   int limit) const = 0;
  // The latest result of each (stream, pipeline), by stream then pipeline.
  virtual std::vector<storage::ResultRecord> results(std::int64_t run, std::optional<int> stream) const = 0;
  virtual std::vector<storage::StreamInfo> streams(std::int64_t run) const = 0;
  virtual std::vector<storage::DecimatedPoint> decimate(std::int64_t run, int stream,
                                                        const std::string& channel, std::int64_t from,
                                                        std::int64_t to, int max_points) const = 0;
};

// The rig's own stores (both must outlive the source).
class StoreReportSource final : public ReportSource {
 public:
  StoreReportSource(const storage::RunStore& store, const storage::SampleReader& reader)
      : store_(store), reader_(reader) {}
  std::vector<storage::SegmentRecord> segments(std::int64_t run) const override;
  std::vector<storage::EventRecord> events(std::int64_t run, std::int64_t after_id, int limit) const override;
  std::vector<storage::ResultRecord> results(std::int64_t run, std::optional<int> stream) const override;
  std::vector<storage::StreamInfo> streams(std::int64_t run) const override;
  std::vector<storage::DecimatedPoint> decimate(std::int64_t run, int stream, const std::string& channel,
                                                std::int64_t from, std::int64_t to,
                                                int max_points) const override;

 private:
  const storage::RunStore& store_;
  const storage::SampleReader& reader_;
};

// The whole run: {format: "fogrig-run-export", version: 1, run, plan, segments: [{label, kind,
// stream, first_sample, last_sample (inclusive; null while open), conditions}], streams, events,
// results} — the shapes of the HTTP API (web/run_json.hpp).
nlohmann::json run_export_json(const ReportSource& source, const storage::RunRecord& run);
// Over the rig's stores (StoreReportSource).
nlohmann::json run_export_json(const storage::RunStore& store, const storage::SampleReader& reader,
                               const storage::RunRecord& run);

// The results table, one row per estimated parameter of each pipeline's latest result:
//   pipeline,verdict,parameter,estimate,std_error,unit,truth,error
// (truth/error empty unless the run was simulated and the pipeline knows the injected value;
// error = estimate − truth). A result without parameters gives one row with its verdict.
// Fields are quoted per RFC 4180 where needed; numbers with 10 significant digits. The API's
// report.csv?stream=K is results_csv(source.results(run, K)).
std::string results_csv(const std::vector<storage::ResultRecord>& results);

// The Allan deviation (°/h) of the IEEE Std 952 model at τ (s) from the noise pipeline's fit
// coefficients {Q_arcsec, N_deg_rth, B_dph, K_dph_rth, R_dph_h} (null or missing terms = 0):
// σ² = 3Q²/τ² + N²/τ + (2 ln 2/π) B² + K² τ/3 + R² τ²/2, with τ in hours and Q in degrees.
double allan_model_dph(const nlohmann::json& coefficients, double tau_s);

// A self-contained HTML page (inline CSS and SVG, no script, print CSS for PDF): the run and its
// conditions (segments), plots of the rate channels (min/max band and mean, decimated to 600
// points) and temperatures of stream 0, the Allan deviation with its confidence intervals for
// each noise result, the results table (estimate ± std error, truth and error when simulated,
// tests, verdicts) and the run's warnings and errors.
std::string run_report_html(const ReportSource& source, const storage::RunRecord& run);
// Over the rig's stores (StoreReportSource).
std::string run_report_html(const storage::RunStore& store, const storage::SampleReader& reader,
                            const storage::RunRecord& run);

}  // namespace fogrig::web
