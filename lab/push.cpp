#include "lab/push.hpp"

#include <fmt/format.h>

#include <nlohmann/json.hpp>
#include <set>
#include <span>
#include <stdexcept>
#include <vector>

#include "lab/lab_schema.hpp"
#include "lab/pg.hpp"
#include "lab/table_specs.hpp"
#include "storage/database.hpp"
#include "storage/run_store.hpp"
#include "storage/schema.hpp"

namespace fogrig::lab {
namespace {

// Position of one table: the highest rowid sent, and a mark (runs: the runs re-sent while not
// final, {"<run id>": first chunk rowid to re-send}; units: the highest last_seen sent).
struct Position {
  std::int64_t last_rowid = 0;
  std::string mark;
};

std::string id_list(const std::set<std::int64_t>& ids) {
  std::string s;
  for (const auto id : ids) s += (s.empty() ? "" : ",") + std::to_string(id);
  return s.empty() ? "NULL" : s;
}

// Rolls a transaction back unless released (SQLite read snapshot or PostgreSQL transaction).
template <class F>
struct Undo {
  F f;
  bool armed = true;
  ~Undo() {
    if (armed) try {
        f();
      } catch (...) {
      }
  }
};
template <class F>
Undo(F) -> Undo<F>;

// The rows past the position of (lab, rig) in every uploaded table.
Backlog backlog_in(storage::Database& db, const std::string& lab, const std::string& rig_id) {
  std::map<std::string, std::int64_t> pos;
  auto st = db.prepare("SELECT table_name, last_rowid FROM lab_uploads WHERE lab_id = ? AND rig_id = ?");
  st.bind(1, lab).bind(2, rig_id);
  while (st.step()) pos[st.column_text(0)] = st.column_int64(1);
  Backlog b;
  for (const auto& t : table_specs(false)) {
    const std::string name = t.name;
    b.rows += db.query_int(fmt::format("SELECT count(*) FROM {} WHERE rowid > {}", name, pos[name]));
    if (name == "sample_chunks")
      b.chunk_bytes = db.query_int(fmt::format(
          "SELECT coalesce(sum(length(summary) + length(data)), 0) FROM sample_chunks WHERE rowid > {}",
          pos[name]));
  }
  return b;
}

}  // namespace

void check_rig_id(const std::string& id) {
  bool ok = !id.empty() && id.size() <= 64;
  for (const char ch : id)
    ok = ok && ((ch >= 'a' && ch <= 'z') || (ch >= 'A' && ch <= 'Z') || (ch >= '0' && ch <= '9') ||
                ch == '.' || ch == '_' || ch == '-');
  if (!ok) throw std::invalid_argument(fmt::format("rig id '{}': 1 to 64 of A-Z a-z 0-9 . _ -", id));
}

Backlog rig_backlog(const std::string& db_path, const std::string& lab_id, const std::string& rig_id) {
  storage::Database db(db_path, storage::DatabaseOptions{5000, false});  // migrated by its writer
  std::string lab = lab_id;
  if (lab.empty()) {
    auto st = db.prepare("SELECT lab_id FROM lab_uploads WHERE rig_id = ? ORDER BY updated_at DESC LIMIT 1");
    st.bind(1, rig_id);
    if (st.step()) lab = st.column_text(0);
  }
  return backlog_in(db, lab, rig_id);
}

void PushStats::add(const PushStats& o) {
  for (const auto& [name, c] : o.tables) {
    tables[name].sent += c.sent;
    tables[name].written += c.written;
  }
  chunk_bytes_sent += o.chunk_bytes_sent;
  batches += o.batches;
  more = o.more;
}

struct LabPusher::Impl {
  PushOptions opt;
  storage::Database db;
  PgConnection pg;
  std::string lab;
  std::vector<TableSpec> specs;

