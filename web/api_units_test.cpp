// GET /api/v1/units, /api/v1/units/{serial}, and the unit serials of POST /api/v1/runs.
#include "storage/run_store.hpp"
#include "storage/unit_store.hpp"
#include "web/testing/api_fixture.hpp"

namespace fogrig::web {
namespace {

using testing::error_of;

class ApiUnitsTest : public testing::ApiServerTest {
 protected:
  void SetUp() override {
    storage::UnitStore units(db_path);
    units.upsert_unit(storage::make_unit_record("SIM-0001", "FOG-S4-200", "space4", "A", "1.2.3"));
    units.link_run_unit(db.run1, 0, "SIM-0001", "imu", "reported");
    units.link_run_unit(db.run3, 1, "SIM-0001", "right", "request");
    units.link_run_unit(db.run3, 0, "SN-B", "left", "reported");
  }
};

TEST_F(ApiUnitsTest, ListAndOneUnitWithItsRuns) {
  start();
  const auto list = get("/api/v1/units");
  ASSERT_EQ(list.status, 200) << list.body;
  const auto units = list.json()["units"];
  ASSERT_EQ(units.size(), 2u);
  EXPECT_EQ(units[0]["serial"], "SIM-0001");
  EXPECT_EQ(units[0]["part_number"], "FOG-S4-200");
  EXPECT_EQ(units[0]["unit_type"], "space4");
  EXPECT_EQ(units[0]["firmware"], "1.2.3");
  EXPECT_EQ(units[0]["run_count"], 2);
  EXPECT_EQ(units[1]["serial"], "SN-B");
  EXPECT_EQ(units[1]["run_count"], 1);

  const auto one = get("/api/v1/units/SIM-0001");
  ASSERT_EQ(one.status, 200) << one.body;
  const auto u = one.json();
  EXPECT_EQ(u["hardware_revision"], "A");
  ASSERT_EQ(u["runs"].size(), 2u);
  EXPECT_EQ(u["runs"][0]["run_id"], db.run3);
  EXPECT_EQ(u["runs"][0]["stream"], 1);
  EXPECT_EQ(u["runs"][0]["unit_name"], "right");
  EXPECT_EQ(u["runs"][0]["source"], "request");
  EXPECT_EQ(u["runs"][0]["status"], "failed");
  EXPECT_EQ(u["runs"][1]["run_id"], db.run1);
  EXPECT_EQ(u["runs"][1]["procedure"], "static-bias");

  const auto missing = get("/api/v1/units/NOPE");
  EXPECT_EQ(missing.status, 404);
  EXPECT_EQ(error_of(missing)["field"], "serial");
  EXPECT_EQ(error_of(get("/api/v1/units?limit=3"))["field"], "limit");
}

// A unit's calibration files: the ground-calibration results of its stream of each of its runs,
// each served as the file itself.
TEST_F(ApiUnitsTest, CalibrationFilesOfAUnitAreListedAndServed) {
  {
    storage::RunStore store(db_path);
    const nlohmann::json right = {
        {"format", "fogrig-calibration"}, {"unit", "right"}, {"bias_dph", {0.1, 0.2}}};
    const nlohmann::json left = {{"format", "fogrig-calibration"}, {"unit", "left"}};
    store.put_result(db.run3, "ground-calibration", 1, {{"diagnostics", {{"calibration", right}}}}, 1);
    store.put_result(db.run3, "ground-calibration", 1, {{"diagnostics", {{"calibration", left}}}}, 0);
    store.put_result(db.run1, "noise", 1, {{"diagnostics", {{"calibration", left}}}},
                     0);  // not a calibration
  }
  start();
  const auto u = get("/api/v1/units/SIM-0001").json();
  ASSERT_EQ(u["calibration_files"].size(), 1u) << u.dump(1);
  EXPECT_EQ(u["calibration_files"][0]["run_id"], db.run3);
  EXPECT_EQ(u["calibration_files"][0]["stream"], 1);
  const std::string href = u["calibration_files"][0]["href"];
  EXPECT_EQ(href, "/api/v1/runs/" + std::to_string(db.run3) + "/calibration.json?stream=1");
  const auto file = get(href);
  ASSERT_EQ(file.status, 200) << file.body;
  EXPECT_EQ(file.json()["unit"], "right");
  EXPECT_EQ(file.json()["bias_dph"][1], 0.2);
  const auto b = get("/api/v1/runs/" + std::to_string(db.run3) + "/calibration.json");  // stream 0
  ASSERT_EQ(b.status, 200) << b.body;
  EXPECT_EQ(b.json()["unit"], "left");
  EXPECT_EQ(get("/api/v1/units/SN-B").json()["calibration_files"].size(), 1u);

  const auto none = get("/api/v1/runs/" + std::to_string(db.run1) + "/calibration.json");
  EXPECT_EQ(none.status, 404) << none.body;
  EXPECT_EQ(error_of(none)["field"], "stream");
  EXPECT_EQ(error_of(get("/api/v1/runs/" + std::to_string(db.run3) + "/calibration.json?stream=x"))["field"],
            "stream");
  EXPECT_EQ(get("/api/v1/runs/999/calibration.json").status, 404);
}

TEST_F(ApiUnitsTest, RunStartPassesTheSerialsToTheUnitsHook) {
  ApiHooks h;
  nlohmann::json seen;
  h.start_run = [](const std::string&, const nlohmann::json&, const std::string&) { return std::int64_t{5}; };
  h.start_run_with_units = [&seen](const std::string& procedure, const nlohmann::json&, const std::string&,
                                   const nlohmann::json& units) {
    seen = units;
    if (units.contains("unit_serial") && units["unit_serial"] == "WRONG")
      throw BadRequest("unit_serial: the request names unit serial 'WRONG' but unit imu reports 'SIM-0001'",
                       "unit_serial");
    return std::int64_t{procedure == "noise" ? 6 : 7};
  };
  start(h);
  auto r = client->post("/api/v1/runs", {{"procedure", "noise"}, {"unit_serial", "SIM-0001"}});
  EXPECT_EQ(r.status, 201) << r.body;
  EXPECT_EQ(r.json()["id"], 6);
  EXPECT_EQ(seen, (nlohmann::json{{"unit_serial", "SIM-0001"}}));
  r = client->post("/api/v1/runs", {{"procedure", "noise"}, {"unit_serials", {{"a", "X"}}}});
  EXPECT_EQ(r.status, 201);
  EXPECT_EQ(seen, (nlohmann::json{{"unit_serials", {{"a", "X"}}}}));
  r = client->post("/api/v1/runs", {{"procedure", "noise"}});
  EXPECT_EQ(r.status, 201);
  EXPECT_EQ(seen, nlohmann::json::object());
  r = client->post("/api/v1/runs", {{"procedure", "noise"}, {"unit_serial", "WRONG"}});
  EXPECT_EQ(r.status, 400);
  EXPECT_EQ(error_of(r)["field"], "unit_serial");
}

TEST_F(ApiUnitsTest, WithoutTheUnitsHookASerialIsRefused) {
  ApiHooks h;
  int calls = 0;
  h.start_run = [&calls](const std::string&, const nlohmann::json&, const std::string&) {
    ++calls;
    return std::int64_t{5};
  };
  start(h);
  const auto r = client->post("/api/v1/runs", {{"procedure", "noise"}, {"unit_serials", {{"a", "X"}}}});
  EXPECT_EQ(r.status, 400);
  EXPECT_EQ(error_of(r)["field"], "unit_serials");
  EXPECT_EQ(calls, 0);
  EXPECT_EQ(client->post("/api/v1/runs", {{"procedure", "noise"}}).status, 201);
  EXPECT_EQ(calls, 1);
}

}  // namespace
}  // namespace fogrig::web
