#include "lab/reader.hpp"

#include <fmt/format.h>

#include <algorithm>
#include <map>
#include <mutex>
#include <stdexcept>

#include "lab/lab_schema.hpp"
#include "lab/reader_impl.hpp"
#include "storage/decimation.hpp"
#include "storage/sample_codec.hpp"
#include "storage/storage_error.hpp"

namespace fogrig::lab {
namespace reader_detail {

nlohmann::json parse_json(const std::string& text, std::string_view column) {
  try {
    return nlohmann::json::parse(text);
  } catch (const nlohmann::json::exception& e) {
    throw storage::StorageError(
        fmt::format("lab store: stored JSON of column '{}' is invalid: {}", column, e.what()),
        storage::StorageErrorKind::corrupt);
  }
}

std::int64_t to_int(const std::string& s) { return s.empty() ? 0 : std::stoll(s); }

}  // namespace reader_detail
namespace {

using reader_detail::parse_json;
using reader_detail::to_int;

int hex_digit(char c) {
  if (c >= '0' && c <= '9') return c - '0';
  if (c >= 'a' && c <= 'f') return c - 'a' + 10;
  if (c >= 'A' && c <= 'F') return c - 'A' + 10;
  return -1;
}

// A bytea cell in PostgreSQL's hex output ("\x0a1b…") as bytes.
std::vector<std::uint8_t> bytea(const std::string& cell_text, std::string_view what) {
  if (cell_text.size() < 2 || cell_text[0] != '\\' || cell_text[1] != 'x' || cell_text.size() % 2 != 0)
    throw storage::StorageError(fmt::format("lab store: {} is not hex bytea output", what),
                                storage::StorageErrorKind::corrupt);
  std::vector<std::uint8_t> out((cell_text.size() - 2) / 2);
  for (std::size_t i = 0; i < out.size(); ++i) {
    const int hi = hex_digit(cell_text[2 + 2 * i]), lo = hex_digit(cell_text[3 + 2 * i]);
    if (hi < 0 || lo < 0)
      throw storage::StorageError(fmt::format("lab store: {} is not hex bytea output", what),
                                  storage::StorageErrorKind::corrupt);
    out[i] = static_cast<std::uint8_t>(hi * 16 + lo);
  }
  return out;
}

// The columns of storage::RunStore's full and summary rows, in its order.
constexpr const char* kRunColumns =
    "id, procedure, params, plan, rig_config, sim_config, status, created_at, started_at, ended_at, "
    "operator, "
    "reason, progress";
constexpr const char* kSummaryColumns =
    "id, procedure, 'null', 'null', 'null', CASE WHEN sim_config = 'null' OR sim_config = '' THEN 'null' "
    "ELSE "
    "'{}' END, status, created_at, started_at, ended_at, operator, reason, progress";

storage::RunRecord read_run(const PgResult& r, int row, int at) {
  storage::RunRecord run;
  run.id = to_int(cell(r, row, at + 0));
  run.procedure = cell(r, row, at + 1);
  run.params = parse_json(cell(r, row, at + 2), "runs.params");
  run.plan = parse_json(cell(r, row, at + 3), "runs.plan");
  run.rig_config = parse_json(cell(r, row, at + 4), "runs.rig_config");
  run.sim_config = parse_json(cell(r, row, at + 5), "runs.sim_config");
  try {
    run.status = storage::run_status_from_string(cell(r, row, at + 6));
  } catch (const std::invalid_argument& e) {
    throw storage::StorageError(fmt::format("lab store: runs.status: {}", e.what()),
                                storage::StorageErrorKind::corrupt);
  }
  run.created_at = cell(r, row, at + 7);
  run.started_at = cell(r, row, at + 8);
  run.ended_at = cell(r, row, at + 9);
  run.operator_name = cell(r, row, at + 10);
  run.reason = cell(r, row, at + 11);
  run.progress = parse_json(cell(r, row, at + 12), "runs.progress");
  return run;
}

}  // namespace

LabReader::Impl::Impl(const std::string& conninfo, PgTimeouts t) : pg(conninfo, t) {
  const int v = lab_schema_version(pg);
  if (v > kLabSchemaVersion)
    throw LabError(
        fmt::format("the lab store has schema version {}, newer than this build ({}): upgrade fogrig", v,
                    kLabSchemaVersion),
        LabErrorKind::schema);
  if (v < kLabSchemaVersion) migrate_lab(pg);  // an older (or new, empty) store: as a push would
  lab_id(pg);                                  // LabError(schema) when not a lab store
}

LabReader::LabReader(const std::string& conninfo, PgTimeouts timeouts)
    : impl_(std::make_unique<Impl>(conninfo, timeouts)) {}
LabReader::~LabReader() = default;

std::vector<RigInfo> LabReader::rigs() const {
  std::lock_guard lk(impl_->mu);
  const auto r = impl_->q(
      "SELECT rig_id, (SELECT count(*) FROM runs WHERE runs.rig_id = rigs.rig_id), "
      "to_char(last_upload AT TIME ZONE 'UTC', 'YYYY-MM-DD\"T\"HH24:MI:SS.MS\"Z\"') FROM rigs "
      "ORDER BY rig_id COLLATE \"C\"",
      {}, "listing the rigs");
  std::vector<RigInfo> out;
  out.reserve(static_cast<std::size_t>(rows(r)));
  for (int i = 0; i < rows(r); ++i) out.push_back({cell(r, i, 0), to_int(cell(r, i, 1)), cell(r, i, 2)});
  return out;
}

bool LabReader::has_rig(const std::string& rig) const {
  std::lock_guard lk(impl_->mu);
  const auto r = impl_->q(
      "SELECT EXISTS (SELECT 1 FROM rigs WHERE rig_id = $1) OR EXISTS (SELECT 1 FROM runs WHERE rig_id = $1)",
      {rig}, "looking up a rig");
  return cell(r, 0, 0) == "t";
}

namespace {

// The run list's query (list_runs, list_run_summaries): SELECT rig_id, kSummaryColumns … with its
// parameters in `params`.
std::string run_list_query(const LabRunFilter& f, std::vector<std::string>& params, int extra_rows = 0) {
  if (f.limit < 1 || f.limit > 1000)
    throw std::invalid_argument(fmt::format("limit {} is out of range 1..1000", f.limit));
  std::string where;
  auto add = [&](const std::string& cond, std::string value) {
    params.push_back(std::move(value));
    where += (where.empty() ? " WHERE " : " AND ") + fmt::format(fmt::runtime(cond), params.size());
  };
  if (f.rig) add("rig_id = ${}", *f.rig);
  if (f.status) add("status = ${}", std::string(storage::to_string(*f.status)));
  if (f.procedure) add("procedure = ${}", *f.procedure);
  if (f.text) {
    // The rig's search (storage/run_store.cpp): the text in "id procedure status operator
    // reason", lowered in ASCII only (SQLite's lower(); PostgreSQL's lower() would fold more).
    constexpr const char* kAsciiLower =
        "translate({}, 'ABCDEFGHIJKLMNOPQRSTUVWXYZ', 'abcdefghijklmnopqrstuvwxyz')";
    const std::string hay = fmt::format(fmt::runtime(kAsciiLower),
                                        "id::text || ' ' || procedure || ' ' || status || ' ' || "
                                        "coalesce(operator, '') || ' ' || coalesce(reason, '')");
    add(fmt::format("strpos({}, {}) > 0", hay, fmt::format(fmt::runtime(kAsciiLower), "${}")), *f.text);
  }
  std::string order;
  if (f.rig) {
    // The rig's own order and cursor: the primary key (rig_id, id) backwards.
    if (f.before_id) add("id < ${}", std::to_string(*f.before_id));
    order = "id DESC";
  } else {
    // Newest first across rigs: runs_by_created_rig (created_at, rig_id, id) backwards.
    if (f.before) {
      params.push_back(f.before->created_at);
      params.push_back(f.before->rig_id);
      params.push_back(std::to_string(f.before->id));
      const auto n = params.size();
      where += fmt::format("{}(created_at, rig_id, id) < (${}, ${}, ${}::bigint)",
                           where.empty() ? " WHERE " : " AND ", n - 2, n - 1, n);
    }
    order = "created_at DESC, rig_id DESC, id DESC";
  }
  return fmt::format("SELECT rig_id, {} FROM runs{} ORDER BY {} LIMIT {}", kSummaryColumns, where, order,
                     f.limit + extra_rows);
}

}  // namespace

std::vector<LabRunRecord> LabReader::list_runs(const LabRunFilter& f) const {
  std::vector<std::string> params;
  const std::string sql = run_list_query(f, params);
  std::lock_guard lk(impl_->mu);
  const auto r = impl_->q(sql, params, "listing runs");
  std::vector<LabRunRecord> out;
  out.reserve(static_cast<std::size_t>(rows(r)));
  for (int i = 0; i < rows(r); ++i) out.push_back({cell(r, i, 0), read_run(r, i, 1)});
  return out;
}

LabRunSummaryPage LabReader::list_run_summaries(const LabRunFilter& f) const {
  std::vector<std::string> params;
  const std::string sql = run_list_query(f, params, 1);
  std::lock_guard lk(impl_->mu);
  const auto r = impl_->q(sql, params, "listing runs");
  LabRunSummaryPage page;
  page.more = rows(r) > f.limit;
  const int n = std::min(rows(r), f.limit);
  auto& out = page.rows;
  out.reserve(static_cast<std::size_t>(n));
  for (int i = 0; i < n; ++i) {
    // kSummaryColumns after rig_id: id, procedure, params, plan, rig_config, sim_config ('null' or
    // '{}'), status, created_at, started_at, ended_at, operator, reason, progress.
    LabRunSummaryRow row;
    row.rig_id = cell(r, i, 0);
    row.id = to_int(cell(r, i, 1));
    row.procedure = cell(r, i, 2);
    row.simulated = cell(r, i, 6) != "null";
    row.status = cell(r, i, 7);
    try {
      storage::run_status_from_string(row.status);
    } catch (const std::invalid_argument& e) {
      throw storage::StorageError(fmt::format("lab store: runs.status: {}", e.what()),
                                  storage::StorageErrorKind::corrupt);
    }
    row.created_at = cell(r, i, 8);
    row.started_at = cell(r, i, 9);
    row.ended_at = cell(r, i, 10);
    row.operator_name = cell(r, i, 11);
    row.reason = cell(r, i, 12);
    row.progress_json = cell(r, i, 13);
    out.push_back(std::move(row));
  }
  return page;
}

std::vector<RigMetrics> LabReader::rig_metrics() const {
  std::lock_guard lk(impl_->mu);
  const auto up = impl_->q(
      "SELECT rig_id, floor(extract(epoch FROM last_upload))::bigint FROM rigs ORDER BY rig_id COLLATE \"C\"",
      {}, "reading the rigs' last uploads");
  const auto counts = impl_->q("SELECT rig_id, status, count(*) FROM runs GROUP BY rig_id, status", {},
                               "counting the runs by rig and status");
  std::map<std::string, RigMetrics> by_rig;
  const auto entry = [&](const std::string& rig) -> RigMetrics& {
    auto& m = by_rig[rig];
    if (m.runs.empty()) {
      m.rig_id = rig;
      m.runs.assign(static_cast<std::size_t>(storage::RunStatus::interrupted) + 1, 0);
    }
    return m;
  };
  for (int i = 0; i < rows(up); ++i) entry(cell(up, i, 0)).last_upload_unix_s = to_int(cell(up, i, 1));
  for (int i = 0; i < rows(counts); ++i) {
    storage::RunStatus status{};
    try {
      status = storage::run_status_from_string(cell(counts, i, 1));
    } catch (const std::invalid_argument& e) {
      throw storage::StorageError(fmt::format("lab store: runs.status: {}", e.what()),
                                  storage::StorageErrorKind::corrupt);
    }
    entry(cell(counts, i, 0)).runs[static_cast<std::size_t>(status)] = to_int(cell(counts, i, 2));
  }
  std::vector<RigMetrics> out;
  out.reserve(by_rig.size());
  for (auto& [rig, m] : by_rig) out.push_back(std::move(m));
  return out;
}

std::optional<storage::RunRecord> LabReader::get_run(const std::string& rig, std::int64_t id) const {
  std::lock_guard lk(impl_->mu);
  const auto r = impl_->q(fmt::format("SELECT {} FROM runs WHERE rig_id = $1 AND id = $2", kRunColumns),
                          {rig, std::to_string(id)}, "reading a run");
  if (rows(r) == 0) return std::nullopt;
  return read_run(r, 0, 0);
}

std::vector<storage::SegmentRecord> LabReader::segments(const std::string& rig, std::int64_t run) const {
  std::lock_guard lk(impl_->mu);
  const auto r = impl_->q(
      "SELECT id, run_id, stream, label, kind, first_sample, last_sample, conditions FROM segments "
      "WHERE rig_id = $1 AND run_id = $2 ORDER BY id",
      {rig, std::to_string(run)}, "reading segments");
  std::vector<storage::SegmentRecord> out;
  for (int i = 0; i < rows(r); ++i) {
    storage::SegmentRecord s;
    s.id = to_int(cell(r, i, 0));
    s.run_id = to_int(cell(r, i, 1));
    s.stream = static_cast<int>(to_int(cell(r, i, 2)));
    s.label = cell(r, i, 3);
    s.kind = cell(r, i, 4);
    s.first_sample = to_int(cell(r, i, 5));
    s.last_sample = to_int(cell(r, i, 6));
    s.conditions = parse_json(cell(r, i, 7), "segments.conditions");
    out.push_back(std::move(s));
  }
  return out;
}

std::vector<storage::EventRecord> LabReader::events(const std::string& rig, std::int64_t run,
                                                    std::int64_t after_id, int limit) const {
  std::lock_guard lk(impl_->mu);
  const auto r = impl_->q(
      "SELECT id, run_id, time, sample, level, source, message, data FROM events "
      "WHERE rig_id = $1 AND run_id = $2 AND id > $3 ORDER BY id LIMIT $4",
      {rig, std::to_string(run), std::to_string(after_id), std::to_string(limit)}, "reading events");
  std::vector<storage::EventRecord> out;
  for (int i = 0; i < rows(r); ++i) {
    storage::EventRecord e;
    e.id = to_int(cell(r, i, 0));
    e.run_id = to_int(cell(r, i, 1));
    e.time = cell(r, i, 2);
    e.sample = to_int(cell(r, i, 3));
    e.level = cell(r, i, 4);
    e.source = cell(r, i, 5);
    e.message = cell(r, i, 6);
    e.data = parse_json(cell(r, i, 7), "events.data");
    out.push_back(std::move(e));
  }
  return out;
}

std::vector<storage::ResultRecord> LabReader::results(const std::string& rig, std::int64_t run,
                                                      std::optional<int> stream) const {
  std::lock_guard lk(impl_->mu);
  // As the rig's: the latest of each (stream, pipeline); "C" collation is SQLite's BINARY order.
  const auto r = impl_->q(
      "SELECT id, run_id, stream, pipeline, version, result, created_at FROM results WHERE rig_id = $1 AND "
      "id IN "
      "(SELECT max(id) FROM results WHERE rig_id = $1 AND run_id = $2 AND ($3 < 0 OR stream = $3) "
      "GROUP BY stream, pipeline) ORDER BY stream, pipeline COLLATE \"C\"",
      {rig, std::to_string(run), std::to_string(stream ? *stream : -1)}, "reading results");
  std::vector<storage::ResultRecord> out;
  for (int i = 0; i < rows(r); ++i) {
    storage::ResultRecord res;
    res.id = to_int(cell(r, i, 0));
    res.run_id = to_int(cell(r, i, 1));
    res.stream = static_cast<int>(to_int(cell(r, i, 2)));
    res.pipeline = cell(r, i, 3);
    res.version = static_cast<int>(to_int(cell(r, i, 4)));
    res.result = parse_json(cell(r, i, 5), "results.result");
    res.created_at = cell(r, i, 6);
    out.push_back(std::move(res));
  }
  return out;
}

std::optional<storage::StreamInfo> LabReader::Impl::stream(const std::string& rig, std::int64_t run,
                                                           int stream) {
  const auto l = q("SELECT layout FROM streams WHERE rig_id = $1 AND run_id = $2 AND stream = $3",
                   {rig, std::to_string(run), std::to_string(stream)}, "reading a stream");
  if (rows(l) == 0) return std::nullopt;
  storage::StreamInfo info;
  info.stream = stream;
  try {
    info.layout = storage::StreamLayout::from_json(parse_json(cell(l, 0, 0), "streams.layout"));
  } catch (const std::invalid_argument& e) {
    throw storage::StorageError(fmt::format("lab store: streams.layout: {}", e.what()),
                                storage::StorageErrorKind::corrupt);
  }
  const auto c =
      q("SELECT coalesce(sum(count), 0), min(first_index), max(last_index) FROM sample_chunks "
        "WHERE rig_id = $1 AND run_id = $2 AND stream = $3",
        {rig, std::to_string(run), std::to_string(stream)}, "reading a stream's chunks");
  info.samples = to_int(cell(c, 0, 0));
  if (!cell(c, 0, 1).empty()) {
    info.first_index = to_int(cell(c, 0, 1));
    info.last_index = to_int(cell(c, 0, 2));
  }
  return info;
}

std::vector<storage::StreamInfo> LabReader::streams(const std::string& rig, std::int64_t run) const {
  std::lock_guard lk(impl_->mu);
  const auto r = impl_->q("SELECT stream FROM streams WHERE rig_id = $1 AND run_id = $2 ORDER BY stream",
                          {rig, std::to_string(run)}, "listing streams");
  std::vector<storage::StreamInfo> out;
  for (int i = 0; i < rows(r); ++i)
    if (auto s = impl_->stream(rig, run, static_cast<int>(to_int(cell(r, i, 0)))))
      out.push_back(std::move(*s));
  return out;
}

std::optional<storage::StreamInfo> LabReader::stream(const std::string& rig, std::int64_t run,
                                                     int stream) const {
  std::lock_guard lk(impl_->mu);
  return impl_->stream(rig, run, stream);
}

std::vector<storage::DecimatedPoint> LabReader::decimate(const std::string& rig, std::int64_t run, int stream,
                                                         const std::string& channel, std::int64_t from,
                                                         std::int64_t to, int max_points) const {
  if (max_points < 1) throw std::invalid_argument(fmt::format("max_points {} must be >= 1", max_points));
  std::lock_guard lk(impl_->mu);
  const auto info = impl_->stream(rig, run, stream);
  if (!info) throw std::invalid_argument(fmt::format("run {} has no stream {}", run, stream));
  const auto ch = storage::decimation_channel(info->layout, channel);
  if (info->samples == 0) return {};
  from = std::max(from, info->first_index);
  to = std::min(to, info->last_index);
  if (from > to) return {};
  storage::Decimator dec(ch, from, to, max_points);
  const std::vector<std::string> key{rig, std::to_string(run), std::to_string(stream)};
  auto params = key;
  params.push_back(std::to_string(from));
  params.push_back(std::to_string(to));
  const auto r = impl_->q(
      "SELECT first_index, last_index, count, summary FROM sample_chunks WHERE rig_id = $1 AND run_id = $2 "
      "AND stream = $3 AND first_index <= $5 AND last_index >= $4 ORDER BY first_index",
      params, "reading chunk summaries");
  // The chunks across a bucket edge or the range's ends: their data, in one query.
  std::string edges;
  for (int i = 0; i < rows(r); ++i) {
    const auto first = to_int(cell(r, i, 0));
    if (!dec.add_summary(first, to_int(cell(r, i, 1)), to_int(cell(r, i, 2)),
                         bytea(cell(r, i, 3), "sample_chunks.summary")))
      edges += (edges.empty() ? "" : ",") + std::to_string(first);
  }
  if (!edges.empty()) {
    auto p = key;
    p.push_back("{" + edges + "}");
    const auto d = impl_->q(
        "SELECT data FROM sample_chunks WHERE rig_id = $1 AND run_id = $2 AND stream = $3 "
        "AND first_index = ANY($4::bigint[])",
        p, "reading chunk data");
    for (int i = 0; i < rows(d); ++i) dec.add_data(bytea(cell(d, i, 0), "sample_chunks.data"));
  }
  return dec.finish();
}

std::vector<core::RawSample> LabReader::read(const std::string& rig, std::int64_t run, int stream,
                                             std::int64_t from, std::int64_t to) const {
  std::vector<core::RawSample> out;
  if (from > to) return out;
  std::lock_guard lk(impl_->mu);
  const auto r = impl_->q(
      "SELECT data FROM sample_chunks WHERE rig_id = $1 AND run_id = $2 AND stream = $3 AND first_index <= "
      "$5 "
      "AND last_index >= $4 ORDER BY first_index",
      {rig, std::to_string(run), std::to_string(stream), std::to_string(from), std::to_string(to)},
      "reading chunks");
  for (int i = 0; i < rows(r); ++i) storage::decode_chunk(bytea(cell(r, i, 0), "sample_chunks.data"), out);
  // Only the edge chunks can hold samples outside [from, to] (as SampleReader::read).
  const auto first = std::lower_bound(out.begin(), out.end(), from,
                                      [](const core::RawSample& s, std::int64_t i) { return s.index < i; });
  out.erase(out.begin(), first);
  const auto last = std::upper_bound(out.begin(), out.end(), to,
                                     [](std::int64_t i, const core::RawSample& s) { return i < s.index; });
  out.erase(last, out.end());
  return out;
}

}  // namespace fogrig::lab