  Impl(const std::string& db_path, const std::string& conninfo, PushOptions o)
      : opt(std::move(o)), db(db_path, storage::DatabaseOptions{5000, false}), pg(conninfo, opt.timeouts) {
    check_rig_id(opt.rig_id);
    storage::migrate(db);
    // A commit the lab acknowledged must survive a crash of the lab's server, or the position
    // would move past rows the lab then loses: on for this session whatever the server's default.
    pg.exec("SET synchronous_commit TO on", "setting synchronous_commit");
    if (opt.statement_timeout_ms > 0)
      pg.exec(fmt::format("SET statement_timeout TO {}", opt.statement_timeout_ms),
              "setting statement_timeout");
    migrate_lab(pg);
    lab = fogrig::lab::lab_id(pg);
    // results.stream exists from a later rig schema on: read it only when there.
    const auto has_stream =
        db.query_int("SELECT count(*) FROM pragma_table_info('results') WHERE name = 'stream'");
    specs = table_specs(has_stream > 0);
  }

  std::map<std::string, Position> positions() {
    std::map<std::string, Position> p;
    auto st =
        db.prepare("SELECT table_name, last_rowid, mark FROM lab_uploads WHERE lab_id = ? AND rig_id = ?");
    st.bind(1, lab).bind(2, opt.rig_id);
    while (st.step()) p[st.column_text(0)] = {st.column_int64(1), st.column_text(2)};
    return p;
  }

  std::string select_sql(const TableSpec& t, const Position& pos, const std::set<std::int64_t>& resend,
                         const nlohmann::json& open_chunks) const {
    std::string cols;
    const bool chunks = std::string_view(t.name) == "sample_chunks";
    for (const auto& c : t.cols) cols += fmt::format(", {}", c.expr ? c.expr : c.name);
    if (chunks) {
      // New chunks, then the chunks of runs still growing from their first open chunk on.
      std::string again;
      for (const auto& [run, from] : open_chunks.items())
        again += fmt::format(" OR (c.run_id = {} AND c.rowid >= {} AND c.rowid <= {})", std::stoll(run),
                             from.get<std::int64_t>(), pos.last_rowid);
      return fmt::format(
          "SELECT c.rowid{} FROM sample_chunks c JOIN runs r ON r.id = c.run_id WHERE c.rowid > {}{} "
          "ORDER BY c.rowid",
          cols, pos.last_rowid, again);
    }
    const std::string name = t.name;
    std::string where = fmt::format("rowid > {}", pos.last_rowid);
    if (name == "runs") where += fmt::format(" OR id IN ({})", id_list(resend));
    if (name == "segments" || name == "streams" || name == "run_units")
      where += fmt::format(" OR run_id IN ({})", id_list(resend));
    if (name == "units" && !pos.mark.empty()) where += " OR last_seen >= ?1";
    std::string sql = fmt::format("SELECT rowid{} FROM {} WHERE {} ORDER BY rowid", cols, name, where);
    if (name == "events") sql += fmt::format(" LIMIT {}", opt.max_rows);
    return sql;
  }

