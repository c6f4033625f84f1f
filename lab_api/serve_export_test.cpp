// lab serve's HDF5 export against the rig's own: a rig database (a completed run with a six-channel
// unit beside a four-gyro one, a run still running, a run without samples) pushed into a
// throwaway PostgreSQL cluster; GET /api/v1/rigs/{rig}/runs/{id}/export.h5 over a real socket,
// read back with h5py (test/hdf5_dump.py), equals the rig's export of the same run written from
// its SQLite file, every value; the filename names the rig; 404s and the 409 name the cause.
#include <fmt/format.h>
#include <gtest/gtest.h>

#include <array>
#include <cstdio>
#include <cstdlib>
#include <fstream>
#include <string>

#include "export/hdf5_export.hpp"
#include "lab/testing/rig_tables.hpp"
#include "lab_api/serve_api.hpp"
#include "lab_api/testing/pushed_lab.hpp"
#include "web/client.hpp"
#include "web/server.hpp"

namespace fogrig::lab_api::export_test {  // its own namespace: the test sources build as one unity unit
namespace {

using nlohmann::json;

// Debian's python3, with its python3-h5py (scripts/install-deps installs it).
constexpr const char* kPython = "/usr/bin/python3";

bool have_h5py() { return std::system(fmt::format("{} -c 'import h5py' 2>/dev/null", kPython).c_str()) == 0; }

// test/hdf5_dump.py's JSON of an HDF5 file (h5py), or "failed: …" when it cannot read it.
std::string h5py_dump(const std::string& path) {
  const std::string cmd =
      fmt::format("{} '{}/test/hdf5_dump.py' '{}' 2>&1", kPython, FOGRIG_SOURCE_DIR, path);
  FILE* p = popen(cmd.c_str(), "r");
  if (!p) return {};
  std::string out;
  std::array<char, 65536> buf{};
  std::size_t n = 0;
  while ((n = fread(buf.data(), 1, buf.size(), p)) > 0) out.append(buf.data(), n);
  return pclose(p) == 0 ? out : "failed: " + out;
}

class LabExport : public ::testing::Test {
 protected:
  static void SetUpTestSuite() {
    lab_ = test_support::PushedLab::make({"rig-a"}, [](const test_support::PushedLab::Dbs& dbs) {
      lab_test::RigBuilder a(dbs.at("rig-a"));
      a.add_run(5000, false, 1);
      a.add_run(700, true, 2);
      a.runs.create_run("noise", json::object(), json::object(), json::object(), nullptr, "tester");
    });
  }
  static void TearDownTestSuite() { lab_.reset(); }
  void SetUp() override {
    if (!lab_testing::postgres_bin_dir()) GTEST_SKIP() << test_support::kNoPostgres;
    ASSERT_TRUE(lab_) << "the suite's set-up failed (above)";
  }
  static std::unique_ptr<test_support::PushedLab> lab_;
};
std::unique_ptr<test_support::PushedLab> LabExport::lab_;

TEST_F(LabExport, EachRunsFileHoldsTheRigsValues) {
  if (!have_h5py())
    GTEST_SKIP() << "no h5py for /usr/bin/python3 (scripts/install-deps installs python3-h5py)";
  LabApi lab(lab_->options());
  web::Server server(lab.handler(), {});
  auto c = web::HttpClient::from_url(server.url());
  const std::string db = lab_->db("rig-a");
  for (const int run : {1, 2}) {
    const auto r = c.get(fmt::format("/api/v1/rigs/rig-a/runs/{}/export.h5", run));
    ASSERT_EQ(r.status, 200) << r.body.substr(0, 300);
    EXPECT_EQ(r.header("Content-Type"), "application/x-hdf5");
    EXPECT_EQ(r.header("Content-Disposition"),
              fmt::format("attachment; filename=\"fogrig-rig-a-run-{}.h5\"", run));
    ASSERT_EQ(r.body.rfind("\x89HDF", 0), 0u) << "not an HDF5 file";
    const auto from_lab = lab_->file(fmt::format("lab-{}.h5", run));
    std::ofstream(from_lab, std::ios::binary) << r.body;
    const auto from_rig = lab_->file(fmt::format("rig-{}.h5", run));
    {
      storage::RunStore store(db);
      storage::SampleReader reader(db);
      exports::write_run_hdf5(store, reader, run, from_rig);
    }
    const auto want = h5py_dump(from_rig);
    ASSERT_EQ(want.rfind('{', 0), 0u) << want.substr(0, 300);
    EXPECT_EQ(json::parse(want)["streams"].size(), 2u) << "both units' streams";
    const auto got = h5py_dump(from_lab);
    EXPECT_TRUE(got == want) << "run " << run
                             << ": the lab's file differs from the rig's\nlab: " << got.substr(0, 400)
                             << "\nrig: " << want.substr(0, 400);
  }
}

TEST_F(LabExport, UnknownRunsAndARunWithoutSamplesNameTheCause) {
  LabApi lab(lab_->options());
  const auto h = lab.handler();
  const auto field = [&](const std::string& target, int status) {
    const auto r = test_support::get(h, target);
    EXPECT_EQ(r.status, status) << target << ": " << r.body;
    return test_support::body(r)["error"].value("field", std::string(r.status == 409 ? "conflict" : ""));
  };
  EXPECT_EQ(field("/api/v1/rigs/rig-z/runs/1/export.h5", 404), "rig");
  EXPECT_EQ(field("/api/v1/rigs/rig-a/runs/9/export.h5", 404), "id");
  EXPECT_EQ(field("/api/v1/rigs/rig-a/runs/3/export.h5", 409), "conflict");
  EXPECT_EQ(field("/api/v1/rigs/rig-a/runs/1/export.h5?x=1", 400), "x");
}

}  // namespace
}  // namespace fogrig::lab_api::export_test
