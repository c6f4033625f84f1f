// Reads the lab store (PostgreSQL) back into the rig's own record types (docs/lab.md "One API over
// the lab"), so the web layer's serialisers give the JSON a rig gives, byte for byte.
//
// Every row is the rig's, keyed by (rig_id, id); the text columns hold the rig's exact JSON text
// and are parsed as storage::RunStore parses them. Sample chunks are the rig's bytes: a decimated
// read walks their summaries with storage::Decimator (storage/decimation.hpp), the same code the
// rig's SampleReader runs, and decodes only the chunks that straddle a bucket edge.
//
// One LabReader owns one connection and serialises its calls (a mutex): share it between threads
// or keep one per thread. Errors: LabError (lab/pg.hpp) for the connection, the server or a
// schema newer than this build (checked at open: the reader never migrates);
// storage::StorageError (corrupt) for stored JSON or a chunk that does not parse;
// std::invalid_argument naming the field for a bad argument (limit, channel, max_points).
#pragma once

#include <cstdint>
#include <memory>
#include <optional>
#include <string>
#include <vector>

#include "lab/pg.hpp"
#include "storage/acceptance_store.hpp"
#include "storage/certificate_store.hpp"
#include "storage/run_store.hpp"
#include "storage/sample_store.hpp"
#include "storage/unit_store.hpp"

namespace fogrig::lab {

struct LabRunRecord {
  std::string rig_id;
  storage::RunRecord run;
};

// A run of the list as stored (LabReader::list_run_summaries): the summary's columns as text and
// the progress JSON as the rig wrote it, not parsed (lab serve's run list splices it into its page).
struct LabRunSummaryRow {
  std::string rig_id;
  std::int64_t id = 0;
  std::string procedure, status, created_at, started_at, ended_at, operator_name, reason;
  bool simulated = false;
  std::string progress_json;
};

struct LabRunSummaryPage {
  std::vector<LabRunSummaryRow> rows;
  bool more = false;  // a run matches behind the last row
};

struct LabRunFilter {
  std::optional<std::string> rig;
  std::optional<storage::RunStatus> status;
  std::optional<std::string> procedure;
  // Runs whose id, procedure, status, operator or reason contain this text, ASCII
  // case-insensitive: the rig's storage::RunFilter::text, so a rig's page of matches is its own.
  std::optional<std::string> text;
  int limit = 100;  // 1..1000
  // Paging, newest first. With `rig`: ids < before_id (the rig's own cursor). Across rigs the
  // order is (created_at, rig_id, id) descending and the cursor is the last row's triple.
  std::optional<std::int64_t> before_id;
  struct Cursor {
    std::string created_at, rig_id;
    std::int64_t id = 0;
  };
  std::optional<Cursor> before;
};

struct LabUnitRecord {
  std::string rig_id;
  storage::UnitRecord unit;  // runs: the runs of that rig that recorded it
};

struct LabRunUnitRecord {
  std::string rig_id;
  storage::RunUnitRecord link;  // with the run's procedure, status and created_at
};

struct LabAcceptanceRecord {
  std::string rig_id;
  storage::AcceptanceRecord acceptance;
};

struct LabAcceptanceFilter {
  std::optional<std::string> rig;
  std::optional<std::string> unit_serial;
  std::optional<std::string> outcome;
  int limit = 100;  // 1..1000
};

struct RigInfo {
  std::string rig_id;
  std::int64_t runs = 0;
  std::string last_upload;  // ISO 8601 UTC of the rig's last push batch ("" when unknown)
};

struct RigMetrics {
  std::string rig_id;
  std::vector<std::int64_t> runs;                  // by storage::RunStatus (its every value)
  std::optional<std::int64_t> last_upload_unix_s;  // none: no upload recorded
};

class LabReader {
 public:
  // Connects; throws LabError (connection) or LabError (schema) for a store that is not a lab
  // store or whose schema is newer than this build.
  explicit LabReader(const std::string& conninfo, PgTimeouts timeouts = {});
  ~LabReader();
  LabReader(const LabReader&) = delete;
  LabReader& operator=(const LabReader&) = delete;