  // Streams one table's selected rows into a staging table and upserts them; returns the counts
  // and updates the table's new position.
  TableCounts send_table(const TableSpec& t, const std::string& sql, const std::string& units_mark,
                         Position& next, std::int64_t& chunk_bytes, bool& more) {
    const bool chunks = std::string_view(t.name) == "sample_chunks";
    auto st = db.prepare(sql);
    if (std::string_view(t.name) == "units" && sql.find("?1") != std::string::npos) st.bind(1, units_mark);
    TableCounts n;
    std::string buf;
    bool copying = false;
    const std::string what = fmt::format("sending {}", t.name);
    std::string collist = "rig_id";
    for (const auto& c : t.cols) collist += fmt::format(", {}", c.name);
    while (st.step()) {
      const std::int64_t rowid = st.column_int64(0);
      if (chunks && rowid > next.last_rowid && chunk_bytes >= opt.max_chunk_bytes) {
        more = true;  // the budget is spent: the rest goes in the next batch
        break;
      }
      if (!copying) {
        pg.exec(
            fmt::format(
                "CREATE TEMP TABLE stage_{0} (LIKE {0} INCLUDING DEFAULTS INCLUDING STORAGE) ON COMMIT DROP",
                t.name),
            fmt::format("staging {}", t.name));
        pg.begin_copy(fmt::format("COPY stage_{} ({}) FROM STDIN", t.name, collist), what);
        copying = true;
      }
      append_text(buf, opt.rig_id);
      for (std::size_t i = 0; i < t.cols.size(); ++i) {
        const int col = static_cast<int>(i) + 1;
        buf += '\t';
        if (st.is_null(col)) {
          buf += "\\N";
        } else if (t.cols[i].kind == Kind::blob) {
          const auto b = st.column_blob(col);
          append_hex(buf, b);
          chunk_bytes += static_cast<std::int64_t>(b.size());
        } else {
          append_text(buf, st.column_text(col));
        }
      }
      buf += '\n';
      if (std::string_view(t.name) == "units") {
        const auto seen = st.column_text(7);
        if (seen > next.mark) next.mark = seen;
      }
      if (rowid > next.last_rowid) next.last_rowid = rowid;
      ++n.sent;
      if (buf.size() >= (1u << 20)) {
        pg.put_copy(buf, what);
        buf.clear();
      }
    }
    if (std::string_view(t.name) == "events" && n.sent >= opt.max_rows) more = true;
    if (!copying) return n;
    pg.put_copy(buf, what);
    pg.end_copy(what);
    std::string keys = "rig_id", sets, lhs, rhs;
    for (const auto* k : t.keys) keys += fmt::format(", {}", k);
    for (const auto& c : t.cols) {
      bool key = false;
      for (const auto* k : t.keys) key = key || std::string_view(k) == c.name;
      if (key || std::string_view(c.name) == "rig_chunk_id") continue;
      sets += fmt::format("{}{} = EXCLUDED.{}", sets.empty() ? "" : ", ", c.name, c.name);
      lhs += fmt::format("{}{}.{}", lhs.empty() ? "" : ", ", t.name, c.name);
      rhs += fmt::format("{}EXCLUDED.{}", rhs.empty() ? "" : ", ", c.name);
    }
    const std::string conflict =
        t.mutable_rows ? fmt::format("DO UPDATE SET {} WHERE ({}) IS DISTINCT FROM ({})", sets, lhs, rhs)
                       : std::string("DO NOTHING");
    const auto r =
        pg.exec(fmt::format("INSERT INTO {0} ({1}) SELECT {1} FROM stage_{0} ON CONFLICT ({2}) {3}", t.name,
                            collist, keys, conflict),
                fmt::format("writing {} of rig {}", t.name, opt.rig_id));
    n.written = affected_rows(r);
    return n;
  }

