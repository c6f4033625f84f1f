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
  EXPECT_EQ(p.steps[0].as<AcquireStep>().samples, 1);  // 0.8 samples rounds to one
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
          .as<TurntableStep>()
          .axis,
      3);
}

TEST(PlanJson, ThePlannedDurationMustBeFinite) {
  std::string steps;
  for (int i = 0; i < 4; ++i)
    steps += std::string(i ? "," : "") + R"({"id":"s)" + std::to_string(i) +
             R"(","type":"acquire","label":"x","samples":0,"motion":{"move_by_deg":720,"rate_dps":1e-306}})";
  EXPECT_EQ(field_of(R"({"steps": [)" + steps + "]}"), "steps");
}

// The plan is read by core's reader: types, unknown keys and ranges in the words of every reader
// (core/json_reader.hpp), the field the path of the value.
TEST(PlanJson, TypesUnknownKeysAndRangesAreNamedAsEveryReaderNamesThem) {
  auto what = [](const std::string& text) {
    try {
      Plan::from_json(json::parse(text));
    } catch (const PlanError& e) {
      return e.field() + " | " + e.what();
    }
    return std::string("no error");
  };
  EXPECT_EQ(what(R"({"steps":[{"id":"a","type":"acquire","label":3,"samples":10}]})"),
            "steps[0].label | steps[0].label: must be a string, got a number");
  EXPECT_EQ(what(R"({"steps":[{"id":"a","type":"wait","duration_s":1,"colour":"red"}]})"),
            "steps[0].colour | steps[0].colour: unknown key");
  EXPECT_EQ(what(R"({"steps":[{"id":"a","type":"wait"}]})"),
            "steps[0].duration_s | steps[0].duration_s: is required");
  EXPECT_EQ(what(R"({"steps":[{"id":"a","type":"wait","duration_s":true}]})"),
            "steps[0].duration_s | steps[0].duration_s: must be a number, got a boolean");
  EXPECT_EQ(what(R"({"steps":[{"id":"a","type":"turntable","mode":"stop","wait_settled":"yes"}]})"),
            "steps[0].wait_settled | steps[0].wait_settled: must be true or false, got a string");
  EXPECT_EQ(what(R"([1])").rfind("plan | ", 0), 0u) << what(R"([1])");
}

TEST(PlanJson, AnEmptyUnknownKeyIsNamed) {
  // {"": {}} was a PlanError with an empty field.
  EXPECT_EQ(field_of(R"({"procedurup":"main","id":"s12","kind":"static","": {}})"), "\"\"");
  EXPECT_EQ(field_of(R"({"steps": [{"id":"a","type":"wait","duration_s":1,"":1}]})"), "steps[0].\"\"");
}

