// The suspenders' decisions (pure): table status and interlock, chamber band, link-error window.
// The probes against the emulated devices are EngineRigTest's.
#include "procedures/suspenders.hpp"

#include <gtest/gtest.h>

namespace fogrig::procedures::detail {
namespace {

TEST(Suspenders, TableFaultAndOpenInterlockTripWithThePolicy) {
  EXPECT_FALSE(table_status_trip(1, {rig::TableAxisState::settled, 0}, SuspendPolicy::abort));
  EXPECT_FALSE(table_status_trip(1, {rig::TableAxisState::moving, 0}, SuspendPolicy::abort));
  const auto f = table_status_trip(2, {rig::TableAxisState::fault, 7}, SuspendPolicy::pause);
  ASSERT_TRUE(f);
  EXPECT_EQ(f->kind, SuspenderKind::table);
  EXPECT_EQ(f->what, "table fault on axis 2 (code 7)");
  EXPECT_EQ(f->policy, SuspendPolicy::pause);

  EXPECT_FALSE(table_interlock_trip(1, rig::TableInterlock::closed, SuspendPolicy::abort));
  const auto open = table_interlock_trip(3, rig::TableInterlock::open, SuspendPolicy::abort);
  ASSERT_TRUE(open);
  EXPECT_EQ(open->what, "table interlock open on axis 3");
  EXPECT_EQ(open->policy, SuspendPolicy::abort);
  EXPECT_EQ(table_interlock_trip(1, rig::TableInterlock::fault, SuspendPolicy::abort)->what,
            "table interlock fault on axis 1");
}

TEST(Suspenders, ChamberOutOfBandOnlyBeyondTheBand) {
  EXPECT_FALSE(chamber_band_trip(42.9, 40.0, 3.0, SuspendPolicy::pause));
  EXPECT_FALSE(chamber_band_trip(37.0, 40.0, 3.0, SuspendPolicy::pause));  // exactly on the band's edge
  EXPECT_FALSE(chamber_band_trip(10.0, 40.0, 0.0, SuspendPolicy::pause));  // band 0: off
  const auto t = chamber_band_trip(36.5, 40.0, 3.0, SuspendPolicy::pause);
  ASSERT_TRUE(t);
  EXPECT_EQ(t->kind, SuspenderKind::chamber);
  EXPECT_EQ(t->what, "chamber out of band: air 36.50 °C, set point 40.00 °C (band ±3.00 °C)");
}

TEST(Suspenders, KindAndPolicyNamesAreTheEventTexts) {
  EXPECT_STREQ(to_string(SuspenderKind::stream), "stream");
  EXPECT_STREQ(to_string(SuspenderKind::chamber), "chamber");
  EXPECT_STREQ(to_string(SuspenderKind::table), "table");
  EXPECT_STREQ(to_string(SuspenderKind::link), "link");
  EXPECT_STREQ(to_string(SuspendPolicy::pause), "pause");
  EXPECT_STREQ(to_string(SuspendPolicy::abort), "abort");
}

TEST(Suspenders, LinkSnapshotReadsTheCountersItWatches) {
  daq::LinkCounters c;
  c.frames = 100;
  c.crc_errors = 3;
  c.sync_losses = 9;
  c.lost_samples = 2;
  const LinkSnapshot s = link_snapshot(c, 42);
  EXPECT_EQ(s.index, 42);
  EXPECT_EQ(s.frames, 100);
  EXPECT_EQ(s.crc_errors, 3);
  EXPECT_EQ(s.lost_samples, 2);
}

// 200 Hz, link_window_s 10 s = 2000 samples, link_error_rate 1 %.
class LinkWindow : public ::testing::Test {
 protected:
  std::optional<Suspended> add(std::int64_t index, std::int64_t frames, std::int64_t lost) {
    // One lost frame is a CRC error and a counter gap, as the decoder counts a corrupted frame.
    return window.add({index, frames, lost, lost}, so, 200.0);
  }
  SuspenderOptions so;
  LinkErrorWindow window;
};

TEST_F(LinkWindow, ALostFrameCountsOnceOverAFullWindow) {
  EXPECT_FALSE(add(0, 0, 0));
  EXPECT_FALSE(add(2000, 2000, 0));
  // 40 of 2000 frames lost over the last full window (2 %): CRC error and gap are one frame.
  const auto t = add(4000, 3960, 40);
  ASSERT_TRUE(t);
  EXPECT_EQ(t->kind, SuspenderKind::link);
  EXPECT_EQ(t->policy, SuspendPolicy::pause);
  EXPECT_EQ(t->what, "link error rate 0.0200 above 0.0100 (40 frames lost of 2000 in 10.0 s of rig time)");
}

TEST_F(LinkWindow, BelowTheRateOverAFullWindowDoesNotTrip) {
  EXPECT_FALSE(add(0, 0, 0));
  EXPECT_FALSE(add(2000, 1990, 10));  // 0.5 %
  EXPECT_FALSE(add(4000, 3985, 15));  // base 2000: 5 of 2000 lost
}

TEST_F(LinkWindow, ABurstTripsBeforeAFullWindowOnlyAboveTheRateOfAFullOne) {
  EXPECT_FALSE(add(0, 0, 0));
  EXPECT_FALSE(add(200, 180, 20));  // 20 lost: not more than 1 % of 2000
  const auto t = add(400, 370, 30);
  ASSERT_TRUE(t);
  EXPECT_EQ(t->what, "link error rate 0.0750 above 0.0100 (30 frames lost of 400 in 2.0 s of rig time)");
}

TEST_F(LinkWindow, RestartedCountersStartANewWindow) {
  EXPECT_FALSE(add(0, 0, 0));
  EXPECT_FALSE(add(200, 180, 20));
  // A new link: its counters start again; the window starts at its first reading.
  EXPECT_FALSE(add(300, 10, 0));
  const auto t = add(500, 195, 25);
  ASSERT_TRUE(t);
  EXPECT_EQ(t->what, "link error rate 0.1190 above 0.0100 (25 frames lost of 210 in 1.0 s of rig time)");
  window.clear();
  EXPECT_FALSE(add(500, 195, 25));  // one reading: nothing lost within the window
}

}  // namespace
}  // namespace fogrig::procedures::detail
