// GET /api/v1/runs/{id}/export.h5 over a real socket: the bytes of export/hdf5_export.hpp's file
// of the same run (object times are not stored, so the same run exports to the same bytes),
// streamed with its content type; an unknown run 404, a run with no samples 409.
#include <fstream>
#include <iterator>

#include "export/hdf5_export.hpp"
#include "web/testing/api_fixture.hpp"

namespace fogrig::web {
namespace {

class ExportH5Test : public testing::ApiServerTest {};

TEST_F(ExportH5Test, ServesTheRunsHdf5File) {
  start();
  const auto r = get("/api/v1/runs/1/export.h5");
  ASSERT_EQ(r.status, 200) << r.body;
  EXPECT_EQ(r.header("Content-Type"), "application/x-hdf5");
  EXPECT_NE(r.header("Content-Disposition").find("attachment; filename=\"fogrig-run-1.h5\""),
            std::string::npos);
  ASSERT_GT(r.body.size(), 8u);
  EXPECT_EQ(r.body.substr(0, 8), std::string("\x89HDF\r\n\x1a\n", 8)) << "the HDF5 signature";

  const std::string direct = dir.file("direct.h5");
  {
    storage::RunStore store(db_path);
    storage::SampleReader reader(db_path);
    const auto stats = exports::write_run_hdf5(store, reader, 1, direct);
    EXPECT_EQ(stats.samples, testing::SampleDb::kSamples);
  }
  std::ifstream f(direct, std::ios::binary);
  const std::string bytes((std::istreambuf_iterator<char>(f)), std::istreambuf_iterator<char>());
  EXPECT_EQ(r.body.size(), bytes.size());
  EXPECT_TRUE(r.body == bytes) << "the same file";
  for (const auto& e : std::filesystem::directory_iterator(std::filesystem::temp_directory_path()))
    EXPECT_NE(e.path().filename().string().rfind("fogrig-export-", 0), 0u) << "left behind: " << e.path();
}

TEST_F(ExportH5Test, UnknownRunOrNoSamplesAnswerBeforeAnyByte) {
  start();
  const auto missing = get("/api/v1/runs/99/export.h5");
  EXPECT_EQ(missing.status, 404) << missing.body;
  const auto empty = get("/api/v1/runs/2/export.h5");
  EXPECT_EQ(empty.status, 409) << empty.body;
  EXPECT_NE(empty.body.find("run 2 has no stored samples to export"), std::string::npos) << empty.body;
  EXPECT_EQ(get("/api/v1/runs/1/export.h5?x=1").status, 400);
}

}  // namespace
}  // namespace fogrig::web
