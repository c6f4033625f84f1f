// The procedure library: every template expands to a plan that validates, with the segments
// and conditions its pipeline reads; short variants run end to end on the emulated table and
// chamber (engine_rig_test.cpp's rig), with an operator thread answering the prompts.
// FOGRIG_LONG_TESTS=1 also runs the full thermal cyclogram (default parameters) and prints its
// rig-time duration.
#include "procedures/library.hpp"

#include <gtest/gtest.h>

#include <cstdlib>
#include <filesystem>
#include <map>
#include <set>
#include <thread>

#include "procedures/engine.hpp"
#include "procedures/testing/engine_rig.hpp"

namespace fogrig::procedures {
namespace {

using nlohmann::json;
using storage::RunStatus;
using namespace std::chrono_literals;

const std::vector<std::string> kNames = {"noise",   "multiposition", "rate-ladder", "axes-m1",
                                         "axes-m2", "magnetic",      "thermal",     "ground-calibration"};

RigInfo rig_info() {
  RigInfo r;
  r.zero_azimuth_deg = 30.0;
  return r;
}

// The plan JSON is a contract (stored with every run, served by the API): every built-in
// procedure's plan comes back from its own JSON byte for byte, with the steps' modes,
// actions, sources and crossings written as the strings they were before they became enums.
TEST(Library, EveryPlanRoundTripsByteIdentical) {
  const auto& cat = Catalog::builtin();
  std::set<std::string> modes, actions, sources, crosses;
  for (const ProcedureSpec* spec : cat.all()) {
    const Plan p = cat.expand(spec->name, json::object(), rig_info());
    const std::string text = p.to_json().dump();
    const Plan again = Plan::from_json(json::parse(text));
    EXPECT_EQ(again.to_json().dump(), text) << spec->name;
    const json written = json::parse(text);
    for (const auto& s : written["steps"]) {
      if (s.contains("mode")) modes.insert(s["mode"].get<std::string>());
      if (s.contains("action") && s["action"].is_string()) actions.insert(s["action"].get<std::string>());
      if (s.contains("source")) sources.insert(s["source"].get<std::string>());
      if (s.contains("cross")) crosses.insert(s["cross"].get<std::string>());
    }
  }
  // The library uses most of them (plan_test.cpp checks every value of every enum).
  EXPECT_EQ(modes, (std::set<std::string>{"position", "rate", "stop"}));
  EXPECT_TRUE(actions.count("set_point") && actions.count("wait_temp") && actions.count("terminate") &&
              actions.count("profile"));
  EXPECT_EQ(sources, (std::set<std::string>{"imu"}));
  EXPECT_EQ(crosses, (std::set<std::string>{"up", "down"}));
}

std::vector<const Step*> acquisitions(const Plan& p) {
  std::vector<const Step*> v;
  for (const auto& s : p.steps)
    if (s.is<AcquireStep>()) v.push_back(&s);
  return v;
}

TEST(Library, EveryProcedureExpandsValidatesAndNamesItsPipeline) {
  const auto& cat = Catalog::builtin();
  for (const auto& name : kNames) {
    ASSERT_NE(cat.find(name), nullptr) << name;
    const Plan p = cat.expand(name, json::object(), rig_info());
    EXPECT_EQ(p.pipelines, std::vector<std::string>{name});
    const Plan again = Plan::from_json(p.to_json());
    EXPECT_EQ(again.to_json(), p.to_json()) << name;
    for (const Step* s : acquisitions(p)) {
      const AcquireStep& a = s->as<AcquireStep>();
      EXPECT_TRUE(a.conditions.contains("setup")) << name << " " << s->id;
      EXPECT_TRUE(a.conditions.contains("shield") || name == "noise") << name << " " << s->id;
      if (a.kind == "turn") {
        EXPECT_TRUE(a.motion.has_value()) << s->id;
        EXPECT_EQ(a.measure, (std::vector<std::string>{"azimuth_deg", "turn_deg", "rate_dps"}));
      }
    }
    std::printf("[ duration ] %-20s %3zu steps, planned rig time %.0f s (%.2f h)\n", name.c_str(),
                p.steps.size(), p.duration_s(), p.duration_s() / 3600);
  }
}

TEST(Library, MagneticIs25AzimuthsWithoutAndWithTheShield) {
  const Plan p = Catalog::builtin().expand("magnetic", json::object(), rig_info());
  std::map<bool, std::vector<double>> table;  // shield → table positions
  std::vector<json> prompts;
  std::optional<double> at;
  for (const auto& s : p.steps) {
    if (const auto* prompt = s.get_if<PromptStep>()) prompts.push_back(prompt->action);
    if (const auto* t = s.get_if<TurntableStep>()) at = t->position_deg;
    if (const auto* a = s.get_if<AcquireStep>()) table[a->conditions["shield"].get<bool>()].push_back(*at);
  }
  ASSERT_EQ(table[false].size(), 25u);
  ASSERT_EQ(table[true].size(), 25u);
  for (std::size_t i = 1; i < 25; ++i)
    EXPECT_DOUBLE_EQ(table[true][i - 1] - table[true][i], 15.0);  // ψ += 15°
  EXPECT_DOUBLE_EQ(table[false][0], 30.0);                        // ψ0 − ψ_start
  EXPECT_NE(std::find(prompts.begin(), prompts.end(), json{{"op", "shield"}, {"fitted", true}}),
            prompts.end());
  EXPECT_NE(std::find(prompts.begin(), prompts.end(), json{{"op", "shield"}, {"fitted", false}}),
            prompts.end());
}

TEST(Library, ThermalGivesTheTenCellsWithFourAndTwoSegments) {
  const Plan p = Catalog::builtin().expand("thermal", json::object(), rig_info());
  std::map<std::pair<double, double>, int> cells;
  std::set<int> cycles;
  for (const Step* s : acquisitions(p)) {
    const AcquireStep& a = s->as<AcquireStep>();
    EXPECT_EQ(a.samples, 240000);
    cells[{a.conditions["temp_level_c"].get<double>(), a.conditions["grad_level_c_per_min"].get<double>()}]++;
    cycles.insert(a.conditions["cycle"].get<int>());
    EXPECT_EQ(a.kind, a.conditions["grad_level_c_per_min"].get<double>() == 0 ? "hold" : "ramp");
  }
  const std::map<std::pair<double, double>, int> expected = {
      {{10, 0}, 4},    {{20, 0}, 4},    {{30, 0}, 4},     {{40, 0}, 4},     {{10, 0.25}, 2},
      {{20, 0.25}, 2}, {{30, 0.25}, 2}, {{20, -0.25}, 2}, {{30, -0.25}, 2}, {{40, -0.25}, 2}};
  EXPECT_EQ(cells, expected);
  EXPECT_EQ(cycles, (std::set<int>{1, 2}));
}

TEST(Library, AxesProceduresTurnInTheThreeSetups) {
  for (const char* name : {"axes-m1", "axes-m2"}) {
    const Plan p = Catalog::builtin().expand(name, json::object(), rig_info());
    std::map<std::string, int> turns;
    std::vector<std::string> mounts;
    for (const auto& s : p.steps) {
      if (const auto* prompt = s.get_if<PromptStep>(); prompt && prompt->action.value("op", "") == "mount")
        mounts.push_back(prompt->action["setup"]);
      if (const auto* a = s.get_if<AcquireStep>(); a && a->kind == "turn") turns[a->conditions["setup"]]++;
    }
    EXPECT_EQ(mounts, (std::vector<std::string>{"Z", "X", "Y"})) << name;
    EXPECT_EQ(turns, (std::map<std::string, int>{{"X", 2}, {"Y", 2}, {"Z", 2}})) << name;
  }
}

TEST(Library, BadParametersNameTheField) {
  auto field_of = [](const std::string& name, const json& params) {
    try {
      Catalog::builtin().expand(name, params, rig_info());
    } catch (const PlanError& e) {
      return e.field();
    }
    return std::string("<no error>");
  };
  EXPECT_EQ(field_of("rate-ladder", {{"rates_dps", "1,x"}}), "params.rates_dps");
  EXPECT_EQ(field_of("rate-ladder", {{"setups", "ZQ"}}), "params.setups");
  EXPECT_EQ(field_of("magnetic", {{"positions", 40}}), "params.positions");
  EXPECT_EQ(field_of("thermal", {{"setup", "W"}}), "params.setup");
  EXPECT_EQ(field_of("axes-m1", {{"rate_dps", 0}}), "params.rate_dps");
}

// Short variants of every procedure on the emulators.
class LibraryOnRig : public ::testing::Test {
 protected:
  void SetUp() override {
    dir_ = std::filesystem::temp_directory_path() /
           ("fogrig_library_" + std::to_string(::getpid()) + "_" +
            ::testing::UnitTest::GetInstance()->current_test_info()->name());
    std::filesystem::remove_all(dir_);
    std::filesystem::create_directories(dir_);
    db_ = (dir_ / "runs.db").string();
  }
  void TearDown() override { std::filesystem::remove_all(dir_); }

