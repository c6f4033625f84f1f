// GET /api/v1/runs/{id}/report.json|csv over a real socket (web/report.hpp, shared with
// `fogrig export`).
#include "web/report.hpp"

#include <cmath>
#include <sstream>

#include "web/svg_plot.hpp"
#include "web/testing/api_fixture.hpp"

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
  EXPECT_EQ(lines[0], "pipeline,verdict,parameter,estimate,std_error,unit,truth,error,stream");
  EXPECT_NE(r.body.find("allan,pass,,,,,,,0\n"), std::string::npos) << r.body;
  EXPECT_NE(r.body.find("noise,pass,N_g1,0.0021,1e-05,deg/sqrt(h),0.002,0.0001,0\n"), std::string::npos)
      << r.body;
  EXPECT_NE(r.body.find("noise,pass,\"B, \"\"g2\"\"\",0.5,,deg/h,,,0\n"), std::string::npos) << r.body;
  EXPECT_EQ(get("/api/v1/runs/2/report.csv").body,
            "pipeline,verdict,parameter,estimate,std_error,unit,truth,error,stream\n");
}

TEST_F(ReportTest, HtmlIsSelfContainedWithPlotsAndTables) {
  {
    storage::RunStore store(db_path);
    store.put_result(
        db.run1, "noise", 1,
        {{"pipeline", "noise"},
         {"verdict", "pass"},
         {"parameters", {{{"name", "N_g1"}, {"estimate", 0.0021}, {"std_error", 1e-5}, {"truth", 0.002}}}},
         {"diagnostics",  // where the noise pipeline puts its curves
          {{"gyros",
            {{"g1",
              {{"allan",
                {{"tau_s", {0.1, 1.0, 10.0}},
                 {"adev_dph", {1.0, 0.3, 0.1}},
                 {"ci_lo_dph", {0.9, 0.25, 0.07}},
                 {"ci_hi_dph", {1.1, 0.35, 0.14}}}},
               {"fit", {{"coefficients", {{"N_deg_rth", 0.005}, {"B_dph", 0.1}}}}}}}}}}}});
  }
  start();
  const auto r = get("/api/v1/runs/1/report.html");
  ASSERT_EQ(r.status, 200) << r.body;
  EXPECT_EQ(r.header("Content-Type"), "text/html; charset=utf-8");
  const auto& h = r.body;
  EXPECT_EQ(h.rfind("<!doctype html>", 0), 0u);
  EXPECT_EQ(h.find("<script"), std::string::npos);
  EXPECT_EQ(h.find("src=\""), std::string::npos) << "nothing external";
  EXPECT_NE(h.find("@media print"), std::string::npos);
  EXPECT_GE(testing::count(h, "<svg"), 4u) << "rate channels, temperatures, Allan";
  EXPECT_NE(h.find("Rate g1"), std::string::npos);
  EXPECT_NE(h.find("Temperatures"), std::string::npos);
  EXPECT_NE(h.find("Allan deviation (noise)"), std::string::npos);
  EXPECT_NE(h.find(">g1 fit<"), std::string::npos);
  EXPECT_NE(h.find("stroke-dasharray"), std::string::npos) << "the fitted model, dashed";
  EXPECT_NE(h.find("<td>az0</td>"), std::string::npos) << "conditions";
  EXPECT_NE(h.find("<td>N_g1</td><td class=\"n\">0.0021</td><td class=\"n\">1e-05</td>"), std::string::npos);
  EXPECT_NE(h.find("(+5.0 %)"), std::string::npos) << "error against the injected truth";
  EXPECT_NE(h.find("gap of 2 samples"), std::string::npos) << "warnings listed";
  EXPECT_NE(h.find("class=\"pass\""), std::string::npos);
  EXPECT_EQ(get("/api/v1/runs/3/report.html").status, 200) << "a run without data";
  EXPECT_EQ(get("/api/v1/runs/99/report.html").status, 404);
}

