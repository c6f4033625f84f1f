#include "procedures/run_failure.hpp"

#include <spdlog/spdlog.h>

#include <chrono>

#include "storage/run_store.hpp"

namespace fogrig::procedures::detail {

namespace {
// How long a run's failure is retried into a database another connection keeps locked.
constexpr auto kRecordFailureFor = std::chrono::seconds(60);
}  // namespace

void record_run_failure(const std::string& db_path, std::int64_t run, const std::string& reason,
                        const StorageReserve& reserve, WallClock& clock) {
  const auto give_up = clock.now() + kRecordFailureFor;
  for (;;) {
    try {
      storage::RunStore store(db_path);
      store.set_status(run, storage::RunStatus::failed, reason);
      store.add_event(run, "error", "engine", reason);
      return;
    } catch (const storage::StorageError& e) {
      if (e.kind() == storage::StorageErrorKind::disk_full && reserve.release()) {
        spdlog::warn("run {}: disk full: the storage reserve {} is released to record the failure", run,
                     reserve.path());
        continue;
      }
      if (e.kind() != storage::StorageErrorKind::busy || clock.now() > give_up) {
        spdlog::error("run {}: could not record the failure: {}", run, e.what());
        return;
      }
      spdlog::warn("run {}: recording the failure: {}; retrying", run, e.what());
      clock.sleep_for(std::chrono::milliseconds(200));
    } catch (const std::exception& e) {
      spdlog::error("run {}: could not record the failure: {}", run, e.what());
      return;
    }
  }
}

}  // namespace fogrig::procedures::detail
