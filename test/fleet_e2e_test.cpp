// `fogrig fleet` through the CLI binary: five units of one part (and one of another) on a real
// SQLite file, each with stored runs linked to it (RunStore, UnitStore) and judged by `fogrig
// accept` against the shipped sheet specs/space-4fog-turn-on.json; the fleet figures must be
// those of the values the runs carry.
#include <gtest/gtest.h>
#include <unistd.h>

#include <cmath>
#include <filesystem>
#include <fstream>

#include "procedures/pipelines/result.hpp"
#include "storage/run_store.hpp"
#include "storage/unit_store.hpp"
#include "test/child_process.hpp"

namespace fogrig {
namespace {

using namespace std::chrono_literals;
using nlohmann::json;
using pipelines::Parameter;
using pipelines::Result;

class FleetTest : public ::testing::Test {
 protected:
  void SetUp() override {
    dir_ = std::filesystem::temp_directory_path() / ("fogrig_fleet_e2e_" + std::to_string(::getpid()));
    std::filesystem::remove_all(dir_);
    std::filesystem::create_directories(dir_);
    db_ = (dir_ / "fleet.db").string();
  }
  void TearDown() override { std::filesystem::remove_all(dir_); }

  // A completed run of `procedure` with one result, recorded by unit `serial`.
  void run(const std::string& serial, const std::string& procedure, const std::vector<Parameter>& ps) {
    storage::RunStore store(db_);
    const auto id =
        store.create_run(procedure, json::object(), json::object(), json::object(), nullptr, "test");
    store.set_status(id, storage::RunStatus::running);
    store.set_status(id, storage::RunStatus::completed);
    Result r;
    r.pipeline = procedure;
    r.run = id;
    r.parameters = ps;
    store.put_result(id, procedure, 1, r.to_json());
    storage::UnitStore(db_).link_run_unit(id, 0, serial, "imu", "reported");
  }
  static std::vector<Parameter> per_gyro(const std::string& prefix, const std::string& unit,
                                         const std::vector<double>& v, double se) {
    std::vector<Parameter> ps;
    for (std::size_t g = 0; g < v.size(); ++g)
      ps.push_back({prefix + "_g" + std::to_string(g + 1), unit, v[g], se, std::nullopt});
    return ps;
  }
  // A unit of `part` with three turn-ons, a rate ladder whose gyro 1 scale factor is `sf_g1`
  // (standard error 2 ppm) and a noise run.
  void unit(const std::string& serial, const std::string& part, double sf_g1) {
    storage::UnitRecord u;
    u.serial = serial;
    u.part_number = part;
    storage::UnitStore(db_).upsert_unit(u);
    for (const double d : {0.0, 0.01, -0.01})
      run(serial, "multiposition", per_gyro("bias", "deg/h", {0.80 + d, -0.60 + d, 0.45 + d, -0.95}, 0.02));
    auto ps = per_gyro("sf", "ppm", {sf_g1, -250, 310, -380}, 2.0);
    for (auto& p : per_gyro("sf_asym", "ppm", {15, 10, -12, 8}, 2.0)) ps.push_back(p);
    run(serial, "rate-ladder", ps);
    auto ns = per_gyro("N", "deg/rth", {0.0050, 0.0052, 0.0048, 0.0051}, 0.0001);
    for (auto& p : per_gyro("B", "deg/h", {0.020, 0.021, 0.019, 0.022}, 0.002)) ns.push_back(p);
    run(serial, "noise", ns);
  }
  std::pair<int, std::string> fogrig(const std::vector<std::string>& args) {
    test::ChildProcess p(FOGRIG_CLI, args);
    std::string out = p.read_all(60s);
    const auto code = p.wait(10s);
    return {code.value_or(-1), out};
  }
  void accept(const std::string& serial, std::string sheet = "") {
    if (sheet.empty())
      sheet = (std::filesystem::path(FOGRIG_SOURCE_DIR) / "specs" / "space-4fog-turn-on.json").string();
    const auto [code, out] = fogrig({"accept", "--db", db_, "--unit", serial, "--spec", sheet, "--json"});
    ASSERT_EQ(code, 0) << out;
  }

