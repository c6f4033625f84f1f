// GET / and static files: served from static_dir, never from outside it.
#include <filesystem>
#include <fstream>

#include "web/testing/api_fixture.hpp"

namespace fogrig::web {
namespace {

namespace fs = std::filesystem;

void write(const fs::path& p, const std::string& text) {
  fs::create_directories(p.parent_path());
  std::ofstream(p) << text;
}

class StaticFilesTest : public ::testing::Test {
 protected:
  void SetUp() override {
    write(dir.path() / "www" / "index.html", "<h1>index</h1>");
    write(dir.path() / "www" / "sub" / "app.css", "body{}");
    write(dir.path() / "www" / "sub" / "index.html", "sub index");
    write(dir.path() / "secret.txt", "top secret");
    write(dir.path() / "www-evil" / "x.txt", "sibling");  // shares the root's name as a prefix
    fs::create_symlink(dir.path() / "secret.txt", dir.path() / "www" / "link.txt");
    ApiContext ctx;
    ctx.db_path = dir.file("runs.db");
    ctx.static_dir = (dir.path() / "www").string();
    api = std::make_unique<Api>(ctx);
  }
  Response get(const std::string& target, const std::string& method = "GET") {
    return api->handle(Request::from_target(method, target));
  }
  testing::TempDir dir;
  std::unique_ptr<Api> api;
};

TEST_F(StaticFilesTest, ServesIndexAndFiles) {
  const auto index = get("/");
  EXPECT_EQ(index.status, 200);
  EXPECT_EQ(index.body, "<h1>index</h1>");
  EXPECT_EQ(index.content_type, "text/html; charset=utf-8");
  EXPECT_EQ(get("/index.html").body, "<h1>index</h1>");
  const auto css = get("/sub/app.css");
  EXPECT_EQ(css.body, "body{}");
  EXPECT_EQ(css.content_type, "text/css; charset=utf-8");
  EXPECT_EQ(get("/sub/").body, "sub index");
  EXPECT_EQ(get("/api/v1/runs").status, 200);  // the API still wins
}

TEST_F(StaticFilesTest, RefusesTraversal) {
  for (const char* t :
       {"/../secret.txt", "/%2e%2e/secret.txt", "/sub/../../secret.txt", "/sub/%2E%2E/%2e%2e/secret.txt",
        "/..%2fsecret.txt", "/link.txt", "/../www-evil/x.txt", "/.%2e/www-evil/x.txt", "/sub/./app.css",
        "/nothing.html", "/sub", "/%00index.html", "/..\\secret.txt"}) {
    const auto r = get(t);
    EXPECT_EQ(r.status, 404) << t;
    EXPECT_EQ(r.body.find("top secret"), std::string::npos) << t;
    EXPECT_EQ(r.body.find("sibling"), std::string::npos) << t;
  }
}

TEST_F(StaticFilesTest, OnlyGetAndApiPathsStayJson404) {
  const auto post = get("/index.html", "POST");
  EXPECT_EQ(post.status, 405);
  EXPECT_EQ(post.headers.at("Allow"), "GET");
  const auto api404 = get("/api/v1/nothing");
  EXPECT_EQ(api404.status, 404);
  EXPECT_EQ(nlohmann::json::parse(api404.body)["error"]["code"], "not_found");
}

TEST_F(StaticFilesTest, OverTheSocketWithRawTraversalTarget) {
  Server server(api->handler());
  HttpClient c("127.0.0.1", server.port());
  EXPECT_EQ(c.get("/").body, "<h1>index</h1>");
  c.send_raw("GET /../secret.txt HTTP/1.1\r\nHost: t\r\n\r\n");
  const auto r = c.read_response();
  EXPECT_EQ(r.status, 404);
  EXPECT_EQ(r.body.find("top secret"), std::string::npos);
}

TEST(StaticFiles, MissingDirectoryFailsAtConstruction) {
  testing::TempDir dir;
  ApiContext ctx;
  ctx.db_path = dir.file("runs.db");
  ctx.static_dir = dir.file("no-such-dir");
  EXPECT_THROW(Api{ctx}, std::invalid_argument);
}

TEST(StaticFiles, ShippedIndexPageIsServed) {
  testing::TempDir dir;
  ApiContext ctx;
  ctx.db_path = dir.file("runs.db");
  ctx.static_dir = std::string(FOGRIG_SOURCE_DIR) + "/web/static";
  Api api(ctx);
  const auto r = api.handle(Request::from_target("GET", "/"));
  EXPECT_EQ(r.status, 200);
  EXPECT_NE(r.body.find("/api/v1/runs"), std::string::npos);
}

}  // namespace
}  // namespace fogrig::web
