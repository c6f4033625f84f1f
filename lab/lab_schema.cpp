#include "lab/lab_schema.hpp"

#include <fmt/format.h>

#include <array>
#include <cstdlib>
#include <stdexcept>

namespace fogrig::lab {
namespace {

// The advisory lock key of schema changes (migrations, new partitions): "fogrig-lab" in ASCII.
constexpr const char* kSchemaLock = "SELECT pg_advisory_xact_lock(7378431604585103713)";

// migrations[i] takes the schema from version i to i+1. Never edit a shipped entry: add one.
// Columns mirror the rig's SQLite tables (storage/schema.cpp): integers as bigint, text as text
// (JSON kept as the rig's exact text), blobs as bytea.
constexpr std::array<const char*, kLabSchemaVersion> kMigrations{
    R"sql(
CREATE TABLE lab_info (lab_id uuid PRIMARY KEY, created_at timestamptz NOT NULL DEFAULT now());
INSERT INTO lab_info(lab_id) VALUES (gen_random_uuid());
CREATE TABLE runs (
  rig_id text NOT NULL, id bigint NOT NULL, procedure text NOT NULL, params text NOT NULL,
  plan text NOT NULL, rig_config text NOT NULL, sim_config text NOT NULL, status text NOT NULL,
  created_at text NOT NULL, started_at text NOT NULL, ended_at text NOT NULL, operator text NOT NULL,
  reason text NOT NULL, progress text NOT NULL,
  PRIMARY KEY (rig_id, id));
CREATE INDEX runs_by_status ON runs(status, rig_id, id);
CREATE INDEX runs_by_created ON runs(created_at);
CREATE TABLE segments (
  rig_id text NOT NULL, id bigint NOT NULL, run_id bigint NOT NULL, stream bigint NOT NULL,
  label text NOT NULL, kind text NOT NULL, first_sample bigint NOT NULL, last_sample bigint NOT NULL,
  conditions text NOT NULL,
  PRIMARY KEY (rig_id, id));
CREATE INDEX segments_by_run ON segments(rig_id, run_id, id);
CREATE TABLE events (
  rig_id text NOT NULL, id bigint NOT NULL, run_id bigint NOT NULL, time text NOT NULL,
  sample bigint NOT NULL, level text NOT NULL, source text NOT NULL, message text NOT NULL,
  data text NOT NULL,
  PRIMARY KEY (rig_id, id));
CREATE INDEX events_by_run ON events(rig_id, run_id, id);
CREATE TABLE results (
  rig_id text NOT NULL, id bigint NOT NULL, run_id bigint NOT NULL, pipeline text NOT NULL,
  version bigint NOT NULL, result text NOT NULL, created_at text NOT NULL, stream bigint NOT NULL DEFAULT 0,
  PRIMARY KEY (rig_id, id));
CREATE INDEX results_by_run ON results(rig_id, run_id, pipeline, id);
CREATE TABLE streams (
  rig_id text NOT NULL, run_id bigint NOT NULL, stream bigint NOT NULL, layout text NOT NULL,
  PRIMARY KEY (rig_id, run_id, stream));
CREATE TABLE sample_chunks (
  rig_id text NOT NULL, run_id bigint NOT NULL, stream bigint NOT NULL, first_index bigint NOT NULL,
  last_index bigint NOT NULL, count bigint NOT NULL, encoding bigint NOT NULL, summary bytea NOT NULL,
  data bytea NOT NULL, run_month date NOT NULL, rig_chunk_id bigint NOT NULL,
  PRIMARY KEY (rig_id, run_id, stream, first_index, run_month)
) PARTITION BY RANGE (run_month);
ALTER TABLE sample_chunks ALTER COLUMN summary SET STORAGE EXTERNAL, ALTER COLUMN data SET STORAGE EXTERNAL;
CREATE TABLE units (
  rig_id text NOT NULL, serial text NOT NULL, part_number text NOT NULL, unit_type text NOT NULL,
  hardware_revision text NOT NULL, firmware text NOT NULL, first_seen text NOT NULL, last_seen text NOT NULL,
  PRIMARY KEY (rig_id, serial));
CREATE INDEX units_by_serial ON units(serial);
CREATE TABLE run_units (
  rig_id text NOT NULL, run_id bigint NOT NULL, stream bigint NOT NULL, serial text NOT NULL,
  unit_name text NOT NULL, source text NOT NULL,
  PRIMARY KEY (rig_id, run_id, stream));
CREATE INDEX run_units_by_serial ON run_units(serial, rig_id, run_id);
CREATE TABLE acceptances (
  rig_id text NOT NULL, id bigint NOT NULL, created_at text NOT NULL, unit_serial text NOT NULL,
  spec_name text NOT NULL, spec_version text NOT NULL, spec_sha256 text NOT NULL, spec text NOT NULL,
  decision_rule text NOT NULL, outcome text NOT NULL, runs text NOT NULL, record text NOT NULL,
  authorised_by text NOT NULL,
  PRIMARY KEY (rig_id, id));
CREATE INDEX acceptances_by_unit ON acceptances(unit_serial, rig_id, id);
)sql",
    // 1 -> 2: each rig's last upload (written by every push batch), and the index of the run list
    // across rigs (newest first: created_at, then rig and id).
    R"sql(
CREATE TABLE rigs (rig_id text PRIMARY KEY, last_upload timestamptz NOT NULL);
INSERT INTO rigs(rig_id, last_upload) SELECT DISTINCT rig_id, now() FROM runs;
CREATE INDEX runs_by_created_rig ON runs(created_at, rig_id, id);
)sql",
    // 2 -> 3: the indexes of lab serve's two reads that scanned: the acceptance list across rigs
    // (lab/reader_units.cpp: newest created_at first, then rig in "C" order, then id descending:
    // the index in exactly that order, read forwards) and the serials of a part (the fleet: an
    // index-only scan in the serials' "C" order, rig_id in the index for the rig filter).
    R"sql(
CREATE INDEX acceptances_by_created_rig ON acceptances(created_at DESC, rig_id COLLATE "C", id DESC);
CREATE INDEX units_by_part ON units(part_number, serial COLLATE "C", rig_id);
)sql",
    // 3 -> 4: the certificates each rig issued (the signed JSON's exact text), served again by
    // lab serve without a key: by id, and an acceptance's newest first.
    R"sql(
