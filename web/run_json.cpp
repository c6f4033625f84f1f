#include "web/run_json.hpp"

#include <fmt/format.h>

#include <optional>
#include <stdexcept>
#include <string>

#include "web/errors.hpp"

namespace fogrig::web {
namespace {

nlohmann::json time_or_null(const std::string& t) { return t.empty() ? nlohmann::json() : nlohmann::json(t); }

}  // namespace

nlohmann::json run_summary_json(const storage::RunRecord& r) {
  return {{"id", r.id},
          {"procedure", r.procedure},
          {"status", std::string(storage::to_string(r.status))},
          {"created_at", r.created_at},
          {"started_at", time_or_null(r.started_at)},
          {"ended_at", time_or_null(r.ended_at)},
          {"operator_name", r.operator_name},
          {"reason", r.reason},
          {"simulated", !r.sim_config.is_null()},
          {"progress", r.progress}};
}

nlohmann::json run_json(const storage::RunRecord& r) {
  nlohmann::json j = run_summary_json(r);
  j["params"] = r.params;
  j["plan"] = r.plan;
  j["rig_config"] = r.rig_config;
  j["sim_config"] = r.sim_config;
  return j;
}

nlohmann::json segment_json(const storage::SegmentRecord& s) {
  return {{"id", s.id},
          {"run_id", s.run_id},
          {"stream", s.stream},
          {"label", s.label},
          {"kind", s.kind},
          {"first_sample", s.first_sample},
          {"last_sample", s.last_sample < 0 ? nlohmann::json() : nlohmann::json(s.last_sample)},
          {"conditions", s.conditions}};
}

nlohmann::json event_json(const storage::EventRecord& e) {
  return {{"id", e.id},           {"run_id", e.run_id},
          {"time", e.time},       {"sample", e.sample < 0 ? nlohmann::json() : nlohmann::json(e.sample)},
          {"level", e.level},     {"source", e.source},
          {"message", e.message}, {"data", e.data}};
}

nlohmann::json result_json(const storage::ResultRecord& r) {
  return {{"id", r.id},           {"run_id", r.run_id}, {"stream", r.stream},        {"pipeline", r.pipeline},
          {"version", r.version}, {"result", r.result}, {"created_at", r.created_at}};
}

const nlohmann::json* calibration_file_of(const storage::ResultRecord& r) {
  if (r.pipeline != "ground-calibration" || !r.result.is_object()) return nullptr;
  const auto d = r.result.find("diagnostics");
  if (d == r.result.end() || !d->is_object()) return nullptr;
  const auto c = d->find("calibration");
  return c != d->end() && c->is_object() ? &*c : nullptr;
}

nlohmann::json stream_json(const storage::StreamInfo& s) {
  return {{"stream", s.stream},
          {"layout", s.layout.to_json()},
          {"samples", s.samples},
          {"first_index", s.first_index},
          {"last_index", s.last_index}};
}

std::optional<storage::RunStatus> run_status_param(const Query& q) {
  const auto s = q.get("status");
  if (!s) return std::nullopt;
  try {
    return storage::run_status_from_string(*s);
  } catch (const std::invalid_argument&) {
    throw BadRequest(
        fmt::format("status must be one of planned|running|paused|completed|stopped|aborted|halted|"
                    "failed|interrupted (got '{}')",
                    *s),
        "status");
  }
}

}  // namespace fogrig::web
