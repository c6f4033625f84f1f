// The store side of Engine::resume: reading where an interrupted run restarts (on the caller's
// thread, reads only) and opening the resumed run (on its run thread, the writes).
#pragma once

#include <cstdint>
#include <string>

#include "procedures/plan.hpp"
#include "procedures/resume_plan.hpp"
#include "storage/run_store.hpp"

namespace fogrig::procedures::detail {

// plan_resume over the run's stored events, page by page. Throws StateError when the run's
// main sequence had ended, storage::StorageError.
ResumePoint read_resume_point(const storage::RunStore& store, std::int64_t run, const Plan& plan);

// The segments the interruption left open are closed empty (the step is redone; their samples
// stay stored), the stream continues after the last stored sample of stream 0, and the resume
// is recorded (event "run resumed after interruption: continuing from step …" with
// {interruption, from_step, from_index, replays, discarded_segments, first_sample}). Returns the
// first sample index. Throws storage::StorageError.
std::int64_t open_resumed_run(storage::RunStore& store, const std::string& db_path, std::int64_t run,
                              const Plan& plan, const ResumePoint& at, const std::string& interruption);

}  // namespace fogrig::procedures::detail
