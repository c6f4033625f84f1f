#include "procedures/pipelines/rate_ladder.hpp"

#include <gtest/gtest.h>

#include <cmath>
#include <random>

#include "core/units.hpp"
#include "procedures/pipelines/testing/synthetic.hpp"

namespace fogrig::pipelines {
namespace {

SyntheticConfig ladder_config(std::uint64_t seed, bool noise, double rate_hz) {
  std::mt19937_64 rng(seed);
  std::uniform_real_distribution<double> bias(-1.0, 1.0), sf(-500.0, 500.0), asym(-20.0, 20.0),
      mis(-3e-4, 3e-4);
  SyntheticConfig c;
  c.seed = seed;
  c.noise = noise;
  c.rate_hz = rate_hz;
  for (auto& g : c.gyros) {
    g.bias_dph = bias(rng);
    g.sf_ppm = sf(rng);
    g.asym_ppm = asym(rng);
    g.arw_deg_rth = 0.005;
    g.bias_instability_dph = 0.02;
  }
  for (double* d : {&c.misalignment.d12, &c.misalignment.d21, &c.misalignment.d31, &c.misalignment.d42})
    *d = mis(rng);
  return c;
}

// Each setup: the ladder ±0.1 … 10 °/s, every segment 108 s (3 revolutions at 10 °/s). With
// 36 s segments the asymmetry SE is ≈ 1.3 ppm and the worst of 8 gyros reached 5.1 ppm; 108 s
// brings the SE to ≈ 0.8 ppm.
RunData ladder_run(SyntheticRig& rig) {
  RunData d;
  d.site = rig.config().site;
  d.rate_hz = rig.config().rate_hz;
  for (pipelines::Setup s : {pipelines::Setup::z_up, pipelines::Setup::x_up, pipelines::Setup::y_up})
    for (double r : {0.1, 0.5, 1.0, 2.0, 5.0, 10.0})
      for (double sign : {1.0, -1.0}) {
        const double angle = 108.0 * r;
        d.segments.push_back(rig.motion_segment("rate", "rate", s, 20.0, sign * r, sign * angle));
      }
  return d;
}

TEST(RateLadder, RecoversScaleFactorAndAsymmetry) {
  double worst_sf = 0, worst_asym = 0;
  for (std::uint64_t seed : {1u, 2u}) {
    const SyntheticConfig c = ladder_config(seed, true, 20.0);  // 20 Hz: 0.5° per sample at 10 °/s
    SyntheticRig rig(c);
    RateLadderOptions opt;
    opt.axes = c.misalignment;  // as the axes calibration gives them (to ≲ 1″)
    const Result r = analyze_rate_ladder(ladder_run(rig), opt);
    for (int g = 1; g <= 4; ++g) {
      const std::string s = "_g" + std::to_string(g);
      worst_sf = std::max(worst_sf, std::abs(r.find("sf" + s)->estimate - c.gyros[g - 1].sf_ppm));
      worst_asym = std::max(worst_asym, std::abs(r.find("sf_asym" + s)->estimate - c.gyros[g - 1].asym_ppm));
      EXPECT_LT(r.find("sf_nonlin" + s)->estimate, 5.0);
    }
  }
  std::printf("rate ladder: worst SF error %.2f ppm, asymmetry %.2f ppm\n", worst_sf, worst_asym);
  EXPECT_LT(worst_sf, 10.0);
  EXPECT_LT(worst_asym, 5.0);
}

// The skew gyro without prior axes: its sensitivity vector from the three setups gives the
// scale factor, the asymmetry and its direction (d42, d43); gyros 1–3 as with the axes given.
TEST(RateLadder, SkewGyroNeedsNoPriorAxes) {
  double worst_sf = 0, worst_asym = 0, worst_angle = 0, worst_z = 0, worst_123 = 0;
  std::mt19937_64 pick(std::random_device{}());
  for (int k = 0; k < 3; ++k) {
    const std::uint64_t seed = pick() % 100000u;
    SCOPED_TRACE("seed " + std::to_string(seed));
    SyntheticConfig c = ladder_config(seed, true, 20.0);
    std::mt19937_64 rng(seed + 1);
    std::uniform_real_distribution<double> mis(-3e-4, 3e-4);
    c.misalignment.d43 = mis(rng);
    SyntheticRig rig(c), rig2(c);
    const Result r = analyze_rate_ladder(ladder_run(rig));  // nominal axes
    RateLadderOptions opt;
    opt.axes = c.misalignment;
    const Result given = analyze_rate_ladder(ladder_run(rig2), opt);  // same samples
    const Parameter* sf = r.find("sf_g4");
    const Parameter* asym = r.find("sf_asym_g4");
    worst_sf = std::max(worst_sf, std::abs(sf->estimate - c.gyros[3].sf_ppm));
    worst_asym = std::max(worst_asym, std::abs(asym->estimate - c.gyros[3].asym_ppm));
    worst_z = std::max(worst_z, std::abs(sf->estimate - c.gyros[3].sf_ppm) / *sf->std_error);
    for (const auto& [name, truth] :
         {std::pair{"d42", c.misalignment.d42}, std::pair{"d43", c.misalignment.d43}}) {
      const Parameter* d = r.find(name);
      ASSERT_NE(d, nullptr) << name;
      worst_angle = std::max(worst_angle, std::abs(d->estimate - units::rad_to_arcsec(truth)));
    }
    EXPECT_EQ(r.diagnostics["gyros"]["g4"]["method"], "sensitivity vector (three rotation axes)");
    for (int g = 1; g <= 3; ++g)
      for (const char* p : {"sf_g", "sf_asym_g"}) {
        const std::string n = p + std::to_string(g);
        worst_123 = std::max(worst_123, std::abs(r.find(n)->estimate - given.find(n)->estimate));
      }
    // With the axes given the skew gyro's vector fit gives the same answer, to a small fraction
    // of its standard error (0.01 ppm, a fixed bound, failed on 1 seed in a few hundred: 0.0145
    // ppm against an SE of 0.6 ppm).
    EXPECT_NEAR(given.find("sf_g4")->estimate, sf->estimate, 0.05 * *sf->std_error);
  }
  std::printf(
      "rate ladder, skew gyro with nominal axes: worst SF error %.2f ppm (%.1f SE), asymmetry %.2f ppm, "
      "d42/d43 %.2f arcsec; gyros 1-3 differ from the axes-given fit by %.3f ppm\n",
      worst_sf, worst_z, worst_asym, worst_angle, worst_123);
  EXPECT_LT(worst_sf, 10.0);
  EXPECT_LT(worst_asym, 5.0);
  EXPECT_LT(worst_z, 4.5);
  EXPECT_LT(worst_angle, 3.0);
  EXPECT_LT(worst_123, 0.5);  // δ² ≲ 10⁻⁷
}

// The table's wobble ε in the budget: the skew gyro's sensitivity vector has each setup's
// component off by s·δu (δu ⊥ u, σ ε/√2 per direction), so var(k) grows by Σ_j (s_j/|s|)²·ε²|s⊥j|²/2
// = 3·(1/3)·ε²·(2/3)/2 = ε²/3 for the skew axis; the estimates, and gyros 1–3, do not change.
TEST(RateLadder, TheTablesWobbleIsInTheSkewGyrosBudget) {
  const SyntheticConfig c = ladder_config(3, true, 20.0);
  SyntheticRig rig(c);
  const RunData d = ladder_run(rig);
  RateLadderOptions with;
  with.rotation_axis_error_arcsec = 5.0;
  const Result r0 = analyze_rate_ladder(d), r1 = analyze_rate_ladder(d, with);
  const double eps_ppm = units::to_ppm(units::arcsec_to_rad(5.0));
  const double se0 = *r0.find("sf_g4")->std_error, se1 = *r1.find("sf_g4")->std_error;
  EXPECT_NEAR(se1 * se1 - se0 * se0, eps_ppm * eps_ppm / 3.0, 0.02 * eps_ppm * eps_ppm / 3.0)
      << se0 << " " << se1;
  EXPECT_DOUBLE_EQ(r1.find("sf_g4")->estimate, r0.find("sf_g4")->estimate);
  EXPECT_GT(*r1.find("d42")->std_error, *r0.find("d42")->std_error);
  for (int g = 1; g <= 3; ++g)
    EXPECT_DOUBLE_EQ(*r1.find("sf_g" + std::to_string(g))->std_error,
                     *r0.find("sf_g" + std::to_string(g))->std_error);
}

TEST(RateLadder, SeesNonLinearity) {
  SyntheticConfig c = ladder_config(3, false, 20.0);
  RateLadderOptions opt;
  opt.axes = c.misalignment;
  {
    SyntheticRig rig(c);
    const Result r = analyze_rate_ladder(ladder_run(rig), opt);
    for (int g = 1; g <= 4; ++g) EXPECT_LT(r.find("sf_nonlin_g" + std::to_string(g))->estimate, 0.5);
  }
  for (auto& g : c.gyros) g.nonlin_ppm = 100.0;
  SyntheticRig rig(c);
  const Result r = analyze_rate_ladder(ladder_run(rig), opt);
  // 100 ppm·ω|ω|/FS leaves a residual of tens of ppm of full scale after the line with asymmetry.
  for (int g = 1; g <= 4; ++g) EXPECT_GT(r.find("sf_nonlin_g" + std::to_string(g))->estimate, 5.0);
}

TEST(RateLadder, NeedsBothSigns) {
  SyntheticRig rig(ladder_config(1, false, 20.0));
  RunData d = ladder_run(rig);
  std::erase_if(d.segments, [](const SegmentData& s) { return *s.conditions.rate_dps < 0; });
  EXPECT_THROW(analyze_rate_ladder(d), std::invalid_argument);
}

// --- the table's rate instability and the encoder ------------------------------------------

// The virtual rig's table: 5 ppm rate instability (τ 1 s), 1″ encoder noise; 60 s per rate.
SyntheticConfig table_config(std::uint64_t seed, bool readback, bool encoder) {
  SyntheticConfig c = ladder_config(seed, true, 20.0);
  c.table_rate_stability_ppm = 5.0;
  c.rate_readback_at_start = readback;
  c.table_encoder_noise_arcsec = encoder ? 1.0 : -1.0;
  return c;
}

RunData table_run(SyntheticRig& rig, double dwell_s) {
  RunData d;
  d.site = rig.config().site;
  d.rate_hz = rig.config().rate_hz;
  for (pipelines::Setup s : {pipelines::Setup::z_up, pipelines::Setup::x_up, pipelines::Setup::y_up})
    for (double r : {0.1, 0.5, 1.0, 2.0, 5.0, 10.0})
      for (double sign : {1.0, -1.0})
        d.segments.push_back(
            rig.motion_segment("rate" + std::to_string(sign * r) + "-" + std::string(to_string(s)), "rate", s,
                               20.0, sign * r, sign * r * dwell_s));
  return d;
}

struct Coverage {
  double worst_sf = 0, worst_asym = 0, worst_z = 0;
  double instability_ppm = 0;
};

Coverage coverage(bool readback, bool encoder, const std::vector<std::uint64_t>& seeds) {
  Coverage cv;
  for (std::uint64_t seed : seeds) {
    const SyntheticConfig c = table_config(seed, readback, encoder);
    SyntheticRig rig(c);
    RateLadderOptions opt;
    opt.axes = c.misalignment;
    const Result r = analyze_rate_ladder(table_run(rig, 60.0), opt);
    for (int g = 1; g <= 4; ++g) {
      const Parameter* sf = r.find("sf_g" + std::to_string(g));
      const Parameter* asym = r.find("sf_asym_g" + std::to_string(g));
      const double e_sf = std::abs(sf->estimate - c.gyros[g - 1].sf_ppm);
      const double e_asym = std::abs(asym->estimate - c.gyros[g - 1].asym_ppm);
      cv.worst_sf = std::max(cv.worst_sf, e_sf);
      cv.worst_asym = std::max(cv.worst_asym, e_asym);
      cv.worst_z = std::max({cv.worst_z, e_sf / *sf->std_error, e_asym / *asym->std_error});
    }
    const auto& inst = r.diagnostics["table_rate_instability_ppm"];
    if (inst.is_number()) cv.instability_ppm = std::max(cv.instability_ppm, inst.get<double>());
    EXPECT_EQ(r.diagnostics["reference"][encoder ? "encoder" : "rate_dps"], 36);
  }
  return cv;
}

// The table's rate error is in the standard errors: with the rate read at each segment's start
// (a point sample of the instability, σ 5 ppm: as the engine records rate_dps) and with the
// commanded rate, every SF and asymmetry error stays within 3 SE (fixed seeds: the test cannot
// flake); with the encoder the instability cancels.
TEST(RateLadder, TableRateInstabilityIsInTheStandardErrors) {
  const std::vector<std::uint64_t> seeds = {11, 12, 13, 14};
  const Coverage readback = coverage(true, false, seeds);
  const Coverage commanded = coverage(false, false, seeds);
  const Coverage encoder = coverage(false, true, seeds);
  for (const auto& [what, cv] : {std::pair{"rate read at the start", readback},
                                 std::pair{"commanded rate", commanded}, std::pair{"encoder angle", encoder}})
    std::printf(
        "rate ladder, table 5 ppm, 60 s per rate, %s: worst SF error %.2f ppm, asymmetry %.2f ppm, "
        "worst |error|/SE %.2f, estimated instability %.2f ppm\n",
        what, cv.worst_sf, cv.worst_asym, cv.worst_z, cv.instability_ppm);
  EXPECT_LT(readback.worst_z, 3.0);
  EXPECT_LT(commanded.worst_z, 3.0);
  EXPECT_LT(encoder.worst_z, 3.0);
  EXPECT_GT(readback.instability_ppm, 2.5);  // the point readings' 5 ppm, seen in the residuals
  EXPECT_LT(readback.instability_ppm, 8.0);
  EXPECT_LT(encoder.worst_sf, 5.0);
  EXPECT_LT(encoder.worst_asym, 3.0);
  EXPECT_LT(encoder.worst_sf, readback.worst_sf);
}

TEST(RateLadder, AJumpingEncoderReadingIsRefused) {
  SyntheticRig rig(table_config(5, false, true));
  RunData d = table_run(rig, 60.0);
  EXPECT_NO_THROW(analyze_rate_ladder(d));
  RunData jumped = d;
  SegmentData& s = jumped.segments[7];
  *s.conditions.table_angle_deg += 0.01;  // 36″: one bad reading
  try {
    analyze_rate_ladder(jumped);
    FAIL() << "a jumping encoder reading must be refused";
  } catch (const std::invalid_argument& e) {
    const std::string m = e.what();
    EXPECT_NE(m.find("segment '" + s.label + "'"), std::string::npos) << m;
    EXPECT_NE(m.find("encoder reading jumped"), std::string::npos) << m;
  }
  RunData turn = d;  // a whole turn miscounted
  *turn.segments[30].conditions.table_angle_deg += 360.0;
  EXPECT_THROW(analyze_rate_ladder(turn), std::invalid_argument);
  RunData late = d;  // readings that are not on the samples' clock
  *late.segments[3].conditions.table_angle_start_s += 1000.0;
  *late.segments[3].conditions.table_angle_end_s += 1000.0;
  try {
    analyze_rate_ladder(late);
    FAIL();
  } catch (const std::invalid_argument& e) {
    EXPECT_NE(std::string(e.what()).find("not on the same clock"), std::string::npos) << e.what();
  }
  RunData half = d;  // an angle without its times
  half.segments[2].conditions.table_angle_end_s.reset();
  EXPECT_THROW(analyze_rate_ladder(half), std::invalid_argument);
}

}  // namespace
}  // namespace fogrig::pipelines
