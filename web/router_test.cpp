// Handler layer without sockets: query parsing, typed accessors, routing, error JSON.
#include "web/router.hpp"

#include <fmt/format.h>
#include <gtest/gtest.h>

namespace fogrig::web {
namespace {

nlohmann::json body(const Response& r) { return nlohmann::json::parse(r.body); }

TEST(Query, ParsesAndDecodes) {
  const auto q = Query::parse("a=1&name=hello+world&pct=%2Fx%20y&empty=&flag");
  EXPECT_EQ(q.get("a"), "1");
  EXPECT_EQ(q.get("name"), "hello world");
  EXPECT_EQ(q.get("pct"), "/x y");
  EXPECT_FALSE(q.has("empty"));  // blank form field counts as absent
  EXPECT_FALSE(q.has("flag"));
  EXPECT_FALSE(q.has("missing"));
  EXPECT_EQ(q.get_or("missing", "dflt"), "dflt");
}

TEST(Query, IntegerRangeErrorNamesTheField) {
  const auto q = Query::parse("limit=0&big=99999999999999999999&x=12abc&ok=7");
  EXPECT_EQ(q.integer("ok", 1, 10, 3), 7);
  EXPECT_EQ(q.integer("absent", 1, 10, 3), 3);
  for (const char* key : {"limit", "big", "x"}) {
    try {
      (void)q.integer(key, 1, 1000, 100);
      ADD_FAILURE() << key << " should be rejected";
    } catch (const BadRequest& e) {
      EXPECT_EQ(e.field(), key);
      EXPECT_EQ(std::string(e.what()), std::string(key) + " must be an integer 1..1000");
      EXPECT_EQ(e.status(), 400);
    }
  }
}

TEST(Query, RepeatedKeyBadEscapeAndUnknownKeysAreErrors) {
  try {
    Query::parse("limit=1&limit=2");
    FAIL();
  } catch (const BadRequest& e) {
    EXPECT_EQ(e.field(), "limit");
  }
  try {
    Query::parse("to=%4");
    FAIL();
  } catch (const BadRequest& e) {
    EXPECT_EQ(e.field(), "to");
  }
  const auto q = Query::parse("limt=5");
  try {
    q.only_keys({"limit", "before"});
    FAIL();
  } catch (const BadRequest& e) {
    EXPECT_EQ(e.field(), "limt");
    EXPECT_NE(std::string(e.what()).find("limit, before"), std::string::npos);
  }
  EXPECT_NO_THROW(Query::parse("limit=5").only_keys({"limit"}));
}

TEST(Query, ChoiceListsTheChoices) {
  const auto q = Query::parse("unit=furlong");
  try {
    (void)q.choice("unit", {"dph", "dps"}, "dph");
    FAIL();
  } catch (const BadRequest& e) {
    EXPECT_EQ(e.field(), "unit");
    EXPECT_EQ(std::string(e.what()), "unit must be one of dph|dps");
  }
  EXPECT_EQ(Query::parse("").choice("unit", {"dph", "dps"}, "dph"), "dph");
}

TEST(Request, FromTargetSplitsPathAndQuery) {
  const auto r = Request::from_target("GET", "/api/v1/runs%2Fx?limit=5");
  EXPECT_EQ(r.path, "/api/v1/runs/x");
  EXPECT_EQ(r.query.get("limit"), "5");
  EXPECT_THROW(Request::from_target("GET", "http://host/abs"), BadRequest);
  EXPECT_THROW(Request::from_target("GET", "/bad%zz"), BadRequest);
}

class RouterTest : public ::testing::Test {
 protected:
  void SetUp() override {
    router.add("GET", "/api/v1/runs", [](const Request&, const PathParams&) {
      return Response::json({{"list", 1}});
    });
    router.add("POST", "/api/v1/runs",
               [](const Request&, const PathParams&) { return Response::json({}, 201); });
    router.add("GET", "/api/v1/runs/{id}", [](const Request&, const PathParams& p) {
      return Response::json({{"id", p.id("id")}});
    });
    router.add("GET", "/api/v1/runs/{id}/events",
               [](const Request&, const PathParams&) -> Response { throw Conflict("wrong state"); });
    router.add("GET", "/boom", [](const Request&, const PathParams&) -> Response {
      throw std::runtime_error("disk on fire");
    });
    router.add("GET", "/inval", [](const Request&, const PathParams&) -> Response {
      throw std::invalid_argument("channel 'g9' does not exist");
    });
  }
  Response get(const std::string& target, const std::string& method = "GET") {
    return router.handle(Request::from_target(method, target));
  }
  Router router;
};

TEST_F(RouterTest, MatchesLiteralsAndCaptures) {
  EXPECT_EQ(body(get("/api/v1/runs"))["list"], 1);
  EXPECT_EQ(body(get("/api/v1/runs/42"))["id"], 42);
  EXPECT_EQ(get("/api/v1/runs", "POST").status, 201);
  EXPECT_EQ(get("/api/v1/runs/42").content_type, "application/json; charset=utf-8");
}

TEST_F(RouterTest, NotFoundIsJson) {
  for (const char* t : {"/api/v1/nope", "/api/v1/runs/", "/api/v1/runs/1/2/3", "/"}) {
    const auto r = get(t);
    EXPECT_EQ(r.status, 404) << t;
    EXPECT_EQ(body(r)["error"]["code"], "not_found") << t;
  }
}

TEST_F(RouterTest, WrongMethodIs405WithAllow) {
  const auto r = get("/api/v1/runs", "DELETE");
  EXPECT_EQ(r.status, 405);
  EXPECT_EQ(r.headers.at("allow"), "GET, POST");  // header names are case-insensitive
  EXPECT_EQ(body(r)["error"]["code"], "method_not_allowed");
  EXPECT_EQ(get("/api/v1/runs/3", "POST").headers.at("Allow"), "GET");
}

TEST_F(RouterTest, BadIdNamesTheField) {
  const auto r = get("/api/v1/runs/abc");
  EXPECT_EQ(r.status, 400);
  EXPECT_EQ(body(r)["error"]["field"], "id");
  EXPECT_EQ(get("/api/v1/runs/0").status, 400);
}

TEST_F(RouterTest, ExceptionsBecomeStatuses) {
  EXPECT_EQ(get("/api/v1/runs/1/events").status, 409);
  EXPECT_EQ(body(get("/api/v1/runs/1/events"))["error"]["code"], "conflict");
  const auto boom = get("/boom");
  EXPECT_EQ(boom.status, 500);
  EXPECT_EQ(body(boom)["error"]["code"], "internal");
  EXPECT_EQ(body(boom)["error"]["message"], "disk on fire");
  EXPECT_FALSE(body(boom)["error"].contains("field"));
  EXPECT_EQ(get("/inval").status, 400);
}

TEST_F(RouterTest, RejectsBadPatternsAndDuplicates) {
  auto h = [](const Request&, const PathParams&) { return Response{}; };
  EXPECT_THROW(router.add("GET", "/api/v1/runs", h), std::invalid_argument);
  EXPECT_THROW(router.add("GET", "api", h), std::invalid_argument);
  EXPECT_THROW(router.add("GET", "/x/a{id}", h), std::invalid_argument);
  for (const char* bad : {"/x/{id}pdf", "/x/{id}.", "/x/{}.pdf", "/x/{a}.{b}", "/x/{a}.p}", "/x/{a{b}"})
    EXPECT_THROW(router.add("GET", bad, h), std::invalid_argument) << bad;
}

// "{name}.ext": the segment less its extension; another extension, or the extension alone, is
// not that route.
TEST_F(RouterTest, ACaptureWithAnExtensionTakesTheSegmentLessIt) {
  for (const char* ext : {"json", "pdf"})
    router.add("GET", fmt::format("/api/v1/certificates/{{cid}}.{}", ext),
               [e = std::string(ext)](const Request&, const PathParams& p) {
                 return Response::json({{"cid", p.str("cid")}, {"ext", e}});
               });
  EXPECT_EQ(body(get("/api/v1/certificates/FRC-rig.A-7-20261220T153000Z.pdf")),
            nlohmann::json({{"cid", "FRC-rig.A-7-20261220T153000Z"}, {"ext", "pdf"}}));
  EXPECT_EQ(body(get("/api/v1/certificates/x.json"))["ext"], "json");
  EXPECT_EQ(get("/api/v1/certificates/x.txt").status, 404);
  EXPECT_EQ(get("/api/v1/certificates/.pdf").status, 404);
  EXPECT_EQ(get("/api/v1/certificates/x").status, 404);
  EXPECT_EQ(get("/api/v1/certificates/x.pdf", "POST").status, 405);
}

TEST_F(RouterTest, FallbackServesUnmatchedPaths) {
  router.set_fallback([](const Request& req) { return Response::text("static " + req.path, "text/plain"); });
  EXPECT_EQ(get("/index.html").body, "static /index.html");
  EXPECT_EQ(body(get("/api/v1/runs"))["list"], 1);
}

}  // namespace
}  // namespace fogrig::web
