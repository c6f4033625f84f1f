// The injected truth of a simulated run, read from the sim config stored with it (the fully
// resolved `--sim-config` JSON of architecture.md "Simulation config"; the procedures library
// must not depend on sim/, so this reads the JSON itself). Keys that are absent take the
// documented defaults of docs/sim-config.md where the pipelines need them; a key of the wrong
// type throws std::invalid_argument naming it.
//
// Also the site of a run: `rig_config.site` (the rig's config: `fogrig demo` hands the daemon
// the virtual rig's site there), else the paper's site (Kharkiv). The sim config fills the
// truth columns only: no value a pipeline estimates with comes from it.
#pragma once

#include <nlohmann/json.hpp>
#include <optional>
#include <string>
#include <vector>

#include "core/earth.hpp"
#include "core/geomagnetic.hpp"
#include "core/gyro_model.hpp"
#include "storage/run_store.hpp"

namespace fogrig::procedures {

struct RunTruth {
  core::Site site;
  double rate_hz = 200.0;
  std::vector<core::GyroErrorModel> gyros;  // config units (°/h, ppm, ...), full_scale_dps = range
  core::Misalignment misalignment;          // rad
  bool magnetic_field = true;               // magnetic.model != "none"
  core::DipoleModel dipole;
  double shield_attenuation = 30.0;
  double zero_azimuth_deg = 0.0;

  // The field at the site in L (tesla); zero when the model is "none".
  core::Vec3 field_L_tesla() const;
  // Deterministic non-rate error of gyro g (1..4), °/h, at a static position: bias + thermal
  // drift b_T(T, G) + magnetic error of the field in P (attenuated when shielded).
  double static_error_dph(int g, const core::Vec3& field_P_tesla, double temp_c, double grad_c_per_min) const;
  // Misalignment angle by contract name (d12 … d43), arcsec.
  double angle_arcsec(const std::string& name) const;
};

// nullopt for a run without a sim config (a real rig).
std::optional<RunTruth> run_truth(const storage::RunRecord& run);
RunTruth parse_run_truth(const nlohmann::json& sim_config);

core::Site run_site(const storage::RunRecord& run);

}  // namespace fogrig::procedures
