#include "acceptance/fleet.hpp"

#include <gtest/gtest.h>

#include <cmath>
#include <random>

namespace fogrig::acceptance {
namespace {

using nlohmann::json;

FleetTarget target_of(const std::vector<double>& values, std::optional<double> u,
                      std::optional<double> lower = -10.0, std::optional<double> upper = 10.0) {
  FleetTarget t{"scale_factor", "sf_g1", "ppm", lower, upper, {}};
  for (std::size_t i = 0; i < values.size(); ++i)
    t.points.push_back({"SN" + std::to_string(i), static_cast<std::int64_t>(i + 1),
                        "2026-12-20T10:00:0" + std::to_string(i) + "Z", values[i], u});
  return t;
}

TEST(Fleet, FiguresOfAKnownSet) {
  const auto s = fleet_stats(target_of({1, 2, 3, 4, 5}, 0.5));
  ASSERT_EQ(s.count, 5u);
  ASSERT_TRUE(s.mean && s.std_dev && s.net_std_dev && s.cpk && s.chart && s.rms_std_error);
  const double sd = std::sqrt(2.5);
  EXPECT_DOUBLE_EQ(s.mean->value, 3.0);
  EXPECT_NEAR(s.mean->std_error, sd / std::sqrt(5.0), 1e-12);
  EXPECT_NEAR(s.std_dev->value, sd, 1e-12);
  EXPECT_NEAR(s.std_dev->std_error, sd / std::sqrt(8.0), 1e-12);
  EXPECT_NEAR(*s.rms_std_error, 0.5, 1e-12);
  EXPECT_NEAR(s.net_std_dev->value, 1.5, 1e-12);                                   // √(2.5 − 0.25)
  EXPECT_NEAR(s.net_std_dev->std_error, 2.5 * std::sqrt(2.0 / 4.0) / 3.0, 1e-12);  // s²√(2/(n−1))/(2σ)
  EXPECT_NEAR(s.cpk->value, 7.0 / 4.5, 1e-12);                                     // (10 − 3)/(3·1.5)
  const double rel = (2.5 * std::sqrt(0.5) / 3.0) / 1.5;
  EXPECT_NEAR(s.cpk->std_error, std::sqrt(2.5 / (45.0 * 2.25) + (7.0 / 4.5) * (7.0 / 4.5) * rel * rel),
              1e-12);
  EXPECT_DOUBLE_EQ(s.chart->mr_bar, 1.0);
  EXPECT_DOUBLE_EQ(s.chart->upper, 3.0 + 2.66);
  EXPECT_DOUBLE_EQ(s.chart->mr_upper, 3.267);
  EXPECT_TRUE(s.chart->out_of_control.empty());
  EXPECT_TRUE(s.notes.empty());
}

TEST(Fleet, WithoutMeasurementUncertaintyCpkErrorIsBissells) {
  const auto s = fleet_stats(target_of({1, 2, 3, 4, 5}, 0.0));
  ASSERT_TRUE(s.cpk);
  EXPECT_NEAR(s.net_std_dev->value, std::sqrt(2.5), 1e-12);
  const double cpk = 7.0 / (3.0 * std::sqrt(2.5));
  EXPECT_NEAR(s.cpk->value, cpk, 1e-12);
  EXPECT_NEAR(s.cpk->std_error, std::sqrt(1.0 / 45.0 + cpk * cpk / 8.0), 1e-12);
}

TEST(Fleet, OneSidedLimitAndAnOutOfControlUnit) {
  const auto s = fleet_stats(target_of({0, 0.1, -0.1, 0.05, 5}, 0.01, std::nullopt, 8.0));
  ASSERT_TRUE(s.cpk && s.chart);
  EXPECT_NEAR(s.cpk->value, (8.0 - s.mean->value) / (3.0 * s.net_std_dev->value), 1e-12);
  EXPECT_EQ(s.chart->out_of_control, std::vector<std::size_t>{4});
}

TEST(Fleet, SpreadWithinTheUncertaintyHasNoNetDeviationNorCpk) {
  const auto s = fleet_stats(target_of({1.0, 1.1, 0.9}, 1.0));
  EXPECT_TRUE(s.std_dev);
  EXPECT_FALSE(s.net_std_dev);
  EXPECT_FALSE(s.cpk);
  ASSERT_EQ(s.notes.size(), 1u);
  EXPECT_NE(s.notes[0].find("within the measurements' uncertainty"), std::string::npos);
}

TEST(Fleet, MissingStandardErrorOrLimitsOrUnitsAreNamed) {
  auto t = target_of({1, 2, 3}, 0.1);
  t.points[1].std_error.reset();
  auto s = fleet_stats(t);
  EXPECT_FALSE(s.rms_std_error);
  EXPECT_FALSE(s.net_std_dev);
  EXPECT_NE(s.notes.at(0).find("no standard error"), std::string::npos);

  s = fleet_stats(target_of({1, 2, 3}, 0.1, std::nullopt, std::nullopt));
  EXPECT_TRUE(s.net_std_dev);
  EXPECT_FALSE(s.cpk);
  EXPECT_NE(s.notes.at(0).find("no limit"), std::string::npos);

  s = fleet_stats(target_of({4.0}, 0.3));
  ASSERT_TRUE(s.mean);
  EXPECT_DOUBLE_EQ(s.mean->std_error, 0.3);
  EXPECT_FALSE(s.std_dev || s.chart || s.cpk);

  s = fleet_stats(target_of({}, 0.3));
  EXPECT_EQ(s.count, 0u);
  EXPECT_FALSE(s.mean);
}

// Simulated fleets: units of true spread σ = 1 about 0, each measured with u = 0.5, limits ±4
// (true Cpk 4/3). The stated standard errors must cover the truth about as often as a normal
// 95 % interval should (small-sample bias and the approximations allow a few points either way).
TEST(Fleet, StandardErrorsCoverTheTruthOnSimulatedFleets) {
  std::mt19937_64 rng(20261220);
  std::normal_distribution<double> unit(0.0, 1.0), meas(0.0, 0.5);
  const int trials = 2000, n = 25;
  int mean_in = 0, net_in = 0, cpk_in = 0, net_defined = 0;
  double net_sum = 0.0;
  for (int k = 0; k < trials; ++k) {
    std::vector<double> v;
    for (int i = 0; i < n; ++i) v.push_back(unit(rng) + meas(rng));
    const auto s = fleet_stats(target_of(v, 0.5, -4.0, 4.0));
    if (std::abs(s.mean->value) <= 1.96 * s.mean->std_error) ++mean_in;
    if (!s.net_std_dev) continue;
    ++net_defined;
    net_sum += s.net_std_dev->value;
    if (std::abs(s.net_std_dev->value - 1.0) <= 1.96 * s.net_std_dev->std_error) ++net_in;
    if (std::abs(s.cpk->value - 4.0 / 3.0) <= 1.96 * s.cpk->std_error) ++cpk_in;
  }
  const double mean_cov = double(mean_in) / trials, net_cov = double(net_in) / net_defined,
               cpk_cov = double(cpk_in) / net_defined;
  std::printf("coverage of 95 %% intervals: mean %.3f, net sd %.3f, cpk %.3f; mean net sd %.4f (truth 1)\n",
              mean_cov, net_cov, cpk_cov, net_sum / net_defined);
  EXPECT_EQ(net_defined, trials);
  EXPECT_NEAR(mean_cov, 0.95, 0.025);
  EXPECT_NEAR(net_cov, 0.95, 0.03);
  EXPECT_NEAR(cpk_cov, 0.95, 0.03);
  EXPECT_NEAR(net_sum / net_defined, 1.0, 0.03);
}

json record_with(const std::vector<json>& measurements) { return {{"measurements", measurements}}; }

json measurement(const std::string& req, const std::string& par, double est, double u) {
  return {{"requirement", req}, {"parameter", par},       {"estimate", est},      {"std_error", u},
          {"unit", "ppm"},      {"lower_limit", -1000.0}, {"upper_limit", 1000.0}};
}

TEST(Fleet, TargetsTakeEachUnitsNewestJudgement) {
  std::vector<StoredAcceptance> acc{
      {"SN1", 1, "2026-12-01T00:00:00Z",
       record_with({measurement("sf", "sf_g1", 10, 1), measurement("bias", "bias_g1", 0.1, 0.01)})},
      {"SN2", 2, "2026-12-02T00:00:00Z", record_with({measurement("sf", "sf_g1", 20, 1)})},
      {"SN1", 3, "2026-12-03T00:00:00Z", record_with({measurement("sf", "sf_g1", 30, 1)})},
      {"SN3", 4, "2026-12-04T00:00:00Z",
       record_with({{{"requirement", "sf"}, {"parameter", "sf_g1"}, {"estimate", nullptr}}})},  // no value
  };
  const auto all = fleet_targets(acc);
  ASSERT_EQ(all.size(), 2u);
  EXPECT_EQ(all[0].requirement, "bias");
  const auto& sf = all[1];
  EXPECT_EQ(sf.parameter, "sf_g1");
  EXPECT_EQ(sf.unit, "ppm");
  EXPECT_EQ(sf.upper_limit, 1000.0);
  ASSERT_EQ(sf.points.size(), 2u);  // SN1's newest (30) and SN2 (20), in acceptance order
  EXPECT_EQ(sf.points[0].serial, "SN2");
  EXPECT_EQ(sf.points[1].estimate, 30.0);
  EXPECT_EQ(fleet_targets(acc, "sf").size(), 1u);

  acc.push_back({"SN4", 5, "2026-12-05T00:00:00Z", json::object()});
  try {
    fleet_targets(acc);
    FAIL();
  } catch (const std::invalid_argument& e) {
    EXPECT_NE(std::string(e.what()).find("acceptance 5"), std::string::npos);
  }
}

TEST(Fleet, JsonHasEveryFigure) {
  const auto j = to_json(fleet_stats(target_of({1, 2, 3, 4, 5}, 0.5)));
  for (const char* k : {"requirement", "parameter", "unit", "lower_limit", "upper_limit", "count", "mean",
                        "std_dev", "rms_std_error", "net_std_dev", "cpk", "chart", "points", "notes"})
    EXPECT_TRUE(j.contains(k)) << k;
  EXPECT_EQ(j["points"].size(), 5u);
  EXPECT_EQ(j["chart"]["moving_ranges"].size(), 4u);
}

}  // namespace
}  // namespace fogrig::acceptance
