#include "acceptance/assess.hpp"

#include <gtest/gtest.h>

#include <cmath>
#include <random>

#include "acceptance/record.hpp"

namespace fogrig::acceptance {
namespace {

using nlohmann::json;
using pipelines::Parameter;
using pipelines::Result;

Spec sheet(const std::string& rule, const json& requirements, const json& extra = json::object()) {
  json j = {{"name", "t"},
            {"version", "1"},
            {"part_numbers", {"PN"}},
            {"procedures", {"multiposition", "rate-ladder"}},
            {"decision_rule", rule},
            {"requirements", requirements}};
  j.update(extra);
  return parse_spec(j.dump());
}

Result result(const std::string& pipeline, const std::vector<Parameter>& ps) {
  Result r;
  r.pipeline = pipeline;
  r.parameters = ps;
  return r;
}

RunInput mp_run(std::int64_t id, const std::vector<double>& bias, double se = 0.01,
                const std::string& status = "completed") {
  std::vector<Parameter> ps;
  for (std::size_t g = 0; g < bias.size(); ++g)
    ps.push_back({"bias_g" + std::to_string(g + 1), "deg/h", bias[g], se, std::nullopt});
  return {id, "multiposition", status, {result("multiposition", ps)}};
}

const json kBias =
    json::parse(R"([{"id": "bias", "parameter": "bias_g*", "unit": "deg/h", "max_abs": 1.0}])");

TEST(Assess, PassesWhenEveryMeasurementPasses) {
  const Spec s = sheet("ilac-g8", kBias);
  const Assessment a = assess(s, {mp_run(1, {0.8, -0.6, 0.45, -0.95}, 0.01)});
  EXPECT_EQ(a.outcome, Outcome::pass);
  ASSERT_EQ(a.measurements.size(), 4u);
  EXPECT_EQ(a.measurements[3].parameter, "bias_g4");
  EXPECT_EQ(a.measurements[3].decision.verdict, Verdict::pass);  // 0.95 + 0.02 ≤ 1
  EXPECT_DOUBLE_EQ(*a.measurements[3].decision.expanded_uncertainty, 0.02);
  EXPECT_EQ(a.measurements[0].runs, std::vector<std::int64_t>{1});
  EXPECT_EQ(a.measurements[0].pipeline, "multiposition");
}

TEST(Assess, ConditionalVerdictsAndWhetherTheyCount) {
  const auto runs = std::vector<RunInput>{mp_run(1, {0.99, 0, 0, 0}, 0.01)};
  Assessment a = assess(sheet("ilac-g8", kBias), runs);
  EXPECT_EQ(a.measurements[0].decision.verdict, Verdict::conditional_pass);
  const double p = *a.measurements[0].decision.probability_of_conformance;
  EXPECT_GT(p, 0.5);
  EXPECT_LT(p, 1.0);
  EXPECT_EQ(a.outcome, Outcome::fail);  // a conditional pass does not count by default
  a = assess(sheet("ilac-g8", kBias, {{"conditional_pass_counts", true}}), runs);
  EXPECT_EQ(a.outcome, Outcome::pass);
  a = assess(sheet("guarded", kBias), runs);
  EXPECT_EQ(a.measurements[0].decision.verdict, Verdict::fail);
  a = assess(sheet("simple", kBias), runs);
  EXPECT_EQ(a.outcome, Outcome::pass);
}

TEST(Assess, ConvertsToTheRequirementsUnit) {
  const Spec s = sheet(
      "simple", json::parse(R"([{"id": "b", "parameter": "bias_g1", "unit": "deg/s", "max_abs": 0.0003}])"));
  const Assessment a = assess(s, {mp_run(1, {0.9})});  // 0.9 °/h = 0.00025 °/s
  ASSERT_EQ(a.measurements.size(), 1u);
  EXPECT_NEAR(a.measurements[0].estimate, 0.00025, 1e-15);
  EXPECT_NEAR(*a.measurements[0].std_error, 0.01 / 3600.0, 1e-15);
  EXPECT_EQ(a.outcome, Outcome::pass);
  // A stored parameter in a unit of another quantity is an error naming it.
  RunInput bad = mp_run(2, {0.9});
  bad.results[0].parameters[0].unit = "ppm";
  const Assessment b = assess(s, {bad});
  EXPECT_EQ(b.outcome, Outcome::error);
  EXPECT_NE(b.errors.at(0).find("bias_g1"), std::string::npos) << b.errors.at(0);
}

TEST(Assess, MissingParameterOrFailedRunIsAnErrorNamingIt) {
  const Spec s = sheet("ilac-g8", kBias);
  Assessment a = assess(s, {mp_run(1, {0.1, 0.1, 0.1})});  // no bias_g4
  EXPECT_EQ(a.outcome, Outcome::error);
  ASSERT_EQ(a.errors.size(), 1u);
  EXPECT_NE(a.errors[0].find("bias_g4 missing"), std::string::npos) << a.errors[0];
  a = assess(s, {mp_run(7, {0.1, 0.1, 0.1, 0.1}, 0.01, "failed")});
  EXPECT_EQ(a.outcome, Outcome::error);
  EXPECT_NE(a.errors[0].find("run 7 is failed"), std::string::npos) << a.errors[0];
  // A definite failure wins over an error.
  a = assess(s, {mp_run(1, {5.0, 0.1, 0.1})});
  EXPECT_EQ(a.outcome, Outcome::fail);
  // No standard error: an error under ilac-g8, decided under simple.
  RunInput no_se = mp_run(1, {0.1, 0.1, 0.1, 0.1});
  no_se.results[0].parameters[2].std_error.reset();
  a = assess(s, {no_se});
  EXPECT_EQ(a.outcome, Outcome::error);
  EXPECT_NE(a.errors[0].find("bias_g3: no standard error"), std::string::npos) << a.errors[0];
  EXPECT_EQ(assess(sheet("simple", kBias), {no_se}).outcome, Outcome::pass);
  // A non-finite estimate.
  RunInput nan = mp_run(1, {0.1, std::nan(""), 0.1, 0.1});
  EXPECT_EQ(assess(sheet("simple", kBias), {nan}).outcome, Outcome::error);
}

TEST(Assess, TheNewestCompletedRunIsRead) {
  const Spec s = sheet("simple", kBias);
  const Assessment a = assess(s, {mp_run(3, {0.5, 0.5, 0.5, 0.5}), mp_run(9, {0.2, 0.2, 0.2, 0.2}),
                                  mp_run(12, {9, 9, 9, 9}, 0.01, "aborted")});
  EXPECT_EQ(a.outcome, Outcome::pass);
  EXPECT_EQ(a.measurements[0].runs, std::vector<std::int64_t>{9});
  EXPECT_DOUBLE_EQ(a.measurements[0].estimate, 0.2);
}

TEST(Assess, PolicyStopsAfterTheFirstFailedRequirement) {
  const json reqs = json::parse(R"([
    {"id": "bias", "parameter": "bias_g*", "unit": "deg/h", "max_abs": 1.0},
    {"id": "sf", "parameter": "sf_g*", "unit": "ppm", "max_abs": 1000}
  ])");
  const auto runs = std::vector<RunInput>{mp_run(1, {5.0, 0.1, 0.1, 0.1})};
  Assessment a = assess(sheet("simple", reqs), runs);
  EXPECT_EQ(a.outcome, Outcome::fail);
  EXPECT_EQ(a.measurements.size(), 8u);  // measure_all: sf measured (and missing: errors)
  a = assess(sheet("simple", reqs, {{"policy", "stop_on_first_fail"}}), runs);
  EXPECT_EQ(a.outcome, Outcome::fail);
  EXPECT_EQ(a.measurements.size(), 4u);  // the failed requirement whole, then stop
  EXPECT_EQ(a.not_assessed, std::vector<std::string>{"sf"});
}

TEST(Assess, TurnOnRepeatability) {
  // s of {1, 2, 3} = 1; SE = 1/√4 = 0.5; net: √(1 − 0.25²) with u = 0.25.
  const Repeatability r = turn_on_repeatability({1, 2, 3}, {0.25, 0.25, 0.25});
  EXPECT_DOUBLE_EQ(r.s, 1.0);
  EXPECT_DOUBLE_EQ(r.s_std_error, 0.5);
  EXPECT_DOUBLE_EQ(*r.net, std::sqrt(1.0 - 0.0625));
  EXPECT_FALSE(turn_on_repeatability({1, 2}, {0.1, std::nullopt}).net);
  EXPECT_DOUBLE_EQ(*turn_on_repeatability({1, 1.001}, {1.0, 1.0}).net, 0.0);  // scatter below the noise

  const json req = json::parse(R"([{"id": "rep", "kind": "turn_on_repeatability", "parameter": "bias_g1",
    "procedure": "multiposition", "unit": "deg/h", "max": 0.1, "min_runs": 3}])");
  const Spec s = sheet("ilac-g8", req);
  std::vector<RunInput> runs = {mp_run(4, {0.80}), mp_run(5, {0.82}), mp_run(6, {0.81})};
  Assessment a = assess(s, runs);
  ASSERT_EQ(a.measurements.size(), 1u);
  const Measurement& m = a.measurements[0];
  EXPECT_NEAR(m.estimate, 0.01, 1e-12);
  EXPECT_NEAR(*m.std_error, 0.01 / 2.0, 1e-12);
  EXPECT_EQ(m.runs, (std::vector<std::int64_t>{4, 5, 6}));
  EXPECT_EQ(m.decision.verdict, Verdict::pass);
  EXPECT_EQ(m.detail["turn_ons"].size(), 3u);
  // Too few runs: an error naming the parameter and the count.
  a = assess(s, {runs[0], runs[1]});
  EXPECT_EQ(a.outcome, Outcome::error);
  EXPECT_NE(a.errors[0].find("needs 3 completed runs"), std::string::npos) << a.errors[0];
  // A large scatter fails.
  runs.push_back(mp_run(8, {1.5}));
  EXPECT_EQ(assess(s, runs).outcome, Outcome::fail);
}

