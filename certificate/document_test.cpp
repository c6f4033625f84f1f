#include "certificate/document.hpp"

#include <gtest/gtest.h>

#include "certificate/signature.hpp"
#include "certificate/testing/support.hpp"

namespace fogrig::certificate {
namespace {

using nlohmann::json;

std::string document_error_of(const CertificateContext& ctx, const json& a) {
  try {
    build_certificate(ctx, a);
  } catch (const CertificateError& e) {
    return e.what();
  }
  return "no error";
}

TEST(Document, CarriesWhatTheCertificateMustSay) {
  const json doc = build_certificate(testing::context(), testing::acceptance_record());
  EXPECT_EQ(doc["certificate_id"], "FRC-rigA-42-20261220T153000Z");
  EXPECT_EQ(doc["issue_date"], "2026-12-20");
  EXPECT_EQ(doc["virtual_rig"], true);
  EXPECT_EQ(doc["virtual_rig_notice"], kVirtualRigNotice);
  EXPECT_EQ(doc["station"]["site"]["latitude_deg"], 43.56);
  EXPECT_EQ(doc["equipment"].size(), 2u);
  EXPECT_EQ(doc["equipment"][0]["serial"], "T-1001");
  EXPECT_EQ(doc["unit"]["serial"], "SN-0042");
  EXPECT_EQ(doc["method"]["software_version"], "fogrig 0.1.0 (git test)");
  ASSERT_EQ(doc["method"]["runs"].size(), 1u);  // only the record's run 7
  EXPECT_EQ(doc["method"]["runs"][0]["id"], 7);
  EXPECT_EQ(doc["method"]["runs"][0]["samples_sha256"], std::string(64, 'b'));
  EXPECT_EQ(doc["method"]["runs"][0]["conditions"]["unit_temp_max_c"], 25.5);
  EXPECT_EQ(doc["results"].size(), 6u);
  EXPECT_TRUE(doc["results"][1]["lower_limit"].is_null());
  EXPECT_TRUE(doc["results"][2]["std_error"].is_null());
  EXPECT_NE(doc["decision_rule"]["explanation"].get<std::string>().find("Guarded acceptance"),
            std::string::npos);
  EXPECT_EQ(doc["decision_rule"]["k"], 2);
  EXPECT_NE(doc["traceability"].get<std::string>().find("virtual rig"), std::string::npos);
  EXPECT_EQ(doc["authorised_by"], "alice");
  EXPECT_FALSE(doc.contains("signature"));

  auto real = testing::context(false);
  real.authorised_by = "bob (quality)";
  const json r = build_certificate(real, testing::acceptance_record());
  EXPECT_FALSE(r.contains("virtual_rig_notice"));
  EXPECT_NE(r["traceability"].get<std::string>().find("traceable to the SI"), std::string::npos);
  EXPECT_EQ(r["authorised_by"], "bob (quality)");
  EXPECT_FALSE(r.contains("authorised_token")) << "a record posted without a token";

  // The token that posted the acceptance (the API's "authorised_token" of the record).
  json posted = testing::acceptance_record();
  posted["authorised_token"] = "olga";
  EXPECT_EQ(build_certificate(real, posted)["authorised_token"], "olga");
}

TEST(Document, ErrorsNameTheField) {
  const auto ctx = testing::context();
  auto a = testing::acceptance_record();
  a["measurements"][3]["verdict"] = "ok";
  EXPECT_EQ(document_error_of(ctx, a).rfind("acceptance.measurements[3].verdict: must be one of", 0), 0u)
      << document_error_of(ctx, a);
  a = testing::acceptance_record();
  a["measurements"][0]["estimate"] = "0.1";
  EXPECT_EQ(document_error_of(ctx, a), "acceptance.measurements[0].estimate: must be a number or null");
  a = testing::acceptance_record();
  a["measurements"][0]["estimate"] = nullptr;
  EXPECT_EQ(document_error_of(ctx, a),
            "acceptance.measurements[0].estimate: is required unless the verdict is error");
  a = testing::acceptance_record();
  a["measurements"][4]["estimate"] = nullptr;  // verdict error: no estimate is fine
  EXPECT_EQ(document_error_of(ctx, a), "no error");
  a = testing::acceptance_record();
  a.erase("unit");
  EXPECT_EQ(document_error_of(ctx, a), "acceptance.unit: is required");
  a = testing::acceptance_record();
  a["runs"] = json::array({7, 9});
  EXPECT_EQ(document_error_of(ctx, a), "context.runs: has no information on run 9 of the acceptance");
  a = testing::acceptance_record();
  a.erase("authorised_by");
  EXPECT_EQ(document_error_of(ctx, a),
            "acceptance.authorised_by: is required (nobody authorised the acceptance)");
  a = testing::acceptance_record();
  a["decision_rule"] = {{"k", 2}};
  EXPECT_EQ(document_error_of(ctx, a),
            "acceptance.decision_rule.rule: is required (simple, guarded or ilac-g8)");
  auto bad_ctx = ctx;
  bad_ctx.station_id = "rig A";
  EXPECT_EQ(document_error_of(bad_ctx, testing::acceptance_record()),
            "context.station_id: must be A-Z a-z 0-9 _ - . (got 'rig A')");
  bad_ctx = ctx;
  bad_ctx.issued_at = "2026-12-20 15:30";
  EXPECT_EQ(document_error_of(bad_ctx, testing::acceptance_record())
                .rfind("context.issued_at: must be ISO 8601", 0),
            0u);
  EXPECT_EQ(document_error_of(ctx, json::array()), "acceptance: must be a JSON object");
}

TEST(Document, DecisionRuleExplanations) {
  EXPECT_NE(decision_rule_explanation({{"rule", "simple"}, {"k", 2}}).find("Simple acceptance"),
            std::string::npos);
  EXPECT_NE(decision_rule_explanation({{"rule", "ilac-g8"}, {"k", 2}}).find("probability of conformance"),
            std::string::npos);
  EXPECT_EQ(decision_rule_explanation({{"rule", "guarded"}, {"explanation", "as agreed"}}), "as agreed");
}

}  // namespace
}  // namespace fogrig::certificate
