// End to end: `fogrig export --format hdf5` of a run recorded by `fogrig demo`, read back with
// h5py (test/hdf5_dump.py, Debian's python3-h5py) and every value checked against the database:
// each sample's counts, index, counter, time tag, statuses and temperatures, the LSBs and units,
// the segments, events, run record, plan and results; and bad input (an unknown run, a run with
// no samples). The API's export.h5 is tested in web/export_test.cpp.
#include <gtest/gtest.h>
#include <unistd.h>

#include <filesystem>
#include <fstream>
#include <nlohmann/json.hpp>

#include "storage/run_store.hpp"
#include "storage/sample_store.hpp"
#include "test/child_process.hpp"

namespace fogrig {
namespace {

using nlohmann::json;
using namespace std::chrono_literals;

class Hdf5ExportTest : public ::testing::Test {
 protected:
  static void SetUpTestSuite() {
    dir_ = std::filesystem::temp_directory_path() / ("fogrig_hdf5_e2e_" + std::to_string(::getpid()));
    std::filesystem::remove_all(dir_);
    std::filesystem::create_directories(dir_);
    db_ = (dir_ / "run.db").string();
    auto [code, out] = test::run_command(
        FOGRIG_CLI, {"demo", "--param", "duration_s=30", "--exit", "--port", "0", "--db", db_, "--quiet"},
        120s);
    ASSERT_EQ(code, 0) << out;
  }
  static void TearDownTestSuite() { std::filesystem::remove_all(dir_); }
  static std::string path(const std::string& name) { return (dir_ / name).string(); }
  static std::pair<int, std::string> fogrig(const std::vector<std::string>& args) {
    test::ChildProcess p(FOGRIG_CLI, args);
    std::string out = p.read_all(60s);
    const auto code = p.wait(10s);
    return {code.value_or(-1), out};
  }
  // The file as h5py reads it.
  static json dump(const std::string& h5) {
    auto [code, out] = test::run_command(FOGRIG_H5PY_PYTHON,
                                         {std::string(FOGRIG_SOURCE_DIR) + "/test/hdf5_dump.py", h5}, 60s);
    EXPECT_EQ(code, 0) << out;
    return json::parse(out);
  }
  static std::filesystem::path dir_;
  static std::string db_;
};
std::filesystem::path Hdf5ExportTest::dir_;
std::string Hdf5ExportTest::db_;

void expect_matches_database(const json& f, const std::string& db) {
  storage::RunStore store(db);
  storage::SampleReader reader(db);
  const auto run = store.get_run(1);
  ASSERT_TRUE(run);
  EXPECT_EQ(f["attrs"]["format"], "fogrig-run");
  EXPECT_EQ(f["attrs"]["format_version"], 1);
  EXPECT_EQ(f["attrs"]["run_id"], 1);
  EXPECT_EQ(f["record"]["procedure"], run->procedure);
  EXPECT_EQ(f["record"]["params"], run->params);
  EXPECT_EQ(f["record"]["sim_config"], run->sim_config);
  EXPECT_EQ(f["record"]["status"], "completed");
  EXPECT_EQ(f["plan"], run->plan);
  const auto results = store.results(1);
  ASSERT_EQ(f["results"].size(), results.size());
  ASSERT_FALSE(results.empty());
  for (std::size_t i = 0; i < results.size(); ++i) {
    EXPECT_EQ(f["results"][i]["pipeline"], results[i].pipeline);
    EXPECT_EQ(f["results"][i]["result"], results[i].result);
  }
  const auto segs = store.segments(1);
  ASSERT_EQ(f["segments"].size(), segs.size());
  for (std::size_t i = 0; i < segs.size(); ++i) {
    const json& s = f["segments"][i];
    EXPECT_EQ(s["label"], segs[i].label);
    EXPECT_EQ(s["kind"], segs[i].kind);
    EXPECT_EQ(s["stream"], segs[i].stream);
    EXPECT_EQ(s["first_sample"], segs[i].first_sample);
    EXPECT_EQ(s["last_sample"], segs[i].last_sample);
    EXPECT_EQ(json::parse(s["conditions"].get<std::string>()), segs[i].conditions);
  }
  const auto events = store.events(1);
  ASSERT_EQ(f["events"].size(), events.size());
  ASSERT_FALSE(events.empty());
  for (std::size_t i = 0; i < events.size(); ++i) {
    const json& e = f["events"][i];
    EXPECT_EQ(e["id"], events[i].id);
    EXPECT_EQ(e["time"], events[i].time);
    EXPECT_EQ(e["sample"], events[i].sample);
    EXPECT_EQ(e["level"], events[i].level);
    EXPECT_EQ(e["source"], events[i].source);
    EXPECT_EQ(e["message"], events[i].message);
    EXPECT_EQ(json::parse(e["data"].get<std::string>()), events[i].data);
  }

  const auto streams = reader.streams(1);
  ASSERT_EQ(f["streams"].size(), streams.size());
  for (const auto& info : streams) {
    const json& g = f["streams"][std::to_string(info.stream)];
    const auto& L = info.layout;
    EXPECT_EQ(g["attrs"]["unit_type"], L.unit_type);
    EXPECT_EQ(g["attrs"]["rate_hz"], L.rate_hz);
    EXPECT_EQ(g["attrs"]["samples"], info.samples);
    EXPECT_EQ(json::parse(g["attrs"]["layout"].get<std::string>()), L.to_json());
    const json& d = g["datasets"];
    const auto samples = reader.read(1, info.stream, info.first_index, info.last_index);
    ASSERT_EQ(static_cast<std::int64_t>(samples.size()), info.samples);
    ASSERT_GE(samples.size(), 6000u) << "30 s at 200 Hz";
    for (const auto& [name, ds] : d.items()) {
      ASSERT_EQ(ds["values"].size(), samples.size()) << name;
      EXPECT_EQ(ds["compression"], "gzip") << name;
      EXPECT_TRUE(ds["shuffle"].get<bool>()) << name;
      EXPECT_TRUE(ds["chunked"].get<bool>()) << name;
    }
    EXPECT_EQ(d["index"]["dtype"], "<i8");
    EXPECT_EQ(d["counter"]["dtype"], "<u2");
    EXPECT_EQ(d["time_us"]["dtype"], "<u4");
    for (std::size_t i = 0; i < samples.size(); ++i) {
      const auto& s = samples[i];
      ASSERT_EQ(d["index"]["values"][i], s.index) << i;
      ASSERT_EQ(d["counter"]["values"][i], s.counter) << i;
      ASSERT_EQ(d["time_us"]["values"][i], s.time_us) << i;
      ASSERT_EQ(d["unit_status"]["values"][i], s.unit_status) << i;
      for (int c = 0; c < L.rate_channels; ++c) {
        const std::string name = L.rate_channel_name(c);
        const json& ch = d[name];
        ASSERT_EQ(ch["values"][i], s.rate[static_cast<std::size_t>(c)]) << name << " " << i;
        // value = count × lsb, exactly the database's SI value.
        ASSERT_EQ(ch["si"][i].get<double>(), s.rate[static_cast<std::size_t>(c)] * L.rate_lsb(c)) << name;
        ASSERT_EQ(d["status_" + name]["values"][i], s.status[static_cast<std::size_t>(c)]) << name;
      }
      for (int c = 0; c < L.temp_channels; ++c) {
        const json& t = d["t" + std::to_string(c + 1)];
        ASSERT_EQ(t["values"][i], s.temp[static_cast<std::size_t>(c)]);
        ASSERT_EQ(t["si"][i].get<double>(), s.temp[static_cast<std::size_t>(c)] * L.temp_lsb_c);
      }
    }
    for (int c = 0; c < L.rate_channels; ++c) {
      const json& a = d[L.rate_channel_name(c)]["attrs"];
      EXPECT_EQ(a["lsb"].get<double>(), L.rate_lsb(c));
      EXPECT_EQ(a["unit"], "rad/s");
      EXPECT_EQ(d[L.rate_channel_name(c)]["dtype"], "<i4");
    }
    EXPECT_EQ(d["t1"]["attrs"]["unit"], "degC");
    EXPECT_EQ(d["t1"]["dtype"], "<i2");
  }
}

TEST_F(Hdf5ExportTest, EveryValueReadByH5pyMatchesTheDatabase) {
  const std::string out = path("run1.h5");
  auto [code, msg] = fogrig({"export", "--run", "1", "--db", db_, "--format", "hdf5", "--out", out});
  ASSERT_EQ(code, 0) << msg;
  EXPECT_NE(msg.find("samples in 1 stream"), std::string::npos) << msg;
  EXPECT_FALSE(std::filesystem::exists(out + ".part"));
  expect_matches_database(dump(out), db_);
}

TEST_F(Hdf5ExportTest, BadInputNamesTheProblem) {
  auto [c1, m1] = fogrig({"export", "--run", "7", "--db", db_, "--format", "hdf5", "--out", path("x.h5")});
  EXPECT_EQ(c1, 2) << m1;
  EXPECT_NE(m1.find("--run 7: no such run"), std::string::npos) << m1;
  // A run with no samples: created in the store, nothing recorded.
  const std::string empty_db = path("empty.db");
  storage::RunStore(empty_db).create_run("noise", json::object(), json::object(), json::object(), nullptr,
                                         "test");
  auto [c2, m2] =
      fogrig({"export", "--run", "1", "--db", empty_db, "--format", "hdf5", "--out", path("e.h5")});
  EXPECT_EQ(c2, 2) << m2;
  EXPECT_NE(m2.find("run 1 has no stored samples to export"), std::string::npos) << m2;
  EXPECT_FALSE(std::filesystem::exists(path("e.h5")));
  EXPECT_FALSE(std::filesystem::exists(path("e.h5.part")));
  auto [c3, m3] = fogrig({"export", "--run", "1", "--db", db_, "--format", "hdf5", "--out", "-"});
  EXPECT_EQ(c3, 2) << m3;
}

}  // namespace
}  // namespace fogrig
