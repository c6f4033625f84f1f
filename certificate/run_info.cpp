#include "certificate/run_info.hpp"

#include <algorithm>
#include <map>
#include <stdexcept>

#include "certificate/signature.hpp"
#include "core/sha256.hpp"
#include "storage/sample_digest.hpp"

namespace fogrig::certificate {

using nlohmann::json;

RunFacts run_facts(const storage::RunStore& runs, const storage::SampleReader& reader, std::int64_t run) {
  const auto rec = runs.get_run(run);
  if (!rec) throw std::invalid_argument("run " + std::to_string(run) + ": no such run");
  RunFacts out;
  out.virtual_rig = !rec->sim_config.is_null();
  RunInfo& info = out.info;
  info.id = run;
  info.procedure = rec->procedure;
  info.plan_sha256 = core::sha256_hex(rec->plan.dump());
  info.started_at = rec->started_at;
  info.ended_at = rec->ended_at;

  const auto digest = storage::run_samples_digest(reader, run);
  info.samples_sha256 = digest.sha256;
  info.samples = digest.samples;
  for (const auto& s : digest.streams) {
    if (s.temp_min_c)
      info.unit_temp_min_c = std::min(info.unit_temp_min_c.value_or(*s.temp_min_c), *s.temp_min_c);
    if (s.temp_max_c)
      info.unit_temp_max_c = std::max(info.unit_temp_max_c.value_or(*s.temp_max_c), *s.temp_max_c);
  }

  json c = json::object();
  if (rec->rig_config.is_object() && rec->rig_config.contains("ambient_c") &&
      rec->rig_config.at("ambient_c").is_number())
    c["ambient_c"] = rec->rig_config.at("ambient_c");
  std::map<std::string, std::pair<double, double>> ranges;
  for (const auto& seg : runs.segments(run)) {
    if (!seg.conditions.is_object()) continue;
    for (const auto& [k, v] : seg.conditions.items()) {
      if (k.size() < 3 || k.compare(k.size() - 2, 2, "_c") != 0 || !v.is_number()) continue;
      const double x = v.get<double>();
      auto [it, fresh] = ranges.try_emplace(k, x, x);
      if (!fresh) it->second = {std::min(it->second.first, x), std::max(it->second.second, x)};
    }
  }
  for (const auto& [k, r] : ranges) {
    c[k + "_min"] = r.first;
    c[k + "_max"] = r.second;
  }
  info.conditions = std::move(c);
  return out;
}

}  // namespace fogrig::certificate
