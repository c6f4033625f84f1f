// The audit cap's bookkeeping (web/audit_cap.hpp) on explicit times; through the API in
// api_tokens_test.cpp (AFloodOfRefusalsIsCappedAndCountedInTheAudit).
#include "web/audit_cap.hpp"

#include <gtest/gtest.h>

namespace fogrig::web {
namespace {

using Clock = AuditCap::Clock;
using std::chrono::milliseconds;
using std::chrono::seconds;

TEST(AuditCap, RecordsTheFirstRefusalsOfAWindowAndCountsTheRest) {
  AuditCap cap({3, seconds(10), 100});
  const auto t0 = Clock::time_point{} + seconds(1'000'000);
  std::vector<AuditCap::Suppressed> ended;
  int recorded = 0;
  for (int i = 0; i < 10; ++i) recorded += cap.admit("10.0.0.1", t0 + milliseconds(100 * i), ended) ? 1 : 0;
  EXPECT_EQ(recorded, 3);
  EXPECT_TRUE(ended.empty());
  EXPECT_TRUE(cap.admit("10.0.0.2", t0 + seconds(1), ended)) << "another address has its own window";
  EXPECT_TRUE(cap.take_ended(t0 + seconds(9)).empty()) << "the window is still open";

  const auto s = cap.take_ended(t0 + seconds(10));
  ASSERT_EQ(s.size(), 1u) << "10.0.0.2 had nothing suppressed: no summary";
  EXPECT_EQ(s[0].client, "10.0.0.1");
  EXPECT_EQ(s[0].count, 7u);
  EXPECT_EQ(s[0].first, t0 + milliseconds(300));
  EXPECT_EQ(s[0].last, t0 + milliseconds(900));
  EXPECT_TRUE(cap.take_ended(t0 + seconds(11)).empty()) << "taken once";
  EXPECT_TRUE(cap.admit("10.0.0.1", t0 + seconds(11), ended)) << "a new window records again";
}

TEST(AuditCap, ARefusalAfterItsWindowGivesTheSummaryOfTheOldOne) {
  AuditCap cap({1, seconds(5), 100});
  const auto t0 = Clock::time_point{} + seconds(1'000'000);
  std::vector<AuditCap::Suppressed> ended;
  EXPECT_TRUE(cap.admit("a", t0, ended));
  EXPECT_FALSE(cap.admit("a", t0 + seconds(1), ended));
  EXPECT_FALSE(cap.admit("a", t0 + seconds(2), ended));
  EXPECT_TRUE(cap.admit("a", t0 + seconds(6), ended));
  ASSERT_EQ(ended.size(), 1u);
  EXPECT_EQ(ended[0].count, 2u);
}

TEST(AuditCap, AddressesBeyondTheLimitShareOneWindowAndTakeAllEmptiesTheCap) {
  AuditCap cap({2, seconds(60), 2});
  const auto t0 = Clock::time_point{} + seconds(1'000'000);
  std::vector<AuditCap::Suppressed> ended;
  EXPECT_TRUE(cap.admit("a", t0, ended));
  EXPECT_TRUE(cap.admit("b", t0, ended));
  int recorded = 0;
  for (int i = 0; i < 10; ++i) recorded += cap.admit("c" + std::to_string(i), t0, ended) ? 1 : 0;
  EXPECT_EQ(recorded, 2) << "the cap tracks 2 addresses; the others share one window";
  auto all = cap.take_all();
  ASSERT_EQ(all.size(), 1u);
  EXPECT_EQ(all[0].client, "(other addresses)");
  EXPECT_EQ(all[0].count, 8u);
  EXPECT_TRUE(cap.take_all().empty());
  EXPECT_TRUE(cap.admit("a", t0 + seconds(1), ended)) << "emptied: a new window";
}

}  // namespace
}  // namespace fogrig::web
