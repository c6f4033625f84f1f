// Bearer tokens and roles, over a real socket: 401 vs 403, WWW-Authenticate, the rate limit on
// failed tokens (429 + Retry-After), reads open on loopback, health always open.
#include <set>
#include <thread>

#include "core/sha256.hpp"
#include "web/testing/api_fixture.hpp"

namespace fogrig::web {
namespace {

using testing::error_of;

TEST(AuthCrypto, Sha256KnownVectorsAndHex) {
  EXPECT_EQ(core::sha256_hex("abc"), "ba7816bf8f01cfea414140de5dae2223b00361a396177a9cb410ff61f20015ad");
  EXPECT_EQ(core::sha256_hex(""), "e3b0c44298fc1c149afbf4c8996fb92427ae41e4649b934ca495991b7852b855");
  EXPECT_EQ(digest_from_hex("BA7816BF8F01CFEA414140DE5DAE2223B00361A396177A9CB410FF61F20015AD"),
            core::sha256("abc"));
  EXPECT_THROW(digest_from_hex("abc"), std::invalid_argument);
  EXPECT_THROW(digest_from_hex(std::string(63, '0') + "g"), std::invalid_argument);
  EXPECT_EQ(role_from_string("operator"), Role::operator_);
  EXPECT_THROW(role_from_string("root"), std::invalid_argument);
}

TEST(AuthCrypto, RandomTokensAre256BitHexAndDistinct) {
  std::set<std::string> seen;
  for (int i = 0; i < 50; ++i) {
    const auto t = random_token();
    ASSERT_EQ(t.size(), 64u);
    EXPECT_EQ(t.find_first_not_of("0123456789abcdef"), std::string::npos) << t;
    seen.insert(t);
  }
  EXPECT_EQ(seen.size(), 50u);
}

ApiHooks start_hook() {
  ApiHooks h;
  h.start_run = [](const std::string&, const nlohmann::json&, const std::string&) { return std::int64_t{9}; };
  h.control_run = [](std::int64_t, const std::string&) {};
  return h;
}

class AuthTest : public testing::ApiServerTest {
 protected:
  void SetUp() override {
    auth.enabled = true;
    auth.tokens = {{"vera", Role::viewer, core::sha256(kViewer)},
                   {"otto", Role::operator_, core::sha256(kOperator)},
                   {"ada", Role::admin, core::sha256(kAdmin)}};
    auth.max_failures = 3;
    auth.failure_window = std::chrono::seconds(30);
  }
  ClientResponse as(const std::string& token, const std::string& method, const std::string& target,
                    const std::string& body = {}) {
    Headers h{{"Content-Type", std::string(kJsonContentType)}};
    if (!token.empty()) h["Authorization"] = "Bearer " + token;
    return client->request(method, target, body, h);
  }
  static constexpr const char* kViewer = "viewer-token-0123456789abcdef";
  static constexpr const char* kOperator = "operator-token-0123456789abcdef";
  static constexpr const char* kAdmin = "admin-token-0123456789abcdef";
};

TEST_F(AuthTest, RolesAndStatusCodes) {
  start(start_hook());
  // Health stays open; everything else needs a token.
  EXPECT_EQ(get("/api/v1/health").status, 200);
  auto r = get("/api/v1/runs");
  EXPECT_EQ(r.status, 401);
  EXPECT_EQ(error_of(r)["code"], "unauthorized");
  EXPECT_EQ(r.header("WWW-Authenticate"), R"(Bearer realm="fogrig")");
  EXPECT_EQ(get("/api/v1/openapi.json").status, 401);

  // Reads: any role.
  for (const char* t : {kViewer, kOperator, kAdmin}) {
    EXPECT_EQ(as(t, "GET", "/api/v1/runs").status, 200) << t;
    EXPECT_EQ(as(t, "GET", "/api/v1/runs/1").status, 200) << t;
  }
  // An unknown run is still a 404 once authorised (auth is checked first: 401 without a token).
  EXPECT_EQ(as(kViewer, "GET", "/api/v1/runs/99").status, 404);
  EXPECT_EQ(get("/api/v1/runs/99").status, 401);

  // Control: operator or admin; a viewer gets 403 (authenticated, wrong role).
  const std::string body = R"({"procedure":"noise"})";
  r = as(kViewer, "POST", "/api/v1/runs", body);
  EXPECT_EQ(r.status, 403);
  EXPECT_EQ(error_of(r)["code"], "forbidden");
  EXPECT_NE(error_of(r)["message"].get<std::string>().find("operator"), std::string::npos) << r.body;
  EXPECT_NE(r.header("WWW-Authenticate").find("insufficient_scope"), std::string::npos);
  EXPECT_EQ(as(kViewer, "POST", "/api/v1/runs/1/stop", "{}").status, 403);
  EXPECT_EQ(as(kOperator, "POST", "/api/v1/runs", body).status, 201);
  EXPECT_EQ(as(kAdmin, "POST", "/api/v1/runs", body).status, 201);
  EXPECT_EQ(as(kOperator, "POST", "/api/v1/runs/1/stop", "{}").status, 202);
  EXPECT_EQ(as("", "POST", "/api/v1/runs", body).status, 401);

  // Other schemes and malformed headers are 401 invalid_token.
  r = client->request("GET", "/api/v1/runs", {}, {{"Authorization", std::string("Basic dXNlcjpwdw==")}});
  EXPECT_EQ(r.status, 401);
  EXPECT_NE(r.header("WWW-Authenticate").find("invalid_token"), std::string::npos);
  // The scheme is case-insensitive.
  r = client->request("GET", "/api/v1/runs", {}, {{"Authorization", std::string("bearer ") + kViewer}});
  EXPECT_EQ(r.status, 200);
}

// Regression (found writing fuzz_http_request's "no answer without a token" property):
// "//api/v1/runs" matched the runs route (the router skips
// empty segments) while the role check saw no "/api/" prefix and let it through without a token.
TEST_F(AuthTest, EmptyPathSegmentsCannotBypassTheRoleCheck) {
  start(start_hook());
  for (const char* t : {"//api/v1/runs", "//api/v1/runs/1", "/api//v1/runs", "///metrics", "//metrics",
                        "/%2Fapi/v1/runs", "/api/v1//runs"}) {
    const auto r = get(t);
    EXPECT_EQ(r.status, 400) << t << " -> " << r.body;
    EXPECT_EQ(error_of(r)["field"], "target") << t;
    EXPECT_EQ(r.body.find("alice"), std::string::npos) << t << " leaks a run: " << r.body;
  }
  const auto post = as("", "POST", "//api/v1/runs", R"({"procedure":"noise"})");
  EXPECT_EQ(post.status, 400) << post.body;
  EXPECT_EQ(get("/api/v1/runs").status, 401);
}

TEST_F(AuthTest, FailedTokensAreRateLimitedPerAddress) {
  start(start_hook());
  for (int i = 0; i < 3; ++i) {
    auto r = as("wrong-" + std::to_string(i), "GET", "/api/v1/runs");
    EXPECT_EQ(r.status, 401);
    EXPECT_NE(r.header("WWW-Authenticate").find("invalid_token"), std::string::npos);
  }
  // The address is blocked now, even for a valid token (no guessing while blocked).
  auto r = as(kViewer, "GET", "/api/v1/runs");
  EXPECT_EQ(r.status, 429);
  EXPECT_EQ(error_of(r)["code"], "too_many_requests");
  const int retry = std::stoi(r.header("Retry-After"));
  EXPECT_GE(retry, 1);
  EXPECT_LE(retry, 30);
  EXPECT_EQ(get("/api/v1/health").status, 200) << "health stays open";
  // A missing token is not a guess and is not counted; another address is not blocked.
  Request other = Request::from_target("GET", "/api/v1/runs");
  other.remote_address = "192.0.2.7";
  other.headers["Authorization"] = std::string("Bearer ") + kViewer;
  EXPECT_EQ(api->handle(other).status, 200);
}

TEST_F(AuthTest, TheBlockEndsAfterTheWindow) {
  auth.max_failures = 1;
  auth.failure_window = std::chrono::seconds(1);
  start(start_hook());
  EXPECT_EQ(as("bad", "GET", "/api/v1/runs").status, 401);
  EXPECT_EQ(as(kViewer, "GET", "/api/v1/runs").status, 429);
  std::this_thread::sleep_for(std::chrono::milliseconds(1100));
  EXPECT_EQ(as(kViewer, "GET", "/api/v1/runs").status, 200);
}

TEST_F(AuthTest, ReadsOpenOnLoopback) {
  auth.open_reads_on_loopback = true;
  start(start_hook());
  EXPECT_EQ(get("/api/v1/runs").status, 200) << "a GET from 127.0.0.1 needs no token";
  EXPECT_EQ(as("", "POST", "/api/v1/runs", R"({"procedure":"noise"})").status, 401) << "control still does";
  EXPECT_EQ(as("nope", "GET", "/api/v1/runs").status, 401) << "a wrong token is still wrong";
  Request remote = Request::from_target("GET", "/api/v1/runs");
  remote.remote_address = "192.0.2.8";
  EXPECT_EQ(api->handle(remote).status, 401) << "not from another host";
  EXPECT_TRUE(is_loopback_address("127.0.0.1"));
  EXPECT_TRUE(is_loopback_address("::1"));
  EXPECT_FALSE(is_loopback_address("10.0.0.1"));
}

}  // namespace
}  // namespace fogrig::web
