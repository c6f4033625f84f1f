// The hook-backed control routes and the OpenAPI document, over a real socket.
#include <mutex>
#include <set>

#include "web/testing/api_fixture.hpp"

namespace fogrig::web {
namespace {

using testing::error_of;

struct Calls {
  std::mutex mutex;
  std::vector<std::string> log;
  void add(std::string s) {
    std::lock_guard lock(mutex);
    log.push_back(std::move(s));
  }
};

ApiHooks recording_hooks(Calls& calls) {
  ApiHooks h;
  h.start_run = [&calls](const std::string& procedure, const nlohmann::json& params, const std::string& op) {
    if (procedure == "busy") throw Conflict("a run is already active");
    if (procedure == "nope") throw std::invalid_argument("unknown procedure 'nope'");
    calls.add("start " + procedure + " " + params.dump() + " " + op);
    return std::int64_t{77};
  };
  h.control_run = [&calls](std::int64_t run, const std::string& action) {
    if (action == "resume") throw Conflict("run is not paused");
    calls.add("control " + std::to_string(run) + " " + action);
  };
  h.answer_prompt = [&calls](std::int64_t run, const std::string& answer) {
    calls.add("answer " + std::to_string(run) + " " + answer);
  };
  h.rig_status = [] { return nlohmann::json{{"imu", {{"connected", true}}}}; };
  h.list_procedures = [] { return nlohmann::json::array({{{"name", "noise"}}}); };
  h.accept = [&calls](const AcceptanceSubmission& s) {
    calls.add("accept " + s.unit_serial);
    return nlohmann::json{{"id", 1}, {"outcome", "pass"}};
  };
  h.list_specs = [] { return nlohmann::json::array({{{"name", "noise-quick"}}}); };
  h.fleet = [&calls](const std::string& part, const std::string& requirement, const std::string& parameter) {
    if (part == "NONE") throw BadRequest("part: no unit of part NONE in the database", "part");
    calls.add("fleet " + part + " " + requirement + " " + parameter);
    return nlohmann::json{{"part", part}, {"targets", nlohmann::json::array()}};
  };
  h.certificate = [](std::int64_t id, const std::string& format) {
    return CertificateFile{"FRC-t-" + std::to_string(id), "application/" + format, "{}"};
  };
  h.issued_certificates = [](std::int64_t) { return nlohmann::json::array(); };
  h.stored_certificate = [](const std::string&, const std::string&) -> std::optional<CertificateFile> {
    return std::nullopt;
  };
  return h;
}

class ApiHooksTest : public testing::ApiServerTest {
 protected:
  void SetUp() override {
    live = std::make_shared<LiveHub>();
    start(recording_hooks(calls));
  }
  Calls calls;
};

TEST_F(ApiHooksTest, FleetPassesTheQueryAndNamesAMissingPart) {
  auto r = client->get("/api/v1/fleet?part=FOG-S4-200&requirement=scale_factor&parameter=sf_g2");
  EXPECT_EQ(r.status, 200) << r.body;
  EXPECT_EQ(nlohmann::json::parse(r.body)["part"], "FOG-S4-200");
  ASSERT_FALSE(calls.log.empty());
  EXPECT_EQ(calls.log.back(), "fleet FOG-S4-200 scale_factor sf_g2");
  r = client->get("/api/v1/fleet");
  EXPECT_EQ(r.status, 400);
  EXPECT_EQ(nlohmann::json::parse(r.body)["error"]["field"], "part");
  r = client->get("/api/v1/fleet?part=NONE");
  EXPECT_EQ(r.status, 400);
  EXPECT_EQ(nlohmann::json::parse(r.body)["error"]["field"], "part");
  r = client->get("/api/v1/fleet?part=X&color=red");
  EXPECT_EQ(r.status, 400) << "an unknown query key is named";
}

TEST_F(ApiHooksTest, StartRun) {
  const auto r = client->post("/api/v1/runs",
                              {{"procedure", "noise"}, {"params", {{"hours", 2}}}, {"operator", "dana"}});
  EXPECT_EQ(r.status, 201);
  EXPECT_EQ(r.json()["id"], 77);
  EXPECT_EQ(r.header("Location"), "/api/v1/runs/77");
  ASSERT_EQ(calls.log.size(), 1u);
  EXPECT_EQ(calls.log[0], R"(start noise {"hours":2} dana)");
  EXPECT_EQ(client->post("/api/v1/runs", {{"procedure", "noise"}}).status, 201);  // params default {}

  struct Case {
    std::string body;
    int status;
    const char* field;
  };
  for (const auto& c :
       {Case{R"({"params": {}})", 400, "procedure"}, Case{R"({"procedure": 5})", 400, "procedure"},
        Case{R"({"procedure": "noise", "params": [1]})", 400, "params"},
        Case{R"({"procedure": "noise", "color": "red"})", 400, "color"}, Case{"{not json", 400, "body"},
        Case{"[1,2]", 400, "body"}}) {
    const auto e = client->request("POST", "/api/v1/runs", c.body, {{"Content-Type", "application/json"}});
    EXPECT_EQ(e.status, c.status) << c.body;
    EXPECT_EQ(error_of(e)["field"], c.field) << c.body;
  }
  const auto busy = client->post("/api/v1/runs", {{"procedure", "busy"}});
  EXPECT_EQ(busy.status, 409);
  EXPECT_EQ(error_of(busy)["code"], "conflict");
  EXPECT_EQ(client->post("/api/v1/runs", {{"procedure", "nope"}}).status, 400);
  EXPECT_EQ(calls.log.size(), 2u);  // the failures called nothing else
}

TEST_F(ApiHooksTest, ControlAndPrompt) {
  const auto id = std::to_string(db.run2);
  for (const char* action : {"pause", "stop", "abort"}) {
    const auto r = client->post("/api/v1/runs/" + id + "/" + action, nlohmann::json::object());
    EXPECT_EQ(r.status, 202) << action;
    EXPECT_EQ(r.json()["action"], action);
  }
  EXPECT_EQ(client->post("/api/v1/runs/" + id + "/resume", nlohmann::json::object()).status, 409);
  EXPECT_EQ(client->post("/api/v1/runs/999/pause", nlohmann::json::object()).status, 404);
  EXPECT_EQ(client->post("/api/v1/runs/" + id + "/halt", nlohmann::json::object()).status, 404);
  EXPECT_EQ(client->get("/api/v1/runs/" + id + "/pause").status, 405);

  const auto a = client->post("/api/v1/runs/" + id + "/prompt", {{"answer", "done"}});
  EXPECT_EQ(a.status, 202);
  EXPECT_EQ(error_of(client->post("/api/v1/runs/" + id + "/prompt", {{"reply", "done"}}))["field"], "reply");
  EXPECT_EQ(error_of(client->post("/api/v1/runs/" + id + "/prompt", nlohmann::json::object()))["field"],
            "answer");
  EXPECT_EQ(calls.log, (std::vector<std::string>{"control " + id + " pause", "control " + id + " stop",
                                                 "control " + id + " abort", "answer " + id + " done"}));
}

// A POST a route takes must carry JSON: 415 naming Content-Type otherwise, before any hook runs
// (a browser form or a text/plain "simple request" from another site never reaches the engine).
TEST_F(ApiHooksTest, PostWithoutJsonContentTypeIs415) {
  const std::string body = R"({"procedure": "noise"})";
  for (const std::string ct : {"text/plain", "application/x-www-form-urlencoded",
                               "multipart/form-data; boundary=b", "application/jsonx", "text/json"}) {
    const auto r = client->request("POST", "/api/v1/runs", body, {{"Content-Type", ct}});
    EXPECT_EQ(r.status, 415) << ct;
    EXPECT_EQ(error_of(r)["code"], "unsupported_media_type") << ct;
    EXPECT_EQ(error_of(r)["field"], "Content-Type") << ct;
    EXPECT_NE(error_of(r)["message"].get<std::string>().find(ct), std::string::npos) << r.body;
  }
  // A body without any Content-Type.
  auto r = client->request("POST", "/api/v1/runs", body);
  EXPECT_EQ(r.status, 415) << r.body;
  EXPECT_NE(error_of(r)["message"].get<std::string>().find("application/json"), std::string::npos) << r.body;
  // A form post without a body is refused too; a bodiless POST without a type is fine.
  r = client->request("POST", "/api/v1/runs/1/stop", {},
                      {{"Content-Type", "application/x-www-form-urlencoded"}});
  EXPECT_EQ(r.status, 415);
  EXPECT_TRUE(calls.log.empty()) << calls.log.front();
  EXPECT_EQ(client->request("POST", "/api/v1/runs/1/stop").status, 202);
  // JSON with parameters, in any case, and +json types are JSON.
  for (const std::string ct :
       {"application/json;charset=utf-8", "APPLICATION/JSON", "application/merge-patch+json"})
    EXPECT_EQ(client->request("POST", "/api/v1/runs", body, {{"Content-Type", ct}}).status, 201) << ct;
  // A POST on a path without a POST route is still a 405, whatever its type.
  EXPECT_EQ(client->request("POST", "/api/v1/health", "x", {{"Content-Type", "text/plain"}}).status, 405);
}

TEST_F(ApiHooksTest, RigAndProcedures) {
  EXPECT_EQ(client->get("/api/v1/rig").json()["imu"]["connected"], true);
  EXPECT_EQ(client->get("/api/v1/procedures").json()["procedures"][0]["name"], "noise");
}

TEST_F(ApiHooksTest, HugeBodyIs413) {
  const auto r = client->request("POST", "/api/v1/runs", std::string(2 << 20, ' '));  // 2 MiB > 1 MiB
  EXPECT_EQ(r.status, 413);
  EXPECT_EQ(error_of(r)["code"], "payload_too_large");
  EXPECT_TRUE(calls.log.empty());
}

// Every implemented route is in docs/api/openapi.json and every documented operation is
// implemented (with all hooks set, the Api serves its full surface).
TEST_F(ApiHooksTest, OpenApiDocumentMatchesTheRoutes) {
  const auto r = client->get("/api/v1/openapi.json");
  ASSERT_EQ(r.status, 200);
  EXPECT_EQ(r.header("Content-Type"), "application/json; charset=utf-8");
  const auto doc = r.json();
  EXPECT_EQ(doc["openapi"].get<std::string>().substr(0, 3), "3.0");
  std::set<std::string> documented;
  const std::set<std::string> verbs{"get", "put", "post", "delete", "patch", "head", "options"};
  for (const auto& [path, item] : doc["paths"].items()) {
    for (const auto& [verb, op] : item.items()) {
      if (!verbs.count(verb)) continue;
      std::string m = verb;
      for (auto& ch : m) ch = static_cast<char>(std::toupper(static_cast<unsigned char>(ch)));
      documented.insert(std::string(m).append(" ").append(path));
      EXPECT_TRUE(op.contains("responses")) << m << " " << path;
    }
  }
  std::set<std::string> implemented;
  for (const auto& route : api->routes()) implemented.insert(route.method + " " + route.pattern);
  for (const auto& d : documented)
    EXPECT_TRUE(implemented.count(d)) << "documented but not implemented: " << d;
  for (const auto& i : implemented)
    EXPECT_TRUE(documented.count(i)) << "implemented but not documented: " << i;
  EXPECT_GE(implemented.size(), 16u);
  // Every $ref points at something that exists.
  std::function<void(const nlohmann::json&)> check_refs = [&](const nlohmann::json& j) {
    if (j.is_object()) {
      for (const auto& [k, v] : j.items()) {
        if (k == "$ref") {
          const auto ptr = v.get<std::string>().substr(1);  // "#/components/..." -> "/components/..."
          EXPECT_TRUE(doc.contains(nlohmann::json::json_pointer(ptr))) << v;
        } else {
          check_refs(v);
        }
      }
    } else if (j.is_array()) {
      for (const auto& v : j) check_refs(v);
    }
  };
  check_refs(doc);
  EXPECT_EQ(r.body, Api::openapi_document());
}

TEST(ApiWithoutHooks, ServesOnlyTheReadSurface) {
  testing::TempDir dir;
  ApiContext ctx;
  ctx.db_path = dir.file("empty.db");
  Api api(ctx);
  for (const auto& route : api.routes()) {
    // Token management needs no hook: it is the database's (api_tokens.cpp).
    if (route.pattern.rfind("/api/v1/tokens", 0) == 0) continue;
    EXPECT_EQ(route.method, "GET") << route.pattern;
    EXPECT_NE(route.pattern, "/api/v1/rig");
  }
  EXPECT_EQ(api.handle(Request::from_target("GET", "/api/v1/runs")).status, 200);
}

}  // namespace
}  // namespace fogrig::web
