// The ground pipelines on stored runs: synthetic runs (pipelines::SyntheticRig, the core sensor
// model with random seeds) are written to a real SQLite file through storage/ as a real run is
// — a run record with its sim config (the truth), segments with their conditions, raw samples
// encoded as the IMU's frames carry them (rate counts of 2⁻²¹ °/s, temperature counts of
// 1/256 °C) through the SampleWriter — and analyze_run must recover the injected truth within
// the issue-6 targets. Static-heavy runs use 20 Hz streams (the statistics are means; at 20 Hz
// the per-sample ARW noise is 0.8 LSB, enough to dither the count quantisation), runs with
// turns 200 Hz. FOGRIG_LONG=1 runs more seeds.
#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <cstdlib>
#include <random>

#include "core/geomagnetic.hpp"
#include "core/units.hpp"
#include "daq/compensation.hpp"
#include "daq/fog_frame.hpp"
#include "procedures/pipelines/testing/synthetic.hpp"
#include "procedures/pipelines/thermal.hpp"
#include "procedures/plan.hpp"
#include "procedures/run_analysis.hpp"
#include "procedures/run_truth.hpp"
#include "storage/run_store.hpp"
#include "storage/sample_store.hpp"
#include "storage/testing/support.hpp"
#include "storage/unit_store.hpp"

