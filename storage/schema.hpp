// Versioned schema of the fogrig database (storage-internal).
//
// Version 1: runs, segments, events, results. Version 2: streams, sample_chunks. Version 3:
// units, run_units (storage/unit_store.hpp). Version 4: acceptances (storage/acceptance_store.hpp). Version
// 5: lab_uploads (lab/push.hpp). Version 6: results.stream (the unit a result judges). Version 7: tokens,
// audit (storage/token_store.hpp). Version 8: certificates (storage/certificate_store.hpp). Each migration N
// -> N+1 runs in its own BEGIN IMMEDIATE transaction and records a row in schema_version, so concurrent
// openers serialise and a crash mid-migration leaves version N. A database newer than this build throws
// StorageError naming both versions.
#pragma once

#include "storage/database.hpp"

namespace fogrig::storage {

inline constexpr int kSchemaVersion = 8;

// The applied version: 0 for an empty database.
int schema_version(Database& db);

// Applies migrations up to target (default: the current version). target < current is a no-op.
void migrate(Database& db, int target = kSchemaVersion);

}  // namespace fogrig::storage
