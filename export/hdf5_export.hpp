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
#include <optional>
#include <stdexcept>
#include <string>
#include <vector>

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

// What the export reads of a run: the rig's SQLite stores (write_run_hdf5 below), or the lab's
// reader of one rig (lab_api/serve_export.cpp), which give the same records and samples.
class Hdf5RunSource {
 public:
  virtual ~Hdf5RunSource() = default;
  virtual std::optional<storage::RunRecord> run(std::int64_t id) const = 0;
  virtual std::vector<storage::StreamInfo> streams(std::int64_t run) const = 0;
  // The latest result of each (stream, pipeline), as storage::RunStore::results.
  virtual std::vector<storage::ResultRecord> results(std::int64_t run) const = 0;
  virtual std::vector<storage::SegmentRecord> segments(std::int64_t run) const = 0;
  virtual std::vector<storage::EventRecord> events(std::int64_t run, std::int64_t after_id,
                                                   int limit) const = 0;
  // The samples with index in [from, to], in index order.
  virtual std::vector<core::RawSample> read(std::int64_t run, int stream, std::int64_t from,
                                            std::int64_t to) const = 0;
};

Hdf5ExportStats write_run_hdf5(const Hdf5RunSource& source, std::int64_t run, const std::string& path,
                               const Hdf5ExportOptions& options = {});
// The same over the rig's stores.
Hdf5ExportStats write_run_hdf5(const storage::RunStore& store, const storage::SampleReader& reader,
                               std::int64_t run, const std::string& path,
                               const Hdf5ExportOptions& options = {});

}  // namespace fogrig::exports