  // Runs `name` with `params` to the end, answering every prompt with its first choice;
  // returns the rig-time duration (s) and checks the status.
  double run(test::Rig& rig, const std::string& name, const json& params) {
    EngineOptions o;
    o.db_path = db_;
    o.turntable = rig.turntable.get();
    o.chamber = rig.chamber.get();
    o.zero_azimuth_deg = 30.0;
    o.stream_timeout = 2000ms;
    Engine engine(o, rig.imu);
    const auto id = engine.start(name, params);
    std::atomic<bool> done{false};
    std::thread op([&] {
      while (!done) {
        const json p = engine.open_prompt();
        if (!p.is_null()) {
          try {
            engine.answer_prompt(id, p["choices"][0].get<std::string>());
          } catch (const StateError&) {
          }
        }
        std::this_thread::sleep_for(2ms);
      }
    });
    const auto st = engine.wait(id);
    done = true;
    op.join();
    storage::RunStore store(db_);
    const auto rec = store.get_run(id);
    EXPECT_EQ(st, RunStatus::completed) << name << ": " << rec->reason;
    if (st != RunStatus::completed) {
      const auto evs = store.events(id);
      for (std::size_t k = evs.size() > 30 ? evs.size() - 30 : 0; k < evs.size(); ++k)
        std::printf("  event %lld @%lld: %s %s\n", static_cast<long long>(evs[k].id),
                    static_cast<long long>(evs[k].sample), evs[k].message.c_str(),
                    evs[k].data.dump().c_str());
    }
    double rig_s = 0;
    for (const auto& e : store.events(id))
      if (e.data.contains("rig_duration_s")) rig_s = e.data["rig_duration_s"].get<double>();
    for (const auto& seg : store.segments(id)) {
      EXPECT_GE(seg.last_sample, seg.first_sample) << name << " " << seg.label;
      if (seg.kind == "turn") {
        EXPECT_TRUE(seg.conditions.contains("turn_deg")) << seg.label;
      }
      EXPECT_TRUE(seg.conditions.contains("azimuth_deg")) << seg.label;
    }
    std::printf("[ rig time ] %-20s %.0f s (%.2f h)\n", name.c_str(), rig_s, rig_s / 3600);
    return rig_s;
  }

