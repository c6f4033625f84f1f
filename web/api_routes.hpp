// Internal to web/: the route groups of web::Api, one file each.
#pragma once

#include <chrono>
#include <string>

#include "web/api.hpp"
#include "web/router.hpp"
#include "web/store_pool.hpp"

namespace fogrig::web::detail {

struct ApiEnv {
  const ApiContext* ctx;
  StorePool* stores;
  std::chrono::steady_clock::time_point started;
};

// The run as stored, or NotFound naming "id".
storage::RunRecord require_run(storage::RunStore& runs, std::int64_t id);

void add_run_routes(Router& r, const ApiEnv& env);      // api_runs.cpp
void add_sample_routes(Router& r, const ApiEnv& env);   // api_samples.cpp
void add_unit_routes(Router& r, const ApiEnv& env);     // api_units.cpp
void add_control_routes(Router& r, const ApiEnv& env);  // api_control.cpp (only hooks that are set)
// GET of files under `dir` (index.html for "/"); non-GET -> 405; /api/... -> 404 JSON.
Handler static_files(const std::string& dir);  // static_files.cpp

}  // namespace fogrig::web::detail
