#include "storage/certificate_store.hpp"

#include <fmt/format.h>
#include <gtest/gtest.h>

#include <thread>
#include <vector>

#include "storage/database.hpp"
#include "storage/testing/support.hpp"

namespace fogrig::storage {
namespace {

IssuedCertificate cert(const std::string& id, std::int64_t acceptance, const std::string& issued_at,
                       const std::string& doc) {
  return {id, acceptance, issued_at, doc};
}

TEST(CertificateStore, KeepsEachDocumentsExactBytesOnARealFile) {
  testing::TempDir dir;
  const auto path = dir.file("rig.db");
  const std::string doc = "{\n  \"certificate_id\": \"FRC-rigA-1-20261220T153000Z\",\n  \"x\": 1.5e-07\n}\n";
  {
    CertificateStore store(path);
    const auto stored = store.add(cert("FRC-rigA-1-20261220T153000Z", 1, "2026-12-20T15:30:00Z", doc));
    EXPECT_EQ(stored.document, doc);
    store.add(cert("FRC-rigA-1-20261220T153100Z", 1, "2026-12-20T15:31:00Z", "{}\n"));
    store.add(cert("FRC-rigA-2-20261220T153000Z", 2, "2026-12-20T15:30:00Z", "{\"b\": 2}\n"));
  }
  CertificateStore again(path);  // a second connection on the same file reads what the first wrote
  EXPECT_EQ(again.count(), 3);
  const auto got = again.get("FRC-rigA-1-20261220T153000Z");
  ASSERT_TRUE(got);
  EXPECT_EQ(got->document, doc);
  EXPECT_EQ(got->acceptance_id, 1);
  EXPECT_EQ(got->issued_at, "2026-12-20T15:30:00Z");
  EXPECT_FALSE(again.get("FRC-rigA-9-20261220T153000Z"));
  const auto of1 = again.for_acceptance(1);
  ASSERT_EQ(of1.size(), 2u);
  EXPECT_EQ(of1[0].certificate_id, "FRC-rigA-1-20261220T153100Z");  // newest first
  EXPECT_EQ(of1[1].certificate_id, "FRC-rigA-1-20261220T153000Z");
  EXPECT_TRUE(again.for_acceptance(7).empty());
}

TEST(CertificateStore, TheSameIdTwiceKeepsTheFirstDocument) {
  testing::TempDir dir;
  CertificateStore store(dir.file("rig.db"));
  store.add(cert("FRC-a-1-20261220T153000Z", 1, "2026-12-20T15:30:00Z", "first\n"));
  const auto second = store.add(cert("FRC-a-1-20261220T153000Z", 1, "2026-12-20T15:30:00Z", "second\n"));
  EXPECT_EQ(second.document, "first\n");
  EXPECT_EQ(store.count(), 1);
}

TEST(CertificateStore, RefusesARowWithoutItsKeys) {
  testing::TempDir dir;
  CertificateStore store(dir.file("rig.db"));
  EXPECT_THROW(store.add(cert("", 1, "t", "{}")), std::invalid_argument);
  EXPECT_THROW(store.add(cert("FRC-a-0-20261220T153000Z", 0, "t", "{}")), std::invalid_argument);
  EXPECT_EQ(store.count(), 0);
}

// Two processes' worth of writers (the daemon's route and `fogrig certificate` beside it): two
// connections adding at once lose nothing.
TEST(CertificateStore, TwoConnectionsAddingAtOnceLoseNothing) {
  testing::TempDir dir;
  const auto path = dir.file("rig.db");
  { CertificateStore init(path); }
  std::vector<std::thread> writers;
  writers.reserve(2);
  for (int w = 0; w < 2; ++w)
    writers.emplace_back([&, w] {
      CertificateStore store(path);
      for (int i = 0; i < 50; ++i)
        store.add(cert(fmt::format("FRC-a-{}-{:06}", w + 1, i), w + 1, "2026-12-20T15:30:00Z", "{}\n"));
    });
  for (auto& t : writers) t.join();
  CertificateStore store(path);
  EXPECT_EQ(store.count(), 100);
  EXPECT_EQ(store.for_acceptance(2).size(), 50u);
}

}  // namespace
}  // namespace fogrig::storage
