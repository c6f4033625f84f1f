#include "lab/reader.hpp"

#include <fmt/format.h>

#include <mutex>
#include <stdexcept>

#include "lab/lab_schema.hpp"
#include "storage/decimation.hpp"
#include "storage/storage_error.hpp"

namespace fogrig::lab {
namespace {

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

// The columns of a unit row (with its run count on that rig) and of an acceptance row, in the
// order of storage::UnitStore's and storage::AcceptanceStore's reads.
constexpr const char* kUnitColumns =
    "rig_id, serial, part_number, unit_type, hardware_revision, firmware, first_seen, last_seen, "
    "(SELECT count(DISTINCT run_id) FROM run_units l WHERE l.rig_id = units.rig_id AND l.serial = "
    "units.serial)";
constexpr const char* kAcceptanceColumns =
    "id, created_at, unit_serial, spec_name, spec_version, spec_sha256, spec, decision_rule, outcome, runs, "
    "record, authorised_by";

LabUnitRecord read_unit(const PgResult& r, int row) {
  LabUnitRecord u;
  u.rig_id = cell(r, row, 0);
  u.unit.serial = cell(r, row, 1);
  u.unit.part_number = cell(r, row, 2);
  u.unit.unit_type = cell(r, row, 3);
  u.unit.hardware_revision = cell(r, row, 4);
  u.unit.firmware = cell(r, row, 5);
  u.unit.first_seen = cell(r, row, 6);
  u.unit.last_seen = cell(r, row, 7);
  u.unit.runs = to_int(cell(r, row, 8));
  return u;
}

storage::AcceptanceRecord read_acceptance(const PgResult& r, int row, int at) {
  storage::AcceptanceRecord a;
  a.id = to_int(cell(r, row, at + 0));
  a.created_at = cell(r, row, at + 1);
  a.unit_serial = cell(r, row, at + 2);
  a.spec_name = cell(r, row, at + 3);
  a.spec_version = cell(r, row, at + 4);
  a.spec_sha256 = cell(r, row, at + 5);
  a.spec_text = cell(r, row, at + 6);
  a.decision_rule = cell(r, row, at + 7);
  a.outcome = cell(r, row, at + 8);
  const auto runs = parse_json(cell(r, row, at + 9), "acceptances.runs");
  try {
    a.runs = runs.get<std::vector<std::int64_t>>();
  } catch (const nlohmann::json::exception& e) {
    throw storage::StorageError(
        fmt::format("lab store: acceptances.runs is not a list of run ids: {}", e.what()),
        storage::StorageErrorKind::corrupt);
  }
  a.record = parse_json(cell(r, row, at + 10), "acceptances.record");
  a.authorised_by = cell(r, row, at + 11);
  return a;
}

}  // namespace

struct LabReader::Impl {
  Impl(const std::string& conninfo, PgTimeouts t) : pg(conninfo, t) {
    const int v = lab_schema_version(pg);
    if (v > kLabSchemaVersion)
      throw LabError(
          fmt::format("the lab store has schema version {}, newer than this build ({}): upgrade fogrig", v,
                      kLabSchemaVersion),
          LabErrorKind::schema);
    if (v < kLabSchemaVersion) migrate_lab(pg);  // an older (or new, empty) store: as a push would
    lab_id(pg);                                  // LabError(schema) when not a lab store
  }
  PgResult q(const std::string& sql, const std::vector<std::string>& params, std::string_view what) {
    return pg.exec_params(sql, params, what);
  }
  std::optional<storage::StreamInfo> stream(const std::string& rig, std::int64_t run, int stream);