// Every value of the steps' enums, in the plan's strings: a plan written out in full (every
// default present) comes back from from_json() and to_json() byte for byte, so the strings
// stored with runs and served by the API are the ones the enums map to.
TEST(PlanJson, EveryModeActionSourceAndCrossingKeepsItsString) {
  const json full =
      json::parse(R"({"procedure":"custom","version":1,"params":{},"rate_hz":200.0,"pipelines":[],
    "steps":[
     {"id":"t1","group":"setup","type":"turntable","title":"","axis":1,"mode":"position","position_deg":90.0,
      "rate_dps":10.0,"wait_settled":true,"expected_s":9.0},
     {"id":"t2","group":"main","type":"turntable","title":"","axis":2,"mode":"rate","rate_dps":-5.0,
      "wait_settled":false},
     {"id":"t3","group":"main","type":"turntable","title":"","axis":1,"mode":"stop","wait_settled":true},
     {"id":"c1","group":"main","type":"chamber","title":"","action":"set_point","set_point_c":25.0},
     {"id":"c2","group":"main","type":"chamber","title":"","action":"ramp","target_c":40.0,
      "rate_c_per_min":1.5,"expected_s":600.0},
     {"id":"c3","group":"main","type":"chamber","title":"","action":"wait_temp","target_c":40.0,"band_c":0.5,
      "stable_s":60.0,"source":"air","timeout_s":0.0},
     {"id":"c4","group":"main","type":"chamber","title":"","action":"wait_temp","target_c":40.0,"cross":"up",
      "band_c":0.5,"stable_s":0.0,"source":"imu","timeout_s":3600.0},
     {"id":"c5","group":"main","type":"chamber","title":"","action":"wait_temp","target_c":20.0,
      "cross":"down","band_c":0.5,"stable_s":0.0,"source":"imu","timeout_s":3600.0},
     {"id":"c6","group":"main","type":"chamber","title":"","action":"profile","phases":[
       {"set_point_c":60.0,"duration_s":120.0},
       {"set_point_c":50.0,"duration_s":60.0,"ramp_to_c":45.0,"rate_c_per_min":1.0}]},
     {"id":"c7","group":"cleanup","type":"chamber","title":"","action":"terminate"}]})");
  const Plan p = Plan::from_json(full);
  EXPECT_EQ(p.to_json().dump(), full.dump());
  EXPECT_EQ(p.steps[1].as<TurntableStep>().mode, MotionMode::rate);
  EXPECT_EQ(p.steps[5].as<ChamberStep>().source, TempSource::air);
  EXPECT_EQ(p.steps[5].as<ChamberStep>().cross, Crossing::none);
  EXPECT_EQ(p.steps[6].as<ChamberStep>().cross, Crossing::up);
  EXPECT_EQ(p.steps[7].as<ChamberStep>().cross, Crossing::down);
  EXPECT_EQ(p.steps[8].as<ChamberStep>().action, ChamberAction::profile);
  EXPECT_EQ(p.steps[9].as<ChamberStep>().action, ChamberAction::terminate);
}

TEST(PlanJson, EachEnumMapsThroughOneTable) {
  for (auto m : {MotionMode::position, MotionMode::rate, MotionMode::stop})
    EXPECT_EQ(parse_motion_mode(to_string(m)), m);
  for (auto a : {ChamberAction::set_point, ChamberAction::ramp, ChamberAction::wait_temp,
                 ChamberAction::terminate, ChamberAction::profile})
    EXPECT_EQ(parse_chamber_action(to_string(a)), a);
  for (auto s : {TempSource::imu, TempSource::air}) EXPECT_EQ(parse_temp_source(to_string(s)), s);
  for (auto c : {Crossing::none, Crossing::up, Crossing::down}) EXPECT_EQ(parse_crossing(to_string(c)), c);
  EXPECT_EQ(to_string(Crossing::none), "");
  EXPECT_EQ(parse_motion_mode("Position"), std::nullopt);
  EXPECT_EQ(parse_chamber_action("wait"), std::nullopt);
  EXPECT_EQ(parse_temp_source(""), std::nullopt);
  EXPECT_EQ(parse_crossing("sideways"), std::nullopt);
}

TEST(PlanJson, BadEnumStringsNameTheField) {
  auto one = [](const std::string& step) {
    try {
      Plan::from_json(json::parse(R"({"steps":[)" + step + "]}"));
    } catch (const PlanError& e) {
      return std::string(e.what());
    }
    return std::string("no error");
  };
  EXPECT_EQ(one(R"({"id":"a","type":"turntable","mode":"spin"})"),
            "steps[0].mode: must be position, rate or stop (got 'spin')");
  EXPECT_EQ(one(R"({"id":"a","type":"chamber","action":"heat"})"),
            "steps[0].action: must be set_point, ramp, wait_temp, terminate or profile (got 'heat')");
  EXPECT_EQ(one(R"({"id":"a","type":"chamber","action":"wait_temp","target_c":1,"cross":"sideways"})"),
            "steps[0].cross: must be up or down (got 'sideways')");
  EXPECT_EQ(one(R"({"id":"a","type":"chamber","action":"wait_temp","target_c":1,"source":"oven"})"),
            "steps[0].source: must be imu or air");
  EXPECT_EQ(one(R"({"id":"a","type":"wait","duration_s":1,"group":"middle"})"),
            "steps[0].group: must be setup, main or cleanup (got 'middle')");
  EXPECT_EQ(one(R"({"id":"a","type":"sleep"})"),
            "steps[0].type: unknown step type 'sleep' (acquire, wait, prompt, turntable, chamber, coil)");
}

}  // namespace
}  // namespace fogrig::procedures