namespace fogrig::procedures {
namespace {

using nlohmann::json;
using pipelines::Setup;
using pipelines::SyntheticConfig;
using pipelines::SyntheticRig;

bool long_mode() {
  const char* v = std::getenv("FOGRIG_LONG");
  return v && std::string(v) == "1";
}
int seeds_count(int normal) { return long_mode() ? 4 * normal : normal; }

std::uint64_t fresh_seed() {
  static std::mt19937_64 rng(std::random_device{}());
  return rng() % 1000000;
}

// The sim config a run of this synthetic unit would store (the resolved format of sim/).
json sim_config_of(const SyntheticConfig& c, double b0_nt = 31000.0, bool magnetic = true) {
  json gyros = json::array();
  for (const auto& e : c.gyros) {
    json co = json::object();
    for (const auto& t : e.thermal.terms) co["c" + std::to_string(t.p) + std::to_string(t.q)] = t.coeff_dph;
    gyros.push_back({{"bias_dph", e.bias_dph},
                     {"sf_ppm", e.sf_ppm},
                     {"asym_ppm", e.asym_ppm},
                     {"nonlin_ppm", e.nonlin_ppm},
                     {"arw_deg_rth", c.noise ? e.arw_deg_rth : 0.0},
                     {"bias_instability_dph", c.noise ? e.bias_instability_dph : 0.0},
                     {"rrw_dph_rth", c.noise ? e.rrw_dph_rth : 0.0},
                     {"quant_arcsec", 0.0},
                     {"mag_dph_per_ut", e.mag_dph_per_ut},
                     {"mag_dir_deg", e.mag_dir_deg},
                     {"mag_axial_dph_per_ut", e.mag_axial_dph_per_ut},
                     {"temp_offset_c", 0.0},
                     {"thermal",
                      {{"preset", e.thermal.terms.empty() ? "none" : "custom"},
                       {"reference_temp_c", e.thermal.reference_temp_c},
                       {"coefficients", co}}}});
  }
  const auto& m = c.misalignment;
  auto as = [](double r) { return units::rad_to_arcsec(r); };
  return {{"seed", c.seed},
          {"site",
           {{"lat_deg", units::rad_to_deg(c.site.lat_rad)},
            {"lon_deg", units::rad_to_deg(c.site.lon_rad)},
            {"height_m", c.site.height_m}}},
          {"magnetic",
           {{"model", magnetic ? "dipole" : "none"},
            {"pole_lat_deg", 78.5},
            {"pole_lon_deg", -69.1},
            {"b0_nt", b0_nt},
            {"shield_attenuation", c.shield_attenuation}}},
          {"imu",
           {{"type", "space4"},
            {"rate_hz", c.rate_hz},
            {"range_dps", 10.0},
            {"gyros", gyros},
            {"misalignment_arcsec",
             {{"d12", as(m.d12)},
              {"d13", as(m.d13)},
              {"d21", as(m.d21)},
              {"d23", as(m.d23)},
              {"d31", as(m.d31)},
              {"d32", as(m.d32)},
              {"d42", as(m.d42)},
              {"d43", as(m.d43)}}}}},
          {"turntable", {{"zero_azimuth_deg", 0.0}}}};
}

// The synthetic field that matches a sim config's dipole of b0_nt.
core::Vec3 dipole_field(const core::Site& site, double b0_nt) {
  core::DipoleModel d = core::paper_dipole();
  d.b0_tesla = units::nt_to_tesla(b0_nt);
  return core::dipole_field_L(d, site);
}

// The rig config the daemon stores: the site (the demo hands the virtual rig's site over).
json rig_config_of(const json& sim_config) {
  json r = json::object();
  if (sim_config.is_object() && sim_config.contains("site")) r["site"] = sim_config["site"];
  return r;
}

// Writes a run as the engine records one: run record, stream 0, one storage segment per
// synthetic segment (conditions JSON), raw counts through the SampleWriter, a short unrecorded
// gap between segments (table motion between acquire steps). Returns the run id.
// With several RunData, stream k holds units[k]'s (every unit on the same sample indices; the
// segments recorded on stream 0, as the engine does).
std::int64_t write_streams(const std::string& db, const std::string& procedure,
                           const std::vector<const pipelines::RunData*>& units, const json& sim_config,
                           const json& rig_config = nullptr) {
  storage::RunStore store(db);
  const std::int64_t run =
      store.create_run(procedure, json::object(), json::object(),
                       rig_config.is_null() ? rig_config_of(sim_config) : rig_config, sim_config, "test");
  store.set_status(run, storage::RunStatus::running);
  for (int stream = 0; stream < static_cast<int>(units.size()); ++stream) {
    const pipelines::RunData& d = *units[static_cast<std::size_t>(stream)];
    storage::StreamLayout layout;
    layout.rate_hz = d.rate_hz;
    {
      storage::SampleWriter writer(db);
      writer.open_stream(run, stream, layout);
      std::int64_t index = 0;
      std::vector<core::RawSample> batch;
      for (const auto& s : d.segments) {
        index += 7;  // gap
        json conditions = s.conditions.to_json();
        if (s.start_s && s.conditions.table_angle_start_s) {  // encoder times onto the run's clock
          const double shift = static_cast<double>(index) / d.rate_hz - *s.start_s;
          conditions["table_angle_start_s"] = *s.conditions.table_angle_start_s + shift;
          conditions["table_angle_end_s"] = *s.conditions.table_angle_end_s + shift;
        }
        // The engine records the segments on stream 0 only (its rig clock); the others share them.
        const std::int64_t seg =
            stream == 0 ? store.begin_segment(run, 0, s.label, s.kind, index, conditions) : std::int64_t{-1};
        batch.clear();
        for (std::size_t k = 0; k < s.samples(); ++k, ++index) {
          core::RawSample r;
          r.index = index;
          r.counter = static_cast<std::uint16_t>(index & 0xFFFF);
          r.time_us = static_cast<std::uint32_t>(static_cast<double>(index) * 1e6 / d.rate_hz);
          for (std::size_t j = 0; j < 4; ++j) {
            r.rate[j] = daq::rate_rads_to_counts(s.rate_rads[j][k]);
            r.temp[j] = daq::temp_c_to_counts(s.temp_c.size() > j ? s.temp_c[j][k] : 25.0);
            r.status[j] = daq::kGyroValid;
          }
          r.unit_status = daq::kUnitAllValid;
          batch.push_back(r);
        }
        writer.push(run, stream, batch);
        writer.flush();
        if (seg >= 0) store.end_segment(seg, index - 1);
      }
    }
  }
  store.set_status(run, storage::RunStatus::completed);
  return run;
}

std::int64_t write_run(const std::string& db, const std::string& procedure, const pipelines::RunData& d,
                       const json& sim_config, const json& rig_config = nullptr) {
  return write_streams(db, procedure, {&d}, sim_config, rig_config);
}

SyntheticConfig unit_config(std::uint64_t seed, double rate_hz, double bi_dph = 0.005) {
  std::mt19937_64 rng(seed);
  SyntheticConfig c;
  c.seed = seed;
  c.rate_hz = rate_hz;
  std::uniform_real_distribution<double> ang(-60, 60), bias(-1, 1), sf(-500, 500), asym(-20, 20);
  for (double* v : {&c.misalignment.d12, &c.misalignment.d13, &c.misalignment.d21, &c.misalignment.d23,
                    &c.misalignment.d31, &c.misalignment.d32, &c.misalignment.d42, &c.misalignment.d43})
    *v = units::arcsec_to_rad(ang(rng));
  for (auto& g : c.gyros) {
    g.bias_dph = bias(rng);
    g.sf_ppm = sf(rng);
    g.asym_ppm = asym(rng);
    g.arw_deg_rth = 0.005;
    g.bias_instability_dph = bi_dph;
  }
  return c;
}

pipelines::RunData empty_run(const SyntheticRig& rig) {
  pipelines::RunData d;
  d.site = rig.config().site;
  d.rate_hz = rig.config().rate_hz;
  return d;
}

// Worst |error| over the parameters whose name starts with `prefix` (and that have a truth).
double worst_error(const pipelines::Result& r, const std::string& prefix, int* count = nullptr) {
  double w = 0;
  int n = 0;
  for (const auto& p : r.parameters) {
    if (p.name.rfind(prefix, 0) != 0 || !p.truth) continue;
    w = std::max(w, std::abs(*p.error()));
    ++n;
  }
  if (count) *count = n;
  return w;
}

class RunPipelines : public ::testing::Test {
 protected:
  storage::testing::TempDir dir;
  std::string db = dir.file("runs.db");
};

// --- multiposition ---------------------------------------------------------------------------

pipelines::RunData multiposition_run(SyntheticRig& rig, double segment_s) {
  pipelines::RunData d = empty_run(rig);
  for (pipelines::Setup s : {pipelines::Setup::z_up, pipelines::Setup::x_up, pipelines::Setup::y_up})
    for (double az : {0.0, 90.0, 180.0, 270.0})
      d.segments.push_back(rig.static_segment("pos_" + std::string(to_string(s)) + std::to_string(int(az)), s,
                                              az, segment_s, true));
  return d;
}

TEST_F(RunPipelines, MultipositionBiasWithinTwoHundredthsOfADegreePerHour) {
  double worst = 0;
  for (int k = 0; k < seeds_count(2); ++k) {
    const std::uint64_t seed = fresh_seed();
    SyntheticConfig c = unit_config(seed, 20.0);
    c.field_L_tesla = dipole_field(c.site, 31000.0);
    for (auto& g : c.gyros) g.mag_dph_per_ut = 0.004, g.mag_dir_deg = 40.0;  // shielded: 1/30 of it
    SyntheticRig rig(c);
    const auto run = write_run(db, "multiposition", multiposition_run(rig, 600.0), sim_config_of(c));
    const pipelines::Result r = analyze_run("multiposition", run, db);
    EXPECT_EQ(r.pipeline, "multiposition");
    EXPECT_EQ(r.run, run);
    int n = 0;
    const double w = worst_error(r, "bias_g", &n);
    EXPECT_EQ(n, 4);
    EXPECT_LT(w, 0.02) << "seed " << seed << "\n" << r.to_json().dump(1);
    worst = std::max(worst, w);
  }
  std::printf("multiposition (12 × 600 s): worst bias error %.4f deg/h\n", worst);
}

// Two units on one fixture, one stream each: each stream's result is that unit's, its truth
// that unit's entry of the sim config — found by the serial the run links to the stream (here
// the second unit, B, was the run's unit: stream 0), not by the stream's number.
TEST_F(RunPipelines, EachStreamOfARunIsJudgedFromItsOwnSamplesAndTruth) {
  const std::uint64_t seed = fresh_seed();
  SyntheticConfig ca = unit_config(seed, 20.0), cb = unit_config(seed + 1, 20.0);
  for (auto* c : {&ca, &cb}) c->field_L_tesla = dipole_field(c->site, 31000.0);
  for (std::size_t g = 0; g < 4; ++g)  // the units' biases 0.6 °/h apart
    ca.gyros[g].bias_dph = 0.3 + 0.1 * static_cast<double>(g),
    cb.gyros[g].bias_dph = -0.3 - 0.1 * static_cast<double>(g);
  SyntheticRig rig_a(ca), rig_b(cb);
  const auto da = multiposition_run(rig_a, 600.0), db_data = multiposition_run(rig_b, 600.0);
  json sc = sim_config_of(ca);
  sc["imu"]["serial"] = "A";
  json b = sim_config_of(cb)["imu"];
  b["serial"] = "B";
  sc["units"] = json::array({b});
  const auto run = write_streams(db, "multiposition", {&db_data, &da}, sc);  // B on stream 0, A on 1
  {
    storage::UnitStore units(db);
    units.link_run_unit(run, 0, "B", "b", "reported");
    units.link_run_unit(run, 1, "A", "a", "reported");
  }
  const pipelines::Result r0 = analyze_run("multiposition", run, db);
  const pipelines::Result r1 = analyze_run("multiposition", run, db, nullptr, 1);
  EXPECT_EQ(r0.stream, 0);
  EXPECT_EQ(r1.stream, 1);
  EXPECT_EQ(r0.unit_serial, "B");
  EXPECT_EQ(r1.unit_serial, "A");
  EXPECT_EQ(r1.to_json()["stream"], 1);
  EXPECT_EQ(pipelines::Result::from_json(r1.to_json()).unit_serial, "A");
  for (int g = 1; g <= 4; ++g) {
    const std::string name = "bias_g" + std::to_string(g);
    ASSERT_NE(r0.find(name), nullptr);
    ASSERT_NE(r1.find(name), nullptr);
    // Different units, different estimates, each near its own unit's truth.
    EXPECT_GT(std::abs(r0.find(name)->estimate - r1.find(name)->estimate), 0.5) << name << " seed " << seed;
    EXPECT_NEAR(*r0.find(name)->truth, cb.gyros[g - 1].bias_dph, 0.01) << name;
    EXPECT_NEAR(*r1.find(name)->truth, ca.gyros[g - 1].bias_dph, 0.01) << name;
  }
  EXPECT_LT(worst_error(r0, "bias_g"), 0.02) << "seed " << seed << "\n" << r0.to_json().dump(1);
  EXPECT_LT(worst_error(r1, "bias_g"), 0.02) << "seed " << seed << "\n" << r1.to_json().dump(1);
  // Per-stream loading: only that stream's segments.
  LoadOptions o;
  o.stream = 1;
  const StoredRun s1 = load_run_data(db, run, o);
  ASSERT_EQ(s1.segments.size(), da.segments.size()) << "stream 0's segments index stream 1";
  LoadOptions o0;
  const StoredRun s0 = load_run_data(db, run, o0);
  ASSERT_EQ(s0.segments.size(), s1.segments.size());
  EXPECT_NE(s0.segments[0].rate[0], s1.segments[0].rate[0]) << "each stream's own samples";
  EXPECT_EQ(recorded_streams(db, run), (std::vector<int>{0, 1}));
  EXPECT_THROW(analyze_run("multiposition", run, db, nullptr, 2), std::invalid_argument);
}

TEST_F(RunPipelines, StaticSegmentsThatStillSeeTheTableMovingAreTrimmed) {
  // The first 0.5 s of each position still hold the end of the table move (10 °/s), the last
  // 0.3 s the start of the next one: ≈ 300 °/h of bias if averaged in.
  const std::uint64_t seed = fresh_seed();
  const SyntheticConfig c = unit_config(seed, 20.0);
  SyntheticRig rig(c);
  pipelines::RunData d = multiposition_run(rig, 300.0);
  for (auto& s : d.segments) {
    const double az = *s.conditions.azimuth_deg;
    const auto before = rig.motion_segment("m", "turn", s.conditions.setup, az + 5.0, 10.0, 5.0);
    const auto after = rig.motion_segment("m", "turn", s.conditions.setup, az, 10.0, 3.0);
    for (std::size_t j = 0; j < 4; ++j) {
      std::vector<double> whole(before.rate_rads[j].end() - 10, before.rate_rads[j].end());
      whole.insert(whole.end(), s.rate_rads[j].begin(), s.rate_rads[j].end());
      whole.insert(whole.end(), after.rate_rads[j].begin(), after.rate_rads[j].begin() + 6);
      s.rate_rads[j] = std::move(whole);
    }
  }
  const auto run = write_run(db, "multiposition", d, sim_config_of(c));
  const pipelines::Result r = analyze_run("multiposition", run, db);
  EXPECT_LT(worst_error(r, "bias_g"), 0.03) << "seed " << seed << " " << r.diagnostics.dump();
  ASSERT_TRUE(r.diagnostics.contains("unsettled_samples_trimmed"));
  EXPECT_GE(r.diagnostics["unsettled_samples_trimmed"].get<int>(), 12 * 16);
}

// --- rate ladder -----------------------------------------------------------------------------

pipelines::RunData ladder_run(SyntheticRig& rig, double segment_s) {
  pipelines::RunData d = empty_run(rig);
  for (pipelines::Setup s : {pipelines::Setup::z_up, pipelines::Setup::x_up, pipelines::Setup::y_up})
    for (double r : {0.1, 0.5, 1.0, 2.0, 5.0, 10.0})
      for (double sign : {1.0, -1.0}) {
        const double rate = sign * r;
        d.segments.push_back(rig.motion_segment("rate_" + std::string(to_string(s)) + std::to_string(rate),
                                                "rate", s, 30.0, rate, rate * segment_s));
      }
  return d;
}

TEST_F(RunPipelines, RateLadderScaleFactorAndAsymmetryWithinTargets) {
  double worst_sf = 0, worst_asym = 0;
  for (int k = 0; k < seeds_count(2); ++k) {
    const std::uint64_t seed = fresh_seed();
    SyntheticConfig c = unit_config(seed, 20.0);
    c.misalignment.d42 = c.misalignment.d43 = 0;  // the skew gyro's SF needs the axes otherwise
    SyntheticRig rig(c);
    const auto run = write_run(db, "rate-ladder", ladder_run(rig, 108.0), sim_config_of(c));
    const pipelines::Result r = analyze_run("rate-ladder", run, db);
    int n = 0;
    const double sf = worst_error(r, "sf_g", &n);
    EXPECT_EQ(n, 4);
    const double asym = worst_error(r, "sf_asym_g");
    EXPECT_LT(sf, 10.0) << "seed " << seed;
    EXPECT_LT(asym, 5.0) << "seed " << seed;
    worst_sf = std::max(worst_sf, sf);
    worst_asym = std::max(worst_asym, asym);
  }
  std::printf("rate-ladder (3 setups × ±6 rates × 108 s): worst SF error %.2f ppm, asymmetry %.2f ppm\n",
              worst_sf, worst_asym);
}

// The engine's encoder path on a stored run: the table's 5 ppm rate instability in the motion,
// the measured angle and the readings' rig times in the conditions; a reading that jumps fails
// the pipeline with the segment named.
TEST_F(RunPipelines, RateLadderWithTheTableEncoderOnAStoredRun) {
  SyntheticConfig c = unit_config(fresh_seed(), 20.0);
  c.misalignment.d42 = c.misalignment.d43 = 0;
  c.table_rate_stability_ppm = 5.0;
  c.table_encoder_noise_arcsec = 1.0;
  SyntheticRig rig(c);
  pipelines::RunData d = ladder_run(rig, 60.0);
  const pipelines::Result r =
      analyze_run("rate-ladder", write_run(db, "rate-ladder", d, sim_config_of(c)), db);
  EXPECT_EQ(r.diagnostics["reference"]["encoder"], 36);
  double worst_z = 0;
  for (const auto& p : r.parameters)
    if (p.truth && p.std_error) worst_z = std::max(worst_z, std::abs(*p.error()) / *p.std_error);
  std::printf(
      "rate-ladder, encoder reference, stored run: worst SF %.2f ppm, asymmetry %.2f ppm, |e|/SE %.2f\n",
      worst_error(r, "sf_g"), worst_error(r, "sf_asym_g"), worst_z);
  // A random seed: the absolute bounds are 2–3 SE of the worst gyro (one draw gave asymmetry
  // 3.15 ppm at 3.1 SE), the fixed-seed coverage test (pipelines) holds the 3 SE line.
  EXPECT_LT(worst_error(r, "sf_g"), 5.0);
  EXPECT_LT(worst_error(r, "sf_asym_g"), 5.0);
  EXPECT_LT(worst_z, 4.0);
  *d.segments[5].conditions.table_angle_deg += 0.02;
  const auto bad = write_run(db, "rate-ladder", d, sim_config_of(c));
  try {
    analyze_run("rate-ladder", bad, db);
    FAIL() << "a jumping encoder reading must fail the pipeline";
  } catch (const std::invalid_argument& e) {
    EXPECT_NE(std::string(e.what()).find(d.segments[5].label), std::string::npos) << e.what();
  }
}

// --- axes ------------------------------------------------------------------------------------

pipelines::RunData m1_run(SyntheticRig& rig, double static_s) {
  pipelines::RunData d = empty_run(rig);
  for (pipelines::Setup s : {pipelines::Setup::z_up, pipelines::Setup::x_up, pipelines::Setup::y_up}) {
    const std::string n(to_string(s));
    d.segments.push_back(rig.static_segment("static_" + n, s, 30.0, static_s));
    d.segments.push_back(rig.motion_segment("turn_" + n, "turn", s, 30.0, 10.0, 360.0));
    d.segments.push_back(rig.static_segment("static2_" + n, s, 30.0, static_s));
  }
  return d;
}

pipelines::RunData m2_run(SyntheticRig& rig, double static_s) {
  pipelines::RunData d = empty_run(rig);
  for (pipelines::Setup s : {pipelines::Setup::z_up, pipelines::Setup::x_up, pipelines::Setup::y_up}) {
    const std::string n(to_string(s));
    d.segments.push_back(rig.static_segment("static_" + n, s, 0.0, static_s));
    d.segments.push_back(rig.motion_segment("flat+_" + n, "turn", s, 0.0, 10.0, 180.0));
    d.segments.push_back(rig.static_segment("static_rev_" + n, s, -180.0, static_s));
    d.segments.push_back(rig.motion_segment("flat-_" + n, "turn", s, -180.0, -10.0, -180.0));
  }
  return d;
}

TEST_F(RunPipelines, AxesMethodOneWithinTenArcseconds) {
  double worst = 0;
  for (int k = 0; k < seeds_count(2); ++k) {
    const std::uint64_t seed = fresh_seed();
    const SyntheticConfig c = unit_config(seed, 200.0, 0.02);
    SyntheticRig rig(c);
    const auto run = write_run(db, "axes-m1", m1_run(rig, 120.0), sim_config_of(c));
    const pipelines::Result r = analyze_run("axes-m1", run, db);
    int n = 0;
    const double w = worst_error(r, "d", &n);
    EXPECT_EQ(n, 8);
    EXPECT_LT(w, 10.0) << "seed " << seed;
    worst = std::max(worst, w);
  }
  std::printf("axes-m1 (one 360° turn per setup, 2 × 120 s statics): worst %.2f arcsec\n", worst);
}

TEST_F(RunPipelines, AxesMethodTwoWithinThreeArcseconds) {
  double worst = 0;
  for (int k = 0; k < seeds_count(2); ++k) {
    const std::uint64_t seed = fresh_seed();
    const SyntheticConfig c = unit_config(seed, 200.0, 0.02);
    SyntheticRig rig(c);
    const auto run = write_run(db, "axes-m2", m2_run(rig, 60.0), sim_config_of(c));
    const pipelines::Result r = analyze_run("axes-m2", run, db);
    int n = 0;
    const double w = worst_error(r, "d", &n);
    EXPECT_EQ(n, 6);
    EXPECT_LT(w, 3.0) << "seed " << seed << "\n" << r.to_json().dump(1);
    EXPECT_TRUE(r.diagnostics["attitude_error_dropped"].get<bool>());
    worst = std::max(worst, w);
  }
  std::printf("axes-m2 (±180° flat turns, 60 s statics): worst %.2f arcsec\n", worst);
}

// A ψ0 survey error δ turns every measured azimuth by δ (the conditions' azimuth_deg): the same
// samples analysed with δ = 10″ and 60″ move the axes of methods 1 and 2 by far less than their
// noise (docs/methods/ground.md "ψ0": ≤ 0.02″ per 10″ expected).
TEST_F(RunPipelines, AZeroAzimuthSurveyErrorMovesTheAxesLittle) {
  const SyntheticConfig c = unit_config(fresh_seed(), 200.0, 0.02);
  SyntheticRig rig(c);
  for (const std::string name : {"axes-m1", "axes-m2"}) {
    const pipelines::RunData d = name == "axes-m1" ? m1_run(rig, 120.0) : m2_run(rig, 60.0);
    const pipelines::Result exact = analyze_run(name, write_run(db, name, d, sim_config_of(c)), db);
    for (const double delta_arcsec : {10.0, 60.0}) {
      pipelines::RunData shifted = d;
      for (auto& seg : shifted.segments) *seg.conditions.azimuth_deg += delta_arcsec / 3600.0;
      const pipelines::Result r = analyze_run(name, write_run(db, name, shifted, sim_config_of(c)), db);
      double moved = 0;
      for (const auto& p : r.parameters)
        if (p.unit == "arcsec") moved = std::max(moved, std::abs(p.estimate - exact.find(p.name)->estimate));
      std::printf("%s: a %.0f arcsec psi0 error moves the axes by at most %.3f arcsec (worst error %.2f)\n",
                  name.c_str(), delta_arcsec, moved, worst_error(exact, "d"));
      EXPECT_LT(moved, 0.01 * delta_arcsec) << name;
    }
  }
}

// --- magnetic --------------------------------------------------------------------------------

TEST_F(RunPipelines, MagneticPhaseAndAmplitudeWithAnAppliedField) {
  // The Earth field gives S ≈ 0.07 °/h, below what ARW allows in a practical test (docs/methods/
  // ground.md); the compensation coil applies 20× the Earth field, as the procedure proposes.
  double worst_amp = 0, worst_phase = 0;
  for (int k = 0; k < seeds_count(1); ++k) {
    const std::uint64_t seed = fresh_seed();
    SyntheticConfig c = unit_config(seed, 20.0);
    const double b0 = 20 * 31000.0;
    c.field_L_tesla = dipole_field(c.site, b0);
    c.misalignment = core::Misalignment{};
    c.gyros[0].mag_dph_per_ut = 0.004, c.gyros[0].mag_dir_deg = 30.0;
    c.gyros[1].mag_dph_per_ut = 0.005, c.gyros[1].mag_dir_deg = 120.0;
    SyntheticRig rig(c);
    pipelines::RunData d = empty_run(rig);
    for (bool shield : {false, true})
      for (int i = 0; i < 25; ++i)
        d.segments.push_back(rig.static_segment("az" + std::to_string(i) + (shield ? "s" : "o"),
                                                pipelines::Setup::z_up, 15.0 * i, 120.0, shield));
    const auto run = write_run(db, "magnetic", d, sim_config_of(c, b0));
    const pipelines::Result r = analyze_run("magnetic", run, db);
    for (const char* axis : {"x", "y"}) {
      const auto* S = r.find(std::string("S_") + axis + "_mag");
      const auto* ph = r.find(std::string("dphi_") + axis + "_mag");
      ASSERT_TRUE(S && S->truth && ph && ph->truth);
      const double amp = std::abs(*S->error()) / *S->truth;
      EXPECT_LT(amp, 0.05) << axis << " seed " << seed;
      EXPECT_LT(std::abs(*ph->error()), 1.5) << axis << " seed " << seed;
      worst_amp = std::max(worst_amp, amp);
      worst_phase = std::max(worst_phase, std::abs(*ph->error()));
    }
  }
  std::printf(
      "magnetic (20x Earth field, 25 az x 120 s per state): worst amplitude %.2f %%, phase %.2f deg\n",
      100 * worst_amp, worst_phase);
}

// --- thermal ---------------------------------------------------------------------------------

TEST_F(RunPipelines, ThermalAnovaOnAStoredRunMatchesThePureCellsAndFindsTheGradient) {
  SyntheticConfig c = unit_config(fresh_seed(), 20.0, 0.0);
  // The gradient terms of batch1 tripled: with the preset's own (±0.1 °/h at ±0.25 °C/min) the
  // F_G test on (2, 4) degrees of freedom has only ~85 % power on 60 s segments, so a random seed
  // missed it one run in six; tripled, F_G is ~9× larger and significant on every seed.
  for (int j = 0; j < 4; ++j) {
    auto& th = c.gyros[static_cast<std::size_t>(j)].thermal;
    th = core::ThermalModel::preset_model("batch1", j);
    for (auto& term : th.terms)
      if (term.q >= 1) term.coeff_dph *= 3.0;
  }
  SyntheticRig rig(c);
  pipelines::RunData d = empty_run(rig);
  const double seg_s = 60.0;
  for (double T : {10.0, 20.0, 30.0, 40.0})
    for (double G : {-0.25, 0.0, 0.25}) {
      if ((T == 10.0 && G == -0.25) || (T == 40.0 && G == 0.25)) continue;
      for (int k = 0; k < (G == 0.0 ? 4 : 2); ++k)
        d.segments.push_back(rig.thermal_segment(
            "T" + std::to_string(int(T)), seg_s, [=](double t) { return T + G * (t - seg_s / 2) / 60.0; }, T,
            G));
    }
  const auto run = write_run(db, "thermal", d, sim_config_of(c));
  const pipelines::Result r = analyze_run("thermal", run, db);
  // What the stored run holds: the samples as counts.
  for (auto& s : d.segments) {
    for (auto& ch : s.rate_rads)
      for (double& v : ch) v = daq::rate_counts_to_rads(daq::rate_rads_to_counts(v));
    for (auto& ch : s.temp_c)
      for (float& v : ch) v = static_cast<float>(daq::temp_counts_to_c(daq::temp_c_to_counts(v)));
  }
  ASSERT_EQ(r.tests.size(), 12u);  // F_T F_G F_TG per gyro
  for (const auto& t : r.tests) {
    if (t.name.rfind("F_G", 0) == 0) {
      EXPECT_TRUE(t.significant_5) << t.name << " " << t.statistic;
    }
  }
  // The same counts through the pure pipeline: the loader must reproduce them exactly.
  const pipelines::Result pure = pipelines::analyze_thermal(d);
  ASSERT_EQ(pure.tests.size(), r.tests.size());
  for (std::size_t i = 0; i < r.tests.size(); ++i)
    EXPECT_NEAR(r.tests[i].statistic, pure.tests[i].statistic, 1e-9 * std::abs(pure.tests[i].statistic))
        << r.tests[i].name;
}

TEST_F(RunPipelines, ThermalDriftModelOnAStoredRunAgainstTheInjectedPolynomial) {
  // Cells for the ANOVA, then two temperature cycles (fit, validation) whose T and G vary
  // independently (two incommensurate harmonics, up to ≈ 1 °C/min), as 20 Hz counts.
  SyntheticConfig c = unit_config(fresh_seed(), 20.0, 0.0);
  for (int j = 0; j < 4; ++j) {
    auto& th = c.gyros[static_cast<std::size_t>(j)].thermal;
    th = core::ThermalModel::preset_model("batch1", j);
    for (auto& t : th.terms)
      t.coeff_dph *= 2.0;  // twice batch1: the ANOVA decides reliably on 2-minute cells
  }
  SyntheticRig rig(c);
  pipelines::RunData d = empty_run(rig);
  for (double T : {10.0, 20.0, 30.0, 40.0})
    for (double G : {-0.25, 0.0, 0.25}) {
      if ((T == 10.0 && G == -0.25) || (T == 40.0 && G == 0.25)) continue;
      for (int k = 0; k < (G == 0.0 ? 4 : 2); ++k)
        d.segments.push_back(rig.thermal_segment(
            "T" + std::to_string(int(T)), 120.0, [=](double t) { return T + G * (t - 60.0) / 60.0; }, T, G));
    }
  const double period = 6000.0, w = 2.0 * units::kPi / period;
  for (int cyc : {1, 2}) {
    auto s = rig.thermal_segment(
        "cycle" + std::to_string(cyc), period,
        [=](double t) { return 25.0 + 8.0 * std::sin(w * t) + 3.0 * std::sin(2.7 * w * t + 0.6); }, 25.0,
        0.0);
    s.conditions.temp_level_c.reset();
    s.conditions.grad_level_c_per_min.reset();
    s.conditions.cycle = cyc;
    d.segments.push_back(std::move(s));
  }
  const auto run = write_run(db, "thermal", d, sim_config_of(c));
  const pipelines::Result r = analyze_run("thermal", run, db);
  int checked = 0;
  for (int g = 1; g <= 4; ++g) {
    const std::string sfx = "_g" + std::to_string(g);
    ASSERT_TRUE(r.diagnostics.contains("drift_validation" + sfx)) << r.verdict;
    const auto& v = r.diagnostics["drift_validation" + sfx];
    EXPECT_LT(v["after_std_dph"].get<double>(), v["before_std_dph"].get<double>()) << g;
    for (const auto& p : r.parameters) {
      if (p.name.size() != 4 + sfx.size() || p.name.substr(4) != sfx || p.name[2] - '0' + p.name[3] - '0' > 2)
        continue;
      ASSERT_TRUE(p.truth) << p.name;
      EXPECT_LT(std::abs(*p.error()), 4.0 * *p.std_error + 2e-3)
          << p.name << " " << p.estimate << " vs " << *p.truth;
      ++checked;
    }
  }
  EXPECT_EQ(checked, 4 * 6);  // c00 c10 c01 c20 c11 c02 per gyro
}

// --- errors ----------------------------------------------------------------------------------

TEST_F(RunPipelines, MissingSegmentsAreNamed) {
  const SyntheticConfig c = unit_config(3, 20.0);
  SyntheticRig rig(c);
  pipelines::RunData d = empty_run(rig);
  d.segments.push_back(rig.static_segment("only", pipelines::Setup::z_up, 0.0, 10.0));
  const auto run = write_run(db, "noise", d, sim_config_of(c));
  auto message = [&](const std::string& name) {
    try {
      analyze_run(name, run, db);
    } catch (const std::invalid_argument& e) {
      return std::string(e.what());
    }
    return std::string("(no error)");
  };
  EXPECT_NE(message("axes-m1").find("\"turn\""), std::string::npos) << message("axes-m1");
  EXPECT_NE(message("axes-m2").find("\"turn\""), std::string::npos);
  EXPECT_NE(message("rate-ladder").find("\"rate\""), std::string::npos);
  EXPECT_NE(message("thermal").find("temp_level_c"), std::string::npos);
  EXPECT_NE(message("magnetic").find("shield"), std::string::npos) << message("magnetic");
  EXPECT_NE(message("multiposition").find("(no error)"), std::string::npos);
  EXPECT_THROW(analyze_run("nonsense", run, db), PlanError);
  EXPECT_THROW(analyze_run("noise", run + 100, db), std::invalid_argument);
  for (const char* n : {"noise", "multiposition", "rate-ladder", "axes-m1", "axes-m2", "magnetic", "thermal",
                        "ground-calibration"}) {
    const auto names = run_pipeline_names();
    EXPECT_NE(std::find(names.begin(), names.end(), n), names.end()) << n;
  }
}

TEST_F(RunPipelines, RealRunHasNoTruth) {
  const SyntheticConfig c = unit_config(4, 20.0);
  SyntheticRig rig(c);
  const auto run = write_run(db, "multiposition", multiposition_run(rig, 20.0), json());
  const pipelines::Result r = analyze_run("multiposition", run, db);
  for (const auto& p : r.parameters) EXPECT_FALSE(p.truth) << p.name;
  EXPECT_FALSE(r.to_json().dump().find("\"truth\"") != std::string::npos);
}

// --- ground calibration and the re-test with the calibration applied ---------------------------

pipelines::RunData ground_run(SyntheticRig& rig) {
  pipelines::RunData d = empty_run(rig);
  for (pipelines::Setup s : {pipelines::Setup::z_up, pipelines::Setup::x_up, pipelines::Setup::y_up}) {
    const std::string n(to_string(s));
    for (double az : {0.0, 90.0, 180.0, 270.0})
      d.segments.push_back(rig.static_segment("pos_" + n + std::to_string(int(az)), s, az, 60.0));
    d.segments.push_back(rig.motion_segment("turn_" + n, "turn", s, 0.0, 10.0, 360.0));
    d.segments.push_back(rig.motion_segment("flat+_" + n, "turn", s, 0.0, 10.0, 180.0));
    d.segments.push_back(rig.motion_segment("flat-_" + n, "turn", s, -180.0, -10.0, -180.0));
    for (double r : {0.5, 2.0, 5.0, 10.0})
      for (double sign : {1.0, -1.0})
        d.segments.push_back(rig.motion_segment("rate_" + n + std::to_string(sign * r), "rate", s, 0.0,
                                                sign * r, sign * r * 36.0));
  }
  return d;
}

// Applies a calibration to every sample of a synthetic run (what daq's compensation stage does
// to a stream), giving the run an ideal unit would have recorded.
pipelines::RunData compensate(const pipelines::RunData& d, const daq::Calibration& cal) {
  pipelines::RunData out = d;
  daq::Compensator comp(cal, d.rate_hz);
  for (auto& s : out.segments)
    for (std::size_t k = 0; k < s.samples(); ++k) {
      std::vector<double> w(4);
      for (std::size_t j = 0; j < 4; ++j) w[j] = s.rate_rads[j][k];
      const daq::CompensatedSample c = comp.apply(w, std::vector<double>(4, 25.0));
      for (std::size_t j = 0; j < 4; ++j) s.rate_rads[j][k] = c.rate_rads[j];
    }
  return out;
}

TEST_F(RunPipelines, GroundCalibrationFileAndTheRetestWithItApplied) {
  const std::uint64_t seed = fresh_seed();
  const SyntheticConfig c = unit_config(seed, 200.0, 0.005);
  SyntheticRig rig(c);
  const auto run = write_run(db, "ground-calibration", ground_run(rig), sim_config_of(c));
  const pipelines::Result r = analyze_run("ground-calibration", run, db);
  EXPECT_EQ(r.pipeline, "ground-calibration");
  EXPECT_TRUE(r.diagnostics["skipped"].contains("thermal"));
  EXPECT_TRUE(r.diagnostics["skipped"].contains("magnetic"));
  EXPECT_FALSE(r.diagnostics["skipped"].contains("axes-m2")) << r.diagnostics["skipped"].dump();
  EXPECT_FALSE(r.diagnostics["skipped"].contains("rate-ladder")) << r.diagnostics["skipped"].dump();
  EXPECT_EQ(r.diagnostics["axes_source"]["d12"], "axes-m2");
  EXPECT_EQ(r.diagnostics["axes_source"]["d42"], "axes-m1");
  EXPECT_LT(worst_error(r, "bias_g"), 0.05);  // 12 × 60 s statics: ARW-limited (≈ 0.01 °/h 1σ)
  EXPECT_LT(worst_error(r, "sf_g"), 10.0);    // all four, the skew gyro with the estimated axes
  EXPECT_LT(worst_error(r, "d"), 10.0);
  const daq::Calibration cal = daq::Calibration::from_json(r.diagnostics["calibration"]);
  ASSERT_EQ(cal.gyros.size(), 4u);
  ASSERT_EQ(cal.axes.rows(), 4);
  const json summary = r.diagnostics["accuracy_summary"];
  ASSERT_GE(summary.size(), 3u);
  std::printf("ground-calibration before/after (seed %llu):\n", static_cast<unsigned long long>(seed));
  for (const auto& row : summary)
    std::printf("  %-18s %-7s before %9.3f  after %7.3f\n", row["quantity"].get<std::string>().c_str(),
                row["unit"].get<std::string>().c_str(), row["before_max"].get<double>(),
                row["after_max"].get<double>());

  // Re-test: the same unit, a new run (new noise), compensated with the calibration; the stored
  // compensated run is an ideal unit: its truth has every error zero.
  SyntheticConfig c2 = c;
  c2.seed = seed + 1;
  SyntheticRig rig2(c2);
  const pipelines::RunData retest = compensate(ground_run(rig2), cal);
  SyntheticConfig ideal = c2;
  for (auto& g : ideal.gyros) g.bias_dph = g.sf_ppm = g.asym_ppm = 0.0;
  ideal.misalignment = core::Misalignment{};
  const auto run2 = write_run(db, "ground-calibration", retest, sim_config_of(ideal));
  const pipelines::Result after = analyze_run("ground-calibration", run2, db);
  const double bias_after = worst_error(after, "bias_g"), sf_after = worst_error(after, "sf_g"),
               axes_after = worst_error(after, "d");
  std::printf("  re-test with the calibration applied: bias %.4f deg/h, SF %.2f ppm, axes %.2f arcsec\n",
              bias_after, sf_after, axes_after);
  // The re-test's bias error is the calibration's error plus the re-test's own (both ARW- and
  // instability-limited, 60 s statics): within 4.5 of their combined standard errors, each gyro.
  for (int g = 1; g <= 4; ++g) {
    const std::string name = "bias_g" + std::to_string(g);
    const pipelines::Parameter *cal_b = r.find(name), *re_b = after.find(name);
    ASSERT_TRUE(cal_b && re_b && cal_b->std_error && re_b->std_error && re_b->error()) << name;
    const double se = std::hypot(*cal_b->std_error, *re_b->std_error);
    std::printf("  %s re-test error %+.4f deg/h, combined SE %.4f (%+.1f SE)\n", name.c_str(), *re_b->error(),
                se, *re_b->error() / se);
    EXPECT_LT(std::abs(*re_b->error()), 4.5 * se) << name;
  }
  EXPECT_LT(bias_after, 0.1);
  EXPECT_LT(sf_after, 10.0);
  EXPECT_LT(axes_after, 10.0);
}

// No value a pipeline estimates with comes from the sim config (it fills the truth columns
// only): the same ground run stored with its sim config and without one (a real rig's run, the
// same rig config: the site) gives the same estimates and standard errors in every pipeline.
TEST_F(RunPipelines, NoEstimateReadsTheSimConfig) {
  SyntheticConfig c = unit_config(fresh_seed(), 200.0, 0.005);
  c.site = core::Site{units::deg_to_rad(38.5), units::deg_to_rad(-9.0), 40.0};  // not the default site
  SyntheticRig rig(c);
  const pipelines::RunData d = ground_run(rig);
  json sim = sim_config_of(c);
  sim["turntable"]["zero_azimuth_deg"] = 77.0;  // a truth the pipelines must not see
  const auto simulated = write_run(db, "ground-calibration", d, sim);
  const auto real = write_run(db, "ground-calibration", d, json(), rig_config_of(sim));
  for (const std::string name :
       {"multiposition", "rate-ladder", "axes-m1", "axes-m2", "axes-joint", "ground-calibration"}) {
    SCOPED_TRACE(name);
    const pipelines::Result a = analyze_run(name, simulated, db), b = analyze_run(name, real, db);
    ASSERT_EQ(a.parameters.size(), b.parameters.size());
    bool any_truth = false;
    for (std::size_t i = 0; i < a.parameters.size(); ++i) {
      EXPECT_EQ(a.parameters[i].name, b.parameters[i].name);
      EXPECT_EQ(a.parameters[i].estimate, b.parameters[i].estimate) << a.parameters[i].name;
      EXPECT_EQ(a.parameters[i].std_error.value_or(-1.0), b.parameters[i].std_error.value_or(-1.0))
          << a.parameters[i].name;
      EXPECT_FALSE(b.parameters[i].truth.has_value()) << "a real rig's run has no truth";
      any_truth = any_truth || a.parameters[i].truth.has_value();
    }
    EXPECT_TRUE(any_truth) << "the simulated run fills the truth columns";
    EXPECT_EQ(a.diagnostics["site"], b.diagnostics["site"]);
  }
}

}  // namespace
}  // namespace fogrig::procedures