  std::mutex mu;
  PgConnection pg;
};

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

std::vector<LabRunRecord> LabReader::list_runs(const LabRunFilter& f) const {
  if (f.limit < 1 || f.limit > 1000)
    throw std::invalid_argument(fmt::format("limit {} is out of range 1..1000", f.limit));
  std::vector<std::string> params;
  std::string where;
  auto add = [&](const std::string& cond, std::string value) {
    params.push_back(std::move(value));
    where += (where.empty() ? " WHERE " : " AND ") + fmt::format(fmt::runtime(cond), params.size());
  };
  if (f.rig) add("rig_id = ${}", *f.rig);
  if (f.status) add("status = ${}", std::string(storage::to_string(*f.status)));
  if (f.procedure) add("procedure = ${}", *f.procedure);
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
  std::lock_guard lk(impl_->mu);
  const auto r = impl_->q(fmt::format("SELECT rig_id, {} FROM runs{} ORDER BY {} LIMIT {}", kSummaryColumns,
                                      where, order, f.limit),
                          params, "listing runs");
  std::vector<LabRunRecord> out;
  for (int i = 0; i < rows(r); ++i) out.push_back({cell(r, i, 0), read_run(r, i, 1)});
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

std::vector<LabUnitRecord> LabReader::units(const std::optional<std::string>& rig) const {
  std::lock_guard lk(impl_->mu);
  const auto r =
      impl_->q(fmt::format("SELECT {} FROM units{} ORDER BY serial COLLATE \"C\", rig_id COLLATE \"C\"",
                           kUnitColumns, rig ? " WHERE rig_id = $1" : ""),
               rig ? std::vector<std::string>{*rig} : std::vector<std::string>{}, "listing units");
  std::vector<LabUnitRecord> out;
  for (int i = 0; i < rows(r); ++i) out.push_back(read_unit(r, i));
  return out;
}

std::vector<LabUnitRecord> LabReader::unit(const std::string& serial) const {
  std::lock_guard lk(impl_->mu);
  const auto r = impl_->q(
      fmt::format("SELECT {} FROM units WHERE serial = $1 ORDER BY rig_id COLLATE \"C\"", kUnitColumns),
      {serial}, "reading a unit");
  std::vector<LabUnitRecord> out;
  for (int i = 0; i < rows(r); ++i) out.push_back(read_unit(r, i));
  return out;
}

std::vector<LabRunUnitRecord> LabReader::runs_of_unit(const std::string& serial) const {
  std::lock_guard lk(impl_->mu);
  // run_units_by_serial (serial, rig_id, run_id), then each run by its key.
  const auto r = impl_->q(
      "SELECT l.rig_id, l.run_id, l.stream, l.serial, l.unit_name, l.source, r.procedure, r.status, "
      "r.created_at FROM run_units l JOIN runs r ON r.rig_id = l.rig_id AND r.id = l.run_id WHERE l.serial = "
      "$1 "
      "ORDER BY r.created_at DESC, l.rig_id COLLATE \"C\", l.run_id DESC, l.stream",
      {serial}, "reading a unit's runs");
  std::vector<LabRunUnitRecord> out;
  for (int i = 0; i < rows(r); ++i) {
    LabRunUnitRecord l;
    l.rig_id = cell(r, i, 0);
    l.link.run_id = to_int(cell(r, i, 1));
    l.link.stream = static_cast<int>(to_int(cell(r, i, 2)));
    l.link.serial = cell(r, i, 3);
    l.link.unit_name = cell(r, i, 4);
    l.link.source = cell(r, i, 5);
    l.link.procedure = cell(r, i, 6);
    l.link.status = cell(r, i, 7);
    l.link.created_at = cell(r, i, 8);
    out.push_back(std::move(l));
  }
  return out;
}

std::vector<LabAcceptanceRecord> LabReader::acceptances(const LabAcceptanceFilter& f) const {
  if (f.limit < 1 || f.limit > 1000)
    throw std::invalid_argument(fmt::format("limit {} is out of range 1..1000", f.limit));
  std::vector<std::string> params;
  std::string where;
  auto add = [&](const char* column, const std::string& value) {
    params.push_back(value);
    where += fmt::format("{}{} = ${}", where.empty() ? " WHERE " : " AND ", column, params.size());
  };
  if (f.rig) add("rig_id", *f.rig);
  if (f.unit_serial) add("unit_serial", *f.unit_serial);
  if (f.outcome) add("outcome", *f.outcome);
  // With a rig: its primary key (rig_id, id) backwards, the rig's own order.
  const char* order = f.rig ? "id DESC" : "created_at DESC, rig_id COLLATE \"C\", id DESC";
  std::lock_guard lk(impl_->mu);
  const auto r = impl_->q(fmt::format("SELECT rig_id, {} FROM acceptances{} ORDER BY {} LIMIT {}",
                                      kAcceptanceColumns, where, order, f.limit),
                          params, "listing acceptances");
  std::vector<LabAcceptanceRecord> out;
  for (int i = 0; i < rows(r); ++i) out.push_back({cell(r, i, 0), read_acceptance(r, i, 1)});
  return out;
}

std::optional<storage::AcceptanceRecord> LabReader::get_acceptance(const std::string& rig,
                                                                   std::int64_t id) const {
  std::lock_guard lk(impl_->mu);
  const auto r =
      impl_->q(fmt::format("SELECT {} FROM acceptances WHERE rig_id = $1 AND id = $2", kAcceptanceColumns),
               {rig, std::to_string(id)}, "reading an acceptance");
  if (rows(r) == 0) return std::nullopt;
  return read_acceptance(r, 0, 0);
}

std::vector<std::string> LabReader::serials_of_part(const std::string& part,
                                                    const std::optional<std::string>& rig) const {
  std::lock_guard lk(impl_->mu);
  std::vector<std::string> params{part};
  if (rig) params.push_back(*rig);
  const auto r =
      impl_->q(std::string("SELECT DISTINCT serial COLLATE \"C\" FROM units WHERE part_number = $1") +
                   (rig ? " AND rig_id = $2" : "") + " ORDER BY 1",
               params, "listing the units of a part");
  std::vector<std::string> out;
  for (int i = 0; i < rows(r); ++i) out.push_back(cell(r, i, 0));
  return out;
}

std::vector<LabAcceptanceRecord> LabReader::acceptances_of_units(
    const std::vector<std::string>& serials, const std::optional<std::string>& rig) const {
  if (serials.empty()) return {};
  // A text[] literal: each serial double-quoted, its backslashes and quotes escaped.
  std::string list = "{";
  for (const auto& s : serials) {
    list += list.size() > 1 ? ",\"" : "\"";
    for (const char c : s) {
      if (c == '\\' || c == '"') list += '\\';
      list += c;
    }
    list += '"';
  }
  list += '}';
  std::vector<std::string> params{list};
  if (rig) params.push_back(*rig);
  std::lock_guard lk(impl_->mu);
  const auto r =
      impl_->q(fmt::format("SELECT rig_id, {} FROM acceptances WHERE unit_serial = ANY($1::text[]){}",
                           kAcceptanceColumns, rig ? " AND rig_id = $2" : ""),
               params, "reading the acceptances of units");
  std::vector<LabAcceptanceRecord> out;
  for (int i = 0; i < rows(r); ++i) out.push_back({cell(r, i, 0), read_acceptance(r, i, 1)});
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

}  // namespace fogrig::lab
