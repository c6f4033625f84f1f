// The lab's reports against the rig's own: a rig database built with the storage API (samples on
// two streams, results with parameters, tests and Allan curves, results of two units, warnings
// and errors, a run still running), pushed with LabPusher into a throwaway PostgreSQL cluster;
// the lab's report.json, report.html and report.csv are the bytes of the rig's web::Api answer
// on its SQLite file. Only the Content-Disposition filenames differ: the lab's name the rig.
#include <gtest/gtest.h>

#include <algorithm>
#include <string>
#include <vector>

#include "lab/push.hpp"
#include "lab/testing/rig_tables.hpp"
#include "lab_api/serve_api.hpp"
#include "lab_api/testing/pushed_lab.hpp"
#include "web/api.hpp"

namespace fogrig::lab_api::reports_test {  // a namespace of its own: the test sources build as one unity unit
namespace {

using nlohmann::json;
using test_support::body;
using test_support::get;
using test_support::without_rig;

std::string header(const web::Response& r, const std::string& name) {
  const auto it = r.headers.find(name);
  return it == r.headers.end() ? std::string("(none)") : it->second;
}

// "" when equal, else where the bodies part (a report is too long to print whole).
std::string first_difference(const std::string& got, const std::string& want) {
  if (got == want) return {};
  const auto at = static_cast<std::size_t>(
      std::mismatch(got.begin(), got.begin() + static_cast<std::ptrdiff_t>(std::min(got.size(), want.size())),
                    want.begin())
          .first -
      got.begin());
  const auto from = at < 80 ? 0 : at - 80;
  return "sizes " + std::to_string(got.size()) + " (lab) and " + std::to_string(want.size()) +
         " (rig), first difference at byte " + std::to_string(at) + ":\n lab: " + got.substr(from, 160) +
         "\n rig: " + want.substr(from, 160);
}

const json kNoise = {
    {"pipeline", "noise"},
    {"verdict", "fail"},
    {"parameters",
     {{{"name", "N_g1"},
       {"estimate", 0.0021},
       {"std_error", 1e-5},
       {"unit", "deg/sqrt(h)"},
       {"truth", 0.002}},
      {{"name", "B, \"g2\""}, {"estimate", 0.5}, {"unit", "deg/h"}, {"truth", 0.0}},
      {{"name", "K_g1"}, {"estimate", 1.25e-7}}}},
    {"tests",
     {{{"name", "white noise"}, {"statistic", 2.5}, {"critical_5", 3.84}, {"critical_1", 6.63}},
      {{"name", "trend"},
       {"statistic", 9.1},
       {"critical_5", 3.84},
       {"critical_1", 6.63},
       {"significant_1", true}}}},
    {"diagnostics",
     {{"gyros",
       {{"g1",
         {{"allan",
           {{"tau_s", {0.1, 1.0, 10.0, 100.0}},
            {"adev_dph", {1.0, 0.3, 0.1, 0.08}},
            {"ci_lo_dph", {0.9, 0.25, 0.07, 0.04}},
            {"ci_hi_dph", {1.1, 0.35, 0.14, 0.2}}}},
          {"fit", {{"coefficients", {{"N_deg_rth", 0.005}, {"B_dph", 0.1}, {"Q_arcsec", nullptr}}}}}}},
        {"g2", {{"allan", {{"tau_s", {0.1, 1.0}}, {"adev_dph", {0.8, nullptr}}}}}}}}}},
    {"error", {{"g3", "too short"}}}};

// rig-a: run 1 with the results of two units (streams 0 and 1: a section each), run 2 with the
// noise result above and warnings and errors (one section), run 3 still running (an open
// segment, no results).
class LabReports : public ::testing::Test {
 protected:
  static void SetUpTestSuite() {
    lab_ = test_support::PushedLab::make({"rig-a"}, [](const test_support::PushedLab::Dbs& dbs) {
      lab_test::RigBuilder a(dbs.at("rig-a"));
      const auto two_units = a.add_run(1300, false, 1);
      for (int stream : {0, 1})
        a.runs.put_result(two_units, "noise", 1,
                          {{"pipeline", "noise"},
                           {"stream", stream},
                           {"unit_serial", stream == 0 ? "SN-L" : "SN-R"},
                           {"verdict", "pass"},
                           {"parameters", {{{"name", "N_g1"}, {"estimate", stream == 0 ? 0.0021 : 0.0042}}}}},
                          stream);
      const auto noise = a.add_run(24000, false, 2);  // 2 min: buckets of 40 samples, chunks inside them
      a.runs.put_result(noise, "noise", 1, kNoise);
      a.runs.add_event(noise, "warning", "daq", "gap of 2 samples <at> & \"here\"", {{"lost", 2}}, 500);
      a.runs.add_event(noise, "error", "chamber", "band left", {}, 700);
      a.add_run(450, true, 3);
    });
  }
  static void TearDownTestSuite() { lab_.reset(); }
  void SetUp() override {
    if (!lab_testing::postgres_bin_dir()) GTEST_SKIP() << test_support::kNoPostgres;
    ASSERT_TRUE(lab_) << "the suite's set-up failed (above)";
  }

