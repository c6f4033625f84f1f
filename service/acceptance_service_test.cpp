// service::run_acceptance and the sheet loaders on a real SQLite file whose runs and results
// are written with RunStore (the values of the virtual rig's default unit), judged against the
// shipped sheet specs/space-4fog-turn-on.json; every refusal stores nothing.
#include "service/acceptance_service.hpp"

#include <fmt/format.h>
#include <gtest/gtest.h>
#include <unistd.h>

#include <filesystem>
#include <fstream>
#include <tuple>

#include "procedures/pipelines/result.hpp"
#include "storage/run_store.hpp"
#include "storage/sample_store.hpp"
#include "storage/unit_store.hpp"

namespace fogrig::service {
namespace {

using nlohmann::json;
using pipelines::Parameter;

class AcceptanceServiceTest : public ::testing::Test {
 protected:
  void SetUp() override {
    dir_ = std::filesystem::temp_directory_path() /
           ("fogrig_service_" + std::to_string(::getpid()) + "_" +
            ::testing::UnitTest::GetInstance()->current_test_info()->name());
    std::filesystem::remove_all(dir_);
    std::filesystem::create_directories(dir_);
    db_ = (dir_ / "svc.db").string();
    storage::RunStore init(db_);  // creates and migrates the file
  }
  void TearDown() override { std::filesystem::remove_all(dir_); }

  std::int64_t run(const std::string& procedure, const std::vector<Parameter>& ps,
                   storage::RunStatus status = storage::RunStatus::completed) {
    storage::RunStore store(db_);
    const auto id = store.create_run(procedure, json::object(), json::object(), json::object(), nullptr, "t");
    store.set_status(id, storage::RunStatus::running);
    store.set_status(id, status);
    if (status == storage::RunStatus::completed) {
      pipelines::Result r;
      r.pipeline = procedure;
      r.run = id;
      r.parameters = ps;
      store.put_result(id, procedure, 1, r.to_json());
    }
    return id;
  }
  static std::vector<Parameter> per_gyro(const std::string& prefix, const std::string& unit,
                                         const std::vector<double>& v, double se) {
    std::vector<Parameter> ps;
    for (std::size_t g = 0; g < v.size(); ++g)
      ps.push_back({prefix + "_g" + std::to_string(g + 1), unit, v[g], se, std::nullopt});
    return ps;
  }
  // Three turn-ons, a rate ladder and a noise run (unless `noise` is false) of a unit whose gyro 1
  // has bias `bias_g1` (°/h, at the first turn-on) and scale factor `sf_g1` (ppm), unlinked.
  std::vector<std::int64_t> sheet_runs(double bias_g1 = 0.80, double sf_g1 = 400, bool noise = true) {
    std::vector<std::int64_t> ids;
    for (double off : {0.0, 0.01, -0.01})
      ids.push_back(run("multiposition",
                        per_gyro("bias", "deg/h", {bias_g1 + off, -0.60 + off, 0.45 + off, -0.95}, 0.02)));
    auto sf = per_gyro("sf", "ppm", {sf_g1, -250, 310, -380}, 2.0);
    for (auto& p : per_gyro("sf_asym", "ppm", {15, 10, -12, 8}, 2.0)) sf.push_back(p);
    ids.push_back(run("rate-ladder", sf));
    if (!noise) return ids;
    auto n = per_gyro("N", "deg/rth", {0.0050, 0.0052, 0.0048, 0.0051}, 0.0001);
    for (auto& p : per_gyro("B", "deg/h", {0.020, 0.021, 0.019, 0.022}, 0.002)) n.push_back(p);
    ids.push_back(run("noise", n));
    return ids;
  }
  // Links each run as the daemon does on a fixture of two units named "left" and "right": the
  // run's unit `serial` (named `name`) on stream 0, the other unit `beside` on stream 1; and
  // declares both streams in the sample store with the unit names the daemon stores in their
  // layouts (`stored_names` = {stream 0's, stream 1's}; by default the linked names).
  void on_fixture(const std::vector<std::int64_t>& ids, const std::string& serial, const std::string& beside,
                  const std::string& name, std::vector<std::string> stored_names = {}) {
    const std::string other = name == "left" ? "right" : "left";
    if (stored_names.empty()) stored_names = {name, other};
    storage::UnitStore units(db_);
    storage::SampleWriter samples(db_);
    for (const auto id : ids) {
      units.link_run_unit(id, 0, serial, name, "reported");
      units.link_run_unit(id, 1, beside, other, "reported");
      for (int stream = 0; stream < 2; ++stream) {
        storage::StreamLayout layout;
        layout.unit_name = stored_names[static_cast<std::size_t>(stream)];
        samples.open_stream(id, stream, layout);
      }
    }
    samples.flush();
  }
  static double estimate_of(const json& record, const std::string& parameter) {
    for (const auto& m : record["measurements"])
      if (m["parameter"] == parameter && m["requirement"] != "bias_turn_on_repeatability")
        return m["estimate"].get<double>();
    ADD_FAILURE() << "no measurement of " << parameter;
    return 0.0;
  }
  // Three turn-ons, a rate ladder and a noise run of a default unit, linked to SN-0042.
  std::vector<std::int64_t> good_unit(bool link = true) {
    const auto ids = sheet_runs();
    if (link) {
      storage::UnitStore units(db_);
      units.upsert_unit(storage::make_unit_record("SN-0042", "FOG-S4-200", "space4", "A", "1.2.3"));
      for (const auto id : ids) units.link_run_unit(id, 0, "SN-0042", "imu", "reported");
    }
    return ids;
  }
  AcceptanceRequest request() {
    AcceptanceRequest q;
    q.db_path = db_;
    q.unit_serial = "SN-0042";
    q.spec = load_sheet_by_name(shipped_specs_dir(), "space-4fog-turn-on");
    q.authorised_by = "QA";
    q.date = "2026-12-20";
    return q;
  }
  static certificate::Equipment item(const std::string& kind, const std::string& serial,
                                     const std::string& due) {
    return {kind, "model " + serial, serial, due, ""};
  }
  std::int64_t stored() { return storage::AcceptanceStore(db_).count(); }
  // The refusal's field and message; fails the test when the call does not throw.
  std::pair<std::string, std::string> refusal(const AcceptanceRequest& q) {
    try {
      run_acceptance(q);
    } catch (const AcceptanceInputError& e) {
      return {e.field(), e.what()};
    }
    ADD_FAILURE() << "not refused";
    return {};
  }

