// Units of acceptance requirements and of pipeline parameters (docs/acceptance.md "Units").
//
// A fixed table: each unit has a canonical spelling (the one the pipelines emit where they
// emit it: "deg/h", "deg/rth", "deg/h/rth", "deg/h/h", "arcsec", "deg", "ppm", "ug",
// "ug/rtHz"), friendly aliases ("°/h", "deg/sqrt(h)", "µg"…), a quantity ("angular rate",
// "ratio"…) and a factor to the quantity's base unit. Conversion is allowed only within a
// quantity. Pure, thread-safe (the table is immutable). Errors throw UnitError naming both units.
#pragma once

#include <stdexcept>
#include <string>
#include <string_view>
#include <vector>

namespace fogrig::acceptance {

class UnitError : public std::invalid_argument {
 public:
  using std::invalid_argument::invalid_argument;
};

struct UnitInfo {
  const char* canonical;  // "deg/h"
  const char* quantity;   // "angular rate"
  double to_base;         // value in the quantity's base unit = value · to_base
};

// The unit named `name` (canonical or alias, exact spelling); nullptr when unknown.
const UnitInfo* find_unit(std::string_view name);

// Canonical spellings of every known unit, in table order.
std::vector<std::string> known_units();

// `value` in unit `from` expressed in unit `to`. Throws UnitError when a unit is unknown or the
// two measure different quantities ("'deg/h' (angular rate) and 'ppm' (ratio) ...").
double convert(double value, std::string_view from, std::string_view to);

// True when both units are known and measure the same quantity.
bool same_quantity(std::string_view a, std::string_view b);

}  // namespace fogrig::acceptance
