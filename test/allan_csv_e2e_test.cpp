// End to end: fogrig's own CSVs round-trip through `fogrig analyze allan --input`. A noise run
// of the virtual rig (`fogrig demo`), its segment exported with `fogrig export --format csv`,
// analysed from the file: every gyro's ADEV at every τ equals the ADEV of the same segment
// analysed from the database (`fogrig analyze noise --run`). Bad input names the problem.
#include <gtest/gtest.h>
#include <unistd.h>

#include <cmath>
#include <filesystem>
#include <fstream>
#include <nlohmann/json.hpp>
#include <random>

#include "storage/run_store.hpp"
#include "test/child_process.hpp"

namespace fogrig {
namespace {

using nlohmann::json;
using namespace std::chrono_literals;

class AllanCsvTest : public ::testing::Test {
 protected:
  static void SetUpTestSuite() {
    dir_ = std::filesystem::temp_directory_path() / ("fogrig_allan_csv_e2e_" + std::to_string(::getpid()));
    std::filesystem::remove_all(dir_);
    std::filesystem::create_directories(dir_);
    db_ = (dir_ / "noise.db").string();
    auto [code, out] = test::run_command(
        FOGRIG_CLI, {"demo", "--param", "duration_s=120", "--exit", "--port", "0", "--db", db_, "--quiet"},
        120s);
    ASSERT_EQ(code, 0) << out;
  }
  static void TearDownTestSuite() { std::filesystem::remove_all(dir_); }
  static std::string path(const std::string& name) { return (dir_ / name).string(); }

