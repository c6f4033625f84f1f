// A whole stored run as one HDF5 file (docs/export.md "HDF5"): every stream's samples as raw
// counts (integers as stored) with their LSBs and units as attributes, so value = count × lsb
// exactly; the sample index and unit time; segments and events as compound tables; the run
// record, plan and results as JSON strings. Datasets are chunked, shuffled and deflated.
//
// The samples are read through storage::SampleReader a slice at a time (chunk_samples
// samples), never the whole run in memory. The file is written at `path` (truncated); the
// caller renames a temporary file into place if it wants all-or-nothing. Errors throw
// ExportError with a message naming the run or the object (unknown run, a run with no stored
// samples, an HDF5 call that failed). The caller's thread reads the samples while `threads`
// workers shuffle and deflate whole chunks (the bytes HDF5's own filters write) and store them
// with H5Dwrite_chunk; calls on different files may run concurrently (libhdf5 is built
// thread-safe and serialises its own calls).
#pragma once

#include <cstdint>
#include <stdexcept>
#include <string>

#include "storage/run_store.hpp"
#include "storage/sample_store.hpp"

namespace fogrig::exports {

class ExportError : public std::runtime_error {
 public:
  using std::runtime_error::runtime_error;
};

struct Hdf5ExportOptions {
  std::uint64_t chunk_samples = 65536;  // HDF5 chunk length of every sample dataset, and the read slice
  int deflate_level = 1;                // 0..9 (1: fastest; the counts compress little further)
  int threads = 0;                      // chunk compressors; 0 = one per core (at most 4)
};

struct Hdf5ExportStats {
  int streams = 0;
  std::int64_t samples = 0;  // over all streams
};

inline constexpr const char* kHdf5Format = "fogrig-run";
inline constexpr int kHdf5FormatVersion = 1;

Hdf5ExportStats write_run_hdf5(const storage::RunStore& store, const storage::SampleReader& reader,
                               std::int64_t run, const std::string& path,
                               const Hdf5ExportOptions& options = {});

}  // namespace fogrig::exports
