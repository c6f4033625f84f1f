// Magnetic sensitivity pipeline (docs/methods/ground.md §4): static segments of a level unit (Z_P up) at
// azimuths ψ_i, without and with the magnetic shield; per gyro X and Y the fits
//   f_x(ψ) = δΩ_x + S_x sin(ψ + Δφ_x),  f_y(ψ) = δΩ_y + S_y cos(ψ + Δφ_y)
// by linear least squares on (1, sin ψ, cos ψ); the magnetic component (open − shielded); the
// azimuths of largest sensitivity and the angle α between field and gyro axis there (tilted
// dipole at the site); the phase predicted from the declination. Pure; thread-safe.
#pragma once

#include <Eigen/Core>
#include <vector>

#include "core/geomagnetic.hpp"
#include "core/gyro_model.hpp"
#include "procedures/pipelines/magnetic_coil.hpp"
#include "procedures/pipelines/result.hpp"
#include "procedures/pipelines/segment_data.hpp"

namespace fogrig::pipelines {

// f(ψ) = c0 + c1 sin ψ + c2 cos ψ, in °/h, with covariance.
struct HarmonicFit {
  Eigen::Vector3d coeffs_dph = Eigen::Vector3d::Zero();
  Eigen::Matrix3d cov_dph2 = Eigen::Matrix3d::Zero();
  double residual_rms_dph = 0.0;
  int points = 0;
};

// The same in amplitude/phase form; S ≥ 0, Δφ in (−180°, 180°].
struct Sinusoid {
  double offset_dph = 0.0, offset_se_dph = 0.0;
  double amplitude_dph = 0.0, amplitude_se_dph = 0.0;
  double phase_deg = 0.0, phase_se_deg = 0.0;
};

// Throws std::invalid_argument when there are fewer than 4 points or the azimuths do not
// determine sin and cos (e.g. all equal).
// With trend_degree > 0 the fit adds a polynomial in time (times_s, one per point) that absorbs
// the slow bias drift of the sequence; the result still holds only the harmonic part.
HarmonicFit fit_harmonic(const std::vector<double>& azimuth_rad, const std::vector<double>& value_dph,
                         const std::vector<double>& times_s = {}, int trend_degree = 0);
HarmonicFit difference(const HarmonicFit& a, const HarmonicFit& b);  // a − b, covariances add
Sinusoid sine_form(const HarmonicFit& f);                            // δΩ + S sin(ψ + Δφ)  (gyro X)
Sinusoid cosine_form(const HarmonicFit& f);                          // δΩ + S cos(ψ + Δφ)  (gyro Y)

struct MagneticOptions {
  core::DipoleModel dipole = core::paper_dipole();
  int gyro_x = 1;                 // gyro whose axis is X_P (1-based channel)
  int gyro_y = 2;                 // gyro whose axis is Y_P
  double bias_budget_dph = 0.02;  // allowed bias error: above it, shielding is needed
  // Degree of a polynomial in time fitted with each shield state's harmonic (0 = the paper's
  // (1, sin ψ, cos ψ) fit). 1 absorbs a linear bias drift over the sequence, which otherwise
  // leaks into the sin ψ term because ψ advances with time; the closing point ψ25 = ψ1 + 360°
  // makes it separable.
  int trend_degree = 1;
  // The rig's Helmholtz coil: with it, the segments at a coil current give each gyro's
  // sensitivity vector (magnetic_coil.hpp); without it they are left out (a diagnostic says so).
  std::optional<CoilGeometry> coil;
};

// Uses every segment with azimuth_deg and shield set and setup Z and no coil current (others are
// ignored) for the Earth-field terms; with options.coil the coil segments too. Throws
// std::invalid_argument naming the problem when a shield state has too few segments.
// Parameters: dOmega_{x,y}_{open,shielded,mag} (deg/h), S_… (deg/h), dphi_… (deg); with the coil
// also mag_sens_gN, mag_axial_gN (deg/h/uT) and mag_dir_gN (deg) for every gyro.
Result analyze_magnetic(const RunData& data, const MagneticOptions& options = {});

// The magnetic component (open − shielded) that the §2 model implies for gyros X and Y of a
// unit with these errors in the field field_L (tesla) and shield attenuation — the truth of
// the *_mag parameters for a simulated run.
struct MagneticTruth {
  Sinusoid x, y;
};
MagneticTruth magnetic_truth(const std::vector<core::GyroErrorModel>& gyros,
                             const core::Misalignment& misalignment, const core::Vec3& field_L_tesla,
                             double shield_attenuation, int gyro_x = 1, int gyro_y = 2);

}  // namespace fogrig::pipelines
