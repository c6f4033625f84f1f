#include "certificate/format.hpp"

#include <gtest/gtest.h>

namespace fogrig::certificate {
namespace {

using nlohmann::json;

TEST(Format, UncertaintyTwoSignificantDigitsEstimateToTheSamePlace) {
  const auto f = format_result({{"estimate", 0.123456},
                                {"expanded_uncertainty", 0.0123},
                                {"lower_limit", nullptr},
                                {"upper_limit", 0.5},
                                {"verdict", "conditional_pass"},
                                {"probability_of_conformance", 0.9871}});
  EXPECT_EQ(f.estimate, "0.123");
  EXPECT_EQ(f.uncertainty, "0.012");
  EXPECT_EQ(f.lower, "\u2014");
  EXPECT_EQ(f.upper, "0.5");
  EXPECT_EQ(f.probability, "98.7 %");
  EXPECT_EQ(f.verdict, "CONDITIONAL PASS");
  EXPECT_EQ(
      format_result({{"estimate", 1234.5}, {"expanded_uncertainty", 12.3}, {"verdict", "fail"}}).estimate,
      "1234");
  EXPECT_EQ(
      format_result({{"estimate", -0.0001}, {"expanded_uncertainty", 0.5}, {"verdict", "pass"}}).estimate,
      "0.00");
  EXPECT_EQ(
      format_result({{"estimate", 3.14159}, {"expanded_uncertainty", nullptr}, {"verdict", "pass"}}).estimate,
      "3.14159");
  EXPECT_EQ(uncertainty_decimals(0.95), 2);
  EXPECT_EQ(uncertainty_decimals(1.0), 1);
  EXPECT_EQ(uncertainty_decimals(10.0), 0);
}

TEST(Format, PlotGroupsBySameUnitInChunks) {
  json r = json::array();
  for (int i = 0; i < 11; ++i) r.push_back({{"estimate", i}, {"unit", i % 2 ? "ppm" : "deg/h"}});
  r.push_back({{"estimate", nullptr}, {"unit", "ppm"}, {"verdict", "error"}});
  const auto g = plot_groups(r, 4);
  ASSERT_EQ(g.size(), 4u);  // deg/h: 6 results → 4 + 2; ppm: 5 with an estimate → 4 + 1
  EXPECT_EQ(g[0].unit, "deg/h");
  EXPECT_EQ(g[0].rows, (std::vector<std::size_t>{0, 2, 4, 6}));
  EXPECT_EQ(g[1].rows, (std::vector<std::size_t>{8, 10}));
  EXPECT_EQ(g[3].rows, (std::vector<std::size_t>{9}));
  const auto [lo, hi] = plot_range(
      json::array({{{"estimate", 1.0}, {"expanded_uncertainty", 0.5}, {"upper_limit", 3.0}}}), {0});
  EXPECT_NEAR(lo, 0.5 - 0.2, 1e-12);
  EXPECT_NEAR(hi, 3.0 + 0.2, 1e-12);
}

TEST(Format, SiteAndConditions) {
  EXPECT_EQ(
      site_text({{"name", "Lab"}, {"latitude_deg", -43.5}, {"longitude_deg", 1.25}, {"elevation_m", 150.0}}),
      "Lab (43.5000\u00b0 S, 1.2500\u00b0 E, 150 m)");
  EXPECT_EQ(conditions_text({{"unit_temp_min_c", 24.75}, {"unit_temp_max_c", 25.5}, {"ambient_c", 22.0}}),
            "unit temperature 24.75 to 25.50 \u00b0C, ambient_c 22");
}

}  // namespace
}  // namespace fogrig::certificate
