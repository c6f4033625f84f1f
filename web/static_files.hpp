// The operator page's files (web/static_files.cpp), served at / by the rig daemon (web::Api,
// ApiContext::static_dir) and by `fogrig lab serve` (lab_api::LabServeOptions::static_dir).
#pragma once

#include <string>

#include "web/router.hpp"

namespace fogrig::web {

// GET of files under `dir` (index.html for "/"); non-GET -> 405; /api/... -> 404 JSON. Safe
// against path traversal. Throws std::invalid_argument when `dir` does not exist.
Handler static_files(const std::string& dir);

}  // namespace fogrig::web