  std::filesystem::path dir_;
  std::string db_;
};

TEST_F(LibraryOnRig, ShortVariantsRunEndToEnd) {
  test::Rig rig(200);
  run(rig, "noise", {{"duration_s", 20}});
  run(rig, "multiposition", {{"positions", 4}, {"dwell_s", 5}, {"setups", "ZX"}});
  run(rig, "rate-ladder", {{"rates_dps", "1,10"}, {"dwell_s", 5}, {"setups", "ZXY"}});
  run(rig, "axes-m1", {{"static_s", 5}, {"turn_deg", 360}, {"rate_dps", 20}});
  run(rig, "axes-m2", {{"static_s", 5}});
  run(rig, "magnetic", {{"dwell_s", 2}});
}

TEST_F(LibraryOnRig, ThermalWithAFastChamberRunsEndToEnd) {
  // A chamber ten times faster than the default, and the plan told so: the same cyclogram.
  sim::ChamberConfig cc;
  cc.air_time_constant_s = 30;
  cc.imu_time_constant_s = 90;
  test::Rig rig(200, cc);
  const double t = run(rig, "thermal",
                       {{"segment_samples", 6000},
                        {"grad_c_per_min", 1.0},
                        {"air_time_constant_s", 30},
                        {"imu_time_constant_s", 90},
                        {"hold_stable_s", 30}});
  EXPECT_GT(t, 28 * 30.0);  // the 28 segments at least
}

TEST_F(LibraryOnRig, FullThermalCyclogramDuration) {
  if (std::getenv("FOGRIG_LONG_TESTS") == nullptr) GTEST_SKIP() << "set FOGRIG_LONG_TESTS=1 (about a minute)";
  test::Rig rig(400);
  const double t = run(rig, "thermal", json::object());
  EXPECT_GT(t, 9.33 * 3600);  // 28 segments of 20 min at least
}

}  // namespace
}  // namespace fogrig::procedures