// A run whose pipelines judged two units (streams 0 and 1): the lists name each result's
// stream, `?stream=K` picks one unit's, and the report has one section per unit.
TEST_F(ReportTest, ResultsOfSeveralStreamsAreListedPerUnit) {
  {
    storage::RunStore store(db_path);
    for (int stream : {0, 1})
      store.put_result(db.run1, "noise", 1,
                       {{"pipeline", "noise"},
                        {"stream", stream},
                        {"unit_serial", stream == 0 ? "SN-L" : "SN-R"},
                        {"verdict", "pass"},
                        {"parameters", {{{"name", "N_g1"}, {"estimate", stream == 0 ? 0.0021 : 0.0042}}}}},
                       stream);
  }
  start();
  const auto all = get("/api/v1/runs/1/results").json();
  ASSERT_EQ(all["results"].size(), 4u)
      << all.dump();  // bias, allan (fixture) and noise on stream 0; noise on 1
  std::vector<int> streams;
  for (const auto& r : all["results"]) streams.push_back(r["stream"].get<int>());
  EXPECT_EQ(streams, (std::vector<int>{0, 0, 0, 1}));
  const auto one = get("/api/v1/runs/1/results?stream=1").json();
  ASSERT_EQ(one["results"].size(), 1u) << one.dump();
  EXPECT_EQ(one["results"][0]["result"]["unit_serial"], "SN-R");
  EXPECT_EQ(get("/api/v1/runs/1/results?stream=-1").status, 400);
  EXPECT_EQ(get("/api/v1/runs/1/results?stream=x").status, 400);
  const auto csv = get("/api/v1/runs/1/report.csv?stream=1").body;
  EXPECT_EQ(csv,
            "pipeline,verdict,parameter,estimate,std_error,unit,truth,error,stream\nnoise,pass,N_g1,0.0042,,,"
            ",,1\n");
  const auto h = get("/api/v1/runs/1/report.html").body;
  const auto left = h.find("Results: unit SN-L (stream 0)"), right = h.find("Results: unit SN-R (stream 1)");
  ASSERT_NE(left, std::string::npos) << h;
  ASSERT_NE(right, std::string::npos) << h;
  EXPECT_LT(left, right);
  EXPECT_NE(h.find("<td>N_g1</td><td class=\"n\">0.0042</td>", right), std::string::npos)
      << "R's in its section";
  EXPECT_EQ(get("/api/v1/runs/1/report.json").json()["results"][3]["stream"], 1);
}

TEST(Report, AllanModelOfTheFitCoefficients) {
  // White noise N = 0.005 °/√h: σ(1 s) = N·60 = 0.3 °/h; σ(1 h) = N.
  EXPECT_NEAR(allan_model_dph({{"N_deg_rth", 0.005}}, 1.0), 0.3, 1e-12);
  EXPECT_NEAR(allan_model_dph({{"N_deg_rth", 0.005}}, 3600.0), 0.005, 1e-12);
  // Bias instability alone is flat at sqrt(2 ln 2 / π) B ≈ 0.664 B; nulls count as 0.
  EXPECT_NEAR(allan_model_dph({{"B_dph", 0.1}, {"K_dph_rth", nullptr}}, 10.0), 0.06643, 1e-4);
  // Rate random walk K: σ(τ) = K sqrt(τ/3) with τ in h.
  EXPECT_NEAR(allan_model_dph({{"K_dph_rth", 0.3}}, 3 * 3600.0), 0.3, 1e-12);
  // Quantisation Q (arcsec): σ = sqrt(3) Q/τ.
  EXPECT_NEAR(allan_model_dph({{"Q_arcsec", 3600.0}}, 3600.0), std::sqrt(3.0), 1e-12);
}

TEST(SvgPlot, LogAxesAndEscaping) {
  const auto svg = svg_plot({{"a<b", {1, 10, 100}, {1, 0.1, 0.01}, {0.5, 0.05, 0.005}, {2, 0.2, 0.02}, true},
                             {"bad", {0, -1}, {1, 1}, {}, {}, false}},
                            {"t&t", "x", "y", true, true});
  EXPECT_EQ(svg.rfind("<svg", 0), 0u);
  EXPECT_NE(svg.find("a&lt;b"), std::string::npos);
  EXPECT_NE(svg.find("t&amp;t"), std::string::npos);
  EXPECT_EQ(testing::count(svg, "<polyline"), 1u) << "a series with no point on a log axis draws nothing";
  EXPECT_NE(svg.find("<path d=\"M"), std::string::npos) << "error bars";
  EXPECT_NE(svg.find(">100<"), std::string::npos) << "decade ticks";
  EXPECT_NE(svg_plot({}, {"empty", "x", "y"}).find("no data"), std::string::npos);
}

}  // namespace
}  // namespace fogrig::web