  std::filesystem::path dir_;
  std::string db_;
};

TEST_F(FleetTest, FiguresAreThoseOfThePartsUnitsLatestAcceptances) {
  const std::vector<double> sf{380, 400, 420, 395, 405};
  for (std::size_t i = 0; i < sf.size(); ++i) {
    unit("SN-" + std::to_string(i + 1), "FOG-S4-200", sf[i] + 50);  // a first acceptance, superseded
    accept("SN-" + std::to_string(i + 1));
  }
  for (std::size_t i = 0; i < sf.size(); ++i) {  // the units' newer runs and acceptances
    unit("SN-" + std::to_string(i + 1), "FOG-S4-200", sf[i]);
    accept("SN-" + std::to_string(i + 1));
  }
  {  // a unit of another part, judged by a copy of the sheet for that part: not in the fleet
    std::ifstream in(std::filesystem::path(FOGRIG_SOURCE_DIR) / "specs" / "space-4fog-turn-on.json");
    auto sheet = json::parse(in);
    sheet["part_numbers"] = {"FOG-X"};
    const auto path = (dir_ / "other.json").string();
    std::ofstream(path) << sheet.dump();
    unit("OTHER-1", "FOG-X", 900);
    accept("OTHER-1", path);
  }

  const auto [code, out] = fogrig({"fleet", "--db", db_, "--part", "FOG-S4-200", "--requirement",
                                   "scale_factor", "--parameter", "sf_g1", "--json"});
  ASSERT_EQ(code, 0) << out;
  const auto j = json::parse(out);
  EXPECT_EQ(j["units"].size(), 5u);
  EXPECT_EQ(j["acceptances"], 10);
  ASSERT_EQ(j["targets"].size(), 1u);
  const auto& t = j["targets"][0];
  EXPECT_EQ(t["count"], 5);
  EXPECT_EQ(t["unit"], "ppm");
  double mean = 0, ss = 0;
  for (const double v : sf) mean += v / 5.0;
  for (const double v : sf) ss += (v - mean) * (v - mean);
  const double sd = std::sqrt(ss / 4.0);
  EXPECT_NEAR(t["mean"]["value"].get<double>(), mean, 1e-9);
  EXPECT_NEAR(t["mean"]["std_error"].get<double>(), sd / std::sqrt(5.0), 1e-9);
  EXPECT_NEAR(t["std_dev"]["value"].get<double>(), sd, 1e-9);
  EXPECT_NEAR(t["net_std_dev"]["value"].get<double>(), std::sqrt(sd * sd - 4.0), 1e-9);  // u = 2 ppm
  EXPECT_NEAR(t["cpk"]["value"].get<double>(), (1000 - mean) / (3 * std::sqrt(sd * sd - 4.0)), 1e-9);
  EXPECT_EQ(t["points"].size(), 5u);

  // Every target of the part, as a table.
  const auto [tcode, table] = fogrig({"fleet", "--db", db_, "--part", "FOG-S4-200"});
  ASSERT_EQ(tcode, 0) << table;
  EXPECT_NE(table.find("part FOG-S4-200: 5 units, 10 acceptances"), std::string::npos) << table;
  EXPECT_NE(table.find("sf_asym_g4"), std::string::npos) << table;
  EXPECT_NE(table.find("within the measurements' uncertainty"), std::string::npos) << table;  // equal values
}

TEST_F(FleetTest, BadInputNamesTheOption) {
  auto [code, out] = fogrig({"fleet", "--db", db_, "--part", "FOG-S4-200"});
  EXPECT_EQ(code, 2);
  EXPECT_NE(out.find("no database"), std::string::npos) << out;
  unit("SN-1", "FOG-S4-200", 400);
  accept("SN-1");
  std::tie(code, out) = fogrig({"fleet", "--db", db_, "--part", "FOG-NONE"});
  EXPECT_EQ(code, 2);
  EXPECT_NE(out.find("--part: no unit of part FOG-NONE"), std::string::npos) << out;
  std::tie(code, out) = fogrig({"fleet", "--db", db_, "--part", "FOG-S4-200", "--requirement", "nope"});
  EXPECT_EQ(code, 2);
  EXPECT_NE(out.find("--requirement: no acceptance of part FOG-S4-200 judged nope"), std::string::npos)
      << out;
}

}  // namespace
}  // namespace fogrig