  // Runs fogrig with stderr merged; returns {exit code, output}.
  static std::pair<int, std::string> fogrig(const std::vector<std::string>& args) {
    test::ChildProcess p(FOGRIG_CLI, args);
    std::string out = p.read_all(60s);
    const auto code = p.wait(10s);
    return {code.value_or(-1), out};
  }
  static std::filesystem::path dir_;
  static std::string db_;
};
std::filesystem::path AllanCsvTest::dir_;
std::string AllanCsvTest::db_;

TEST_F(AllanCsvTest, AdevOfTheExportedSegmentEqualsTheAdevFromTheDatabase) {
  ASSERT_EQ(storage::RunStore(db_).segments(1).size(), 1u) << "the noise run has one static segment";
  const std::string csv = path("segment.csv");
  auto [c1, m1] =
      fogrig({"export", "--run", "1", "--db", db_, "--format", "csv", "--segment-index", "0", "--out", csv});
  ASSERT_EQ(c1, 0) << m1;
  auto [c2, from_csv] =
      test::run_command(FOGRIG_CLI, {"analyze", "allan", "--input", csv, "--rate-hz", "200", "--json"}, 60s);
  ASSERT_EQ(c2, 0) << from_csv;
  auto [c3, from_db] = test::run_command(
      FOGRIG_CLI, {"analyze", "noise", "--run", "1", "--db", db_, "--json", "--no-store"}, 60s);
  ASSERT_EQ(c3, 0) << from_db;
  const json file = json::parse(from_csv);
  const json gyros = json::parse(from_db)["diagnostics"]["gyros"];
  EXPECT_EQ(file["unit"], "dph");
  EXPECT_TRUE(file["skipped"].empty()) << file["skipped"];
  ASSERT_EQ(file["channels"].size(), 4u)
      << "g1_dps..g4_dps; index, counter, time, temperatures, status left out";
  for (int g = 0; g < 4; ++g) {
    const json& ch = file["channels"][static_cast<std::size_t>(g)];
    const std::string name = "g" + std::to_string(g + 1);
    EXPECT_EQ(ch["name"], name + "_dps");
    const json& db = gyros.at(name)["allan"];
    ASSERT_EQ(ch["tau_s"].size(), db["tau_s"].size()) << name;
    ASSERT_GE(ch["tau_s"].size(), 8u) << name;
    for (std::size_t k = 0; k < ch["tau_s"].size(); ++k) {
      EXPECT_DOUBLE_EQ(ch["tau_s"][k].get<double>(), db["tau_s"][k].get<double>());
      const double a = ch["adev"][k].get<double>(), b = db["adev_dph"][k].get<double>();
      EXPECT_NEAR(a, b, 1e-9 * b) << name << " tau " << ch["tau_s"][k];
    }
    EXPECT_FALSE(ch["coefficients"].is_null()) << name;
    // K by the block-mean REML of the series, from the file (°/s, scaled) and from the database
    // (rad/s) alike.
    const json& fit = gyros.at(name)["fit"];
    EXPECT_EQ(ch["model"]["k_method"], "block_reml") << name;
    EXPECT_EQ(fit["method"]["K_dph_rth"], "block_reml") << name;
    for (const char* key : {"coefficients", "std_error"}) {
      const double k_file = ch[key == std::string("std_error") ? "coefficients_std_error" : key]["K_dph_rth"];
      const double k_db = fit[key]["K_dph_rth"];
      EXPECT_NEAR(k_file, k_db, 1e-6 * k_db + 1e-9) << name << " " << key;
    }
  }

  // --columns picks two of them (the same curves); --unit dps gives the ADEV in °/s.
  auto [c4, two] = test::run_command(FOGRIG_CLI,
                                     {"analyze", "allan", "--input", csv, "--rate-hz", "200", "--columns",
                                      "g3_dps,g2_dps", "--unit", "dps", "--json"},
                                     60s);
  ASSERT_EQ(c4, 0) << two;
  const json t = json::parse(two);
  ASSERT_EQ(t["channels"].size(), 2u);
  EXPECT_EQ(t["channels"][0]["name"], "g2_dps") << "in the file's order";
  EXPECT_EQ(t["channels"][1]["name"], "g3_dps");
  const double a = t["channels"][0]["adev"][0].get<double>() * 3600.0;
  const double b = gyros.at("g2")["allan"]["adev_dph"][0].get<double>();
  EXPECT_NEAR(a, b, 1e-9 * b);
}

TEST_F(AllanCsvTest, AConstantOrShortColumnIsReportedAndTheOthersAnalysed) {
  const std::string csv = path("mixed.csv");
  {
    std::ofstream f(csv);
    f << "counter,time_us,g1_dps,g2_dps,t1_c,status\n";
    std::mt19937_64 rng(7);
    std::normal_distribution<double> n(0.0, 1e-3);
    for (int i = 0; i < 4000; ++i) f << i << ',' << i * 5000 << ',' << n(rng) << ",0.25,25.5,32768\n";
  }
  auto [code, out] =
      test::run_command(FOGRIG_CLI, {"analyze", "allan", "--input", csv, "--rate-hz", "200", "--json"}, 60s);
  ASSERT_EQ(code, 0) << out;
  const json j = json::parse(out);
  ASSERT_EQ(j["channels"].size(), 1u);
  EXPECT_EQ(j["channels"][0]["name"], "g1_dps");
  ASSERT_EQ(j["skipped"].size(), 1u);
  EXPECT_EQ(j["skipped"][0]["name"], "g2_dps");
  EXPECT_NE(j["skipped"][0]["reason"].get<std::string>().find("constant"), std::string::npos) << j["skipped"];
  // The table form says so too.
  auto [c2, text] = fogrig({"analyze", "allan", "--input", csv, "--rate-hz", "200"});
  ASSERT_EQ(c2, 0) << text;
  EXPECT_NE(text.find("column g2_dps not analysed: constant"), std::string::npos) << text;
}

TEST_F(AllanCsvTest, BadInputNamesTheProblem) {
  const std::string none = path("none.csv");
  {
    std::ofstream f(none);
    f << "index,counter,time_us,t1_c,status\n";
    for (int i = 0; i < 100; ++i) f << i << ',' << i << ',' << i * 5000 << ",25.0,32768\n";
  }
  auto [c1, m1] = fogrig({"analyze", "allan", "--input", none, "--rate-hz", "200"});
  EXPECT_EQ(c1, 2) << m1;
  EXPECT_NE(m1.find("no rate column"), std::string::npos) << m1;
  EXPECT_NE(m1.find("counter"), std::string::npos) << "names what it left out: " << m1;

  const std::string csv = path("two.csv");
  {
    std::ofstream f(csv);
    f << "t_s,g1_dps,status\n";
    for (int i = 0; i < 100; ++i) f << i * 0.005 << ',' << (i % 7) * 1e-3 << ",32768\n";
  }
  auto [c2, m2] =
      fogrig({"analyze", "allan", "--input", csv, "--rate-hz", "200", "--columns", "g1_dps,g9_dps"});
  EXPECT_EQ(c2, 2) << m2;
  EXPECT_NE(m2.find("--columns g9_dps: no such column"), std::string::npos) << m2;
  auto [c3, m3] = fogrig({"analyze", "allan", "--input", csv, "--rate-hz", "200", "--columns", "status"});
  EXPECT_EQ(c3, 2) << m3;
  EXPECT_NE(m3.find("--columns status: not a rate column"), std::string::npos) << m3;
}

}  // namespace
}  // namespace fogrig
