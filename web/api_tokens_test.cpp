// Tokens managed at run time and the audit trail: the Authenticator with database tokens
// (storage::TokenStore), and /api/v1/tokens, /whoami and /audit through the real HTTP server.
#include <fmt/chrono.h>

#include <map>
#include <set>
#include <thread>

#include "core/sha256.hpp"
#include "storage/database.hpp"
#include "storage/token_store.hpp"
#include "web/testing/api_fixture.hpp"

namespace fogrig::web {
namespace {

using testing::error_of;

constexpr const char* kSeedAdmin = "seed-admin-token-0123456789abcdef";
constexpr const char* kSeedViewer = "seed-viewer-token-0123456789abcdef";

std::string hex_of(const std::string& secret) { return core::sha256_hex(secret); }

AuthOptions seed_options() {
  AuthOptions o;
  o.enabled = true;
  o.tokens = {{"root", Role::admin, core::sha256(kSeedAdmin)},
              {"vera", Role::viewer, core::sha256(kSeedViewer)}};
  o.max_failures = 100;
  return o;
}

TEST(TokenSecret, Is32RandomBytesAsBase64Url) {
  std::set<std::string> seen;
  for (int i = 0; i < 50; ++i) {
    const auto s = new_token_secret();
    ASSERT_EQ(s.size(), 43u);  // 256 bit in unpadded base64url
    EXPECT_EQ(s.find_first_not_of("ABCDEFGHIJKLMNOPQRSTUVWXYZabcdefghijklmnopqrstuvwxyz0123456789-_"),
              std::string::npos)
        << s;
    seen.insert(s);
  }
  EXPECT_EQ(seen.size(), 50u);
}

TEST(AuthenticatorDatabase, AddWorksAtOnceRevokeAndExpiryFailTheNextCheck) {
  testing::TempDir dir;
  storage::TokenStore store(dir.file("t.db"));
  Authenticator auth(seed_options(), &store);
  const std::string secret = new_token_secret();
  EXPECT_EQ(auth.check("Bearer " + secret, "10.0.0.1", Role::viewer, true).kind, AuthDecision::unauthorized);

  store.add("ci", "operator", hex_of(secret), "", "test");
  auto d = auth.check("Bearer " + secret, "10.0.0.1", Role::operator_, false);
  EXPECT_EQ(d.kind, AuthDecision::allowed) << d.message;
  EXPECT_EQ(d.who, "ci");
  EXPECT_EQ(d.source, "database");
  ASSERT_TRUE(d.role);
  EXPECT_EQ(*d.role, Role::operator_);
  EXPECT_EQ(auth.check("Bearer " + secret, "10.0.0.1", Role::admin, false).kind, AuthDecision::forbidden);

  ASSERT_TRUE(store.revoke("ci"));
  d = auth.check("Bearer " + secret, "10.0.0.1", Role::operator_, false);
  EXPECT_EQ(d.kind, AuthDecision::unauthorized);
  EXPECT_EQ(d.message, "the bearer token has been revoked");
  EXPECT_EQ(d.message.find("ci"), std::string::npos);
  EXPECT_EQ(d.message.find(secret), std::string::npos);

  // Expiry: valid until its time, refused from the first check after it.
  const std::string soon = new_token_secret();
  const auto until = std::chrono::system_clock::now() + std::chrono::milliseconds(1500);
  const auto secs = std::chrono::floor<std::chrono::seconds>(until);
  store.add("soon", "viewer", hex_of(soon), fmt::format("{:%Y-%m-%dT%H:%M:%S}Z", secs), "test");
  EXPECT_EQ(auth.check("Bearer " + soon, "10.0.0.1", Role::viewer, true).kind, AuthDecision::allowed);
  std::this_thread::sleep_until(secs + std::chrono::milliseconds(50));
  d = auth.check("Bearer " + soon, "10.0.0.1", Role::viewer, true);
  EXPECT_EQ(d.kind, AuthDecision::unauthorized);
  EXPECT_EQ(d.message, "the bearer token has expired");

  // The config's tokens still work beside the database's.
  d = auth.check(std::string("Bearer ") + kSeedAdmin, "10.0.0.1", Role::admin, false);
  EXPECT_EQ(d.kind, AuthDecision::allowed);
  EXPECT_EQ(d.who, "root");
  EXPECT_EQ(d.source, "config");
  EXPECT_EQ(auth.failures(), 3u);  // unknown, revoked, expired
}

ApiHooks control_hooks(std::string* operator_seen) {
  ApiHooks h;
  h.start_run = [operator_seen](const std::string&, const nlohmann::json&, const std::string& op) {
    *operator_seen = op;
    return std::int64_t{9};
  };
  h.control_run = [](std::int64_t, const std::string&) {};
  return h;
}

class TokenApiTest : public testing::ApiServerTest {
 protected:
  void SetUp() override { auth = seed_options(); }
  ClientResponse as(const std::string& token, const std::string& method, const std::string& target,
                    const std::string& body = {}) {
    Headers h{{"Content-Type", std::string(kJsonContentType)}};
    if (!token.empty()) h["Authorization"] = "Bearer " + token;
    return client->request(method, target, body, h);
  }
  std::string operator_seen;
};

TEST_F(TokenApiTest, AddUseRevokeThroughTheApi) {
  start(control_hooks(&operator_seen));
  // Only admin manages tokens.
  EXPECT_EQ(as(kSeedViewer, "GET", "/api/v1/tokens").status, 403);
  EXPECT_EQ(as("", "GET", "/api/v1/tokens").status, 401);
  auto r = as(kSeedAdmin, "POST", "/api/v1/tokens", R"({"name": "otto", "role": "operator"})");
  ASSERT_EQ(r.status, 201) << r.body;
  const std::string secret = r.json()["secret"];
  EXPECT_EQ(secret.size(), 43u);
  EXPECT_EQ(r.json()["created_by"], "root");
  EXPECT_EQ(r.header("Location"), "/api/v1/tokens/otto");

  // Works at once; the run it starts names it as the operator when the body names none.
  r = as(secret, "GET", "/api/v1/whoami");
  ASSERT_EQ(r.status, 200) << r.body;
  EXPECT_EQ(r.json()["name"], "otto");
  EXPECT_EQ(r.json()["role"], "operator");
  EXPECT_EQ(r.json()["source"], "database");
  EXPECT_EQ(as(secret, "POST", "/api/v1/runs", R"({"procedure": "static-bias"})").status, 201);
  EXPECT_EQ(operator_seen, "otto");
  EXPECT_EQ(as(secret, "POST", "/api/v1/runs", R"({"procedure": "static-bias", "operator": "jo"})").status,
            201);
  EXPECT_EQ(operator_seen, "jo");

  // The list holds both sources and never a secret or a hash.
  r = as(kSeedAdmin, "GET", "/api/v1/tokens");
  ASSERT_EQ(r.status, 200);
  EXPECT_EQ(r.body.find(secret), std::string::npos);
  EXPECT_EQ(r.body.find(core::sha256_hex(secret)), std::string::npos);
  std::map<std::string, nlohmann::json> by_name;
  const auto listed = r.json();
  for (const auto& t : listed["tokens"]) by_name[t["name"]] = t;
  ASSERT_EQ(by_name.size(), 3u);
  EXPECT_EQ(by_name["root"]["source"], "config");
  EXPECT_EQ(by_name["root"]["revocable"], false);
  EXPECT_EQ(by_name["otto"]["source"], "database");
  EXPECT_EQ(by_name["otto"]["state"], "active");

  // Revoked: the next request is a 401 that names nothing secret.
  EXPECT_EQ(as(kSeedAdmin, "DELETE", "/api/v1/tokens/otto").status, 200);
  r = as(secret, "GET", "/api/v1/runs");
  EXPECT_EQ(r.status, 401);
  EXPECT_EQ(error_of(r)["message"], "the bearer token has been revoked");
  EXPECT_EQ(as(kSeedAdmin, "DELETE", "/api/v1/tokens/root").status, 409);  // config: read-only
  EXPECT_EQ(as(kSeedAdmin, "DELETE", "/api/v1/tokens/nobody").status, 404);
}

TEST_F(TokenApiTest, BadInputNamesTheField) {
  start();
  const auto field_of = [&](const std::string& body) {
    const auto r = as(kSeedAdmin, "POST", "/api/v1/tokens", body);
    EXPECT_EQ(r.status, 400) << body << " " << r.body;
    return error_of(r).value("field", std::string());
  };
  EXPECT_EQ(field_of(R"({"name": "x", "role": "root"})"), "role");
  EXPECT_EQ(field_of(R"({"name": "x", "role": "viewer", "expires": "2027-02-30"})"), "expires");
  EXPECT_EQ(field_of(R"({"name": "x", "role": "viewer", "expires": "2020-01-01"})"), "expires");
  EXPECT_EQ(field_of(R"({"name": "a b", "role": "viewer"})"), "name");
  EXPECT_EQ(field_of(R"({"role": "viewer"})"), "name");
  EXPECT_EQ(field_of(R"({"name": "x", "role": "viewer", "secret": "mine"})"), "secret");
  EXPECT_EQ(as(kSeedAdmin, "POST", "/api/v1/tokens", R"({"name": "x", "role": "viewer"})").status, 201);
  EXPECT_EQ(as(kSeedAdmin, "POST", "/api/v1/tokens", R"({"name": "x", "role": "admin"})").status, 409);
  EXPECT_EQ(as(kSeedAdmin, "POST", "/api/v1/tokens", R"({"name": "vera", "role": "admin"})").status, 409);
  EXPECT_EQ(error_of(as(kSeedAdmin, "GET", "/api/v1/audit?since=yesterday"))["field"], "since");
}

TEST_F(TokenApiTest, AuditRecordsEveryChangingRequestAndNoRead) {
  start(control_hooks(&operator_seen));
  EXPECT_EQ(as(kSeedAdmin, "POST", "/api/v1/runs", R"({"procedure": "static-bias"})").status, 201);
  EXPECT_EQ(as(kSeedViewer, "POST", "/api/v1/runs/1/stop").status, 403);
  EXPECT_EQ(as("wrong-token", "POST", "/api/v1/runs/1/pause").status, 401);
  const auto added = as(kSeedAdmin, "POST", "/api/v1/tokens", R"({"name": "ci", "role": "viewer"})");
  ASSERT_EQ(added.status, 201);
  EXPECT_EQ(as(kSeedAdmin, "GET", "/api/v1/runs").status, 200);  // a read: not recorded

  auto r = as(kSeedAdmin, "GET", "/api/v1/audit");
  ASSERT_EQ(r.status, 200) << r.body;
  const auto entries = r.json()["entries"];
  ASSERT_EQ(entries.size(), 4u) << r.body;
  // Newest first.
  EXPECT_EQ(entries[0]["path"], "/api/v1/tokens");
  EXPECT_EQ(entries[0]["status"], 201);
  EXPECT_EQ(entries[0]["token"], "root");
  EXPECT_EQ(entries[0]["role"], "admin");
  EXPECT_EQ(entries[0]["summary"], R"(name="ci" role="viewer")");
  EXPECT_EQ(entries[1]["status"], 401);
  EXPECT_EQ(entries[1]["token"], "");
  EXPECT_EQ(entries[1]["outcome"], "the bearer token is not valid");
  EXPECT_EQ(entries[2]["status"], 403);
  EXPECT_EQ(entries[2]["token"], "vera");
  EXPECT_EQ(entries[2]["method"], "POST");
  EXPECT_EQ(entries[2]["path"], "/api/v1/runs/1/stop");
  EXPECT_EQ(entries[3]["status"], 201);
  EXPECT_EQ(entries[3]["outcome"], "ok id=9");
  EXPECT_EQ(entries[3]["client"], "127.0.0.1");
  // The secret of the new token is in no entry.
  EXPECT_EQ(r.body.find(added.json()["secret"].get<std::string>()), std::string::npos);

  r = as(kSeedAdmin, "GET", "/api/v1/audit?token=vera");
  ASSERT_EQ(r.json()["entries"].size(), 1u);
  r = as(kSeedAdmin, "GET", "/api/v1/audit?limit=2");
  EXPECT_EQ(r.json()["entries"].size(), 2u);
  r = as(kSeedAdmin, "GET", "/api/v1/audit?since=2999-01-01");
  EXPECT_TRUE(r.json()["entries"].empty());
  EXPECT_EQ(as(kSeedViewer, "GET", "/api/v1/audit").status, 403);
}

// A flood of refused POSTs from one address: the first few are recorded one by one, the rest
// counted into one summary entry when the window has passed (web/audit_cap.hpp), so the trail
// stays bounded and still accounts for every refusal; an allowed request is always recorded.
TEST_F(TokenApiTest, AFloodOfRefusalsIsCappedAndCountedInTheAudit) {
  auth.max_failures = 5;  // then 429s
  auth.failure_window = std::chrono::seconds(1);
  audit_refusals_per_window = 4;
  start(control_hooks(&operator_seen));
  std::map<int, int> statuses;
  for (int i = 0; i < 60; ++i)
    ++statuses[as("wrong-token-" + std::to_string(i), "POST", "/api/v1/runs/1/stop").status];
  EXPECT_EQ(statuses[401], 5);
  EXPECT_EQ(statuses[429], 55);
  {
    storage::AuditStore store(db_path);  // the address is blocked for a second: read the table itself
    EXPECT_EQ(store.list({"", "", 1000}).size(), 4u) << "the first 4 refusals; the other 56 counted";
  }
  std::this_thread::sleep_for(std::chrono::milliseconds(1100));  // the block and the window end
  EXPECT_EQ(as(kSeedAdmin, "POST", "/api/v1/runs", R"({"procedure": "static-bias"})").status, 201);
  const auto r = as(kSeedAdmin, "GET", "/api/v1/audit?limit=1000");
  ASSERT_EQ(r.status, 200) << r.body;
  const auto entries = r.json()["entries"];
  ASSERT_EQ(entries.size(), 6u) << "4 refusals, their summary, the start: " << r.body;
  int recorded_refusals = 0;
  std::uint64_t suppressed = 0;
  for (const auto& e : entries) {
    if (e["outcome"].get<std::string>().rfind("suppressed ", 0) == 0) {
      EXPECT_EQ(e["client"], "127.0.0.1");
      EXPECT_EQ(e["status"], 429);
      EXPECT_NE(e["summary"].get<std::string>().find("at most 4 refusals per address in 1 s"),
                std::string::npos)
          << e.dump();
      suppressed += std::stoull(e["outcome"].get<std::string>().substr(11));
    } else if (e["token"] == "") {
      ++recorded_refusals;
    }
  }
  EXPECT_EQ(recorded_refusals, 4);
  EXPECT_EQ(suppressed, 56u) << "every refusal is accounted for: 4 recorded + 56 counted = 60";
  EXPECT_EQ(entries[0]["token"], "root") << "the allowed start, after the summary";
  EXPECT_EQ(entries[0]["status"], 201);
}

TEST_F(TokenApiTest, WhoamiWithoutAuth) {
  auth = {};
  start();
  const auto r = get("/api/v1/whoami");
  ASSERT_EQ(r.status, 200);
  EXPECT_EQ(r.json()["auth_enabled"], false);
  EXPECT_EQ(r.json()["name"], "");
  EXPECT_TRUE(r.json()["role"].is_null());
}

}  // namespace
}  // namespace fogrig::web
