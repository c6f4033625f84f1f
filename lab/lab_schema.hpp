// The lab store's PostgreSQL schema, versioned as the rig's SQLite one (storage/schema.hpp).
//
// Version 1: lab_info (the lab's random id), runs, segments, events, results, streams,
// sample_chunks (partitioned by the run's creation month), units, run_units, acceptances — each
// keyed by (rig_id, the rig's own key). Version 2: rigs (each rig's last upload) and the index of the
// run list across rigs. Version 3: the indexes of the acceptance list across rigs and of a part's
// serials (lab serve's reads, lab/reader_units.cpp). Version 4: certificates. Version 5: a trigger
// that notifies kRunsChangedChannel whenever runs change (lab/change_listener.hpp). Each migration runs in
// one transaction under an advisory lock, so concurrent pushers serialise, and records a row in
// lab_schema_version. A lab store newer than this build throws LabError(schema) naming both versions. Not
// thread-safe per connection (a PgConnection is one thread's).
#pragma once

#include <string>

#include "lab/pg.hpp"

namespace fogrig::lab {

inline constexpr int kLabSchemaVersion = 5;

// The channel every write to the runs table notifies at its commit (schema 5; empty payload).
inline constexpr const char* kRunsChangedChannel = "fogrig_lab_runs";

// The applied version: 0 for an empty database.
int lab_schema_version(PgConnection& pg);

// Migrates to kLabSchemaVersion; throws LabError(schema) when the store is newer.
void migrate_lab(PgConnection& pg);

// Migrates to `version` (1..kLabSchemaVersion) and no further; nothing when the store is at or
// past it (throws LabError(schema) when newer than this build). For the tests of a migration: a
// store left at an older version, as an older build made it. std::invalid_argument when out of range.
void migrate_lab_to(PgConnection& pg, int version);

// The lab's id (a UUID made at its creation): the rig keys its upload position by it, so a
// database pushed to two lab stores keeps one position for each.
std::string lab_id(PgConnection& pg);

// The sample_chunks partition holding runs created in `month` ("2026-12"); created (with its
// bytea columns' storage EXTERNAL: the chunks are zstd already) when missing, under the
// schema's advisory lock. Inside the caller's transaction, which must not hold a lock on
// sample_chunks yet (the creation takes an exclusive one: a deadlock with another pusher).
std::string ensure_chunk_partition(PgConnection& pg, const std::string& month);

}  // namespace fogrig::lab
