// The parameters each pipeline emits (the result contract of architecture.md "Pipeline
// results"), with the unit an acceptance judges them in. A sheet's requirement names a pattern
// over these names; the catalogue lets a sheet be checked before any run: a pattern that
// names no parameter of its procedures, or a unit of another quantity, is a sheet error.
//
// Thermal drift coefficients c_pq_gN are emitted with the unit "deg/h" (the pipeline's label for
// every coefficient); their physical unit is °/h per °C^p·(°C/min)^q, which is what the
// catalogue gives (`unit`), with `emitted_unit` "deg/h". Pure, thread-safe.
#pragma once

#include <string>
#include <string_view>
#include <vector>

namespace fogrig::acceptance {

struct CatalogEntry {
  std::string pipeline;      // "multiposition"
  std::string name;          // "bias_g1"
  std::string unit;          // as judged: "deg/h"
  std::string emitted_unit;  // as the pipeline labels it (== unit but for c_pq)
};

// Every parameter of every pipeline, for units with `gyros` gyros (1..4; channels g1..gN, and
// for a 3-gyro unit the launch-vehicle accelerometers a1..a3).
std::vector<CatalogEntry> parameter_catalog(int gyros);

// The pipeline (= procedure) names the catalogue knows, sorted.
std::vector<std::string> catalog_pipelines();

// Glob match: '*' any run of characters (also none), '?' one character, the rest literally.
bool glob_match(std::string_view pattern, std::string_view name);

}  // namespace fogrig::acceptance
