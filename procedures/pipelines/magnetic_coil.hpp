// The magnetic test with an applied field (docs/methods/ground.md §4, "With the coil"): at each
// azimuth ψ_i of a level unit (Z up) the Helmholtz coil applies +I and −I; the slope of each
// gyro's mean output against the current, b_i (°/h per A), cancels the bias, the Earth rate and
// the Earth field. The coil is fixed in the lab, so its field per ampere in P,
//   f_i = k · R_L_P(ψ_i)ᵀ · ĉ_L   (µT/A; k the coil constant, ĉ_L its axis),
// turns with the table, and b_i = m · f_i for each gyro's magnetic sensitivity vector m (°/h/µT,
// in P): a linear fit of m's three components over the azimuths (the axis's elevation makes the
// vertical one observable), its covariance from the residual scatter, scaled by ν/(ν − 2) for
// the few degrees of freedom ν = azimuths − 3 (the Student-t's variance). m is reported as the
// sensitivity to the field in the gyro's coil plane (magnitude s ≥ 0 and direction θ, the
// convention of core::coil_direction: θ from the gyro's reference direction toward a × it) and
// the axial sensitivity a · m, each with a delta-method standard error; the coil constant's
// calibration uncertainty adds to the magnitudes'. Pure; thread-safe.
#pragma once

#include <nlohmann/json.hpp>
#include <vector>

#include "core/frames.hpp"
#include "core/gyro_model.hpp"
#include "procedures/pipelines/result.hpp"
#include "procedures/pipelines/segment_data.hpp"

namespace fogrig::pipelines {

// The rig's coil (daemon config `coil`, stored with the run's rig configuration).
struct CoilGeometry {
  double ut_per_a = 0.0;                    // k, µT/A
  core::Vec3 axis_L = core::Vec3::UnitX();  // ĉ_L, NWU, unit length
  double ut_per_a_rel_uncertainty = 0.0;    // 1σ of k, relative (its calibration)
};

// One gyro's sensitivity vector and what is reported of it.
struct CoilSensitivity {
  int gyro = 1;
  core::Vec3 m_dph_per_ut = core::Vec3::Zero();  // in P
  core::Mat3 cov = core::Mat3::Zero();
  double sens_dph_per_ut = 0, sens_se = 0;    // in the coil plane, ≥ 0
  double dir_deg = 0, dir_se_deg = 0;         // (−180, 180]
  double axial_dph_per_ut = 0, axial_se = 0;  // along the sensitive axis
};

// m (with its covariance) of gyro `gyro` (1..4) as magnitude, direction and axial part, on the
// nominal axes.
CoilSensitivity decompose_coil_sensitivity(int gyro, const core::Vec3& m, const core::Mat3& cov);

struct CoilFit {
  std::vector<CoilSensitivity> gyros;  // 1..N
  int azimuths = 0;
  nlohmann::json diagnostics;  // per azimuth: ψ, currents, slopes; the fits' residual RMS
};

// Uses the unshielded Z-up static segments with azimuth_deg and a non-zero coil_current_a;
// consecutive segments at one azimuth (within 0.05°) form a group, whose slope needs two
// currents at least 1 mA apart. Throws std::invalid_argument naming the problem when fewer than
// 5 azimuths have a slope or the azimuths do not determine the three components.
CoilFit fit_coil_sensitivity(const RunData& data, const CoilGeometry& coil);

// Adds mag_sens_gN (deg/h/uT), mag_dir_gN (deg), mag_axial_gN (deg/h/uT) to r.
void add_coil_parameters(Result& r, const CoilFit& fit);

// The reported quantities a gyro error model implies (its s, u and s_ax on its actual axes,
// decomposed on the nominal ones as the fit does): the truth of a simulated run.
std::vector<CoilSensitivity> coil_sensitivity_truth(const std::vector<core::GyroErrorModel>& gyros,
                                                    const core::Misalignment& misalignment);

}  // namespace fogrig::pipelines