  // Every rig with a run or an upload, by id.
  std::vector<RigInfo> rigs() const;
  bool has_rig(const std::string& rig) const;
  // Summary rows (as storage::RunFilter::summary): params, plan, rig_config null, sim_config {}
  // for a simulated run. Throws std::invalid_argument for a limit outside 1..1000.
  std::vector<LabRunRecord> list_runs(const LabRunFilter& filter) const;
  // The rows of list_runs unparsed: the status checked, the JSON text left as stored; `more`
  // when a run matches behind them (read in the same query: one row more than the limit).
  LabRunSummaryPage list_run_summaries(const LabRunFilter& filter) const;
  // Each rig's runs by status and its last upload (lab serve's /metrics), by rig id.
  std::vector<RigMetrics> rig_metrics() const;
  std::optional<storage::RunRecord> get_run(const std::string& rig, std::int64_t id) const;
  std::vector<storage::SegmentRecord> segments(const std::string& rig, std::int64_t run) const;
  std::vector<storage::EventRecord> events(const std::string& rig, std::int64_t run, std::int64_t after_id,
                                           int limit) const;
  // The latest result of each (stream, pipeline), by stream then pipeline (as the rig's).
  std::vector<storage::ResultRecord> results(const std::string& rig, std::int64_t run,
                                             std::optional<int> stream) const;
  std::vector<storage::StreamInfo> streams(const std::string& rig, std::int64_t run) const;
  std::optional<storage::StreamInfo> stream(const std::string& rig, std::int64_t run, int stream) const;
  // The units of every rig (or of `rig`), by serial then rig, as storage::UnitStore::list_units.
  std::vector<LabUnitRecord> units(const std::optional<std::string>& rig) const;
  // The unit's row on each rig that saw it, by rig (empty: no rig knows the serial).
  std::vector<LabUnitRecord> unit(const std::string& serial) const;
  // The runs that recorded the unit on every rig: newest created_at first, then rig, then (as
  // storage::UnitStore::runs_of_unit) run id descending and stream.
  std::vector<LabRunUnitRecord> runs_of_unit(const std::string& serial) const;
  // Acceptances newest first: with `rig`, by id descending (the rig's own order); across rigs by
  // created_at descending, then rig, then id. A limit outside 1..1000 throws std::invalid_argument.
  std::vector<LabAcceptanceRecord> acceptances(const LabAcceptanceFilter& filter) const;
  std::optional<storage::AcceptanceRecord> get_acceptance(const std::string& rig, std::int64_t id) const;
  // The certificates the rig issued of its acceptance, newest first (as
  // storage::CertificateStore::for_acceptance), and one by its id.
  std::vector<storage::IssuedCertificate> certificates(const std::string& rig, std::int64_t acceptance) const;
  std::optional<storage::IssuedCertificate> certificate(const std::string& rig,
                                                        const std::string& certificate_id) const;
  // The serials whose unit row (on any rig, or on `rig`) has this part number, by serial.
  std::vector<std::string> serials_of_part(const std::string& part,
                                           const std::optional<std::string>& rig) const;
  // Every acceptance of these units (on every rig, or on `rig`), in no particular order.
  std::vector<LabAcceptanceRecord> acceptances_of_units(const std::vector<std::string>& serials,
                                                        const std::optional<std::string>& rig) const;
  // As storage::SampleReader::read over the lab's chunks: the samples with index in [from, to].
  std::vector<core::RawSample> read(const std::string& rig, std::int64_t run, int stream, std::int64_t from,
                                    std::int64_t to) const;
  // As storage::SampleReader::decimate over the lab's chunks.
  std::vector<storage::DecimatedPoint> decimate(const std::string& rig, std::int64_t run, int stream,
                                                const std::string& channel, std::int64_t from,
                                                std::int64_t to, int max_points) const;

 private:
  struct Impl;
  std::unique_ptr<Impl> impl_;
};

}  // namespace fogrig::lab
