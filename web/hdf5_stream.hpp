// The body of an export written as a file: GET /api/v1/runs/{id}/export.h5 — a run's HDF5
// export (export/hdf5_export.hpp) — and lab serve's of a rig's run. `write` runs on a worker
// thread into a temporary file (unlinked at once, so nothing is left behind), then the file is
// sent in 1 MiB pieces as the connection drains: the I/O threads never write HDF5. An export
// that fails after the head went out ends the body early (logged, naming `what`); the caller
// checks the run first (unknown, no samples) so those answer 404/409 before any byte. The
// destructor waits for the worker.
#pragma once

#include <cstdint>
#include <functional>
#include <memory>
#include <string>

#include "web/http.hpp"

namespace fogrig::web {

std::shared_ptr<StreamSource> file_export_stream(std::function<void(const std::string& path)> write,
                                                 std::string what);

namespace detail {
// The rig's: the worker opens its own stores on db_path.
std::shared_ptr<StreamSource> hdf5_export_stream(std::string db_path, std::int64_t run);
}  // namespace detail

}  // namespace fogrig::web
