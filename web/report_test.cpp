// GET /api/v1/runs/{id}/report.json|csv over a real socket (web/report.hpp, shared with
// `fogrig export`).
#include <sstream>

#include "web/test_fixture.hpp"

namespace fogrig::web {
namespace {

class ReportTest : public testing::ApiServerTest {};

TEST_F(ReportTest, JsonIsTheWholeRun) {
  start();
  const auto r = get("/api/v1/runs/1/report.json");
  ASSERT_EQ(r.status, 200) << r.body;
  EXPECT_NE(r.header("Content-Disposition").find("fogrig-run-1.json"), std::string::npos);
  const auto j = r.json();
  EXPECT_EQ(j["format"], "fogrig-run-export");
  EXPECT_EQ(j["run"]["id"], 1);
  EXPECT_FALSE(j["run"].contains("plan")) << "the plan is a top-level member";
  ASSERT_EQ(j["segments"].size(), 2u);
  EXPECT_EQ(j["segments"][0]["last_sample"], 999);
  EXPECT_TRUE(j["segments"][1]["last_sample"].is_null()) << "open segment";
  EXPECT_EQ(j["events"].size(), 3u);
  EXPECT_EQ(j["results"].size(), 2u);
  EXPECT_EQ(j["streams"][0]["samples"], testing::SampleDb::kSamples);
  EXPECT_EQ(get("/api/v1/runs/99/report.json").status, 404);
  EXPECT_EQ(get("/api/v1/runs/1/report.json?x=1").status, 400);
}

TEST_F(ReportTest, CsvIsTheResultsTable) {
  {
    storage::RunStore store(db_path);
    store.put_result(db.run1, "noise", 1,
                     {{"pipeline", "noise"},
                      {"verdict", "pass"},
                      {"parameters",
                       {{{"name", "N_g1"},
                         {"estimate", 0.0021},
                         {"std_error", 1e-5},
                         {"unit", "deg/sqrt(h)"},
                         {"truth", 0.002}},
                        {{"name", "B, \"g2\""}, {"estimate", 0.5}, {"unit", "deg/h"}}}}});
  }
  start();
  const auto r = get("/api/v1/runs/1/report.csv");
  ASSERT_EQ(r.status, 200) << r.body;
  EXPECT_EQ(r.header("Content-Type"), "text/csv; charset=utf-8");
  std::istringstream in(r.body);
  std::vector<std::string> lines;
  for (std::string l; std::getline(in, l);) lines.push_back(l);
  ASSERT_EQ(lines.size(), 5u) << r.body;  // header, bias, allan (no parameters), 2 noise rows
  EXPECT_EQ(lines[0], "pipeline,verdict,parameter,estimate,std_error,unit,truth,error");
  EXPECT_NE(r.body.find("allan,pass,,,,,,\n"), std::string::npos) << r.body;
  EXPECT_NE(r.body.find("noise,pass,N_g1,0.0021,1e-05,deg/sqrt(h),0.002,0.0001\n"), std::string::npos)
      << r.body;
  EXPECT_NE(r.body.find("noise,pass,\"B, \"\"g2\"\"\",0.5,,deg/h,,\n"), std::string::npos) << r.body;
  EXPECT_EQ(get("/api/v1/runs/2/report.csv").body,
            "pipeline,verdict,parameter,estimate,std_error,unit,truth,error\n");
}

}  // namespace
}  // namespace fogrig::web
