// Plan::from_json on the inputs fuzz_plan_json found (fuzz/corpus/fuzz_plan_json/regress_*):
// each was accepted into a plan that did not survive its own JSON round trip, or hit undefined
// behaviour (a double cast to an integer it does not fit). Each must now be a PlanError naming
// the field — and the plans near them must still be accepted and round-trip.
#include "procedures/plan.hpp"

#include <gtest/gtest.h>

#include <string>

namespace fogrig::procedures {
namespace {

using nlohmann::json;

// The field of the PlanError that parsing `text` throws ("" if it does not throw).
std::string field_of(const std::string& text) {
  try {
    Plan::from_json(json::parse(text));
  } catch (const PlanError& e) {
    return e.field();
  }
  return "";
}

void expect_round_trip(const std::string& text) {
  const Plan p = Plan::from_json(json::parse(text));
  const Plan q = Plan::from_json(json::parse(p.to_json().dump()));
  EXPECT_EQ(q.to_json(), p.to_json()) << text;
  EXPECT_EQ(q.duration_s(), p.duration_s()) << text;
}

const std::string kWait = R"({"id":"a","type":"wait","duration_s":1})";

TEST(PlanJson, VersionMustBeASmallInteger) {
  // 1e300 was cast to int (undefined behaviour).
  EXPECT_EQ(field_of(R"({"version": 1e300, "steps": [)" + kWait + "]}"), "version");
  EXPECT_EQ(field_of(R"({"version": 1.5, "steps": [)" + kWait + "]}"), "version");
  EXPECT_EQ(field_of(R"({"version": 0, "steps": [)" + kWait + "]}"), "version");
  EXPECT_EQ(Plan::from_json(json::parse(R"({"version": 3, "steps": [)" + kWait + "]}")).version, 3);
}

TEST(PlanJson, AcquireDurationGivesAtLeastOneAndBoundedSamples) {
  // 1e-9 s gave 0 samples: accepted, and its own JSON ("samples": 0) then refused.
  EXPECT_EQ(field_of(R"({"steps": [{"id":"a","type":"acquire","label":"x","duration_s":1e-9}]})"),
            "steps[0].duration_s");
  // 1e300 s × 200 Hz was cast to int64 (undefined behaviour).
  EXPECT_EQ(field_of(R"({"steps": [{"id":"a","type":"acquire","label":"x","duration_s":1e300}]})"),
            "steps[0].duration_s");
  EXPECT_EQ(
      field_of(R"({"rate_hz": 1e300, "steps": [{"id":"a","type":"acquire","label":"x","duration_s":1}]})"),
      "rate_hz");
  const Plan p = Plan::from_json(
      json::parse(R"({"steps": [{"id":"a","type":"acquire","label":"x","duration_s":0.004}]})"));
  EXPECT_EQ(p.steps[0].samples, 1);  // 0.8 samples rounds to one
  expect_round_trip(R"({"steps": [{"id":"a","type":"acquire","label":"x","duration_s":2.5}]})");
}

TEST(PlanJson, AcquireTakesNoExpectedSeconds) {
  // expected_s on an acquire step counted in the duration but to_json() dropped it, so the plan
  // stored with a run had another duration than the one that ran.
  EXPECT_EQ(field_of(R"({"steps": [{"id":"a","type":"acquire","label":"x","samples":5,"expected_s":7}]})"),
            "steps[0].expected_s");
  expect_round_trip(
      R"({"steps": [{"id":"a","type":"turntable","mode":"position","position_deg":90,"expected_s":7}]})");
}

TEST(PlanJson, AxisIsCheckedBeforeNarrowing) {
  // 4294967297 was read as int: axis 1.
  EXPECT_EQ(field_of(R"({"steps": [{"id":"a","type":"turntable","axis":4294967297,"mode":"stop"}]})"),
            "steps[0].axis");
  EXPECT_EQ(field_of(R"({"steps": [{"id":"a","type":"acquire","label":"x","samples":0,
                        "motion":{"axis":-4294967295,"move_by_deg":10,"rate_dps":1}}]})"),
            "steps[0].motion.axis");
  EXPECT_EQ(
      Plan::from_json(json::parse(R"({"steps": [{"id":"a","type":"turntable","axis":3,"mode":"stop"}]})"))
          .steps[0]
          .table.axis,
      3);
}

TEST(PlanJson, ThePlannedDurationMustBeFinite) {
  std::string steps;
  for (int i = 0; i < 4; ++i)
    steps += std::string(i ? "," : "") + R"({"id":"s)" + std::to_string(i) +
             R"(","type":"acquire","label":"x","samples":0,"motion":{"move_by_deg":720,"rate_dps":1e-306}})";
  EXPECT_EQ(field_of(R"({"steps": [)" + steps + "]}"), "steps");
}

TEST(PlanJson, AnEmptyUnknownKeyIsNamed) {
  // {"": {}} was a PlanError with an empty field.
  EXPECT_EQ(field_of(R"({"procedurup":"main","id":"s12","kind":"static","": {}})"), "\"\"");
  EXPECT_EQ(field_of(R"({"steps": [{"id":"a","type":"wait","duration_s":1,"":1}]})"), "steps[0].\"\"");
}

}  // namespace
}  // namespace fogrig::procedures
