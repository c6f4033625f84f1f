// End to end: a run recorded by `fogrig demo`, exported with `fogrig export` (json and csv) and
// compared with what the database holds; bad arguments name the problem.
#include <gtest/gtest.h>
#include <unistd.h>

#include <cmath>
#include <filesystem>
#include <fstream>
#include <sstream>

#include "core/raw_sample.hpp"
#include "daq/unit_driver.hpp"
#include "storage/run_store.hpp"
#include "storage/sample_store.hpp"
#include "test/child_process.hpp"

namespace fogrig {
namespace {

using nlohmann::json;
using namespace std::chrono_literals;

class ExportTest : public ::testing::Test {
 protected:
  static void SetUpTestSuite() {
    dir_ = std::filesystem::temp_directory_path() / ("fogrig_export_e2e_" + std::to_string(::getpid()));
    std::filesystem::remove_all(dir_);
    std::filesystem::create_directories(dir_);
    db_ = (dir_ / "export.db").string();
    auto [code, out] = test::run_command(
        FOGRIG_CLI, {"demo", "--param", "duration_s=20", "--exit", "--port", "0", "--db", db_, "--quiet"},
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
std::filesystem::path ExportTest::dir_;
std::string ExportTest::db_;

TEST_F(ExportTest, JsonRoundTripHoldsTheWholeRunRecord) {
  const std::string out = path("run1.json");
  auto [code, msg] = fogrig({"export", "--run", "1", "--db", db_, "--format", "json", "--out", out});
  ASSERT_EQ(code, 0) << msg;
  EXPECT_FALSE(std::filesystem::exists(out + ".part"));
  std::ifstream f(out);
  const json e = json::parse(f);

  storage::RunStore store(db_);
  const auto run = store.get_run(1);
  ASSERT_TRUE(run);
  EXPECT_EQ(e["run"]["id"], 1);
  EXPECT_EQ(e["run"]["procedure"], run->procedure);
  EXPECT_EQ(e["run"]["status"], "completed");
  EXPECT_EQ(e["run"]["params"], run->params);
  EXPECT_EQ(e["run"]["sim_config"], run->sim_config);
  EXPECT_EQ(e["plan"], run->plan);

  const auto segs = store.segments(1);
  ASSERT_EQ(e["segments"].size(), segs.size());
  ASSERT_FALSE(segs.empty());
  for (std::size_t i = 0; i < segs.size(); ++i) {
    const json& s = e["segments"][i];
    EXPECT_EQ(s["label"], segs[i].label);
    EXPECT_EQ(s["kind"], segs[i].kind);
    EXPECT_EQ(s["first_sample"], segs[i].first_sample);
    EXPECT_EQ(s["last_sample"], segs[i].last_sample) << "inclusive, as stored";
    EXPECT_EQ(s["conditions"], segs[i].conditions);
  }
  EXPECT_EQ(segs[0].last_sample - segs[0].first_sample + 1, 4000) << "20 s at 200 Hz";

  const auto events = store.events(1);
  ASSERT_EQ(e["events"].size(), events.size());
  for (std::size_t i = 0; i < events.size(); ++i) {
    EXPECT_EQ(e["events"][i]["message"], events[i].message);
    EXPECT_EQ(e["events"][i]["level"], events[i].level);
  }
  const auto results = store.results(1);
  ASSERT_EQ(e["results"].size(), results.size());
  ASSERT_FALSE(results.empty());
  EXPECT_EQ(e["results"][0]["pipeline"], results[0].pipeline);
  EXPECT_EQ(e["results"][0]["result"], results[0].result);
  ASSERT_EQ(e["streams"].size(), 1u);
  EXPECT_EQ(e["streams"][0]["samples"].get<std::int64_t>(),
            e["streams"][0]["last_index"].get<std::int64_t>() + 1);

  // To stdout, the same document.
  auto [c2, printed] = test::run_command(
      FOGRIG_CLI, {"export", "--run", "1", "--db", db_, "--format", "json", "--out", "-"}, 60s);
  ASSERT_EQ(c2, 0);
  EXPECT_EQ(json::parse(printed), e);
}

TEST_F(ExportTest, CsvHoldsEverySampleOfTheSegmentLosslessly) {
  const std::string out = path("static.csv");
  auto [code, msg] =
      fogrig({"export", "--run", "1", "--db", db_, "--format", "csv", "--segment", "static", "--out", out});
  ASSERT_EQ(code, 0) << msg;
  storage::RunStore store(db_);
  const auto seg = store.segments(1).at(0);
  storage::SampleReader reader(db_);
  const auto samples = reader.read(1, 0, seg.first_sample, seg.last_sample);
  ASSERT_EQ(static_cast<std::int64_t>(samples.size()), seg.last_sample - seg.first_sample + 1);

  std::ifstream f(out);
  std::string line;
  ASSERT_TRUE(std::getline(f, line));
  EXPECT_EQ(line, "index,counter,time_us,g1_dps,g2_dps,g3_dps,g4_dps,t1_c,t2_c,t3_c,t4_c,status");
  std::size_t n = 0;
  while (std::getline(f, line)) {
    ASSERT_LT(n, samples.size());
    std::stringstream ss(line);
    std::string cell;
    std::vector<std::string> cells;
    while (std::getline(ss, cell, ',')) cells.push_back(cell);
    ASSERT_EQ(cells.size(), 12u) << line;
    const auto& s = samples[n];
    EXPECT_EQ(std::stoll(cells[0]), s.index);
    EXPECT_EQ(std::stoul(cells[1]), s.counter);
    for (int g = 0; g < 4; ++g) {
      // counts × 2⁻²¹ °/s is exact in a double and printed round-trip: the counts come back exactly.
      const double dps = std::stod(cells[3 + static_cast<std::size_t>(g)]);
      ASSERT_EQ(static_cast<std::int64_t>(std::llround(dps * 2097152.0)), s.rate[static_cast<std::size_t>(g)])
          << line;
    }
    ++n;
  }
  EXPECT_EQ(n, samples.size());

  // Only one segment: --segment may be left out; --segment-index 0 is the same one.
  auto [c2, m2] = fogrig({"export", "--run", "1", "--db", db_, "--format", "csv", "--segment-index", "0",
                          "--out", path("i0.csv")});
  ASSERT_EQ(c2, 0) << m2;
  EXPECT_EQ(std::filesystem::file_size(path("i0.csv")), std::filesystem::file_size(out));
}

// A stream recorded from a launch-vehicle unit (lv6 layout) exports with its own columns.
TEST_F(ExportTest, CsvOfALaunchVehicleStreamHasItsColumns) {
  const std::string db = path("lv.db");
  std::int64_t run = 0;
  {
    storage::RunStore store(db);
    run = store.create_run("replay", json::object(), json::object(), json::object(), nullptr, "test");
    storage::SampleWriter w(db);
    w.open_stream(run, 0,
                  storage::StreamLayout::from_json(daq::stream_layout_json(daq::UnitType::launch_vehicle)));
    for (int i = 0; i < 10; ++i) {
      core::RawSample s;
      s.index = i;
      s.counter = static_cast<std::uint16_t>(i);
      s.time_us = static_cast<std::uint32_t>(1250 * i);
      for (int c = 0; c < 6; ++c) s.rate[static_cast<std::size_t>(c)] = 1000 * (c + 1) + i;
      s.temp[0] = static_cast<std::int16_t>(25 * 256);
      w.push(run, 0, s);
    }
    w.flush();
    store.end_segment(store.begin_segment(run, 0, "all", "static", 0, json::object()), 9);
  }
  const std::string out = path("lv.csv");
  auto [code, msg] =
      fogrig({"export", "--run", std::to_string(run), "--db", db, "--format", "csv", "--out", out});
  ASSERT_EQ(code, 0) << msg;
  std::ifstream f(out);
  std::string line;
  ASSERT_TRUE(std::getline(f, line));
  EXPECT_EQ(line, "index," + daq::csv_header(daq::UnitType::launch_vehicle));
  EXPECT_NE(line.find("a1_mps2"), std::string::npos) << line;
  int rows = 0;
  while (std::getline(f, line)) {
    std::stringstream ss(line);
    std::string cell;
    std::vector<std::string> cells;
    while (std::getline(ss, cell, ',')) cells.push_back(cell);
    ASSERT_EQ(cells.size(), 11u) << line;  // index + counter,time_us, 3 gyros, 3 accelerometers, t1, status
    // The accelerometers come back from their counts (LSB 2⁻²⁰ m/s²), not as gyros.
    EXPECT_EQ(std::llround(std::stod(cells[6]) * 1048576.0), 4000 + rows) << line;
    ++rows;
  }
  EXPECT_EQ(rows, 10);
}

TEST_F(ExportTest, BadArgumentsNameTheProblem) {
  const std::vector<std::pair<std::vector<std::string>, std::string>> cases = {
      {{"export", "--run", "1", "--db", db_, "--format", "xml", "--out", path("x")},
       "--format xml: must be json or csv"},
      {{"export", "--run", "99", "--db", db_, "--format", "json", "--out", path("x")},
       "--run 99: no such run"},
      {{"export", "--run", "1", "--db", path("none.db"), "--format", "json", "--out", path("x")},
       "no database there"},
      {{"export", "--run", "1", "--db", db_, "--format", "csv", "--segment", "hot", "--out", path("x")},
       "--segment hot: no such segment (segments: 0:static)"},
      {{"export", "--run", "1", "--db", db_, "--format", "csv", "--segment-index", "3", "--out", path("x")},
       "--segment-index 3: the run has 1 segments"},
      {{"export", "--run", "1", "--db", db_, "--format", "json", "--segment", "static", "--out", path("x")},
       "only with --format csv"},
      {{"export", "--run", "1", "--db", db_, "--format", "json", "--out", dir_.string()}, "is a directory"},
      {{"export", "--run", "1", "--db", db_, "--format", "json", "--out", path("no/such/dir/x.json")},
       "cannot create the file"},
  };
  for (const auto& [args, message] : cases) {
    auto [code, out] = fogrig(args);
    EXPECT_EQ(code, 2) << out;
    EXPECT_NE(out.find(message), std::string::npos) << "expected '" << message << "' in: " << out;
  }
  EXPECT_FALSE(std::filesystem::exists(path("x"))) << "a failed export leaves no file";
  auto [code, out] = fogrig({"export", "--db", db_, "--format", "json", "--out", path("x")});
  EXPECT_NE(code, 0);
  EXPECT_NE(out.find("--run"), std::string::npos) << out;
}

}  // namespace
}  // namespace fogrig
