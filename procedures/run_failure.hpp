// Recording a run that failed hard (a storage or recording error): status `failed` with the
// reason and an error event, in a fresh connection. A database another connection keeps locked
// is retried for up to 60 s of `clock` (200 ms apart); a full disk releases the storage reserve
// once and tries again.
// What cannot be recorded is logged (never thrown).
#pragma once

#include <cstdint>
#include <string>

#include "procedures/storage_reserve.hpp"
#include "procedures/wall_clock.hpp"

namespace fogrig::procedures::detail {

void record_run_failure(const std::string& db_path, std::int64_t run, const std::string& reason,
                        const StorageReserve& reserve, WallClock& clock);

}  // namespace fogrig::procedures::detail
