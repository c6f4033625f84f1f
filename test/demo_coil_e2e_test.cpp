// End to end through the CLI: the magnetic procedure with the Helmholtz coil on the virtual rig —
// `fogrig demo` hands the daemon the coil's SCPI endpoint and its calibrated constant; the
// engine applies ±I at each azimuth and reads the current at both ends of every segment; the
// pipeline reports each gyro's sensitivity vector, judged against the injected truth: the
// targets (≤ 3 % magnitude, ≤ 1° direction, in ≤ 2 h of procedure) and the errors within
// their standard errors.
#include <gtest/gtest.h>
#include <unistd.h>

#include <cmath>
#include <filesystem>
#include <fstream>

#include "storage/run_store.hpp"
#include "test/child_process.hpp"

namespace fogrig {
namespace {

using nlohmann::json;
using namespace std::chrono_literals;

const json* coil_result_param(const json& result, const std::string& name) {
  for (const auto& p : result["parameters"])
    if (p["name"] == name) return &p;
  return nullptr;
}

double angle_diff_deg(double a, double b) { return std::remainder(a - b, 360.0); }

TEST(DemoCoil, TheMagneticTestWithTheCoilReachesItsTargets) {
  const auto dir =
      std::filesystem::temp_directory_path() / ("fogrig_demo_coil_" + std::to_string(::getpid()));
  std::filesystem::remove_all(dir);
  std::filesystem::create_directories(dir);
  const std::string cfg = (dir / "sim.json").string(), path = (dir / "coil.db").string();
  {
    std::ofstream f(cfg);
    f << R"({"seed": 2027, "coil": {"ut_per_a": 200, "azimuth_deg": 15, "elevation_deg": 35.26}})";
  }
  auto [code, out] = test::run_command(
      FOGRIG_CLI,
      {"demo", "--procedure", "magnetic", "--param", "dwell_s=60", "--param", "coil_current_a=5", "--param",
       "coil_dwell_s=45", "--sim-config", cfg, "--exit", "--port", "0", "--db", path, "--quiet"},
      600s);
  ASSERT_EQ(code, 0) << out;
  EXPECT_NE(out.find("run 1 (magnetic) completed"), std::string::npos) << out;

  storage::RunStore store(path);
  const auto run = store.get_run(1);
  ASSERT_TRUE(run);
  // The daemon has the rig's coil, never the simulator's truth of it beyond its calibration.
  EXPECT_EQ(run->rig_config["coil"]["ut_per_a"], 200.0);
  EXPECT_EQ(run->rig_config["coil"]["max_current_a"], 5.0);
  // Each coil segment carries the current read at both ends.
  int coil_segments = 0;
  for (const auto& s : store.segments(1)) {
    if (s.label.rfind("mag-coil", 0) != 0) continue;
    ++coil_segments;
    // Within the coil step's settling tolerance (plan tolerance_a, 5 mA): the segment starts once
    // the read-back is in it, so a loaded machine may read the tail of the slew.
    EXPECT_NEAR(std::abs(s.conditions["coil_current_a"].get<double>()), 5.0, 5e-3) << s.label;
  }
  EXPECT_EQ(coil_segments, 50);
  double rig_s = 0;
  for (const auto& e : store.events(1))
    if (e.data.contains("rig_duration_s")) rig_s = e.data["rig_duration_s"].get<double>();
  EXPECT_GT(rig_s, 3000.0);
  EXPECT_LT(rig_s, 7200.0) << "the procedure takes at most 2 h";

  const auto results = store.results(1);
  ASSERT_EQ(results.size(), 1u);
  const json& r = results[0].result;
  for (int g = 1; g <= 4; ++g) {
    const std::string n = "_g" + std::to_string(g);
    const json* s = coil_result_param(r, "mag_sens" + n);
    const json* d = coil_result_param(r, "mag_dir" + n);
    const json* a = coil_result_param(r, "mag_axial" + n);
    ASSERT_TRUE(s && d && a) << r.dump();
    ASSERT_TRUE(s->contains("truth") && d->contains("truth") && a->contains("truth")) << *s;
    const double st = (*s)["truth"], se = (*s)["estimate"], sse = (*s)["std_error"];
    const double dt = (*d)["truth"], de = (*d)["estimate"], dse = (*d)["std_error"];
    const double at = (*a)["truth"], ae = (*a)["estimate"], ase = (*a)["std_error"];
    std::printf(
        "gyro %d: |s| %.6f ± %.6f (truth %.6f, %+.2f %%), direction %.2f ± %.2f° (truth %.2f), axial %.6f ± "
        "%.6f (truth %.6f)\n",
        g, se, sse, st, 100 * (se / st - 1), de, dse, dt, ae, ase, at);
    EXPECT_LT(std::abs(se / st - 1), 0.03) << "gyro " << g;
    EXPECT_LT(std::abs(angle_diff_deg(de, dt)), 1.0) << "gyro " << g;
    EXPECT_LT(std::abs(se - st), 4 * sse) << "gyro " << g;
    EXPECT_LT(std::abs(angle_diff_deg(de, dt)), 4 * dse) << "gyro " << g;
    EXPECT_LT(std::abs(ae - at), 4 * ase) << "gyro " << g;
  }
  std::filesystem::remove_all(dir);
}

// A coil current the rig cannot give is refused before anything runs, naming the parameter.
TEST(DemoCoil, ACurrentBeyondTheSourcesLimitIsRefused) {
  const auto dir =
      std::filesystem::temp_directory_path() / ("fogrig_demo_coil_bad_" + std::to_string(::getpid()));
  std::filesystem::create_directories(dir);
  auto [code, out] = test::run_command(FOGRIG_CLI,
                                       {"demo", "--procedure", "magnetic", "--param", "coil_current_a=8",
                                        "--exit", "--port", "0", "--db", (dir / "x.db").string(), "--quiet"},
                                       120s);
  EXPECT_NE(code, 0) << out;
  EXPECT_NE(out.find("params.coil_current_a"), std::string::npos) << out;
  EXPECT_NE(out.find("limit of 5 A"), std::string::npos) << out;
  std::filesystem::remove_all(dir);
}

}  // namespace
}  // namespace fogrig
