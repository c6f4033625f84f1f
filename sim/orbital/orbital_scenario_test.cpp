// Accuracy of the in-orbit calibration against injected truth (issue 7 targets):
// drift within 1 % of |Δω|, dK within 20 ppm, misalignment within 5″.
#include "sim/orbital/orbital_scenario.hpp"

#include <gtest/gtest.h>

#include <cmath>
#include <random>
#include <sstream>

#include "core/units.hpp"
#include "procedures/pipelines/testing/coverage.hpp"

namespace fogrig::sim::orbital {
namespace {

void expect_targets(const Result& r, const ScenarioConfig& cfg) {
  const double dnorm = cfg.fog.drift_rads.norm();
  for (const char* a : {"x", "y", "z"}) {
    const auto* d = r.find(std::string("drift_") + a);
    const auto* k = r.find(std::string("dK_") + a);
    const auto* p = r.find(std::string("psi_") + a);
    ASSERT_TRUE(d && k && p) << r.verdict;
    EXPECT_LT(std::abs(*d->error()), 0.01 * dnorm) << "drift_" << a << " seed " << cfg.seed;
    EXPECT_LT(std::abs(*k->error()), 20.0) << "dK_" << a << " seed " << cfg.seed;
    EXPECT_LT(std::abs(*p->error()), 5.0) << "psi_" << a << " seed " << cfg.seed;
  }
}

TEST(OrbitalScenario, PaperDefaultsMeetTargets) {
  const ScenarioConfig cfg = ScenarioConfig::paper_defaults();
  const Result r = run_scenario(cfg);
  std::cout << r.to_json()["parameters"].dump(1) << "\n"
            << r.diagnostics["accuracy"].dump(1) << "\n"
            << r.diagnostics["notes"].dump() << "\n"
            << r.diagnostics["segments"].dump() << "\n"
            << r.verdict << "\n";
  expect_targets(r, cfg);
}

}  // namespace
}  // namespace fogrig::sim::orbital