  static std::unique_ptr<test_support::PushedLab> lab_;
};
std::unique_ptr<test_support::PushedLab> LabReports::lab_;

TEST_F(LabReports, EveryReportIsTheRigsBytesWithTheRigInTheFilename) {
  LabApi lab(lab_->options());
  const auto lh = lab.handler();
  web::ApiContext ctx;
  ctx.db_path = lab_->db("rig-a");
  web::Api rig_api(ctx);
  const auto rh = rig_api.handler();
  int compared = 0;
  for (const std::string id : {"1", "2", "3"}) {
    for (const std::string tail :
         {"report.json", "report.html", "report.csv", "report.csv?stream=0", "report.csv?stream=1"}) {
      const auto want = get(rh, "/api/v1/runs/" + id + "/" + tail);
      const auto got = get(lh, "/api/v1/rigs/rig-a/runs/" + id + "/" + tail);
      ASSERT_EQ(want.status, 200) << id << " " << tail << " " << want.body;
      ASSERT_EQ(got.status, 200) << id << " " << tail << " " << got.body;
      EXPECT_EQ(first_difference(got.body, want.body), "") << "run " << id << " " << tail;
      EXPECT_EQ(got.content_type, want.content_type) << tail;
      // The rig's filename with the rig's id in it; report.html has none on either.
      std::string disposition = header(want, "Content-Disposition");
      if (const auto at = disposition.find("fogrig-run-"); at != std::string::npos)
        disposition.replace(at, 7, "fogrig-rig-a-");
      EXPECT_EQ(header(got, "Content-Disposition"), disposition) << tail;
      ++compared;
    }
  }
  EXPECT_EQ(compared, 15);

  // The comparison is of full reports: plots, sections per unit, tables, notes, the whole run.
  const auto html1 = get(lh, "/api/v1/rigs/rig-a/runs/1/report.html").body;
  EXPECT_NE(html1.find("Results: unit SN-R (stream 1)"), std::string::npos);
  const auto html2 = get(lh, "/api/v1/rigs/rig-a/runs/2/report.html").body;
  for (const std::string part :
       {"Rate g1 (min/max band, mean)", "Temperatures", "Allan deviation (noise)", ">g1 fit<",
        "<td>trend</td>", "(+5.0 %)", "gap of 2 samples &lt;at&gt;", "band left", "virtual rig"})
    EXPECT_NE(html2.find(part), std::string::npos) << part;
  const auto export2 = json::parse(get(lh, "/api/v1/rigs/rig-a/runs/2/report.json").body);
  EXPECT_EQ(export2["format"], "fogrig-run-export");
  EXPECT_EQ(export2["streams"].size(), 2u);
  EXPECT_EQ(export2["events"].size(), 4u);
  EXPECT_EQ(export2["results"].size(), 2u);
  EXPECT_EQ(get(lh, "/api/v1/rigs/rig-a/runs/2/report.json").headers.at("Content-Disposition"),
            "inline; filename=\"fogrig-rig-a-run-2.json\"");
  EXPECT_EQ(get(lh, "/api/v1/rigs/rig-a/runs/1/report.csv?stream=1").body,
            "pipeline,verdict,parameter,estimate,std_error,unit,truth,error,stream\nnoise,pass,N_g1,0.0042,,,"
            ",,1\n");
}

TEST_F(LabReports, AnUnknownRunIs404AndABadQuery400NamingTheField) {
  LabApi lab(lab_->options());
  const auto h = lab.handler();
  const auto error = [&](const std::string& target, int status) {
    const auto r = get(h, target);
    EXPECT_EQ(r.status, status) << target << " " << r.body;
    const auto b = json::parse(r.body);
    return b.contains("error") ? b["error"] : json("no error");
  };
  for (const std::string tail : {"report.json", "report.html", "report.csv"}) {
    const auto e = error("/api/v1/rigs/rig-a/runs/99/" + tail, 404);
    EXPECT_EQ(e.value("field", ""), "id") << tail;
    EXPECT_EQ(e.value("message", ""), "run 99 of rig 'rig-a' does not exist") << tail;
    EXPECT_EQ(error("/api/v1/rigs/rig-z/runs/1/" + tail, 404).value("field", ""), "rig") << tail;
    EXPECT_EQ(error("/api/v1/rigs/rig-a/runs/1/" + tail + "?colour=red", 400).value("field", ""), "colour")
        << tail;
    EXPECT_EQ(error("/api/v1/rigs/bad%20rig/runs/1/" + tail, 400).value("field", ""), "rig") << tail;
  }
  EXPECT_EQ(error("/api/v1/rigs/rig-a/runs/1/report.json?stream=0", 400).value("field", ""), "stream");
  EXPECT_EQ(error("/api/v1/rigs/rig-a/runs/1/report.csv?stream=-1", 400).value("field", ""), "stream");
  EXPECT_EQ(error("/api/v1/rigs/rig-a/runs/1/report.csv?stream=x", 400).value("field", ""), "stream");
}

}  // namespace
}  // namespace fogrig::lab_api::reports_test
