// GET /api/v1/acceptances[/{id}] from stored acceptances, the body checks of POST and the
// headers of the certificate routes (their hooks: the daemon's services, tested in service/ and
// end to end in test/acceptance_api_e2e_test.cpp), and a unit's acceptance history.
#include <algorithm>
#include <mutex>

#include "storage/acceptance_store.hpp"
#include "storage/unit_store.hpp"
#include "web/testing/api_fixture.hpp"

namespace fogrig::web {
namespace {

using nlohmann::json;
using testing::error_of;

// A stored acceptance of `serial` with one measurement of bias_g1.
std::int64_t store_acceptance(const std::string& db, const std::string& serial, const std::string& outcome,
                              double estimate) {
  json record = {{"unit", {{"serial", serial}}},
                 {"outcome", outcome},
                 {"measurements", json::array({{{"requirement", "bias"},
                                                {"parameter", "bias_g1"},
                                                {"estimate", estimate},
                                                {"std_error", 0.02},
                                                {"expanded_uncertainty", 0.04},
                                                {"unit", "deg/h"},
                                                {"lower_limit", -2.0},
                                                {"upper_limit", 2.0},
                                                {"verdict", outcome == "pass" ? "pass" : "fail"}}})}};
  const storage::NewAcceptance n{serial,   "sheet", "1.0", std::string(64, 'a'), "{}",
                                 "simple", outcome, {1},   std::move(record),    "QA"};
  return storage::AcceptanceStore(db).add(n).id;
}

class ApiAcceptancesTest : public testing::ApiServerTest {
 protected:
  void SetUp() override {
    a1 = store_acceptance(db_path, "SN-1", "fail", 2.5);
    a2 = store_acceptance(db_path, "SN-2", "pass", 0.1);
    a3 = store_acceptance(db_path, "SN-1", "pass", 0.8);
  }
  std::int64_t a1 = 0, a2 = 0, a3 = 0;
};

TEST_F(ApiAcceptancesTest, ListNewestFirstWithFiltersAndOneRecord) {
  start();
  auto all = get("/api/v1/acceptances").json()["acceptances"];
  ASSERT_EQ(all.size(), 3u);
  EXPECT_EQ(all[0]["id"], a3);
  EXPECT_EQ(all[2]["id"], a1);
  EXPECT_EQ(all[0]["unit_serial"], "SN-1");
  EXPECT_EQ(all[0]["spec"]["name"], "sheet");
  EXPECT_EQ(all[0]["runs"], json::array({1}));
  auto sn1 = get("/api/v1/acceptances?unit=SN-1").json()["acceptances"];
  ASSERT_EQ(sn1.size(), 2u);
  auto passed = get("/api/v1/acceptances?outcome=pass&limit=1").json()["acceptances"];
  ASSERT_EQ(passed.size(), 1u);
  EXPECT_EQ(passed[0]["id"], a3);
  EXPECT_EQ(get("/api/v1/acceptances?unit=SN-1&outcome=fail").json()["acceptances"].size(), 1u);

  const auto one = get("/api/v1/acceptances/" + std::to_string(a2));
  ASSERT_EQ(one.status, 200) << one.body;
  EXPECT_EQ(one.json()["id"], a2);
  EXPECT_EQ(one.json()["measurements"][0]["estimate"], 0.1);

  for (const auto& [target, field] :
       std::vector<std::pair<std::string, std::string>>{{"/api/v1/acceptances?outcome=maybe", "outcome"},
                                                        {"/api/v1/acceptances?limit=0", "limit"},
                                                        {"/api/v1/acceptances?limit=abc", "limit"},
                                                        {"/api/v1/acceptances?colour=red", "colour"}}) {
    const auto r = get(target);
    EXPECT_EQ(r.status, 400) << target;
    EXPECT_EQ(error_of(r)["field"], field) << target << ": " << r.body;
  }
  const auto missing = get("/api/v1/acceptances/999");
  EXPECT_EQ(missing.status, 404);
  EXPECT_EQ(error_of(missing)["field"], "id");
  EXPECT_NE(error_of(missing)["message"].get<std::string>().find("999"), std::string::npos);
}

TEST_F(ApiAcceptancesTest, WithoutHooksThereIsNoPostAndNoCertificate) {
  start();
  const auto post = client->post("/api/v1/acceptances", {{"unit_serial", "SN-1"}, {"spec", "x"}});
  EXPECT_EQ(post.status, 405) << post.body;
  EXPECT_EQ(get("/api/v1/acceptances/" + std::to_string(a1) + "/certificate.pdf").status, 404);
}

TEST_F(ApiAcceptancesTest, PostChecksTheBodyBeforeTheHook) {
  std::mutex mu;
  std::vector<AcceptanceSubmission> seen;
  ApiHooks h;
  h.accept = [&](const AcceptanceSubmission& s) {
    std::lock_guard lock(mu);
    seen.push_back(s);
    if (s.unit_serial == "SN-X") throw BadRequest("unit_serial: no run recorded this unit", "unit_serial");
    return json{{"id", 42}, {"outcome", "pass"}};
  };
  start(std::move(h));
  const auto ok = client->post(
      "/api/v1/acceptances",
      {{"unit_serial", "SN-1"}, {"spec", "space-4fog-turn-on"}, {"runs", {3, 4}}, {"authorised_by", "QA"}});
  ASSERT_EQ(ok.status, 201) << ok.body;
  EXPECT_EQ(ok.header("Location"), "/api/v1/acceptances/42");
  EXPECT_EQ(ok.json()["id"], 42);
  ASSERT_EQ(seen.size(), 1u);
  EXPECT_EQ(seen[0].spec, "space-4fog-turn-on");
  EXPECT_EQ(seen[0].runs, (std::vector<std::int64_t>{3, 4}));
  EXPECT_EQ(seen[0].authorised_by, "QA");
  EXPECT_TRUE(seen[0].spec_sheet.is_null());
  const auto inline_sheet =
      client->post("/api/v1/acceptances", {{"unit_serial", "SN-1"}, {"spec_sheet", {{"name", "s"}}}});
  EXPECT_EQ(inline_sheet.status, 201) << inline_sheet.body;
  ASSERT_EQ(seen.size(), 2u);
  EXPECT_EQ(seen[1].spec_sheet["name"], "s");

  struct Case {
    json body;
    const char* field;
  };
  for (const auto& c :
       std::vector<Case>{{{{"spec", "x"}}, "unit_serial"},
                         {{{"unit_serial", ""}, {"spec", "x"}}, "unit_serial"},
                         {{{"unit_serial", 7}, {"spec", "x"}}, "unit_serial"},
                         {{{"unit_serial", "SN-1"}}, "spec"},
                         {{{"unit_serial", "SN-1"}, {"spec", "x"}, {"spec_sheet", json::object()}}, "spec"},
                         {{{"unit_serial", "SN-1"}, {"spec", 3}}, "spec"},
                         {{{"unit_serial", "SN-1"}, {"spec_sheet", "x"}}, "spec_sheet"},
                         {{{"unit_serial", "SN-1"}, {"spec", "x"}, {"runs", 3}}, "runs"},
                         {{{"unit_serial", "SN-1"}, {"spec", "x"}, {"runs", {1, -2}}}, "runs"},
                         {{{"unit_serial", "SN-1"}, {"spec", "x"}, {"runs", {"a"}}}, "runs"},
                         {{{"unit_serial", "SN-1"}, {"spec", "x"}, {"authorised_by", 1}}, "authorised_by"},
                         {{{"unit_serial", "SN-1"}, {"spec", "x"}, {"colour", 1}}, "colour"}}) {
    const auto r = client->post("/api/v1/acceptances", c.body);
    EXPECT_EQ(r.status, 400) << c.body.dump();
    EXPECT_EQ(error_of(r)["field"], c.field) << c.body.dump() << ": " << r.body;
  }
  EXPECT_EQ(seen.size(), 2u) << "a bad body never reaches the hook";
  // The hook's own refusal keeps its field.
  const auto refused = client->post("/api/v1/acceptances", {{"unit_serial", "SN-X"}, {"spec", "x"}});
  EXPECT_EQ(refused.status, 400);
  EXPECT_EQ(error_of(refused)["field"], "unit_serial");
}

TEST_F(ApiAcceptancesTest, CertificatesHaveTheirTypeAndFileName) {
  std::mutex mu;
  std::vector<std::string> issued;
  ApiHooks h;
  h.certificate = [&](std::int64_t id, const std::string& format) {
    std::lock_guard lock(mu);
    issued.push_back(std::to_string(id) + " " + format);
    const std::string type = format == "pdf"    ? "application/pdf"
                             : format == "html" ? "text/html; charset=utf-8"
                                                : "application/json";
    return CertificateFile{"FRC-rigA-" + std::to_string(id) + "-20261220T150000Z", type, "body of " + format};
  };
  start(std::move(h));
  const std::string base = "/api/v1/acceptances/" + std::to_string(a2) + "/certificate.";
  for (const std::string f : {"json", "html", "pdf"}) {
    const auto r = get(base + f);
    ASSERT_EQ(r.status, 200) << f << ": " << r.body;
    EXPECT_EQ(r.body, "body of " + f);
    EXPECT_NE(r.header("Content-Disposition")
                  .find("filename=\"FRC-rigA-" + std::to_string(a2) + "-20261220T150000Z." + f + "\""),
              std::string::npos)
        << r.header("Content-Disposition");
  }
  EXPECT_EQ(get(base + "pdf").header("Content-Type"), "application/pdf");
  EXPECT_EQ(get(base + "html").header("Content-Type"), "text/html; charset=utf-8");
  // An unknown acceptance: 404 naming the id, and nothing is issued.
  const std::size_t before = issued.size();
  const auto missing = get("/api/v1/acceptances/999/certificate.pdf");
  EXPECT_EQ(missing.status, 404);
  EXPECT_EQ(error_of(missing)["field"], "id");
  EXPECT_EQ(issued.size(), before);
  EXPECT_EQ(get("/api/v1/acceptances/1/certificate.txt").status, 404);
}

// The certificates issued, listed and served again through their hooks: the list of a known
// acceptance only, a stored one by its id with its type and file name, 404 naming the field.
TEST_F(ApiAcceptancesTest, IssuedCertificatesAreListedAndServedAgain) {
  std::mutex mu;
  std::vector<std::string> asked;
  ApiHooks h;
  h.issued_certificates = [&](std::int64_t id) {
    std::lock_guard lock(mu);
    asked.push_back("list " + std::to_string(id));
    return json::array({{{"certificate_id", "FRC-rigA-" + std::to_string(id) + "-20261220T150000Z"},
                         {"acceptance_id", id},
                         {"issued_at", "2026-12-20T15:00:00Z"}}});
  };
  h.stored_certificate = [&](const std::string& cid,
                             const std::string& format) -> std::optional<CertificateFile> {
    std::lock_guard lock(mu);
    asked.push_back(cid + " " + format);
    if (cid != "FRC-rig.A-2-20261220T150000Z") return std::nullopt;
    return CertificateFile{cid, format == "pdf" ? "application/pdf" : "application/json", "stored " + format};
  };
  start(std::move(h));
  const auto list = get("/api/v1/acceptances/" + std::to_string(a2) + "/certificates");
  ASSERT_EQ(list.status, 200) << list.body;
  EXPECT_EQ(json::parse(list.body)["certificates"][0]["acceptance_id"], a2);
  EXPECT_EQ(json::parse(list.body)["issuing"], false) << "no certificate hook: this server issues none";
  const auto unknown = get("/api/v1/acceptances/999/certificates");
  EXPECT_EQ(unknown.status, 404);
  EXPECT_EQ(error_of(unknown)["field"], "id");
  const auto pdf = get("/api/v1/certificates/FRC-rig.A-2-20261220T150000Z.pdf");
  ASSERT_EQ(pdf.status, 200) << pdf.body;
  EXPECT_EQ(pdf.body, "stored pdf");
  EXPECT_EQ(pdf.header("Content-Type"), "application/pdf");
  EXPECT_EQ(pdf.header("Content-Disposition"), "inline; filename=\"FRC-rig.A-2-20261220T150000Z.pdf\"");
  EXPECT_EQ(get("/api/v1/certificates/FRC-rig.A-2-20261220T150000Z.json").header("Content-Disposition"),
            "attachment; filename=\"FRC-rig.A-2-20261220T150000Z.json\"");
  const auto none = get("/api/v1/certificates/FRC-rigA-9-20261220T150000Z.html");
  EXPECT_EQ(none.status, 404);
  EXPECT_EQ(error_of(none)["field"], "certificate_id");
  EXPECT_EQ(get("/api/v1/certificates/FRC-rigA-9-20261220T150000Z.txt").status, 404);
  EXPECT_EQ(get("/api/v1/certificates/FRC-rig.A-2-20261220T150000Z.pdf?x=1").status, 400);
  std::lock_guard lock(mu);
  EXPECT_EQ(std::count(asked.begin(), asked.end(), "list 999"), 0)
      << "an unknown acceptance never reaches the hook";
}

// With tokens on, the hook learns which token posted the acceptance, whatever authorised_by says:
// the record and the certificate name it (service::run_acceptance, certificate/document.cpp).
TEST_F(ApiAcceptancesTest, ThePostingTokenIsGivenBesideTheAuthorisedBy) {
  auth.enabled = true;
  auth.tokens = {{"olga", Role::operator_, core::sha256("oper-token-0123456789abcdef")}};
  std::mutex mu;
  std::vector<AcceptanceSubmission> seen;
  ApiHooks h;
  h.accept = [&](const AcceptanceSubmission& s) {
    std::lock_guard lock(mu);
    seen.push_back(s);
    return json{{"id", 1}, {"outcome", "pass"}};
  };
  start(std::move(h));
  client->set_bearer_token("oper-token-0123456789abcdef");
  const json body = {{"unit_serial", "SN-1"}, {"spec", "s"}, {"authorised_by", "QA (J. Smith)"}};
  ASSERT_EQ(client->post("/api/v1/acceptances", body).status, 201);
  ASSERT_EQ(client->post("/api/v1/acceptances", {{"unit_serial", "SN-1"}, {"spec", "s"}}).status, 201);
  ASSERT_EQ(seen.size(), 2u);
  EXPECT_EQ(seen[0].authorised_by, "QA (J. Smith)");
  EXPECT_EQ(seen[0].authorised_token, "olga");
  EXPECT_EQ(seen[1].authorised_by, "olga") << "no authorised_by: the token's name";
  EXPECT_EQ(seen[1].authorised_token, "olga");
}

// GET /api/v1/specs: the station's sheets from its hook (the daemon lists acceptance.specs_dir,
// app/runtime/acceptance_hooks.cpp; end to end in test/browser/acceptance_pages.mjs), viewer role.
TEST_F(ApiAcceptancesTest, SpecsAreListedFromTheHookForAViewer) {
  auth.enabled = true;
  auth.tokens = {{"vera", Role::viewer, core::sha256("view-token-0123456789abcdef")}};
  int calls = 0;
  ApiHooks h;
  h.list_specs = [&calls] {
    ++calls;
    return json::array({{{"name", "noise-quick"}, {"part_numbers", {"FOG-S4-200"}}, {"requirements", 4}},
                        {{"name", "broken"}, {"error", "spec: sheet broken: name: required"}}});
  };
  start(std::move(h));
  EXPECT_EQ(get("/api/v1/specs").status, 401) << "a read needs a token";
  client->set_bearer_token("view-token-0123456789abcdef");
  const auto r = get("/api/v1/specs");
  ASSERT_EQ(r.status, 200) << r.body;
  const auto specs = r.json()["specs"];
  ASSERT_EQ(specs.size(), 2u) << r.body;
  EXPECT_EQ(specs[0]["name"], "noise-quick");
  EXPECT_EQ(specs[0]["part_numbers"][0], "FOG-S4-200");
  EXPECT_EQ(specs[1]["error"], "spec: sheet broken: name: required");
  const auto bad = get("/api/v1/specs?part=FOG");
  EXPECT_EQ(bad.status, 400);
  EXPECT_EQ(error_of(bad)["field"], "part");
  EXPECT_EQ(calls, 1) << "a bad query never reaches the hook";
  EXPECT_EQ(client->post("/api/v1/specs", json::object()).status, 403) << "a viewer's POST";
}

TEST_F(ApiAcceptancesTest, WithoutTheHookThereIsNoSpecsRoute) {
  start();
  const auto r = get("/api/v1/specs");
  EXPECT_EQ(r.status, 404) << r.body;
}

TEST_F(ApiAcceptancesTest, AUnitShowsItsAcceptancesAndEachRequirementsHistory) {
  storage::UnitStore(db_path).upsert_unit(storage::make_unit_record("SN-1", "FOG", "space4", "A", "1"));
  start();
  const auto u = get("/api/v1/units/SN-1").json();
  ASSERT_EQ(u["acceptances"].size(), 2u) << u.dump();
  EXPECT_EQ(u["acceptances"][0]["id"], a3);
  EXPECT_EQ(u["acceptances"][0]["outcome"], "pass");
  EXPECT_EQ(u["acceptances"][1]["outcome"], "fail");
  EXPECT_EQ(u["acceptances"][0]["spec"]["name"], "sheet");
  ASSERT_EQ(u["requirements"].size(), 1u);
  const auto& req = u["requirements"][0];
  EXPECT_EQ(req["requirement"], "bias");
  EXPECT_EQ(req["parameter"], "bias_g1");
  ASSERT_EQ(req["history"].size(), 2u);
  EXPECT_EQ(req["history"][0]["acceptance_id"], a1) << "oldest first";
  EXPECT_EQ(req["history"][0]["estimate"], 2.5);
  EXPECT_EQ(req["history"][0]["verdict"], "fail");
  EXPECT_EQ(req["history"][1]["estimate"], 0.8);
  EXPECT_EQ(req["history"][1]["expanded_uncertainty"], 0.04);
  EXPECT_EQ(req["history"][1]["upper_limit"], 2.0);
  EXPECT_EQ(get("/api/v1/units/SN-2").status, 404) << "no identity and no run: still unknown";
}

}  // namespace
}  // namespace fogrig::web