CREATE TABLE certificates (
  rig_id text NOT NULL, id bigint NOT NULL, certificate_id text NOT NULL, acceptance_id bigint NOT NULL,
  issued_at text NOT NULL, document text NOT NULL,
  PRIMARY KEY (rig_id, id));
CREATE UNIQUE INDEX certificates_by_cid ON certificates(rig_id, certificate_id);
CREATE INDEX certificates_by_acceptance ON certificates(rig_id, acceptance_id, issued_at DESC, id DESC);
)sql",
    // 4 -> 5: every statement that writes runs, whoever runs it, notifies kRunsChangedChannel at
    // its commit (one notification per transaction: PostgreSQL folds equal ones), so lab serve
    // keeps its run-list pages until the list changes (lab/change_listener.hpp).
    R"sql(
CREATE FUNCTION fogrig_lab_runs_changed() RETURNS trigger LANGUAGE plpgsql AS $$
BEGIN
  PERFORM pg_notify('fogrig_lab_runs', '');
  RETURN NULL;
END
$$;
CREATE TRIGGER runs_changed AFTER INSERT OR UPDATE OR DELETE OR TRUNCATE ON runs
  FOR EACH STATEMENT EXECUTE FUNCTION fogrig_lab_runs_changed();
)sql",
};

int version_in(PgConnection& pg) {
  const auto has =
      pg.exec("SELECT to_regclass('lab_schema_version') IS NOT NULL", "reading the schema version");
  if (cell(has, 0, 0) != "t") return 0;
  const auto v =
      pg.exec("SELECT coalesce(max(version), 0) FROM lab_schema_version", "reading the schema version");
  return std::atoi(cell(v, 0, 0).c_str());
}

