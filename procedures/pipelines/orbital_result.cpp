// OrbitalCalibration → the result contract (pipeline "orbital").
#include "core/units.hpp"
#include "procedures/pipelines/orbital_calibration.hpp"

namespace fogrig::pipelines::orbital {

Result to_result(const OrbitalCalibration& cal, const OrbitalOptions& opt) {
  Result r;
  r.pipeline = "orbital";
  r.version = 1;
  const char* ax[3] = {"x", "y", "z"};
  for (int k = 0; k < 3; ++k)
    r.parameters.push_back(
        {std::string("drift_") + ax[k], "rad/s", cal.drift_rads(k), cal.drift_sigma(k), {}});
  if (cal.sf_done)
    for (int k = 0; k < 3; ++k)
      r.parameters.push_back(
          {std::string("dK_") + ax[k], "ppm", units::to_ppm(cal.dK(k)), units::to_ppm(cal.dK_sigma(k)), {}});
  if (cal.psi_done)
    for (int k = 0; k < 3; ++k)
      r.parameters.push_back({std::string("psi_") + ax[k],
                              "arcsec",
                              units::rad_to_arcsec(cal.psi_rad(k)),
                              units::rad_to_arcsec(cal.psi_sigma(k)),
                              {}});
  nlohmann::json segs = nlohmann::json::array();
  // Segment times, not indices, so they survive decimation and resampling.
  for (const auto& s : cal.segments) {
    nlohmann::json o{{"kind", s.manoeuvre ? (s.sf ? "sf360" : "manoeuvre") : "hold"},
                     {"t_start_s", s.t_begin_s},
                     {"t_end_s", s.t_end_s}};
    if (s.manoeuvre) {
      o["angle_deg"] = units::rad_to_deg(s.angle_rad);
      o["axis"] = {s.axis.x(), s.axis.y(), s.axis.z()};
    }
    segs.push_back(std::move(o));
  }
  auto& d = r.diagnostics;
  d["observer"] = {{"settle_s", opt.settle_s},
                   {"zeta", cal.gains.zeta},
                   {"omega_n_rad_s", cal.gains.omega_n},
                   {"K_B_per_s", cal.gains.K_B},
                   {"K_U_per_s2", cal.gains.K_U},
                   {"drift_average_s", cal.drift_average_s},
                   {"predicted_drift_sigma_rad_s",
                    predicted_drift_sigma(cal.gains, cal.arw_rad_rts, cal.st_sigma_rad, cal.st_rate_hz)}};
  d["telemetry"] = {{"sample_dt_s", cal.sample_dt_s},
                    {"st_rate_hz", cal.st_rate_hz},
                    {"arw_deg_rth_per_axis", units::rad_rts_to_deg_rth(cal.arw_rad_rts)},
                    {"st_noise_arcsec", units::rad_to_arcsec(cal.st_sigma_rad)}};
  d["segments"] = std::move(segs);
  d["rls"] = {{"baseline_s", opt.rls_baseline_s},
              {"pairs", cal.rls_pairs},
              {"residual_arcsec", units::rad_to_arcsec(cal.rls_residual_rad)}};
  d["series"] = cal.series;
  d["notes"] = cal.notes;
  std::string v =
      "drift from " + std::to_string(static_cast<int>(cal.drift_average_s)) + " s of settled hold";
  v += cal.sf_done ? "; scale factor from " + std::to_string(cal.sf_manoeuvres.size()) + " 360° manoeuvres"
                   : "; scale factor not estimated";
  v += cal.psi_done ? "; misalignment from " + std::to_string(cal.rls_pairs) + " tracker pairs"
                    : "; misalignment not estimated";
  r.verdict = v;
  return r;
}

}  // namespace fogrig::pipelines::orbital
