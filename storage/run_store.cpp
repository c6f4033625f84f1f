#include "storage/run_store.hpp"

#include <fmt/format.h>

#include <array>
#include <mutex>

#include "storage/database.hpp"
#include "storage/schema.hpp"

namespace fogrig::storage {
namespace {

constexpr std::array<std::string_view, 9> kStatusNames{
    "planned", "running", "paused", "completed", "stopped", "aborted", "halted", "failed", "interrupted"};

nlohmann::json parse_json(const std::string& text, std::string_view column) {
  try {
    return nlohmann::json::parse(text);
  } catch (const nlohmann::json::exception& e) {
    throw StorageError(fmt::format("stored JSON of column '{}' is invalid: {}", column, e.what()),
                       StorageErrorKind::corrupt);
  }
}

constexpr const char* kRunColumns =
    "id, procedure, params, plan, rig_config, sim_config, status, created_at, started_at, ended_at, "
    "operator, "
    "reason, progress";

RunRecord read_run(const Statement& st) {
  RunRecord r;
  r.id = st.column_int64(0);
  r.procedure = st.column_text(1);
  r.params = parse_json(st.column_text(2), "runs.params");
  r.plan = parse_json(st.column_text(3), "runs.plan");
  r.rig_config = parse_json(st.column_text(4), "runs.rig_config");
  r.sim_config = parse_json(st.column_text(5), "runs.sim_config");
  r.status = run_status_from_string(st.column_text(6));
  r.created_at = st.column_text(7);
  r.started_at = st.column_text(8);
  r.ended_at = st.column_text(9);
  r.operator_name = st.column_text(10);
  r.reason = st.column_text(11);
  r.progress = parse_json(st.column_text(12), "runs.progress");
  return r;
}

}  // namespace

std::string_view to_string(RunStatus s) { return kStatusNames.at(static_cast<std::size_t>(s)); }

RunStatus run_status_from_string(std::string_view s) {
  for (std::size_t i = 0; i < kStatusNames.size(); ++i) {
    if (kStatusNames[i] == s) return static_cast<RunStatus>(i);
  }
  throw std::invalid_argument(fmt::format("'{}' is not a run status", s));
}

bool is_final(RunStatus s) {
  switch (s) {
    case RunStatus::completed:
    case RunStatus::stopped:
    case RunStatus::aborted:
    case RunStatus::halted:
    case RunStatus::failed:
      return true;
    default:
      return false;
  }
}

struct RunStore::Impl {
  explicit Impl(const std::string& p) : db(p) { migrate(db); }
  std::mutex mu;  // the connection is opened without SQLite's own mutex: calls serialise here
  Database db;

  RunStatus status_of(std::int64_t run) {
    auto st = db.prepare("SELECT status FROM runs WHERE id = ?");
    st.bind(1, run);
    if (!st.step()) throw StorageError(fmt::format("run {} not found", run), StorageErrorKind::not_found);
    return run_status_from_string(st.column_text(0));
  }

