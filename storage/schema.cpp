#include "storage/schema.hpp"

#include <fmt/format.h>

#include <array>

namespace fogrig::storage {
namespace {

// migrations[i] takes the schema from version i to i+1. Never edit a shipped entry: add one.
constexpr std::array<const char*, kSchemaVersion> kMigrations{
    // 0 -> 1: the run record.
    R"sql(
CREATE TABLE runs (
  id INTEGER PRIMARY KEY AUTOINCREMENT,
  procedure TEXT NOT NULL,
  params TEXT NOT NULL DEFAULT '{}',
  plan TEXT NOT NULL DEFAULT '{}',
  rig_config TEXT NOT NULL DEFAULT '{}',
  sim_config TEXT NOT NULL DEFAULT 'null',
  status TEXT NOT NULL,
  created_at TEXT NOT NULL,
  started_at TEXT NOT NULL DEFAULT '',
  ended_at TEXT NOT NULL DEFAULT '',
  operator TEXT NOT NULL DEFAULT '',
  reason TEXT NOT NULL DEFAULT '',
  progress TEXT NOT NULL DEFAULT '{}'
);
CREATE INDEX runs_by_status ON runs(status, id);
CREATE INDEX runs_by_procedure ON runs(procedure, id);
CREATE TABLE segments (
  id INTEGER PRIMARY KEY AUTOINCREMENT,
  run_id INTEGER NOT NULL REFERENCES runs(id) ON DELETE CASCADE,
  stream INTEGER NOT NULL,
  label TEXT NOT NULL,
  kind TEXT NOT NULL,
  first_sample INTEGER NOT NULL,
  last_sample INTEGER NOT NULL DEFAULT -1,
  conditions TEXT NOT NULL DEFAULT '{}'
);
CREATE INDEX segments_by_run ON segments(run_id, id);
CREATE TABLE events (
  id INTEGER PRIMARY KEY AUTOINCREMENT,
  run_id INTEGER NOT NULL REFERENCES runs(id) ON DELETE CASCADE,
  time TEXT NOT NULL,
  sample INTEGER NOT NULL DEFAULT -1,
  level TEXT NOT NULL,
  source TEXT NOT NULL,
  message TEXT NOT NULL,
  data TEXT NOT NULL DEFAULT '{}'
);
CREATE INDEX events_by_run ON events(run_id, id);
CREATE TABLE results (
  id INTEGER PRIMARY KEY AUTOINCREMENT,
  run_id INTEGER NOT NULL REFERENCES runs(id) ON DELETE CASCADE,
  pipeline TEXT NOT NULL,
  version INTEGER NOT NULL,
  result TEXT NOT NULL,
  created_at TEXT NOT NULL
);
CREATE INDEX results_by_run ON results(run_id, pipeline, id);
)sql",
    // 1 -> 2: chunked lossless samples. The covering index lets decimated reads scan chunk
    // summaries without touching the (large) data blobs.
    R"sql(
CREATE TABLE streams (
  run_id INTEGER NOT NULL REFERENCES runs(id) ON DELETE CASCADE,
  stream INTEGER NOT NULL,
  layout TEXT NOT NULL,
  PRIMARY KEY (run_id, stream)
);
CREATE TABLE sample_chunks (
  id INTEGER PRIMARY KEY AUTOINCREMENT,
  run_id INTEGER NOT NULL,
  stream INTEGER NOT NULL,
  first_index INTEGER NOT NULL,
  last_index INTEGER NOT NULL,
  count INTEGER NOT NULL,
  encoding INTEGER NOT NULL,
  summary BLOB NOT NULL,
  data BLOB NOT NULL,
  FOREIGN KEY (run_id, stream) REFERENCES streams(run_id, stream) ON DELETE CASCADE
);
CREATE INDEX sample_chunks_by_index ON sample_chunks(run_id, stream, first_index, last_index, count, summary);
)sql",
    // 2 -> 3: the units under test (storage/unit_store.hpp) and which unit each run stream recorded.
    R"sql(
CREATE TABLE units (
  serial TEXT PRIMARY KEY,
  part_number TEXT NOT NULL DEFAULT '',
  unit_type TEXT NOT NULL DEFAULT '',
  hardware_revision TEXT NOT NULL DEFAULT '',
  firmware TEXT NOT NULL DEFAULT '',
  first_seen TEXT NOT NULL,
  last_seen TEXT NOT NULL
);
CREATE TABLE run_units (
  run_id INTEGER NOT NULL REFERENCES runs(id) ON DELETE CASCADE,
  stream INTEGER NOT NULL,
  serial TEXT NOT NULL REFERENCES units(serial),
  unit_name TEXT NOT NULL DEFAULT '',
  source TEXT NOT NULL DEFAULT 'reported',
  PRIMARY KEY (run_id, stream)
);
CREATE INDEX run_units_by_serial ON run_units(serial, run_id);
)sql",
    // 3 -> 4: acceptances of units against specification sheets (storage/acceptance_store.hpp).
    // Self-contained: the unit is named by its serial; the runs judged are a JSON array of run ids.
    R"sql(