  std::filesystem::path dir_;
  std::string db_;
};

TEST_F(AcceptanceServiceTest, TheUnitsRunsAreFoundJudgedAndStoredWithTheEquipmentUsed) {
  const auto ids = good_unit();
  auto q = request();
  q.equipment = {item("turntable", "T-1001", "2026-12-20"), item("chamber", "C-77", "2027-01-15")};
  const auto r = run_acceptance(q);
  EXPECT_EQ(r.outcome, acceptance::Outcome::pass);
  EXPECT_GT(r.stored.id, 0);
  EXPECT_EQ(r.stored.runs, ids);
  const json& rec = r.stored.record;
  EXPECT_EQ(rec["outcome"], "pass");
  EXPECT_EQ(rec["unit"]["part_number"], "FOG-S4-200") << "as the unit reported it";
  EXPECT_EQ(rec["authorised_by"], "QA");
  ASSERT_EQ(rec["equipment"].size(), 2u) << "due today: still valid, and recorded";
  EXPECT_EQ(rec["equipment"][0]["serial"], "T-1001");
  EXPECT_EQ(rec["measurements"].size(), 24u);
  const auto back = storage::AcceptanceStore(db_).get(r.stored.id);
  ASSERT_TRUE(back);
  EXPECT_EQ(back->record, rec);
  // A failed needed run is judged: outcome error, stored.
  auto q2 = request();
  q2.runs = ids;
  q2.runs.back() = run("noise", {}, storage::RunStatus::failed);
  EXPECT_EQ(run_acceptance(q2).outcome, acceptance::Outcome::error);
  EXPECT_EQ(stored(), 2);
}

TEST_F(AcceptanceServiceTest, OverdueEquipmentRefusesNamingTheItemsAndStoresNothing) {
  good_unit();
  auto q = request();
  q.equipment = {item("turntable", "T-1001", "2027-03-31"), item("chamber", "C-77", "2026-12-19"),
                 item("reference", "R-9", "2026-01-31")};
  try {
    run_acceptance(q);
    FAIL() << "not refused";
  } catch (const OverdueEquipmentError& e) {
    EXPECT_EQ(e.field(), "equipment");
    ASSERT_EQ(e.items().size(), 2u);
    const std::string m = e.what();
    EXPECT_NE(m.find("chamber model C-77 s/n C-77 (calibration due 2026-12-19)"), std::string::npos) << m;
    EXPECT_NE(m.find("R-9"), std::string::npos) << m;
    EXPECT_EQ(m.find("T-1001"), std::string::npos) << m;
    EXPECT_NE(m.find("2026-12-20"), std::string::npos) << "names the acceptance date: " << m;
  }
  EXPECT_EQ(stored(), 0);
}

TEST_F(AcceptanceServiceTest, BadInputIsRefusedNamingTheFieldAndNothingIsStored) {
  const auto ids = good_unit();
  struct Case {
    std::string what;
    AcceptanceRequest q;
    std::string field, expect;
  };
  auto unknown = request();
  unknown.unit_serial = "SN-0999";
  auto empty = request();
  empty.unit_serial.clear();
  auto missing = request();
  missing.runs = ids;
  missing.runs.push_back(999);
  auto twice = request();
  twice.runs = {ids[0], ids[0], ids[3], ids[4]};
  auto no_noise = request();
  no_noise.runs = {ids[0], ids[1], ids[2], ids[3]};
  auto other_pn = request();
  other_pn.part_number = "FOG-X";
  auto bad_date = request();
  bad_date.date = "20/12/2026";
  auto not_ours = request();
  const auto foreign = run("noise", per_gyro("N", "deg/rth", {0.005, 0.005, 0.005, 0.005}, 0.0001));
  storage::UnitStore(db_).link_run_unit(foreign, 0, "SN-0099", "imu", "reported");
  not_ours.runs = {ids[0], ids[1], ids[2], ids[3], foreign};
  std::vector<Case> cases = {
      {"unknown serial", unknown, "unit_serial", "no run in"},
      {"empty serial", empty, "unit_serial", "must not be empty"},
      {"missing run", missing, "runs", "run 999 not found"},
      {"run twice", twice, "runs", "listed twice"},
      {"procedure without a run", no_noise, "runs", "needs a noise run"},
      {"part number disagrees", other_pn, "part_number", "reported part number FOG-S4-200"},
      {"bad date", bad_date, "date", "YYYY-MM-DD"},
      {"another unit's run", not_ours, "runs", "recorded unit SN-0099, not SN-0042"},
  };
  for (const auto& c : cases) {
    const auto [field, message] = refusal(c.q);
    EXPECT_EQ(field, c.field) << c.what << ": " << message;
    EXPECT_NE(message.find(c.expect), std::string::npos) << c.what << ": " << message;
  }
  EXPECT_EQ(stored(), 0);
}

// Two units on one fixture: every run records both, and its pipelines judged each stream (A's
// results on stream 0, B's on stream 1). Each unit is judged from the SAME runs, on its stream.
TEST_F(AcceptanceServiceTest, UnitsOnOneFixtureAreEachJudgedFromTheirStreamOfTheSameRuns) {
  const auto ids = sheet_runs(0.80, 400);
  on_fixture(ids, "SN-A", "SN-B", "left");
  // B's results on stream 1 of the same runs: another gyro-1 bias and scale factor.
  const auto b_twin = sheet_runs(-1.20, 700);
  {
    storage::RunStore store(db_);
    for (std::size_t i = 0; i < ids.size(); ++i)
      for (const auto& r : store.results(b_twin[i]))
        store.put_result(ids[i], r.pipeline, r.version, r.result, 1);
  }
  for (const auto& [serial, stream, bias_g1, sf_g1] :
       {std::tuple{"SN-A", 0, 0.80 - 0.01, 400.0}, std::tuple{"SN-B", 1, -1.20 - 0.01, 700.0}}) {
    auto q = request();
    q.unit_serial = serial;
    const auto r = run_acceptance(q);
    EXPECT_EQ(r.stored.runs, ids) << serial << ": the runs that recorded it, on any stream";
    EXPECT_EQ(r.outcome, acceptance::Outcome::pass) << serial;
    EXPECT_DOUBLE_EQ(estimate_of(r.stored.record, "sf_g1"), sf_g1) << serial;
    EXPECT_NEAR(estimate_of(r.stored.record, "bias_g1"), bias_g1, 1e-12) << serial << ": its newest turn-on";
    ASSERT_EQ(r.stored.record["run_streams"].size(), ids.size());
    for (const auto& rs : r.stored.record["run_streams"]) EXPECT_EQ(rs["stream"], stream) << serial;
    // Named explicitly: the same runs, the same stream.
    q.runs = ids;
    const auto named = run_acceptance(q);
    EXPECT_DOUBLE_EQ(estimate_of(named.stored.record, "sf_g1"), sf_g1) << serial;
  }
  EXPECT_EQ(stored(), 4);
}

TEST_F(AcceptanceServiceTest, ANamedRunWithoutTheUnitIsRefusedNamingTheUnitsItRecorded) {
  const auto a_runs = sheet_runs(0.80, 400);
  on_fixture(a_runs, "SN-A", "SN-B", "left");
  const auto c_runs = sheet_runs(0.80, 400);
  on_fixture(c_runs, "SN-C", "SN-D", "left");
  auto q = request();
  q.unit_serial = "SN-A";
  q.runs = {a_runs[0], a_runs[1], a_runs[2], c_runs[3], a_runs[4]};
  auto [field, message] = refusal(q);
  EXPECT_EQ(field, "runs") << message;
  EXPECT_EQ(message, fmt::format("run {} recorded unit SN-C, SN-D, not SN-A", c_runs[3]));
  // B, on stream 1 of A's runs, has its stream's results judged (none stored there: error).
  auto qb = request();
  qb.unit_serial = "SN-B";
  qb.runs = a_runs;
  const auto b = run_acceptance(qb);
  EXPECT_EQ(b.outcome, acceptance::Outcome::error) << b.stored.record.dump();
  EXPECT_EQ(b.stored.record["run_streams"][0]["stream"], 1);
  EXPECT_EQ(stored(), 1);
}

// The link says stream 0 is unit "left" (SN-A), the stored samples of stream 0 say "right": the
// record contradicts itself and is not judged either way.
TEST_F(AcceptanceServiceTest, ALinkTheStoredStreamContradictsIsRefused) {
  const auto ids = sheet_runs();
  on_fixture(ids, "SN-A", "SN-B", "left", {"left", "right"});
  const std::int64_t swapped = run("noise", per_gyro("N", "deg/rth", {0.005, 0.005, 0.005, 0.005}, 0.0001));
  on_fixture({swapped}, "SN-A", "SN-B", "left", {"right", "left"});
  auto q = request();
  q.unit_serial = "SN-A";
  for (const bool named : {false, true}) {
    if (named) q.runs = {ids[0], ids[1], ids[2], ids[3], swapped};
    const auto [field, message] = refusal(q);
    EXPECT_EQ(field, named ? "runs" : "unit_serial") << message;
    EXPECT_NE(
        message.find(fmt::format("run {}: the units table links stream 0 to unit SN-A (named left), but "
                                 "the samples stored on that stream were recorded by the unit named right",
                                 swapped)),
        std::string::npos)
        << message;
  }
  EXPECT_EQ(stored(), 0);
}

TEST_F(AcceptanceServiceTest, SheetsByNameInlineOrFileNameWhatIsWrong) {
  const std::string dir = shipped_specs_dir();
  ASSERT_FALSE(dir.empty());
  const auto names = sheet_names(dir);
  EXPECT_NE(std::find(names.begin(), names.end(), "space-4fog-turn-on"), names.end());
  EXPECT_EQ(load_sheet_by_name(dir, "space-4fog-ieee952").name, "space-4fog-ieee952");
  auto field_of = [](auto&& f) -> std::pair<std::string, std::string> {
    try {
      f();
    } catch (const AcceptanceInputError& e) {
      return {e.field(), e.what()};
    }
    return {"(accepted)", ""};
  };
  auto [f1, m1] = field_of([&] { load_sheet_by_name(dir, "no-such-sheet"); });
  EXPECT_EQ(f1, "spec");
  EXPECT_NE(m1.find("no sheet 'no-such-sheet'"), std::string::npos) << m1;
  EXPECT_NE(m1.find("space-4fog-turn-on"), std::string::npos) << "lists what there is: " << m1;
  EXPECT_EQ(field_of([&] { load_sheet_by_name(dir, "../specs/space-4fog-turn-on"); }).first, "spec");
  EXPECT_EQ(field_of([&] { load_sheet_by_name("", "space-4fog-turn-on"); }).first, "spec");

  std::ifstream in(dir + "/space-4fog-turn-on.json");
  json sheet = json::parse(in);
  EXPECT_EQ(parse_sheet_json(sheet).name, "space-4fog-turn-on");
  sheet["requirements"][2]["tolerance"] = 5;
  auto [f2, m2] = field_of([&] { parse_sheet_json(sheet); });
  EXPECT_EQ(f2, "spec_sheet.requirements[2].tolerance");
  EXPECT_EQ(m2, "unknown key");
  EXPECT_EQ(field_of([&] { parse_sheet_json(json::array()); }).first, "spec_sheet");

  const std::string bad = (dir_ / "bad.json").string();
  std::ofstream(bad) << "{\"name\": ";
  EXPECT_EQ(field_of([&] { load_sheet_file(bad); }).first, "spec");
  EXPECT_EQ(field_of([&] { load_sheet_file((dir_ / "none.json").string()); }).first, "spec");
}

}  // namespace
}  // namespace fogrig::service
