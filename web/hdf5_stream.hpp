// Internal to web/: the body of GET /api/v1/runs/{id}/export.h5 — a run's HDF5 export
// (export/hdf5_export.hpp) written by a worker thread into a temporary file (unlinked at once,
// so nothing is left behind), then sent in 1 MiB pieces as the connection drains. The I/O
// threads never write HDF5. The worker opens its own store on db_path. An export that fails
// after the head went out ends the body early (logged); the caller checks the run first (unknown,
// no samples) so those answer 404/409 before any byte. The destructor waits for the worker.
#pragma once

#include <cstdint>
#include <memory>
#include <string>

#include "web/http.hpp"

namespace fogrig::web::detail {

std::shared_ptr<StreamSource> hdf5_export_stream(std::string db_path, std::int64_t run);

}  // namespace fogrig::web::detail
