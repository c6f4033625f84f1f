// The injected truth of a simulated run, read from the sim config stored with it (the fully
// resolved `--sim-config` JSON of architecture.md "Simulation config"; the procedures library
// must not depend on sim/, so this reads the JSON itself, with core's strict reader and the gyro
// model's own keys, core/gyro_model_json.hpp). Keys that are absent take the documented defaults
// of docs/sim-config.md where the pipelines need them; a key of the wrong type or out of the
// sim's range throws std::invalid_argument naming its path ("sim config: imu.gyros[1].sf_ppm: …").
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

// nullopt for a run without a sim config (a real rig). The truth of the run's stream `stream`
// is that of the sim unit that recorded it: the unit of the sim config (`imu`, the first, or an
// entry of `units`) whose serial is `serial` (the run_units link or the stream layout's unit
// name); without a serial, or none matching, the unit at the stream's place on the fixture
// (stream 0 = `imu`, stream k = `units[k-1]`). A stream beyond the fixture's units throws
// std::invalid_argument naming it.
std::optional<RunTruth> run_truth(const storage::RunRecord& run, int stream = 0,
                                  const std::string& serial = "");
RunTruth parse_run_truth(const nlohmann::json& sim_config);
// The sim config as if the unit of `stream` (see run_truth) were its `imu`: the entry's keys
// override `imu`'s (objects key by key, `gyros` / `accels` entry by entry, as the sim resolves
// them, docs/sim-config.md "Several units").
nlohmann::json unit_sim_config(const nlohmann::json& sim_config, int stream, const std::string& serial = "");

core::Site run_site(const storage::RunRecord& run);

}  // namespace fogrig::procedures
