#include "storage/run_store.hpp"

#include <fmt/format.h>
#include <gtest/gtest.h>

#include <regex>
#include <thread>

#include "storage/testing/support.hpp"

namespace fogrig::storage {
namespace {

using nlohmann::json;

RunFilter filter(std::optional<RunStatus> status, std::optional<std::string> procedure = std::nullopt,
                 int limit = 100, std::optional<std::int64_t> before = std::nullopt) {
  RunFilter f;
  f.status = status;
  f.procedure = std::move(procedure);
  f.limit = limit;
  f.before = before;
  return f;
}

class RunStoreTest : public ::testing::Test {
 protected:
  testing::TempDir dir;
  RunStore store{dir.file("runs.db")};

  std::int64_t make(const std::string& procedure = "bias-static") {
    return store.create_run(procedure, {{"hours", 2}}, {{"steps", json::array()}}, {{"imu", "space4"}},
                            nullptr, "alice");
  }
};

TEST_F(RunStoreTest, CreateAndGetRoundTrip) {
  const json sim = {{"seed", 42}};
  const auto id = store.create_run("axes-m1", {{"k", 1.5}}, {{"p", 2}}, {{"r", "x"}}, sim, "bob");
  const auto r = store.get_run(id);
  ASSERT_TRUE(r);
  EXPECT_EQ(r->id, id);
  EXPECT_EQ(r->procedure, "axes-m1");
  EXPECT_EQ(r->params, (json{{"k", 1.5}}));
  EXPECT_EQ(r->plan, (json{{"p", 2}}));
  EXPECT_EQ(r->rig_config, (json{{"r", "x"}}));
  EXPECT_EQ(r->sim_config, sim);
  EXPECT_EQ(r->status, RunStatus::planned);
  EXPECT_EQ(r->operator_name, "bob");
  EXPECT_TRUE(r->started_at.empty());
  EXPECT_TRUE(std::regex_match(r->created_at, std::regex(R"(\d{4}-\d\d-\d\dT\d\d:\d\d:\d\d\.\d{3}Z)")))
      << r->created_at;
  EXPECT_FALSE(store.get_run(id + 100));
  EXPECT_TRUE(make() > id);
  EXPECT_TRUE(store.get_run(id + 1)->sim_config.is_null());
}

TEST_F(RunStoreTest, StatusTransitionsSetTimesAndRefuseLeavingFinal) {
  const auto id = make();
  store.set_status(id, RunStatus::running);
  auto r = store.get_run(id);
  EXPECT_EQ(r->status, RunStatus::running);
  EXPECT_FALSE(r->started_at.empty());
  EXPECT_TRUE(r->ended_at.empty());
  const std::string started = r->started_at;
  store.set_status(id, RunStatus::paused, "operator");
  store.set_status(id, RunStatus::running);
  r = store.get_run(id);
  EXPECT_EQ(r->started_at, started);  // first running only
  store.set_status(id, RunStatus::aborted, "table fault");
  r = store.get_run(id);
  EXPECT_EQ(r->status, RunStatus::aborted);
  EXPECT_EQ(r->reason, "table fault");
  EXPECT_FALSE(r->ended_at.empty());
  EXPECT_GE(r->ended_at, r->started_at);
  EXPECT_NO_THROW(store.set_status(id, RunStatus::aborted));  // same final status: no-op
  EXPECT_THROW(store.set_status(id, RunStatus::running), StorageError);
  EXPECT_THROW(store.set_status(id + 1000, RunStatus::running), StorageError);
}

TEST_F(RunStoreTest, StatusNamesRoundTrip) {
  for (int i = 0; i <= static_cast<int>(RunStatus::interrupted); ++i) {
    const auto s = static_cast<RunStatus>(i);
    EXPECT_EQ(run_status_from_string(to_string(s)), s);
  }
  EXPECT_THROW(run_status_from_string("finished"), std::invalid_argument);
  EXPECT_TRUE(is_final(RunStatus::completed));
  EXPECT_TRUE(is_final(RunStatus::halted));
  EXPECT_FALSE(is_final(RunStatus::interrupted));
  EXPECT_FALSE(is_final(RunStatus::paused));
}

TEST_F(RunStoreTest, MarkInterruptedTurnsRunningAndPausedOnly) {
  const auto a = make(), b = make(), c = make(), d = make();
  store.set_status(a, RunStatus::running);
  store.set_status(b, RunStatus::running);
  store.set_status(b, RunStatus::paused);
  store.set_status(c, RunStatus::running);
  store.set_status(c, RunStatus::completed);
  const auto ids = store.mark_interrupted("daemon restarted");
  EXPECT_EQ(ids, (std::vector<std::int64_t>{a, b}));
  EXPECT_EQ(store.get_run(a)->status, RunStatus::interrupted);
  EXPECT_EQ(store.get_run(b)->reason, "daemon restarted");
  EXPECT_EQ(store.get_run(c)->status, RunStatus::completed);
  EXPECT_EQ(store.get_run(d)->status, RunStatus::planned);
  ASSERT_EQ(store.events(a).size(), 1u);
  EXPECT_EQ(store.events(a)[0].level, "warning");
  EXPECT_TRUE(store.mark_interrupted("again").empty());
  store.set_status(a, RunStatus::running);  // an interrupted run may be resumed
  EXPECT_EQ(store.get_run(a)->status, RunStatus::running);
}

TEST_F(RunStoreTest, SummaryListsAndCountsByStatus) {
  const auto real = make();
  const auto sim = store.create_run("noise", {{"duration_s", 60}}, {{"steps", json::array({1, 2, 3})}},
                                    {{"imu", "space4"}}, {{"seed", 7}}, "bob");
  store.set_status(sim, RunStatus::running);
  RunFilter f;
  f.summary = true;
  const auto rows = store.list_runs(f);
  ASSERT_EQ(rows.size(), 2u);
  const auto full = store.list_runs({});
  for (std::size_t i = 0; i < rows.size(); ++i) {
    // The summary fields equal the full record's; the big JSON columns are not read.
    EXPECT_EQ(rows[i].id, full[i].id);
    EXPECT_EQ(rows[i].procedure, full[i].procedure);
    EXPECT_EQ(rows[i].status, full[i].status);
    EXPECT_EQ(rows[i].created_at, full[i].created_at);
    EXPECT_EQ(rows[i].operator_name, full[i].operator_name);
    EXPECT_EQ(rows[i].progress, full[i].progress);
    EXPECT_TRUE(rows[i].plan.is_null());
    EXPECT_TRUE(rows[i].params.is_null());
    EXPECT_EQ(rows[i].sim_config.is_null(), full[i].sim_config.is_null());
  }
  EXPECT_EQ(rows[0].id, sim);
  EXPECT_FALSE(rows[0].sim_config.is_null());
  EXPECT_TRUE(rows[1].sim_config.is_null());
  const auto n = store.count_by_status();
  ASSERT_EQ(n.size(), 9u);
  EXPECT_EQ(n[static_cast<std::size_t>(RunStatus::planned)], 1);
  EXPECT_EQ(n[static_cast<std::size_t>(RunStatus::running)], 1);
  EXPECT_EQ(n[static_cast<std::size_t>(RunStatus::completed)], 0);
  EXPECT_EQ(real, rows[1].id);
}

TEST_F(RunStoreTest, ListRunsNewestFirstWithFilters) {
  std::vector<std::int64_t> ids;
  for (int i = 0; i < 6; ++i) ids.push_back(make(i % 2 ? "axes-m1" : "bias-static"));
  store.set_status(ids[1], RunStatus::running);
  store.set_status(ids[4], RunStatus::running);
  auto all = store.list_runs({});
  ASSERT_EQ(all.size(), 6u);
  EXPECT_EQ(all.front().id, ids[5]);
  EXPECT_EQ(all.back().id, ids[0]);
  auto running = store.list_runs(filter(RunStatus::running));
  ASSERT_EQ(running.size(), 2u);
  EXPECT_EQ(running[0].id, ids[4]);
  EXPECT_EQ(running[1].id, ids[1]);
  auto axes = store.list_runs(filter(std::nullopt, "axes-m1", 2));
  ASSERT_EQ(axes.size(), 2u);
  EXPECT_EQ(axes[0].id, ids[5]);
  EXPECT_EQ(axes[1].id, ids[3]);
  auto page = store.list_runs(filter(std::nullopt, "axes-m1", 2, ids[3]));
  ASSERT_EQ(page.size(), 1u);
  EXPECT_EQ(page[0].id, ids[1]);
  EXPECT_TRUE(store.list_runs(filter(RunStatus::failed)).empty());
  EXPECT_THROW(store.list_runs(filter(std::nullopt, std::nullopt, 0)), std::invalid_argument);
  EXPECT_THROW(store.list_runs(filter(std::nullopt, std::nullopt, 1001)), std::invalid_argument);
}

TEST_F(RunStoreTest, PlanAndProgress) {
  const auto id = make();
  store.set_plan(id, {{"steps", {1, 2, 3}}});
  store.set_progress(id, {{"step", 2}, {"fraction", 0.4}});
  const auto r = store.get_run(id);
  EXPECT_EQ(r->plan["steps"].size(), 3u);
  EXPECT_DOUBLE_EQ(r->progress["fraction"].get<double>(), 0.4);
  EXPECT_THROW(store.set_plan(id + 50, {}), StorageError);
}

TEST_F(RunStoreTest, Segments) {
  const auto id = make();
  const auto s1 = store.begin_segment(id, 0, "az 0", "static", 0, {{"azimuth_deg", 0}});
  store.end_segment(s1, 71999);
  const auto s2 = store.begin_segment(id, 0, "turn", "turn", 72000, {{"turn_angle_deg", 90}});
  auto segs = store.segments(id);
  ASSERT_EQ(segs.size(), 2u);
  EXPECT_EQ(segs[0].id, s1);
  EXPECT_EQ(segs[0].last_sample, 71999);
  EXPECT_EQ(segs[0].conditions["azimuth_deg"], 0);
  EXPECT_EQ(segs[1].id, s2);
  EXPECT_EQ(segs[1].kind, "turn");
  EXPECT_EQ(segs[1].first_sample, 72000);
  EXPECT_EQ(segs[1].last_sample, -1);
  EXPECT_THROW(store.end_segment(s2 + 10, 5), StorageError);
  // Closing with the conditions measured over the segment replaces them.
  store.end_segment(s2, 72999, {{"turn_angle_deg", 90}, {"table_angle_deg", 90.001}});
  segs = store.segments(id);
  EXPECT_EQ(segs[1].last_sample, 72999);
  EXPECT_DOUBLE_EQ(segs[1].conditions["table_angle_deg"].get<double>(), 90.001);
  EXPECT_EQ(segs[1].conditions["turn_angle_deg"], 90);
  EXPECT_THROW(store.end_segment(s2 + 10, 5, {}), StorageError);
  EXPECT_THROW(store.begin_segment(id + 10, 0, "x", "static", 0, {}), StorageError);  // foreign key
}

TEST_F(RunStoreTest, EventsPageByIdOldestFirst) {
  const auto id = make();
  const auto other = make();
  std::vector<std::int64_t> ev;
  for (int i = 0; i < 5; ++i)
    ev.push_back(store.add_event(id, "info", "engine", "step " + std::to_string(i), {{"i", i}}, i * 100));
  store.add_event(other, "error", "daq", "crc");
  auto all = store.events(id);
  ASSERT_EQ(all.size(), 5u);
  EXPECT_EQ(all[0].message, "step 0");
  EXPECT_EQ(all[4].sample, 400);
  EXPECT_EQ(all[2].data["i"], 2);
  auto page = store.events(id, ev[1], 2);
  ASSERT_EQ(page.size(), 2u);
  EXPECT_EQ(page[0].id, ev[2]);
  EXPECT_EQ(page[1].id, ev[3]);
  EXPECT_EQ(store.events(other).size(), 1u);
}

TEST_F(RunStoreTest, ResultsLatestPerPipeline) {
  const auto id = make();
  store.put_result(id, "bias", 1, {{"v", 1}});
  store.put_result(id, "allan", 1, {{"v", 2}});
  store.put_result(id, "bias", 2, {{"v", 3}});
  const auto res = store.results(id);
  ASSERT_EQ(res.size(), 2u);
  EXPECT_EQ(res[0].pipeline, "allan");
  EXPECT_EQ(res[1].pipeline, "bias");
  EXPECT_EQ(res[1].version, 2);
  EXPECT_EQ(res[1].result["v"], 3);
  EXPECT_FALSE(res[1].created_at.empty());
}

TEST_F(RunStoreTest, ResultsCarryTheirStream) {
  const auto id = make();
  store.put_result(id, "noise", 1, {{"v", 0}});
  store.put_result(id, "noise", 1, {{"v", 1}}, 1);
  store.put_result(id, "bias", 1, {{"v", 2}}, 1);
  store.put_result(id, "noise", 1, {{"v", 3}}, 1);  // stream 1's newer noise
  const auto all = store.results(id);
  ASSERT_EQ(all.size(), 3u);
  EXPECT_EQ(all[0].stream, 0);
  EXPECT_EQ(all[0].result["v"], 0);
  EXPECT_EQ(all[1].stream, 1);
  EXPECT_EQ(all[1].pipeline, "bias");
  EXPECT_EQ(all[2].stream, 1);
  EXPECT_EQ(all[2].result["v"], 3);
  const auto one = store.results(id, 1);
  ASSERT_EQ(one.size(), 2u);
  EXPECT_EQ(one[1].result["v"], 3);
  ASSERT_EQ(store.results(id, 0).size(), 1u);
  EXPECT_TRUE(store.results(id, 2).empty());
  EXPECT_THROW(store.put_result(id, "noise", 1, {}, -1), std::invalid_argument);
}

TEST_F(RunStoreTest, OneStoreIsSafeToShareBetweenThreads) {
  const auto id = make();
  std::vector<std::thread> threads;
  for (int t = 0; t < 4; ++t) {
    threads.emplace_back([&, t] {
      for (int i = 0; i < 50; ++i) {
        store.add_event(id, "info", "engine", fmt::format("t{} e{}", t, i));
        store.set_progress(id, {{"t", t}, {"i", i}});
        ASSERT_TRUE(store.get_run(id));
      }
    });
  }
  for (auto& th : threads) th.join();
  EXPECT_EQ(store.events(id).size(), 200u);
  EXPECT_TRUE(store.integrity_ok());
}

TEST_F(RunStoreTest, IntegrityAndPersistenceAcrossReopen) {
  const auto id = make();
  store.set_status(id, RunStatus::running);
  EXPECT_TRUE(store.integrity_ok());
  RunStore second(store.path());  // a second connection sees committed state
  EXPECT_EQ(second.get_run(id)->status, RunStatus::running);
  second.set_status(id, RunStatus::completed);
  EXPECT_EQ(store.get_run(id)->status, RunStatus::completed);
}

}  // namespace
}  // namespace fogrig::storage
