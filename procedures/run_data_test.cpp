// load_run_data on a batch: a unit's stream read on the segments the engine recorded on stream 0
// takes the samples of the same rig time, found from the units' time tags (each stream counts its
// indices from its own first sample), with the encoder readings' times moved with them; a stream
// whose tags count another clock is read by index, as before.
#include <gtest/gtest.h>
#include <unistd.h>

#include <filesystem>

#include "procedures/run_analysis.hpp"
#include "storage/run_store.hpp"
#include "storage/sample_store.hpp"

namespace fogrig::procedures {
namespace {

class RunDataStreams : public ::testing::Test {
 protected:
  void SetUp() override {
    dir_ = std::filesystem::temp_directory_path() / ("fogrig_run_data_" + std::to_string(::getpid()));
    std::filesystem::remove_all(dir_);
    std::filesystem::create_directories(dir_);
    db_ = (dir_ / "runs.db").string();
  }
  void TearDown() override { std::filesystem::remove_all(dir_); }
  std::filesystem::path dir_;
  std::string db_;
};

TEST_F(RunDataStreams, AnotherUnitsStreamIsReadAtTheSameRigTime) {
  storage::RunStore store(db_);
  const auto run = store.create_run("custom", {}, {}, {}, {}, "");
  const double lsb = storage::default_rate_lsb_rads();
  {
    storage::SampleWriter writer(db_);
    storage::StreamLayout layout;
    for (int s = 0; s < 3; ++s) writer.open_stream(run, s, layout);
    // The table starts turning at rig sample 1000 (t = 5 s): rate 1000 counts from then on.
    // Stream 1 started 37 samples before stream 0 (its index of rig sample n is n + 37); stream 2
    // too, but its tags count a free-running clock of another phase.
    for (std::int64_t i = 0; i < 3000; ++i)
      for (int s = 0; s < 3; ++s) {
        core::RawSample r;
        r.index = i;
        const std::int64_t n = s == 0 ? i : i - 37;  // the rig sample it is
        r.time_us = static_cast<std::uint32_t>(n * 5000 + (s == 2 ? 1234 : 0));
        r.rate[0] = n >= 1000 ? 1000 : 0;
        writer.push(run, s, r);
      }
    writer.flush();
  }
  const auto seg = store.begin_segment(run, 0, "rate", "rate", 1000, {});
  store.end_segment(seg, 1999,
                    {{"rate_dps", 1.0}, {"table_angle_start_s", 5.0}, {"table_angle_end_s", 10.0}});

  const StoredRun s0 = load_run_data(db_, run, {});
  ASSERT_EQ(s0.segments.size(), 1u);
  EXPECT_EQ(s0.segments[0].segment.first_sample, 1000);
  for (double v : s0.segments[0].rate[0]) ASSERT_DOUBLE_EQ(v, 1000 * lsb);

  LoadOptions o1;
  o1.stream = 1;
  const StoredRun s1 = load_run_data(db_, run, o1);
  ASSERT_EQ(s1.segments.size(), 1u);
  const auto& g1 = s1.segments[0];
  EXPECT_EQ(g1.segment.first_sample, 1037);
  EXPECT_EQ(g1.segment.last_sample, 2036);
  EXPECT_EQ(g1.missing, 0);
  ASSERT_EQ(g1.rate[0].size(), 1000u);
  for (double v : g1.rate[0]) ASSERT_DOUBLE_EQ(v, 1000 * lsb) << "a sample from before the turn";
  EXPECT_DOUBLE_EQ(g1.segment.conditions["table_angle_start_s"].get<double>(), 5.0 + 37 / 200.0);
  EXPECT_DOUBLE_EQ(g1.segment.conditions["table_angle_end_s"].get<double>(), 10.0 + 37 / 200.0);

  LoadOptions o2;
  o2.stream = 2;
  const StoredRun s2 = load_run_data(db_, run, o2);
  ASSERT_EQ(s2.segments.size(), 1u);
  EXPECT_EQ(s2.segments[0].segment.first_sample, 1000) << "tags of another clock: by index";
  EXPECT_DOUBLE_EQ(s2.segments[0].segment.conditions["table_angle_start_s"].get<double>(), 5.0);
}

}  // namespace
}  // namespace fogrig::procedures
