// A run's events and live updates: every event is stored (RunStore::add_event, stamped with the
// rig clock's last sample) and sent to the live subscriber (EngineOptions::on_event), whose
// errors are logged, never thrown. Used by the run thread and, between runs, by the API threads
// (the safe state after an interruption, a retried chamber safe state).
#pragma once

#include <cstdint>
#include <functional>
#include <nlohmann/json.hpp>
#include <string>

#include "procedures/imu_recorder.hpp"
#include "storage/run_store.hpp"

namespace fogrig::procedures::detail {

class RunEvents {
 public:
  RunEvents(std::function<void(const nlohmann::json&)> on_event, const ImuRecorder& imu)
      : on_event_(std::move(on_event)), imu_(imu) {}
  // Sends `j` to the live subscriber (none: nothing).
  void emit(const nlohmann::json& j) const;
  // Stores an event of `run` and emits it; returns its id. Throws storage::StorageError.
  std::int64_t event(storage::RunStore& store, std::int64_t run, const std::string& level,
                     const std::string& message, const nlohmann::json& data = nlohmann::json::object(),
                     const std::string& source = "engine") const;

 private:
  std::function<void(const nlohmann::json&)> on_event_;
  const ImuRecorder& imu_;
};

}  // namespace fogrig::procedures::detail
