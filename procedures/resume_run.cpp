#include "procedures/resume_run.hpp"

#include "procedures/engine.hpp"
#include "storage/sample_store.hpp"

namespace fogrig::procedures::detail {

using nlohmann::json;

ResumePoint read_resume_point(const storage::RunStore& store, std::int64_t run, const Plan& plan) {
  ResumeScanner scan;
  try {
    for (std::int64_t after = 0;;) {
      const auto evs = store.events(run, after, 10000);
      if (evs.empty()) break;
      for (const auto& e : evs) {
        after = e.id;
        scan.add(e.data);
      }
    }
  } catch (const ResumeRefused& e) {
    throw StateError("run " + std::to_string(run) + " was interrupted after its main sequence had ended (" +
                     e.ending + "); it cannot be resumed");
  }
  return scan.plan(plan);
}

std::int64_t open_resumed_run(storage::RunStore& store, const std::string& db_path, std::int64_t run,
                              const Plan& plan, const ResumePoint& at, const std::string& interruption) {
  json discarded = json::array();
  for (const auto& seg : store.segments(run)) {
    if (seg.last_sample != -1) continue;  // closed (an empty one at sample 0 is re-closed: harmless)
    store.end_segment(seg.id, seg.first_sample - 1);
    discarded.push_back({{"segment", seg.id}, {"label", seg.label}, {"first_sample", seg.first_sample}});
  }
  std::int64_t first_index = 0;
  {
    storage::SampleReader reader(db_path);
    for (const auto& si : reader.streams(run))
      if (si.stream == 0 && si.samples > 0) first_index = si.last_index + 1;
  }
  json replay_ids = json::array();
  for (std::size_t i : at.replays) replay_ids.push_back(plan.steps[i].id);
  const std::string from_id = at.from < plan.steps.size() ? plan.steps[at.from].id : "(cleanup)";
  store.add_event(run, "warning", "engine", "run resumed after interruption: continuing from step " + from_id,
                  {{"interruption", interruption},
                   {"from_step", from_id},
                   {"from_index", at.from},
                   {"replays", replay_ids},
                   {"discarded_segments", discarded},
                   {"first_sample", first_index}},
                  first_index - 1);
  return first_index;
}

}  // namespace fogrig::procedures::detail