namespace fogrig::sim::orbital {
namespace {

// Noise-free sensors: what is left is the method's own bias (second-order terms, the
// controller's residual motion, flexible modes). It must be far below the targets.
TEST(OrbitalScenario, NoiseFreeIsNearlyExact) {
  ScenarioConfig cfg = ScenarioConfig::paper_defaults();
  cfg.gyro_arw_deg_rth = 0.0;
  cfg.st_noise_arcsec = 0.0;
  cfg.st_outages_per_h = 0.0;
  const Result r = run_scenario(cfg);
  for (const char* a : {"x", "y", "z"}) {
    EXPECT_LT(std::abs(*r.find(std::string("drift_") + a)->error()), 1e-4 * cfg.fog.drift_rads.norm()) << a;
    EXPECT_LT(std::abs(*r.find(std::string("dK_") + a)->error()), 1.0) << a;
    EXPECT_LT(std::abs(*r.find(std::string("psi_") + a)->error()), 0.3) << a;
  }
}

// Random truths: drift up to 3e-4 rad/s per axis, dK up to ±0.6 %, gyro-triad skew up to
// ±50 µrad, tracker mounting up to ±90″, with the default tracker (5″, 5 Hz, outages).
TEST(OrbitalScenario, RandomTruthsMeetTargets) {
  for (std::uint64_t seed : {1u, 2u, 3u}) {
    std::mt19937_64 rng(1000 + seed);
    std::uniform_real_distribution<double> u(-1.0, 1.0);
    ScenarioConfig cfg = ScenarioConfig::paper_defaults();
    cfg.seed = seed;
    cfg.fog.drift_rads = Vec3(u(rng), u(rng), u(rng)) * 3e-4;
    cfg.fog.dK = Vec3(u(rng), u(rng), u(rng)) * 6e-3;
    const Vec3 phi = Vec3(u(rng), u(rng), u(rng)) * 5e-5;
    cfg.fog.dPsi = -core::skew(phi);
    cfg.st_misalignment_arcsec = Vec3(u(rng), u(rng), u(rng)) * 90.0;
    const Result r = run_scenario(cfg);
    expect_targets(r, cfg);
    EXPECT_TRUE(r.diagnostics["targets"]["psi_met"].get<bool>());
  }
}

// ErrorCoverage campaign (issue 18): drift, dK and the star-tracker misalignment of random truths,
// each error against its standard error.
TEST(OrbitalScenario, ErrorsAreWithinTheirStandardErrorsOverSeeds) {
  pipelines::ErrorCoverage drift, dk, psi;
  const int seeds = pipelines::campaign_seeds(6, 40);
  for (int k = 0; k < seeds; ++k) {
    const auto seed = std::uint64_t{300} + static_cast<std::uint64_t>(k);
    std::mt19937_64 rng(seed);
    std::uniform_real_distribution<double> u(-1.0, 1.0);
    ScenarioConfig cfg = ScenarioConfig::paper_defaults();
    cfg.seed = seed;
    cfg.fog.drift_rads = Vec3(u(rng), u(rng), u(rng)) * 3e-4;
    cfg.fog.dK = Vec3(u(rng), u(rng), u(rng)) * 6e-3;
    cfg.fog.dPsi = -core::skew(Vec3(u(rng), u(rng), u(rng)) * 5e-5);
    cfg.st_misalignment_arcsec = Vec3(u(rng), u(rng), u(rng)) * 90.0;
    const Result r = run_scenario(cfg);
    for (const char* a : {"x", "y", "z"}) {
      for (auto [cov, name] : {std::pair{&drift, "drift_"}, std::pair{&dk, "dK_"}, std::pair{&psi, "psi_"}}) {
        const auto* p = r.find(std::string(name) + a);
        ASSERT_TRUE(p && p->error() && p->std_error) << name << a;
        cov->add(*p->error(), *p->std_error);
      }
    }
  }
  for (const auto& [cov, family] : {std::pair{&drift, "orbital drift"}, std::pair{&dk, "orbital dK"},
                                    std::pair{&psi, "orbital star-tracker misalignment"}}) {
    std::printf("%s\n", cov->summary(family).c_str());
    EXPECT_TRUE(cov->within_goal()) << cov->summary(family);
  }
}

TEST(OrbitalScenario, TelemetryCsvRoundTripGivesTheSameCalibration) {
  ScenarioConfig cfg = ScenarioConfig::paper_defaults();
  cfg.seed = 9;
  const Simulation sim = simulate(cfg);
  std::stringstream ss;
  write_telemetry_csv(ss, sim.telemetry);
  const Telemetry back = read_telemetry_csv(ss);
  ASSERT_EQ(back.size(), sim.telemetry.size());
  const auto a = calibrate_orbital(sim.telemetry, cfg.analysis);
  const auto b = calibrate_orbital(back, cfg.analysis);
  EXPECT_LT((a.drift_rads - b.drift_rads).norm(), 1e-10);
  EXPECT_LT((a.dK - b.dK).norm(), 1e-8);
  EXPECT_LT(units::rad_to_arcsec((a.psi_rad - b.psi_rad).norm()), 0.01);
}

TEST(OrbitalConfig, UnknownAndBadKeysAreNamed) {
  auto msg = [](const char* text) {
    try {
      ScenarioConfig::from_json(nlohmann::json::parse(text));
    } catch (const std::invalid_argument& e) {
      return std::string(e.what());
    }
    return std::string("no error");
  };
  EXPECT_EQ(msg(R"({"sede": 1})"), "orbit-sim config: sede: unknown key");
  EXPECT_EQ(msg(R"({"observer": {"settle": 1}})"), "orbit-sim config: observer.settle: unknown key");
  EXPECT_EQ(msg(R"({"dK": [1, 2]})"), "orbit-sim config: dK: must be an array of 3 numbers");
  EXPECT_EQ(msg(R"({"seed": -1})").rfind("orbit-sim config: seed: ", 0), 0u) << msg(R"({"seed": -1})");
  EXPECT_EQ(msg(R"({"gyro_misalignment": [[0, 0, 0], [0, "x", 0], [0, 0, 0]]})")
                .rfind("orbit-sim config: gyro_misalignment[1][1]: ", 0),
            0u);
  EXPECT_EQ(
      msg(R"({"analysis": {"series_points": 1}})").rfind("orbit-sim config: analysis.series_points: ", 0),
      0u);
  EXPECT_EQ(msg(R"({"spacecraft": {"flex": "no"}})").rfind("orbit-sim config: spacecraft.flex: ", 0), 0u);
  EXPECT_EQ(msg(R"([1])").rfind("orbit-sim config: ", 0), 0u);
  EXPECT_NE(msg(R"({"duration_s": 100})").find("orbit-sim config: duration_s: "), std::string::npos);
  EXPECT_NE(msg(R"({"st_boresight": [0, 0, 1]})").find("orbit-sim config: st_boresight: "),
            std::string::npos);
  // The flexible modes off, a reference star and the inertia read.
  const auto rigid = ScenarioConfig::from_json(nlohmann::json::parse(
      R"({"spacecraft": {"flex": false, "inertia_kgm2": [10, 12, 14]}, "reference_star": {"ra_deg": 10, "dec_deg": -5}})"));
  EXPECT_TRUE(rigid.spacecraft.modes.empty());
  EXPECT_EQ(rigid.spacecraft.inertia_kgm2(1, 1), 12.0);
  EXPECT_EQ(rigid.star_dec_deg, -5.0);
  const auto c = ScenarioConfig::from_json(nlohmann::json::parse(
      R"({"seed": 5, "drift_rad_s": [1e-5, 0, 0], "dK": [0.001, 0, 0], "st_misalignment_arcsec": [1, 2, 3],
          "st_noise_arcsec": 3, "duration_s": 3000})"));
  EXPECT_EQ(c.seed, 5u);
  EXPECT_EQ(c.fog.drift_rads.x(), 1e-5);
  EXPECT_EQ(c.st_noise_arcsec, 3.0);
  EXPECT_EQ(c.duration_s, 3000.0);
  EXPECT_EQ(c.fog.dPsi(0, 1), 2.5e-5);  // untouched keys keep the paper's values
}

TEST(OrbitalTelemetry, CsvErrorsNameTheProblem) {
  auto msg = [](const std::string& text) {
    std::istringstream in(text);
    try {
      read_telemetry_csv(in);
    } catch (const TelemetryFormatError& e) {
      return std::string(e.what());
    }
    return std::string("no error");
  };
  EXPECT_NE(msg("t_s,wx_rads,wy_rads,q0,q1,q2,q3,st_valid\n").find("'wz_rads'"), std::string::npos);
  EXPECT_NE(msg("t_s,wx_rads,wy_rads,wz_rads,q0,q1,q2,q3,st_valid\n0,1,2,x,1,0,0,0,1\n").find("line 2"),
            std::string::npos);
  EXPECT_NE(msg("t_s,wx_rads,wy_rads,wz_rads,q0,q1,q2,q3,st_valid\n0,0,0,0,2,0,0,0,1\n0.1,0,0,0,,,,,0\n")
                .find("not unit"),
            std::string::npos);
  // The raw four-gyro form maps through the least-squares matrix.
  std::istringstream raw(
      "# comment\nt_s,g1_rads,g2_rads,g3_rads,g4_rads,q0,q1,q2,q3,st_valid\n"
      "0,0,0,0,0,1,0,0,0,1\n0.005,1,2,3,-3.4641016151377544,,,,,0\n");
  const Telemetry tm = read_telemetry_csv(raw);
  ASSERT_EQ(tm.size(), 2u);
  EXPECT_NEAR(tm.omega_rads[1].x(), 1.0, 1e-12);
  EXPECT_NEAR(tm.omega_rads[1].z(), 3.0, 1e-12);
}

}  // namespace
}  // namespace fogrig::sim::orbital
