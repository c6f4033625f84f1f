// Rig equipment (turntable, chamber, reference units) and its calibration due dates.
//
// A station lists its equipment in the daemon config ("equipment": [{"kind", "model", "serial",
// "calibration_due", "name"?}], docs/daemon.md); an acceptance records the items it used and the
// certificate lists them. An item may be used up to and including its calibration_due date; on
// a later date it is overdue and an acceptance that needs it must be refused
// (`overdue_equipment` is the pure check; the caller names the items in its error).
// Dates are ISO 8601 calendar dates "YYYY-MM-DD" (UTC).
#pragma once

#include <nlohmann/json.hpp>
#include <span>
#include <string>
#include <string_view>
#include <vector>

namespace fogrig::certificate {

struct Equipment {
  std::string kind;             // turntable | chamber | reference | ... (free text, non-empty)
  std::string model;            // e.g. "Acutrol ACT2000 two-axis table"
  std::string serial;           // the maker's serial number (non-empty, unique per kind)
  std::string calibration_due;  // YYYY-MM-DD: the last day the calibration is valid
  std::string name;             // optional station name of the item ("table A"); may be empty

  nlohmann::json to_json() const;
  bool operator==(const Equipment&) const = default;
};

// Reads a config's equipment array; throws std::invalid_argument naming the key as
// "<key>[i].field: …" (unknown keys, wrong types, empty kind/serial, a date that is not a real
// YYYY-MM-DD day, a duplicate kind+serial).
std::vector<Equipment> equipment_from_json(const nlohmann::json& j, const std::string& key = "equipment");

// True when `date` is a real calendar day written YYYY-MM-DD.
bool is_iso_date(std::string_view date);

// The items of `items` whose calibration_due is before `date` (YYYY-MM-DD), in their order.
// Throws std::invalid_argument when `date` or an item's due date is not YYYY-MM-DD.
std::vector<Equipment> overdue_equipment(std::span<const Equipment> items, std::string_view date);

// "turntable Acutrol ACT2000 s/n T-1001 (calibration due 2026-01-31)" for each item, joined by
// "; " — for the refusal message.
std::string describe_equipment(std::span<const Equipment> items);

}  // namespace fogrig::certificate
