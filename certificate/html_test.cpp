#include "certificate/html.hpp"

#include <gtest/gtest.h>

#include "certificate/document.hpp"
#include "certificate/format.hpp"
#include "certificate/signature.hpp"
#include "certificate/testing/support.hpp"

namespace fogrig::certificate {
namespace {

using nlohmann::json;

std::size_t count(const std::string& s, const std::string& what) {
  std::size_t n = 0;
  for (auto p = s.find(what); p != std::string::npos; p = s.find(what, p + 1)) ++n;
  return n;
}

TEST(Html, HoldsEveryRequiredElement) {
  const auto key = StationKey::generate();
  const json doc = sign_document(build_certificate(testing::context(), testing::acceptance_record(6)), key);
  const std::string h = render_html(doc);
  // Paged media: A4, the id and "page i of n" in every page's margin boxes, the virtual-rig notice.
  EXPECT_NE(h.find("size: A4"), std::string::npos);
  EXPECT_NE(h.find("@top-left { content: \"Certificate FRC-rigA-42-20261220T153000Z\""), std::string::npos);
  EXPECT_NE(h.find("\"page \" counter(page) \" of \" counter(pages)"), std::string::npos);
  EXPECT_NE(h.find("@top-right { content: \"" + std::string(kVirtualRigNotice) + "\""), std::string::npos);
  EXPECT_GE(count(h, kVirtualRigNotice), 3u);
  // Station, equipment, unit, dates, method, conditions.
  for (const char* s : {"Rig A, building 3",
                        "Toulouse lab 2 (43.5600\u00b0 N, 1.4700\u00b0 E, 150 m)",
                        "Acutrol ACT2000",
                        "T-1001",
                        "2027-03-31",
                        "C-77",
                        "SN-0042",
                        "FOG-4A",
                        "2.3.1",
                        "2026-12-20T15:30:00Z",
                        "2026-12-20T12:00:00.000Z",
                        "bias-static",
                        "space4-acceptance version 1.2",
                        "fogrig 0.1.0 (git test)",
                        "unit temperature 24.75 to 25.50 \u00b0C",
                        "Guarded acceptance",
                        "traceability",
                        "alice",
                        "CONDITIONAL PASS",
                        "U (k = 2)"})
    EXPECT_NE(h.find(html_escape(s)), std::string::npos) << s;
  EXPECT_NE(h.find(std::string(64, 'b')), std::string::npos);  // samples SHA-256
  EXPECT_NE(h.find(std::string(64, 'c')), std::string::npos);  // plan SHA-256
  EXPECT_NE(h.find(doc["signature"]["public_key"].get<std::string>()), std::string::npos);
  EXPECT_EQ(h.find("Signed in with token"), std::string::npos) << "a record posted without a token";
  json posted = testing::acceptance_record(6);
  posted["authorised_token"] = "olga";
  EXPECT_NE(render_html(sign_document(build_certificate(testing::context(), posted), key))
                .find("<tr><th>Signed in with token</th><td>olga</td></tr>"),
            std::string::npos);
  // Every result with its values, unit, limits and verdict.
  for (const auto& m : doc["results"]) {
    const auto f = format_result(m);
    const std::string row = "<td>" + m["requirement"].get<std::string>() + "</td><td>" +
                            m["parameter"].get<std::string>() + "</td><td class=\"num\">" + f.estimate +
                            "</td><td class=\"num\">" + f.uncertainty + "</td><td>" +
                            m["unit"].get<std::string>() + "</td><td class=\"num\">" + html_escape(f.lower) +
                            "</td><td class=\"num\">" + f.upper + "</td>";
    EXPECT_NE(h.find(row), std::string::npos) << row;
  }
  // Vector plots: one per unit group, a dot per result.
  EXPECT_EQ(count(h, "<svg class=\"plot\""), 2u);
  EXPECT_EQ(count(h, "<circle"), 6u);
  // Self-contained: nothing fetched.
  EXPECT_EQ(h.find("src="), std::string::npos);
  EXPECT_EQ(h.find("href="), std::string::npos);
}

TEST(Html, EscapesTextAndOmitsTheNoticeForARealRig) {
  auto a = testing::acceptance_record(2);
  a["unit"]["serial"] = "<script>alert(1)</script>";
  const std::string h = render_html(build_certificate(testing::context(false), a));
  EXPECT_EQ(h.find("<script>"), std::string::npos);
  EXPECT_NE(h.find("&lt;script&gt;alert(1)&lt;/script&gt;"), std::string::npos);
  EXPECT_EQ(h.find(kVirtualRigNotice), std::string::npos);
  EXPECT_EQ(h.find("@top-right"), std::string::npos);
}

}  // namespace
}  // namespace fogrig::certificate
