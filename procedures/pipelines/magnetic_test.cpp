#include "procedures/pipelines/magnetic.hpp"

#include <gtest/gtest.h>

#include <cmath>
#include <random>

#include "core/units.hpp"
#include "procedures/pipelines/testing/synthetic.hpp"

namespace fogrig::pipelines {
namespace {

using core::Vec3;
using units::deg_to_rad;

double angle_diff_deg(double a, double b) {
  double d = std::fmod(a - b, 360.0);
  if (d > 180.0) d -= 360.0;
  if (d <= -180.0) d += 360.0;
  return d;
}

SyntheticConfig magnetic_config(std::uint64_t seed, bool noise, double rate_hz) {
  SyntheticConfig c;
  c.seed = seed;
  c.noise = noise;
  c.rate_hz = rate_hz;
  c.field_L_tesla = core::dipole_field_L(core::paper_dipole(), c.site);
  for (int j = 0; j < 4; ++j) {
    auto& g = c.gyros[static_cast<std::size_t>(j)];
    g.bias_dph = 0.8 - 0.3 * j;
    g.sf_ppm = 400.0;
    g.arw_deg_rth = 0.005;
    g.bias_instability_dph = 0.02;
    g.mag_dph_per_ut = 0.004 + 0.001 * j;
    g.mag_dir_deg = 30.0 + 20.0 * j;
    g.mag_axial_dph_per_ut = 0.0002;
  }
  c.misalignment.d12 = units::arcsec_to_rad(20.0);
  c.misalignment.d21 = units::arcsec_to_rad(-30.0);
  return c;
}

// The §4 sequence: 25 azimuths (a full turn plus the closing point), open then shielded.
// interleaved: open and shielded back to back at each azimuth (the procedure change that cancels
// the slow bias drift in the difference); repeats: passes over the 25 azimuths per state.
RunData magnetic_run(SyntheticRig& rig, double segment_s, bool interleaved = false, int repeats = 1,
                     double psi_start_deg = 10.0) {
  RunData d;
  d.site = rig.config().site;
  d.rate_hz = rig.config().rate_hz;
  auto add = [&](int i, bool shield) {
    d.segments.push_back(rig.static_segment("p" + std::to_string(i) + (shield ? "s" : "o"), Setup::z_up,
                                            psi_start_deg + 15.0 * i, segment_s, shield));
  };
  for (int k = 0; k < repeats; ++k) {
    if (interleaved) {
      for (int i = 0; i < 25; ++i) {
        add(i, (i + k) % 2 == 1);
        add(i, (i + k) % 2 == 0);
      }
    } else {
      for (bool shield : {false, true})
        for (int i = 0; i < 25; ++i) add(i, shield);
    }
  }
  return d;
}

struct Errors {
  double amp_pct = 0, phase_deg = 0;
};

// Largest amplitude (%) and phase (deg) error of S_*_mag / dphi_*_mag over gyros X, Y and seeds.
Errors worst_errors(double bi_dph, double segment_s, bool interleaved, int repeats, int seeds) {
  Errors w;
  for (int seed = 1; seed <= seeds; ++seed) {
    SyntheticConfig c = magnetic_config(static_cast<std::uint64_t>(seed) * 977, true, 10.0);
    for (auto& g : c.gyros) g.bias_instability_dph = bi_dph;
    SyntheticRig rig(c);
    const Result r = analyze_magnetic(magnetic_run(rig, segment_s, interleaved, repeats));
    const MagneticTruth t = magnetic_truth(c.gyros, c.misalignment, c.field_L_tesla, c.shield_attenuation);
    for (auto [name, tr] : {std::pair{"x", t.x}, std::pair{"y", t.y}}) {
      const double ea =
          (r.find(std::string("S_") + name + "_mag")->estimate - tr.amplitude_dph) / tr.amplitude_dph;
      const double ep = angle_diff_deg(r.find(std::string("dphi_") + name + "_mag")->estimate, tr.phase_deg);
      w.amp_pct = std::max(w.amp_pct, 100.0 * std::abs(ea));
      w.phase_deg = std::max(w.phase_deg, std::abs(ep));
    }
  }
  return w;
}

TEST(MagneticFit, HarmonicFormsRoundTrip) {
  std::vector<double> psi, vx, vy;
  const double off = 0.3, S = 0.07, phx = 25.0, phy = -140.0;
  for (int i = 0; i < 13; ++i) {
    const double p = deg_to_rad(7.0 + 30.0 * i);
    psi.push_back(p);
    vx.push_back(off + S * std::sin(p + deg_to_rad(phx)));
    vy.push_back(off + S * std::cos(p + deg_to_rad(phy)));
  }
  const Sinusoid sx = sine_form(fit_harmonic(psi, vx));
  const Sinusoid sy = cosine_form(fit_harmonic(psi, vy));
  EXPECT_NEAR(sx.offset_dph, off, 1e-12);
  EXPECT_NEAR(sx.amplitude_dph, S, 1e-12);
  EXPECT_NEAR(sx.phase_deg, phx, 1e-9);
  EXPECT_NEAR(sy.amplitude_dph, S, 1e-12);
  EXPECT_NEAR(sy.phase_deg, phy, 1e-9);
  EXPECT_THROW(fit_harmonic({0.1, 0.1, 0.1, 0.1}, {1, 2, 3, 4}), std::invalid_argument);
  EXPECT_THROW(fit_harmonic({0.1, 0.2}, {1, 2}), std::invalid_argument);
}

TEST(MagneticFit, StandardErrorsMatchMonteCarloScatter) {
  // The delta-method standard errors of S and Δφ must match the scatter over many noisy fits.
  std::mt19937_64 rng(3);
  std::normal_distribution<double> noise(0.0, 0.01);
  const double S = 0.05, ph = 40.0;
  double sum_a = 0, sum_a2 = 0, sum_p = 0, sum_p2 = 0, se_a = 0, se_p = 0;
  const int trials = 2000;
  for (int t = 0; t < trials; ++t) {
    std::vector<double> psi, v;
    for (int i = 0; i < 25; ++i) {
      psi.push_back(deg_to_rad(15.0 * i));
      v.push_back(S * std::sin(psi.back() + deg_to_rad(ph)) + noise(rng));
    }
    const Sinusoid s = sine_form(fit_harmonic(psi, v));
    sum_a += s.amplitude_dph;
    sum_a2 += s.amplitude_dph * s.amplitude_dph;
    sum_p += s.phase_deg;
    sum_p2 += s.phase_deg * s.phase_deg;
    se_a += s.amplitude_se_dph / trials;
    se_p += s.phase_se_deg / trials;
  }
  const double sd_a = std::sqrt(sum_a2 / trials - std::pow(sum_a / trials, 2));
  const double sd_p = std::sqrt(sum_p2 / trials - std::pow(sum_p / trials, 2));
  EXPECT_NEAR(se_a / sd_a, 1.0, 0.08);
  EXPECT_NEAR(se_p / sd_p, 1.0, 0.08);
}

TEST(Magnetic, NoiseFreeRecoversTheModelExactly) {
  SyntheticRig rig(magnetic_config(1, false, 10.0));
  const RunData d = magnetic_run(rig, 1.0);
  const Result r = analyze_magnetic(d);
  const MagneticTruth t = magnetic_truth(rig.config().gyros, rig.config().misalignment,
                                         rig.config().field_L_tesla, rig.config().shield_attenuation);
  EXPECT_NEAR(r.find("S_x_mag")->estimate, t.x.amplitude_dph, 1e-9);
  EXPECT_NEAR(r.find("S_y_mag")->estimate, t.y.amplitude_dph, 1e-9);
  EXPECT_NEAR(r.find("dphi_x_mag")->estimate, t.x.phase_deg, 1e-6);
  EXPECT_NEAR(r.find("dphi_y_mag")->estimate, t.y.phase_deg, 1e-6);
  EXPECT_NEAR(r.find("dOmega_x_mag")->estimate, t.x.offset_dph, 1e-9);
  // The open state also carries the bias; the shielded one the field / 30.
  // (2e-3: the Earth rate on the misaligned axis, Ω_U·δ12 ≈ 0.0011 °/h, also lands in the offset.)
  EXPECT_NEAR(r.find("dOmega_x_open")->estimate, 0.8 + t.x.offset_dph * 30.0 / 29.0, 2e-3);
  // Sensitivity peaks with the field in the coil plane: α ≈ 90° at the extremes (paper 90 ± 3°).
  for (const auto& e : r.diagnostics["extremes"])
    EXPECT_NEAR(e["alpha_deg"].get<double>(), 90.0, 3.0) << e.dump();
  // Predicted phase −D = +16.0° (D ≈ 16° W); the model's axial term shifts it by atan(s_ax/(s cos θ)).
  EXPECT_NEAR(r.diagnostics["dphi_pred_deg"].get<double>(), 16.01, 0.05);
  EXPECT_NEAR(r.diagnostics["dphi_x_mag_minus_pred_deg"].get<double>(), 0.0, 5.0);
}

TEST(Magnetic, RejectsMissingShieldState) {
  SyntheticRig rig(magnetic_config(1, false, 10.0));
  RunData d = magnetic_run(rig, 1.0);
  d.segments.resize(25);  // open only
  EXPECT_THROW(analyze_magnetic(d), std::invalid_argument);
}

// Measurement behind docs/methods/ground.md (run with --gtest_also_run_disabled_tests; ~1 min).
TEST(Magnetic, DISABLED_AccuracySurvey) {
  for (double bi : {0.02, 0.01, 0.005})
    for (bool inter : {false, true})
      for (double seg : {60.0, 300.0, 900.0})
        for (int rep : {1, 4}) {
          const Errors e = worst_errors(bi, seg, inter, rep, 8);
          std::printf("B %.3f dph  %s  segment %4.0f s  x%d: worst amplitude %.1f %%, phase %.2f deg\n", bi,
                      inter ? "interleaved" : "paper      ", seg, rep, e.amp_pct, e.phase_deg);
        }
}

// Errors of the *_mag parameters in units of their standard errors, worst over gyros and seeds.
double worst_z(double field_scale, double segment_s, int seeds) {
  double z = 0;
  for (int seed = 1; seed <= seeds; ++seed) {
    SyntheticConfig c = magnetic_config(static_cast<std::uint64_t>(seed) * 31, true, 10.0);
    c.field_L_tesla *= field_scale;
    SyntheticRig rig(c);
    const Result r = analyze_magnetic(magnetic_run(rig, segment_s));
    const MagneticTruth t = magnetic_truth(c.gyros, c.misalignment, c.field_L_tesla, c.shield_attenuation);
    for (auto [name, tr] : {std::pair{"x", t.x}, std::pair{"y", t.y}}) {
      const Parameter* S = r.find(std::string("S_") + name + "_mag");
      const Parameter* ph = r.find(std::string("dphi_") + name + "_mag");
      z = std::max(z, std::abs(S->estimate - tr.amplitude_dph) / *S->std_error);
      z = std::max(z, std::abs(angle_diff_deg(ph->estimate, tr.phase_deg)) / *ph->std_error);
    }
  }
  return z;
}

TEST(Magnetic, ErrorsAreWithinTheirStandardErrors) {
  // Realistic noise (ARW 0.005 °/√h, B 0.02 °/h), the §4 sequence, 60 s segments at 10 Hz (a
  // segment mean's statistics do not depend on the sample rate). The standard errors come from
  // the fit residuals; the true error must stay within 4 of them.
  EXPECT_LT(worst_z(1.0, 60.0, 4), 4.0);
}

TEST(Magnetic, TargetsReachedWithAnAppliedCoilField) {
  // With the Earth's field (S_mag ≈ 0.07 °/h) the 5 % / 1.5° targets need ≳ 30 h per shield
  // state (ARW alone: σ_S ≈ 2·N/√(total hours)); see docs/methods/ground.md. A compensation
  // coil applying 20× the Earth field (≈ 1 mT) lifts S to ≈ 1.5 °/h and the §4 sequence with
  // 10-minute segments reaches them (σ_S ≈ 0.5 %, σ_Δφ ≈ 0.3°; 2 Hz samples).
  double worst_amp = 0, worst_ph = 0;
  for (int seed = 1; seed <= 3; ++seed) {
    SyntheticConfig c = magnetic_config(static_cast<std::uint64_t>(seed) * 131, true, 2.0);
    c.field_L_tesla *= 20.0;
    SyntheticRig rig(c);
    const Result r = analyze_magnetic(magnetic_run(rig, 600.0));
    const MagneticTruth t = magnetic_truth(c.gyros, c.misalignment, c.field_L_tesla, c.shield_attenuation);
    for (auto [name, tr] : {std::pair{"x", t.x}, std::pair{"y", t.y}}) {
      worst_amp = std::max(
          worst_amp, std::abs(r.find(std::string("S_") + name + "_mag")->estimate / tr.amplitude_dph - 1));
      worst_ph = std::max(
          worst_ph,
          std::abs(angle_diff_deg(r.find(std::string("dphi_") + name + "_mag")->estimate, tr.phase_deg)));
    }
  }
  std::printf("coil field x20, 600 s segments: worst amplitude error %.2f %%, phase %.2f deg\n",
              100 * worst_amp, worst_ph);
  EXPECT_LT(worst_amp, 0.05);
  EXPECT_LT(worst_ph, 1.5);
}

}  // namespace
}  // namespace fogrig::pipelines
