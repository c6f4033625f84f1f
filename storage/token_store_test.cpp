#include "storage/token_store.hpp"

#include <gtest/gtest.h>

#include <stdexcept>
#include <string>

#include "storage/database.hpp"
#include "storage/testing/support.hpp"

namespace fogrig::storage {
namespace {

const std::string kHashA(64, 'a');
const std::string kHashB(64, 'b');

TEST(TokenStore, AddFindListAndRevoke) {
  testing::TempDir dir;
  TokenStore tokens(dir.file("t.db"));
  EXPECT_TRUE(tokens.list().empty());
  const auto t = tokens.add("ci", "operator", kHashA, "2030-01-31", "cli");
  EXPECT_EQ(t.expires_at, "2030-01-31T00:00:00.000Z");
  EXPECT_EQ(token_state(t, utc_now_iso()), std::string("active"));
  const auto found = tokens.find_by_sha256(kHashA);
  ASSERT_TRUE(found);
  EXPECT_EQ(found->name, "ci");
  EXPECT_EQ(found->role, "operator");
  EXPECT_EQ(found->created_by, "cli");
  EXPECT_FALSE(tokens.find_by_sha256(kHashB));
  tokens.add("alice", "admin", kHashB, "", "ci");
  const auto all = tokens.list();
  ASSERT_EQ(all.size(), 2u);
  EXPECT_EQ(all[0].name, "alice");  // by name

  EXPECT_TRUE(tokens.revoke("ci"));
  const auto revoked = tokens.find_by_name("ci");
  ASSERT_TRUE(revoked);
  EXPECT_FALSE(revoked->revoked_at.empty());
  EXPECT_EQ(token_state(*revoked, utc_now_iso()), std::string("revoked"));
  EXPECT_TRUE(tokens.revoke("ci"));  // again: keeps the first time
  EXPECT_EQ(tokens.find_by_name("ci")->revoked_at, revoked->revoked_at);
  EXPECT_FALSE(tokens.revoke("nobody"));
}

TEST(TokenStore, RefusesDuplicatesAndBadFields) {
  testing::TempDir dir;
  TokenStore tokens(dir.file("t.db"));
  tokens.add("ci", "viewer", kHashA, "", "");
  try {
    tokens.add("ci", "viewer", kHashB, "", "");
    FAIL() << "duplicate name stored";
  } catch (const StorageError& e) {
    EXPECT_EQ(e.kind(), StorageErrorKind::constraint);
  }
  EXPECT_THROW(tokens.add("other", "viewer", kHashA, "", ""), StorageError);  // same secret
  EXPECT_THROW(tokens.add("x", "root", kHashB, "", ""), std::invalid_argument);
  EXPECT_THROW(tokens.add("", "viewer", kHashB, "", ""), std::invalid_argument);
  EXPECT_THROW(tokens.add("x", "viewer", "abc", "", ""), std::invalid_argument);
  EXPECT_THROW(tokens.add("x", "viewer", kHashB, "2026-02-30", ""), std::invalid_argument);
  EXPECT_EQ(tokens.list().size(), 1u);
}

TEST(TokenStore, NormalizesExpiry) {
  EXPECT_EQ(normalize_expiry(""), "");
  EXPECT_EQ(normalize_expiry("2027-03-01"), "2027-03-01T00:00:00.000Z");
  EXPECT_EQ(normalize_expiry("2027-03-01T12:30:05Z"), "2027-03-01T12:30:05.000Z");
  EXPECT_EQ(normalize_expiry("2027-03-01T12:30:05.250Z"), "2027-03-01T12:30:05.250Z");
  for (const char* bad : {"2027-13-01", "2027-1-01", "tomorrow", "2027-03-01T25:00:00Z",
                          "2027-03-01T12:30:05", "2027-03-01 12:30:05Z"}) {
    try {
      normalize_expiry(bad);
      ADD_FAILURE() << bad << " accepted";
    } catch (const std::invalid_argument& e) {
      EXPECT_NE(std::string(e.what()).find("expires"), std::string::npos) << e.what();
    }
  }
  TokenRecord t;
  t.expires_at = "2020-01-01T00:00:00.000Z";
  EXPECT_EQ(token_state(t, utc_now_iso()), std::string("expired"));
}

TEST(AuditStore, AppendsAndFiltersNewestFirst) {
  testing::TempDir dir;
  AuditStore audit(dir.file("a.db"));
  AuditEntry e;
  e.token = "ci";
  e.role = "operator";
  e.client = "127.0.0.1";
  e.method = "POST";
  e.path = "/api/v1/runs";
  e.summary = std::string(2000, 's');
  e.status = 201;
  e.outcome = "id 1";
  const auto first = audit.append(e);
  e.token = "";
  e.role = "";
  e.status = 401;
  const auto second = audit.append(e);
  EXPECT_GT(second, first);
  const auto all = audit.list({});
  ASSERT_EQ(all.size(), 2u);
  EXPECT_EQ(all[0].id, second);
  EXPECT_EQ(all[0].status, 401);
  EXPECT_EQ(all[1].token, "ci");
  EXPECT_EQ(all[1].summary.size(), kAuditTextMax);
  EXPECT_FALSE(all[1].time.empty());
  AuditFilter only_ci;
  only_ci.token = "ci";
  EXPECT_EQ(audit.list(only_ci).size(), 1u);
  AuditFilter later;
  later.since = "2999-01-01T00:00:00.000Z";
  EXPECT_TRUE(audit.list(later).empty());
  AuditFilter one;
  one.limit = 1;
  EXPECT_EQ(audit.list(one).size(), 1u);
  one.limit = 0;
  EXPECT_THROW(audit.list(one), std::invalid_argument);
}

}  // namespace
}  // namespace fogrig::storage
