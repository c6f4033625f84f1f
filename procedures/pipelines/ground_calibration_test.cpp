#include "procedures/pipelines/ground_calibration.hpp"

#include <gtest/gtest.h>

#include <map>

#include "procedures/pipelines/testing/synthetic.hpp"

namespace fogrig::pipelines {
namespace {

using nlohmann::json;

std::vector<std::int64_t> ids(const GroundPlan& p, GroundPart part) { return p[part].segments; }

TEST(GroundCalibration, PlanByTheMarkedParts) {
  const std::vector<GroundSegment> segs = {
      {1, "pos1", "static", {{"part", "multiposition"}, {"setup", "Z"}, {"azimuth_deg", 0.0}}},
      {2, "pos2", "static", {{"part", "multiposition"}, {"setup", "Z"}, {"azimuth_deg", 90.0}}},
      {3, "m1s", "static", {{"part", "axes-m1"}, {"setup", "X"}}},
      {4, "m1t", "turn", {{"part", "axes-m1"}, {"setup", "X"}, {"turn_deg", 360.0}}},
      {5, "r+", "rate", {{"part", "rate-ladder"}, {"rate_dps", 5.0}}},
      {6, "r-", "rate", {{"part", "rate-ladder"}, {"rate_dps", -10.0}}},
      {7, "hold", "hold", {{"part", "thermal"}, {"temp_level_c", 10.0}, {"grad_level_c_per_min", -0.25}}},
      {8, "ramp", "ramp", {{"part", "thermal"}, {"temp_level_c", 20.0}, {"grad_level_c_per_min", 0.5}}},
      {9, "mag", "static", {{"part", "magnetic"}, {"shield", false}}},
      {10, "noise", "static", {{"part", "noise"}}},
  };
  const GroundPlan p = plan_ground_calibration(segs);
  EXPECT_TRUE(p.marked_parts);
  EXPECT_EQ(ids(p, GroundPart::statics), (std::vector<std::int64_t>{1, 2}));
  EXPECT_EQ(ids(p, GroundPart::other_statics), (std::vector<std::int64_t>{3, 9, 10}));
  EXPECT_EQ(ids(p, GroundPart::motion), (std::vector<std::int64_t>{3, 4}));
  EXPECT_EQ(ids(p, GroundPart::rates), (std::vector<std::int64_t>{5, 6}));
  EXPECT_EQ(ids(p, GroundPart::thermal), (std::vector<std::int64_t>{7, 8}));
  EXPECT_EQ(ids(p, GroundPart::magnetic), (std::vector<std::int64_t>{9}));
  EXPECT_EQ(ids(p, GroundPart::noise), (std::vector<std::int64_t>{10}));
  // Only the parts with turns or rates need the sample indices (to fill gaps); temperatures
  // only the bias statics and the thermal cells.
  EXPECT_TRUE(p[GroundPart::motion].indices);
  EXPECT_TRUE(p[GroundPart::rates].indices);
  EXPECT_FALSE(p[GroundPart::statics].indices);
  EXPECT_FALSE(p[GroundPart::thermal].indices);
  EXPECT_TRUE(p[GroundPart::statics].temperatures);
  EXPECT_TRUE(p[GroundPart::thermal].temperatures);
  EXPECT_FALSE(p[GroundPart::other_statics].temperatures);
  EXPECT_FALSE(p[GroundPart::noise].temperatures);
  EXPECT_EQ(p.max_rate_dps, 10.0);
  EXPECT_EQ(p.grad_min_c_per_min, -0.25);
  EXPECT_EQ(p.grad_max_c_per_min, 0.5);
}

TEST(GroundCalibration, PlanByKindPrefersTheShieldedStatics) {
  const std::vector<GroundSegment> segs = {
      {1, "open", "static", {{"shield", false}}},
      {2, "shielded", "static", {{"shield", true}}},
      {3, "turn", "turn", json::object()},
      {4, "rate", "rate", {{"rate_dps", 2.0}}},
      {5, "cell", "static", {{"temp_level_c", 30.0}, {"grad_level_c_per_min", 0.0}}},
  };
  const GroundPlan p = plan_ground_calibration(segs);
  EXPECT_FALSE(p.marked_parts);
  EXPECT_EQ(ids(p, GroundPart::statics), (std::vector<std::int64_t>{2}));
  EXPECT_EQ(ids(p, GroundPart::other_statics), (std::vector<std::int64_t>{1}));
  EXPECT_EQ(ids(p, GroundPart::motion), (std::vector<std::int64_t>{2, 3}));
  EXPECT_EQ(ids(p, GroundPart::rates), (std::vector<std::int64_t>{4}));
  EXPECT_EQ(ids(p, GroundPart::thermal), (std::vector<std::int64_t>{5}));
  EXPECT_EQ(ids(p, GroundPart::magnetic), (std::vector<std::int64_t>{1, 2}));
  EXPECT_TRUE(ids(p, GroundPart::noise).empty());
  EXPECT_EQ(p.grad_min_c_per_min, -0.05);  // the default band when the cells are inside it
  EXPECT_EQ(p.grad_max_c_per_min, 0.05);
}

TEST(GroundCalibration, BadConditionsNameTheSegment) {
  const std::vector<GroundSegment> segs = {{1, "pos_Z0", "static", {{"setup", "W"}}}};
  try {
    plan_ground_calibration(segs);
    FAIL() << "no error";
  } catch (const std::invalid_argument& e) {
    EXPECT_NE(std::string(e.what()).find("segment 'pos_Z0'"), std::string::npos) << e.what();
  }
}

TEST(GroundCalibration, LoadsOnePartAtATimeInPipelineOrder) {
  SyntheticConfig c;
  c.seed = 11;
  c.noise = false;
  SyntheticRig rig(c);
  // Twelve positions (their conditions say shield: false, so the magnetic part takes them too)
  // and the turns of method 1; no rates, cells or noise part.
  std::map<std::int64_t, SegmentData> store;
  std::vector<GroundSegment> segs;
  std::int64_t id = 0;
  auto add = [&](SegmentData s) {
    segs.push_back({++id, s.label, s.kind, s.conditions.to_json()});
    store.emplace(id, std::move(s));
  };
  for (pipelines::Setup s : {pipelines::Setup::z_up, pipelines::Setup::x_up, pipelines::Setup::y_up}) {
    for (double az : {0.0, 90.0, 180.0, 270.0})
      add(rig.static_segment("pos_" + std::string(to_string(s)) + std::to_string(int(az)), s, az, 20.0));
    add(rig.motion_segment("turn_" + std::string(to_string(s)), "turn", s, 0.0, 10.0, 360.0));
  }
  const GroundPlan plan = plan_ground_calibration(segs);
  GroundCalibrationInput in;
  in.run = 3;
  in.site = c.site;
  in.rate_hz = c.rate_hz;
  in.gyro_names = {"g1", "g2", "g3", "g4"};
  in.temp_range_c = std::make_pair(24.5, 25.5);
  std::vector<GroundPart> asked;
  auto load = [&](GroundPart part, const GroundPartPlan& p) {
    asked.push_back(part);
    RunData d;
    for (std::int64_t k : p.segments) d.segments.push_back(store.at(k));
    return d;
  };
  std::vector<std::string> annotated;
  auto annotate = [&](const std::string& name, Result&, const RunData& data) {
    annotated.push_back(name);
    EXPECT_FALSE(data.segments.empty()) << name;
  };
  const GroundCalibration gc = run_ground_calibration(in, plan, load, annotate);
  // Empty parts are never asked for; each part once, in the pipelines' order.
  EXPECT_EQ(asked, (std::vector<GroundPart>{GroundPart::statics, GroundPart::motion, GroundPart::magnetic}));
  ASSERT_FALSE(annotated.empty());
  EXPECT_EQ(annotated.front(), "multiposition");
  for (const auto& name : annotated) EXPECT_TRUE(gc.result.diagnostics["pipelines"].contains(name)) << name;
  EXPECT_TRUE(gc.result.diagnostics["pipelines"].contains("multiposition"));
  EXPECT_TRUE(gc.result.diagnostics["skipped"].contains("rate-ladder"));
  EXPECT_TRUE(gc.result.diagnostics["skipped"].contains("thermal"));
  ASSERT_EQ(gc.calibration.gyros.size(), 4u);
  for (int g = 1; g <= 4; ++g) {
    const Parameter* b = gc.result.find("bias_g" + std::to_string(g));
    ASSERT_NE(b, nullptr);
    EXPECT_EQ(gc.calibration.gyros[g - 1].bias_dph, b->estimate);  // no drift model to refer it by
    EXPECT_EQ(gc.calibration.gyros[g - 1].name, "g" + std::to_string(g));
  }
  EXPECT_EQ(gc.calibration.temp_range_c, in.temp_range_c);
  EXPECT_EQ(gc.calibration.max_rate_dps, 10.0);                      // no rate segment: the default
  EXPECT_FALSE(gc.result.diagnostics.contains("accuracy_summary"));  // not simulated

  // Without bias statics the run is refused, naming it.
  const std::vector<GroundSegment> turns_only = {segs[4]};
  EXPECT_THROW(run_ground_calibration(in, plan_ground_calibration(turns_only), load), std::invalid_argument);
}

}  // namespace
}  // namespace fogrig::pipelines