TEST(Assess, RepeatabilityStandardErrorMatchesMonteCarlo) {
  // s/√(2(N−1)) against the spread of s over many draws of N normal values (σ = 1, N = 10).
  std::mt19937_64 rng(1);
  std::normal_distribution<double> nd(0.0, 1.0);
  const int trials = 20000, n = 10;
  double sum = 0, sum2 = 0;
  for (int t = 0; t < trials; ++t) {
    std::vector<double> v(n);
    for (auto& x : v) x = nd(rng);
    const double s = turn_on_repeatability(v, {}).s;
    sum += s, sum2 += s * s;
  }
  const double mean = sum / trials, sd = std::sqrt(sum2 / trials - mean * mean);
  EXPECT_NEAR(sd, 1.0 / std::sqrt(2.0 * (n - 1)), 0.02);  // 0.236 (exact 0.232)
}

TEST(Assess, RecordShape) {
  const Spec s = sheet("ilac-g8", kBias);
  const Assessment a = assess(s, {mp_run(1, {0.8, -0.6, 0.45, -0.95})});
  const json r = make_record(s, {"SN-1", "PN", std::nullopt}, {1}, a, "");
  EXPECT_EQ(r["unit"]["serial"], "SN-1");
  EXPECT_TRUE(r["unit"]["firmware"].is_null());
  EXPECT_EQ(r["spec"]["sha256"], s.sha256);
  EXPECT_EQ(r["outcome"], "pass");
  EXPECT_EQ(r["decision_rule"], "ilac-g8");
  const json& m = r["measurements"][0];
  for (const char* k : {"requirement", "parameter", "estimate", "std_error", "expanded_uncertainty", "unit",
                        "lower_limit", "upper_limit", "verdict", "probability_of_conformance"})
    EXPECT_TRUE(m.contains(k)) << k;
  EXPECT_EQ(m["lower_limit"], -1.0);
  // One-sided: the missing limit is null.
  const Spec one =
      sheet("simple", json::parse(R"([{"id": "b", "parameter": "bias_g1", "unit": "deg/h", "max": 1}])"));
  const json m1 = to_json(assess(one, {mp_run(1, {0.5})}).measurements[0]);
  EXPECT_TRUE(m1["lower_limit"].is_null());
  EXPECT_EQ(m1["upper_limit"], 1.0);
}

}  // namespace
}  // namespace fogrig::acceptance
