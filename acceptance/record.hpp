// The acceptance record (docs/acceptance.md "The record"): what `fogrig accept --json` prints
// and what the `acceptances` table stores in its `record` column. Pure.
#pragma once

#include <cstdint>
#include <nlohmann/json.hpp>
#include <optional>
#include <string>
#include <vector>

#include "acceptance/assess.hpp"
#include "acceptance/spec.hpp"

namespace fogrig::acceptance {

struct UnitIdentity {
  std::string serial;
  std::optional<std::string> part_number;
  std::optional<std::string> firmware;
};

// The record without its id and created_at (the store sets them; see storage/acceptance_store.hpp).
nlohmann::json make_record(const Spec& spec, const UnitIdentity& unit, const std::vector<std::int64_t>& runs,
                           const Assessment& a, const std::string& authorised_by);

}  // namespace fogrig::acceptance