[[noreturn]] void newer(int v) {
  throw LabError(
      fmt::format("the lab store has schema version {}, newer than this build ({}): upgrade fogrig", v,
                  kLabSchemaVersion),
      LabErrorKind::schema);
}

}  // namespace

int lab_schema_version(PgConnection& pg) { return version_in(pg); }

void migrate_lab(PgConnection& pg) { migrate_lab_to(pg, kLabSchemaVersion); }

void migrate_lab_to(PgConnection& pg, int target) {
  if (target < 1 || target > kLabSchemaVersion)
    throw std::invalid_argument(
        fmt::format("lab schema version {} is out of range 1..{}", target, kLabSchemaVersion));
  const int seen = version_in(pg);
  if (seen > kLabSchemaVersion) newer(seen);
  if (seen >= target) return;
  for (;;) {
    pg.exec("BEGIN", "migrating the lab schema");
    try {
      pg.exec(kSchemaLock, "locking the lab schema");
      pg.exec(
          "CREATE TABLE IF NOT EXISTS lab_schema_version (version integer PRIMARY KEY, "
          "applied_at timestamptz NOT NULL DEFAULT now())",
          "creating lab_schema_version");
      const int v = version_in(pg);  // under the lock: another pusher may have migrated
      if (v > kLabSchemaVersion) newer(v);
      if (v >= target) {
        pg.exec("COMMIT", "migrating the lab schema");
        return;
      }
      pg.exec(kMigrations[static_cast<std::size_t>(v)],
              fmt::format("lab schema migration {} -> {}", v, v + 1));
      pg.exec_params("INSERT INTO lab_schema_version(version) VALUES ($1)", {std::to_string(v + 1)},
                     "recording the lab schema version");
      pg.exec("COMMIT", "migrating the lab schema");
    } catch (...) {
      try {
        pg.exec("ROLLBACK", "rolling back the migration");
      } catch (...) {
      }
      throw;
    }
  }
}

std::string lab_id(PgConnection& pg) {
  const auto r = pg.exec("SELECT lab_id::text FROM lab_info LIMIT 1", "reading lab_info");
  if (rows(r) != 1)
    throw LabError("the lab store has no lab_info row: not a fogrig lab store", LabErrorKind::schema);
  return cell(r, 0, 0);
}

std::string ensure_chunk_partition(PgConnection& pg, const std::string& month) {
  // month "YYYY-MM", checked: it becomes part of a table name.
  if (month.size() != 7 || month[4] != '-')
    throw LabError(fmt::format("sample_chunks: run creation month '{}' is not YYYY-MM", month),
                   LabErrorKind::server);
  for (std::size_t i = 0; i < 7; ++i)
    if (i != 4 && (month[i] < '0' || month[i] > '9'))
      throw LabError(fmt::format("sample_chunks: run creation month '{}' is not YYYY-MM", month),
                     LabErrorKind::server);
  const int y = std::atoi(month.substr(0, 4).c_str());
  const int m = std::atoi(month.substr(5, 2).c_str());
  std::string name = fmt::format("sample_chunks_{:04}_{:02}", y, m);
  const auto has =
      pg.exec_params("SELECT to_regclass($1) IS NOT NULL", {name}, "looking up a chunk partition");
  if (cell(has, 0, 0) == "t") return name;
  pg.exec(kSchemaLock, "locking the lab schema");
  const int ny = m == 12 ? y + 1 : y, nm = m == 12 ? 1 : m + 1;
  pg.exec(fmt::format("CREATE TABLE IF NOT EXISTS {0} PARTITION OF sample_chunks FOR VALUES FROM "
                      "('{1:04}-{2:02}-01') TO ('{3:04}-{4:02}-01');"
                      "ALTER TABLE {0} ALTER COLUMN summary SET STORAGE EXTERNAL, "
                      "ALTER COLUMN data SET STORAGE EXTERNAL",
                      name, y, m, ny, nm),
          fmt::format("creating the chunk partition {}", name));
  return name;
}

}  // namespace fogrig::lab
