// SHA-256 of the raw samples of a run: what an acceptance certificate rests on, recomputed by
// `fogrig verify --db` to show that the samples it was computed from are still the same.
//
// The digest is taken over a canonical byte form of the decoded samples, never over the stored
// chunk blobs (whose encoding, chunk length and compression may change), so re-encoding the
// chunks leaves it unchanged and any changed count changes it. The canonical form, all integers
// little-endian, fixed width:
//
//   "fogrig-samples-v1\n"                                   (18 bytes, once)
//   per stream, in increasing stream number:
//     stream   int32 | samples int64                         (12 bytes)
//     per sample, in increasing index (54 bytes):
//       index int64 | counter uint16 | time_us uint32 | rate[0..5] int32 |
//       temp[0..3] int16 | status[0..5] uint8 | unit_status uint16
//
// All six rate, four temperature and six status slots of core::RawSample are hashed (unused
// ones are stored as 0). The stream layout (LSBs, names) is not part of the digest.
//
// The same pass reports each stream's temperature range (the certificate's conditions). Reads
// through a SampleReader in slices, so a 10 h run never sits in memory whole. Throws
// StorageError (via the reader) on a database error, std::invalid_argument for a run with no
// stored samples.
#pragma once

#include <cstdint>
#include <optional>
#include <string>
#include <vector>

#include "storage/sample_store.hpp"

namespace fogrig::storage {

struct StreamDigestInfo {
  int stream = 0;
  std::string unit_name;  // the layout's unit_name (may be empty)
  std::string unit_type;  // space4 | lv6
  std::int64_t samples = 0;
  std::int64_t first_index = 0;
  std::int64_t last_index = -1;
  // Over every temperature channel of every sample (°C, counts × temp_lsb_c); nullopt when the
  // layout has no temperature channel.
  std::optional<double> temp_min_c;
  std::optional<double> temp_max_c;
};

struct RunSamplesDigest {
  std::string sha256;  // 64 lowercase hex digits of the canonical form above
  std::int64_t samples = 0;
  std::vector<StreamDigestInfo> streams;
};

// Digest of every stored stream of `run`. Throws std::invalid_argument naming the run when it
// has no stored samples (nothing to rest a result on).
RunSamplesDigest run_samples_digest(const SampleReader& reader, std::int64_t run);

// The canonical bytes of one sample (54 bytes, appended to out); exposed for tests and docs.
void append_canonical_sample(std::string& out, const core::RawSample& s);

}  // namespace fogrig::storage
