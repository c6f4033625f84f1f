// What the certificate says of each run, read from the database: procedure, plan hash, times,
// conditions and the samples digest (storage/sample_digest.hpp, one pass over every sample).
//
// Conditions: the units' temperature range over the run (every temperature channel of every
// stream), the rig config's ambient_c, and each numeric segment condition whose name ends in
// "_c" (chamber set points …) as "<name>_min"/"<name>_max" over the run's segments. A run that
// was recorded with a sim_config (the truth of the virtual rig) is virtual.
//
// Throws storage::StorageError on a database error, std::invalid_argument naming the run when
// it does not exist or has no samples.
#pragma once

#include <cstdint>

#include "certificate/document.hpp"
#include "storage/run_store.hpp"
#include "storage/sample_store.hpp"

namespace fogrig::certificate {

struct RunFacts {
  RunInfo info;
  bool virtual_rig = false;
};

RunFacts run_facts(const storage::RunStore& runs, const storage::SampleReader& reader, std::int64_t run);

}  // namespace fogrig::certificate