  void update_json(std::int64_t run, const char* column, const nlohmann::json& value) {
    auto st = db.prepare(fmt::format("UPDATE runs SET {} = ? WHERE id = ?", column));
    st.bind(1, value.dump()).bind(2, run).run();
    if (db.changes() == 0)
      throw StorageError(fmt::format("run {} not found", run), StorageErrorKind::not_found);
  }
};

RunStore::RunStore(const std::string& path) : impl_(std::make_unique<Impl>(path)) {}
RunStore::~RunStore() = default;

std::int64_t RunStore::create_run(const std::string& procedure, const nlohmann::json& params,
                                  const nlohmann::json& plan, const nlohmann::json& rig_config,
                                  const nlohmann::json& sim_config, const std::string& operator_name) {
  std::lock_guard lock(impl_->mu);
  auto st = impl_->db.prepare(
      "INSERT INTO runs(procedure, params, plan, rig_config, sim_config, status, created_at, operator) "
      "VALUES (?, ?, ?, ?, ?, 'planned', ?, ?)");
  st.bind(1, procedure).bind(2, params.dump()).bind(3, plan.dump()).bind(4, rig_config.dump());
  st.bind(5, sim_config.dump()).bind(6, utc_now_iso()).bind(7, operator_name);
  st.run();
  return impl_->db.last_insert_rowid();
}

void RunStore::set_status(std::int64_t run, RunStatus status, const std::string& reason) {
  std::lock_guard lock(impl_->mu);
  auto& db = impl_->db;
  Transaction tx(db);
  const RunStatus old = impl_->status_of(run);
  if (is_final(old)) {
    if (old == status) return;  // idempotent
    throw StorageError(
        fmt::format("run {} is {}: a final status cannot become {}", run, to_string(old), to_string(status)));
  }
  const std::string now = utc_now_iso();
  auto st = db.prepare(
      "UPDATE runs SET status = ?1, reason = ?2, "
      "started_at = CASE WHEN ?1 = 'running' AND started_at = '' THEN ?3 ELSE started_at END, "
      "ended_at = CASE WHEN ?4 THEN ?3 ELSE ended_at END WHERE id = ?5");
  st.bind(1, to_string(status)).bind(2, reason).bind(3, now).bind(4, is_final(status) ? 1 : 0).bind(5, run);
  st.run();
  tx.commit();
}

void RunStore::set_plan(std::int64_t run, const nlohmann::json& plan) {
  std::lock_guard lock(impl_->mu);
  impl_->update_json(run, "plan", plan);
}

void RunStore::set_progress(std::int64_t run, const nlohmann::json& progress) {
  std::lock_guard lock(impl_->mu);
  impl_->update_json(run, "progress", progress);
}

std::vector<std::int64_t> RunStore::mark_interrupted(const std::string& reason) {
  std::lock_guard lock(impl_->mu);
  auto& db = impl_->db;
  Transaction tx(db);
  std::vector<std::int64_t> ids;
  {
    auto st = db.prepare("SELECT id FROM runs WHERE status IN ('running', 'paused') ORDER BY id");
    while (st.step()) ids.push_back(st.column_int64(0));
  }
  auto upd = db.prepare("UPDATE runs SET status = 'interrupted', reason = ? WHERE id = ?");
  auto ev = db.prepare(
      "INSERT INTO events(run_id, time, sample, level, source, message, data) VALUES (?, ?, -1, 'warning', "
      "'engine', ?, '{}')");
  const std::string now = utc_now_iso();
  for (const auto id : ids) {
    upd.bind(1, reason).bind(2, id).run();
    ev.bind(1, id).bind(2, now).bind(3, "run interrupted: " + reason).run();
  }
  tx.commit();
  return ids;
}

std::optional<RunRecord> RunStore::get_run(std::int64_t run) const {
  std::lock_guard lock(impl_->mu);
  auto guard = impl_->db.cached(fmt::format("SELECT {} FROM runs WHERE id = ?", kRunColumns));
  Statement& st = *guard;
  st.bind(1, run);
  if (!st.step()) return std::nullopt;
  return read_run(st);
}

std::vector<RunRecord> RunStore::list_runs(const RunFilter& filter) const {
  std::lock_guard lock(impl_->mu);
  if (filter.limit < 1 || filter.limit > 1000) {
    throw std::invalid_argument(fmt::format("limit {} is out of range 1..1000", filter.limit));
  }
  constexpr const char* kSummaryColumns =
      "id, procedure, 'null', 'null', 'null', CASE WHEN sim_config IS NULL OR sim_config = 'null' THEN "
      "'null' "
      "ELSE '{}' END, status, created_at, started_at, ended_at, operator, reason, progress";
  auto guard = impl_->db.cached(fmt::format(
      "SELECT {} FROM runs WHERE (?1 IS NULL OR status = ?1) AND (?2 IS NULL OR procedure = ?2) "
      "AND (?3 IS NULL OR id < ?3) AND (?5 IS NULL OR instr(lower(id || ' ' || procedure || ' ' || "
      "status || ' ' || coalesce(operator, '') || ' ' || coalesce(reason, '')), lower(?5)) > 0) "
      "ORDER BY id DESC LIMIT ?4",
      filter.summary ? kSummaryColumns : kRunColumns));
  Statement& st = *guard;
  if (filter.status) st.bind(1, to_string(*filter.status));
  if (filter.procedure) st.bind(2, *filter.procedure);
  if (filter.before) st.bind(3, *filter.before);
  st.bind(4, filter.limit);
  if (filter.text) st.bind(5, *filter.text);
  std::vector<RunRecord> out;
  while (st.step()) out.push_back(read_run(st));
  return out;
}

std::vector<std::int64_t> RunStore::count_by_status() const {
  std::lock_guard lock(impl_->mu);
  std::vector<std::int64_t> n(kStatusNames.size(), 0);
  auto guard = impl_->db.cached("SELECT status, COUNT(*) FROM runs GROUP BY status");
  Statement& st = *guard;
  while (st.step())
    n.at(static_cast<std::size_t>(run_status_from_string(st.column_text(0)))) = st.column_int64(1);
  return n;
}

std::int64_t RunStore::begin_segment(std::int64_t run, int stream, const std::string& label,
                                     const std::string& kind, std::int64_t first_sample,
                                     const nlohmann::json& conditions) {
  std::lock_guard lock(impl_->mu);
  auto st = impl_->db.prepare(
      "INSERT INTO segments(run_id, stream, label, kind, first_sample, last_sample, conditions) "
      "VALUES (?, ?, ?, ?, ?, -1, ?)");
  st.bind(1, run)
      .bind(2, stream)
      .bind(3, label)
      .bind(4, kind)
      .bind(5, first_sample)
      .bind(6, conditions.dump());
  st.run();
  return impl_->db.last_insert_rowid();
}

void RunStore::end_segment(std::int64_t segment, std::int64_t last_sample) {
  std::lock_guard lock(impl_->mu);
  auto st = impl_->db.prepare("UPDATE segments SET last_sample = ? WHERE id = ?");
  st.bind(1, last_sample).bind(2, segment).run();
  if (impl_->db.changes() == 0)
    throw StorageError(fmt::format("segment {} not found", segment), StorageErrorKind::not_found);
}

void RunStore::end_segment(std::int64_t segment, std::int64_t last_sample, const nlohmann::json& conditions) {
  std::lock_guard lock(impl_->mu);
  auto st = impl_->db.prepare("UPDATE segments SET last_sample = ?, conditions = ? WHERE id = ?");
  st.bind(1, last_sample).bind(2, conditions.dump()).bind(3, segment).run();
  if (impl_->db.changes() == 0)
    throw StorageError(fmt::format("segment {} not found", segment), StorageErrorKind::not_found);
}

std::vector<SegmentRecord> RunStore::segments(std::int64_t run) const {
  std::lock_guard lock(impl_->mu);
  auto guard = impl_->db.cached(
      "SELECT id, run_id, stream, label, kind, first_sample, last_sample, conditions FROM segments "
      "WHERE run_id = ? ORDER BY id");
  Statement& st = *guard;
  st.bind(1, run);
  std::vector<SegmentRecord> out;
  while (st.step()) {
    SegmentRecord s;
    s.id = st.column_int64(0);
    s.run_id = st.column_int64(1);
    s.stream = st.column_int(2);
    s.label = st.column_text(3);
    s.kind = st.column_text(4);
    s.first_sample = st.column_int64(5);
    s.last_sample = st.column_int64(6);
    s.conditions = parse_json(st.column_text(7), "segments.conditions");
    out.push_back(std::move(s));
  }
  return out;
}

std::int64_t RunStore::add_event(std::int64_t run, const std::string& level, const std::string& source,
                                 const std::string& message, const nlohmann::json& data,
                                 std::int64_t sample) {
  std::lock_guard lock(impl_->mu);
  auto guard = impl_->db.cached(
      "INSERT INTO events(run_id, time, sample, level, source, message, data) VALUES (?, ?, ?, ?, ?, ?, ?)");
  Statement& st = *guard;
  st.bind(1, run).bind(2, utc_now_iso()).bind(3, sample).bind(4, level).bind(5, source).bind(6, message);
  st.bind(7, data.dump()).run();
  return impl_->db.last_insert_rowid();
}

std::vector<EventRecord> RunStore::events(std::int64_t run, std::int64_t after_id, int limit) const {
  std::lock_guard lock(impl_->mu);
  auto guard = impl_->db.cached(
      "SELECT id, run_id, time, sample, level, source, message, data FROM events WHERE run_id = ? AND id > ? "
      "ORDER BY id LIMIT ?");
  Statement& st = *guard;
  st.bind(1, run).bind(2, after_id).bind(3, limit);
  std::vector<EventRecord> out;
  while (st.step()) {
    EventRecord e;
    e.id = st.column_int64(0);
    e.run_id = st.column_int64(1);
    e.time = st.column_text(2);
    e.sample = st.column_int64(3);
    e.level = st.column_text(4);
    e.source = st.column_text(5);
    e.message = st.column_text(6);
    e.data = parse_json(st.column_text(7), "events.data");
    out.push_back(std::move(e));
  }
  return out;
}

std::int64_t RunStore::put_result(std::int64_t run, const std::string& pipeline, int version,
                                  const nlohmann::json& result, int stream) {
  if (stream < 0)
    throw std::invalid_argument("result stream must be >= 0 (got " + std::to_string(stream) + ")");
  std::lock_guard lock(impl_->mu);
  auto st = impl_->db.prepare(
      "INSERT INTO results(run_id, stream, pipeline, version, result, created_at) VALUES (?, ?, ?, ?, ?, ?)");
  st.bind(1, run).bind(2, stream).bind(3, pipeline).bind(4, version).bind(5, result.dump());
  st.bind(6, utc_now_iso()).run();
  return impl_->db.last_insert_rowid();
}

std::vector<ResultRecord> RunStore::results(std::int64_t run, std::optional<int> stream) const {
  std::lock_guard lock(impl_->mu);
  auto guard = impl_->db.cached(
      "SELECT id, run_id, stream, pipeline, version, result, created_at FROM results WHERE id IN "
      "(SELECT max(id) FROM results WHERE run_id = ?1 AND (?2 < 0 OR stream = ?2) GROUP BY stream, pipeline) "
      "ORDER BY stream, pipeline");
  Statement& st = *guard;
  st.bind(1, run).bind(2, stream ? *stream : -1);
  std::vector<ResultRecord> out;
  while (st.step()) {
    ResultRecord r;
    r.id = st.column_int64(0);
    r.run_id = st.column_int64(1);
    r.stream = st.column_int(2);
    r.pipeline = st.column_text(3);
    r.version = st.column_int(4);
    r.result = parse_json(st.column_text(5), "results.result");
    r.created_at = st.column_text(6);
    out.push_back(std::move(r));
  }
  return out;
}

bool RunStore::integrity_ok() const {
  std::lock_guard lock(impl_->mu);
  return impl_->db.query_text("PRAGMA integrity_check") == "ok";
}

const std::string& RunStore::path() const { return impl_->db.path(); }

}  // namespace fogrig::storage
