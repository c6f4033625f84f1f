#include "acceptance/spec.hpp"

#include <gtest/gtest.h>

#include <filesystem>
#include <string>

#include "core/sha256.hpp"

namespace fogrig::acceptance {
namespace {

using nlohmann::json;

json minimal() {
  return json::parse(R"({
    "name": "t", "version": "1", "part_numbers": ["PN-1"], "procedures": ["multiposition", "rate-ladder"],
    "decision_rule": "ilac-g8",
    "requirements": [{"id": "bias", "parameter": "bias_g*", "unit": "deg/h", "max_abs": 2}]
  })");
}

// The SpecError's path for the sheet, "" when it parses.
std::string error_path(const json& j, std::string* message = nullptr) {
  try {
    parse_spec(j.dump());
  } catch (const SpecError& e) {
    if (message) *message = e.what();
    return e.path();
  }
  return "";
}

TEST(Spec, ParsesAMinimalSheetAndExpandsThePattern) {
  const Spec s = parse_spec(minimal().dump());
  EXPECT_EQ(s.name, "t");
  EXPECT_EQ(s.decision_rule, DecisionRule::ilac_g8);
  EXPECT_DOUBLE_EQ(s.coverage_factor, 2.0);
  EXPECT_FALSE(s.conditional_pass_counts);
  EXPECT_EQ(s.policy, Policy::measure_all);
  ASSERT_EQ(s.requirements.size(), 1u);
  const auto& r = s.requirements[0];
  ASSERT_EQ(r.targets.size(), 4u);
  for (int g = 1; g <= 4; ++g) {
    EXPECT_EQ(r.targets[g - 1].parameter, "bias_g" + std::to_string(g));
    EXPECT_EQ(r.targets[g - 1].pipelines, std::vector<std::string>{"multiposition"});
  }
  EXPECT_DOUBLE_EQ(r.lower_limit(), -2.0);
  EXPECT_DOUBLE_EQ(r.upper_limit(), 2.0);
}

TEST(Spec, PatternExpansionFollowsScopeAndGyros) {
  json j = minimal();
  j["procedures"] = {"ground-calibration", "rate-ladder"};
  j["requirements"] = json::parse(R"([
    {"id": "sf", "parameter": "sf_g*", "unit": "ppm", "max_abs": 1000},
    {"id": "axes", "parameter": "d??", "unit": "arcmin", "max_abs": 10},
    {"id": "d4", "parameter": "d4?", "procedure": "rate-ladder", "unit": "arcsec", "max_abs": 600}
  ])");
  const Spec s = parse_spec(j.dump());
  const auto& sf = s.requirements[0].targets;
  ASSERT_EQ(sf.size(), 4u);  // sf_g1..4, not sf_asym_g1
  EXPECT_EQ((sf[0].pipelines), (std::vector<std::string>{"ground-calibration", "rate-ladder"}));
  EXPECT_EQ(s.requirements[1].targets.size(), 8u);
  ASSERT_EQ(s.requirements[2].targets.size(), 2u);
  EXPECT_EQ(s.requirements[2].targets[0].parameter, "d42");
  EXPECT_EQ(s.requirements[2].targets[0].pipelines, std::vector<std::string>{"rate-ladder"});
  j["gyros"] = 3;  // the launch-vehicle unit: no skew gyro, so no d42/d43
  EXPECT_THROW(parse_spec(j.dump()), SpecError);
  j["requirements"].erase(2);
  const Spec three = parse_spec(j.dump());
  EXPECT_EQ(three.requirements[0].targets.size(), 3u);
  EXPECT_EQ(three.requirements[1].targets.size(), 6u);
}