  PushStats push_batch() {
    PushStats stats;
    stats.batches = 1;
    auto pos = positions();
    // The runs re-sent while they grow: not final when last sent.
    std::set<std::int64_t> resend;
    nlohmann::json open_chunks = nlohmann::json::object();
    if (!pos["runs"].mark.empty()) {
      try {
        open_chunks = nlohmann::json::parse(pos["runs"].mark);
      } catch (const nlohmann::json::exception&) {
        throw storage::StorageError(
            fmt::format("{}: lab_uploads mark of runs is not JSON: {}", db.path(), pos["runs"].mark),
            storage::StorageErrorKind::corrupt);
      }
      for (const auto& [run, from] : open_chunks.items()) resend.insert(std::stoll(run));
    }

    db.exec("BEGIN");  // one read snapshot for the whole batch
    Undo end_read{[this] { db.exec("ROLLBACK"); }};
    // The chunk partitions this batch needs, each created (if missing) in its own short
    // transaction first: creating one inside the batch's transaction, which already holds a lock
    // on sample_chunks from its staging table, deadlocks with another rig doing the same.
    {
      auto st =
          db.prepare(fmt::format("SELECT DISTINCT substr(created_at, 1, 7) FROM runs WHERE id IN "
                                 "(SELECT DISTINCT run_id FROM sample_chunks WHERE rowid > {}) OR id IN ({})",
                                 pos["sample_chunks"].last_rowid, id_list(resend)));
      while (st.step()) {
        pg.exec("BEGIN", "creating a chunk partition");
        Undo undo{[this] { pg.exec("ROLLBACK", "rolling back a chunk partition"); }};
        ensure_chunk_partition(pg, st.column_text(0));
        pg.exec("COMMIT", "creating a chunk partition");
        undo.armed = false;
      }
    }
    pg.exec("BEGIN", "starting the upload transaction");
    Undo pg_rollback{[this] { pg.exec("ROLLBACK", "rolling back the upload"); }};

    std::map<std::string, Position> next = pos;
    for (const auto& t : specs) {
      const std::string sql = select_sql(t, pos[t.name], resend, open_chunks);
      bool more = false;
      stats.tables[t.name] =
          send_table(t, sql, pos["units"].mark, next[t.name], stats.chunk_bytes_sent, more);
      stats.more = stats.more || more;
    }
    // Runs not final in this snapshot are re-sent next time, with their chunks from each
    // stream's last (possibly still growing) chunk on.
    nlohmann::json open = nlohmann::json::object();
    {
      auto st = db.prepare(fmt::format("SELECT id, status FROM runs WHERE id > {} OR id IN ({})",
                                       pos["runs"].last_rowid, id_list(resend)));
      auto first_open = db.prepare(
          "SELECT min(m) FROM (SELECT max(rowid) AS m FROM sample_chunks WHERE run_id = ? GROUP BY stream)");
      const std::int64_t after_all = db.query_int("SELECT coalesce(max(rowid), 0) + 1 FROM sample_chunks");
      while (st.step()) {
        bool final = false;
        try {
          final = storage::is_final(storage::run_status_from_string(st.column_text(1)));
        } catch (const std::invalid_argument&) {
        }
        if (final) continue;
        const std::int64_t run = st.column_int64(0);
        first_open.reset();
        first_open.bind(1, run);
        std::int64_t from = after_all;
        if (first_open.step() && !first_open.is_null(0)) from = first_open.column_int64(0);
        open[std::to_string(run)] = from;
      }
    }
    next["runs"].mark = open.empty() ? "" : open.dump();

    pg.exec_params(
        "INSERT INTO rigs(rig_id, last_upload) VALUES ($1, now()) ON CONFLICT (rig_id) DO UPDATE SET "
        "last_upload = excluded.last_upload",
        {opt.rig_id}, "recording the rig's upload");
    pg.exec("COMMIT", "committing the upload");
    pg_rollback.armed = false;
    db.exec("COMMIT");
    end_read.armed = false;

    // Only now the position: a crash before this line re-sends rows the lab already holds.
    storage::Transaction tx(db);
    auto up = db.prepare(
        "INSERT INTO lab_uploads(lab_id, rig_id, table_name, last_rowid, mark, updated_at) VALUES (?, ?, ?, "
        "?, ?, ?) "
        "ON CONFLICT(lab_id, rig_id, table_name) DO UPDATE SET last_rowid = excluded.last_rowid, "
        "mark = excluded.mark, updated_at = excluded.updated_at");
    const auto now = storage::utc_now_iso();
    for (const auto& [name, p] : next) {
      up.bind(1, lab).bind(2, opt.rig_id).bind(3, name).bind(4, p.last_rowid).bind(5, p.mark).bind(6, now);
      up.run();
    }
    tx.commit();
    return stats;
  }

  Backlog backlog() { return backlog_in(db, lab, opt.rig_id); }
};

LabPusher::LabPusher(const std::string& db_path, const std::string& conninfo, PushOptions options)
    : impl_(std::make_unique<Impl>(db_path, conninfo, std::move(options))) {}

LabPusher::~LabPusher() = default;

PushStats LabPusher::push_batch() { return impl_->push_batch(); }

PushStats LabPusher::push_all() {
  PushStats total;
  do {
    total.add(impl_->push_batch());
  } while (total.more);
  return total;
}

Backlog LabPusher::backlog() { return impl_->backlog(); }

const std::string& LabPusher::lab_id() const { return impl_->lab; }

void LabPusher::interrupt() { impl_->pg.interrupt(); }

}  // namespace fogrig::lab