CREATE TABLE acceptances (
  id INTEGER PRIMARY KEY AUTOINCREMENT,
  created_at TEXT NOT NULL,
  unit_serial TEXT NOT NULL,
  spec_name TEXT NOT NULL,
  spec_version TEXT NOT NULL,
  spec_sha256 TEXT NOT NULL,
  spec TEXT NOT NULL,
  decision_rule TEXT NOT NULL,
  outcome TEXT NOT NULL CHECK (outcome IN ('pass', 'fail', 'error')),
  runs TEXT NOT NULL DEFAULT '[]',
  record TEXT NOT NULL,
  authorised_by TEXT NOT NULL DEFAULT ''
);
CREATE INDEX acceptances_by_unit ON acceptances(unit_serial, id);
CREATE INDEX acceptances_by_outcome ON acceptances(outcome, id);
)sql",
    // 4 -> 5: the upload position of each table into a lab store (lab/push.hpp, docs/lab.md),
    // per lab store (its lab_id) and rig id. Self-contained: names no other table.
    R"sql(
CREATE TABLE lab_uploads (
  lab_id TEXT NOT NULL,
  rig_id TEXT NOT NULL,
  table_name TEXT NOT NULL,
  last_rowid INTEGER NOT NULL DEFAULT 0,
  mark TEXT NOT NULL DEFAULT '',
  updated_at TEXT NOT NULL,
  PRIMARY KEY (lab_id, rig_id, table_name)
);
)sql",
    // 5 -> 6: the stream (unit) of the run a result judges: the pipelines run once per recorded stream.
    // Rows from before are stream 0's. Self-contained: one column and its index.
    R"sql(
ALTER TABLE results ADD COLUMN stream INTEGER NOT NULL DEFAULT 0;
CREATE INDEX results_by_run_stream ON results(run_id, stream, pipeline, id);
)sql",
    // 6 -> 7: bearer tokens managed at run time and the audit trail of changing requests
    // (storage/token_store.hpp). Self-contained: names no other table. A token is kept as the
    // SHA-256 of its secret only; audit rows are only ever inserted.
    R"sql(
CREATE TABLE tokens (
  name TEXT PRIMARY KEY,
  role TEXT NOT NULL CHECK (role IN ('viewer', 'operator', 'admin')),
  sha256 TEXT NOT NULL UNIQUE,
  created_at TEXT NOT NULL,
  expires_at TEXT NOT NULL DEFAULT '',
  revoked_at TEXT NOT NULL DEFAULT '',
  created_by TEXT NOT NULL DEFAULT ''
);
CREATE TABLE audit (
  id INTEGER PRIMARY KEY AUTOINCREMENT,
  time TEXT NOT NULL,
  token TEXT NOT NULL DEFAULT '',
  role TEXT NOT NULL DEFAULT '',
  client TEXT NOT NULL DEFAULT '',
  method TEXT NOT NULL,
  path TEXT NOT NULL,
  summary TEXT NOT NULL DEFAULT '',
  status INTEGER NOT NULL,
  outcome TEXT NOT NULL DEFAULT ''
);
CREATE INDEX audit_by_token ON audit(token, id);
)sql",
    // 7 -> 8: the certificates the station issued, each signed document's exact bytes
    // (storage/certificate_store.hpp), so the rig and the lab store can serve it again without
    // the key. Self-contained: the acceptance is named by its id.
    R"sql(
CREATE TABLE certificates (
  id INTEGER PRIMARY KEY AUTOINCREMENT,
  certificate_id TEXT NOT NULL UNIQUE,
  acceptance_id INTEGER NOT NULL,
  issued_at TEXT NOT NULL,
  document TEXT NOT NULL
);
CREATE INDEX certificates_by_acceptance ON certificates(acceptance_id, issued_at, id);
)sql",
};

}  // namespace

int schema_version(Database& db) {
  const auto has_table =
      db.query_int("SELECT count(*) FROM sqlite_master WHERE type='table' AND name='schema_version'");
  if (has_table == 0) return 0;
  return static_cast<int>(db.query_int("SELECT coalesce(max(version), 0) FROM schema_version"));
}

void migrate(Database& db, int target) {
  if (target > kSchemaVersion) {
    throw StorageError(fmt::format("schema migration of {}: target version {} unknown (this build knows {})",
                                   db.path(), target, kSchemaVersion));
  }
  if (schema_version(db) >= target) {
    // Still refuse a database from a newer build.
    const int v = schema_version(db);
    if (v > kSchemaVersion) {
      throw StorageError(fmt::format("database {} has schema version {}, newer than this build ({})",
                                     db.path(), v, kSchemaVersion));
    }
    return;
  }
  for (;;) {
    Transaction tx(db);  // re-read the version under the write lock: another opener may have migrated
    db.exec(
        "CREATE TABLE IF NOT EXISTS schema_version (version INTEGER PRIMARY KEY, applied_at TEXT NOT NULL)");
    const int v = schema_version(db);
    if (v > kSchemaVersion) {
      throw StorageError(fmt::format("database {} has schema version {}, newer than this build ({})",
                                     db.path(), v, kSchemaVersion));
    }
    if (v >= target) {
      tx.commit();
      return;
    }
    db.exec(kMigrations[static_cast<std::size_t>(v)]);
    auto st = db.prepare("INSERT INTO schema_version(version, applied_at) VALUES (?, ?)");
    st.bind(1, v + 1).bind(2, utc_now_iso()).run();
    tx.commit();
  }
}

}  // namespace fogrig::storage