TEST(Spec, ErrorsNameTheField) {
  std::string msg;
  struct Case {
    std::function<void(json&)> edit;
    std::string path;
  };
  const std::vector<Case> cases = {
      {[](json& j) { j.erase("name"); }, "name"},
      {[](json& j) { j["name"] = 3; }, "name"},
      {[](json& j) { j["colour"] = "red"; }, "colour"},
      {[](json& j) { j["part_numbers"] = json::array(); }, "part_numbers"},
      {[](json& j) {
         j["part_numbers"] = {"A", 7};
       },
       "part_numbers[1]"},
      {[](json& j) {
         j["procedures"] = {"multiposition", "tea"};
       },
       "procedures[1]"},
      {[](json& j) { j["decision_rule"] = "lenient"; }, "decision_rule"},
      {[](json& j) { j.erase("decision_rule"); }, "decision_rule"},
      {[](json& j) { j["coverage_factor"] = 0; }, "coverage_factor"},
      {[](json& j) { j["coverage_factor"] = "2"; }, "coverage_factor"},
      {[](json& j) { j["policy"] = "sometimes"; }, "policy"},
      {[](json& j) { j["gyros"] = 5; }, "gyros"},
      {[](json& j) { j["requirements"] = json::array(); }, "requirements"},
      {[](json& j) { j["requirements"][0]["unit"] = "ppm"; }, "requirements[0].unit"},
      {[](json& j) { j["requirements"][0]["unit"] = "deg/fortnight"; }, "requirements[0].unit"},
      {[](json& j) { j["requirements"][0]["parameter"] = "bias_x*"; }, "requirements[0].parameter"},
      {[](json& j) { j["requirements"][0]["parameter"] = "N_g*"; },
       "requirements[0].parameter"},  // not in scope
      {[](json& j) { j["requirements"][0]["max_abs"] = -1; }, "requirements[0].max_abs"},
      {[](json& j) { j["requirements"][0]["max"] = 1; }, "requirements[0].max_abs"},
      {[](json& j) { j["requirements"][0].erase("max_abs"); }, "requirements[0]"},
      {[](json& j) { j["requirements"][0]["limit"] = 1; }, "requirements[0].limit"},
      {[](json& j) { j["requirements"][0]["id"] = "a b"; }, "requirements[0].id"},
      {[](json& j) { j["requirements"][0]["procedure"] = "noise"; }, "requirements[0].procedure"},
      {[](json& j) { j["requirements"][0]["min_runs"] = 3; }, "requirements[0].min_runs"},
      {[](json& j) { j["requirements"][0]["kind"] = "vibes"; }, "requirements[0].kind"},
      {[](json& j) {
         j["requirements"][0].erase("max_abs");
         j["requirements"][0]["min"] = 2;
         j["requirements"][0]["max"] = 1;
       },
       "requirements[0].min"},
      {[](json& j) { j["requirements"].push_back(j["requirements"][0]); }, "requirements[1].id"},
      {[](json& j) { j["conditional_pass_counts"] = 1; }, "conditional_pass_counts"},
      {[](json& j) {
         j["decision_rule"] = "guarded";
         j["conditional_pass_counts"] = true;
       },
       "conditional_pass_counts"},
  };
  for (std::size_t i = 0; i < cases.size(); ++i) {
    json j = minimal();
    cases[i].edit(j);
    EXPECT_EQ(error_path(j, &msg), cases[i].path) << "case " << i << ": " << msg;
    EXPECT_NE(msg.find(cases[i].path), std::string::npos) << msg;
  }
  // Not JSON, not an object.
  EXPECT_THROW(parse_spec("{"), SpecError);
  EXPECT_THROW(parse_spec("[]"), SpecError);
  // The wrong-unit message names both units and the parameter.
  json j = minimal();
  j["requirements"][0]["unit"] = "arcsec";
  error_path(j, &msg);
  EXPECT_NE(msg.find("'arcsec' (angle)"), std::string::npos) << msg;
  EXPECT_NE(msg.find("bias_g1"), std::string::npos) << msg;
  EXPECT_NE(msg.find("'deg/h' (angular rate)"), std::string::npos) << msg;
}

TEST(Spec, HashesTheExactBytes) {
  const std::string a = minimal().dump(), b = minimal().dump(2);
  EXPECT_EQ(parse_spec(a).sha256, core::sha256_hex(a));
  EXPECT_NE(parse_spec(a).sha256, parse_spec(b).sha256);  // same content, other bytes
}

TEST(Spec, ShippedSheetsParse) {
  const std::filesystem::path dir = std::filesystem::path(FOGRIG_SOURCE_DIR) / "specs";
  int n = 0;
  for (const auto& f : std::filesystem::directory_iterator(dir)) {
    if (f.path().extension() != ".json") continue;
    ++n;
    EXPECT_NO_THROW(load_spec(f.path().string())) << f.path();
  }
  EXPECT_GE(n, 2);
  const Spec s = load_spec((dir / "space-4fog-ieee952.json").string());
  std::size_t targets = 0;
  for (const auto& r : s.requirements) targets += r.targets.size();
  // 4 bias + 4 sf + 4 asym + 4 N + 4 B + 8 angles + 2 magnetic + 4 + 4 thermal.
  EXPECT_EQ(targets, 38u);
  EXPECT_THROW(load_spec((dir / "no-such-sheet.json").string()), SpecError);
}

}  // namespace
}  // namespace fogrig::acceptance
