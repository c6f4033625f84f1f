#include "procedures/run_events.hpp"

#include <spdlog/spdlog.h>

namespace fogrig::procedures::detail {

using nlohmann::json;

void RunEvents::emit(const json& j) const {
  if (!on_event_) return;
  try {
    on_event_(j);
  } catch (const std::exception& e) {
    spdlog::warn("engine: live subscriber failed: {}", e.what());
  }
}

std::int64_t RunEvents::event(storage::RunStore& store, std::int64_t run, const std::string& level,
                              const std::string& message, const json& data, const std::string& source) const {
  const std::int64_t sample = imu_.last_index();
  const std::int64_t id = store.add_event(run, level, source, message, data, sample);
  emit({{"type", "event"},
        {"run", run},
        {"id", id},
        {"level", level},
        {"source", source},
        {"message", message},
        {"sample", sample},
        {"data", data}});
  return id;
}

}  // namespace fogrig::procedures::detail
