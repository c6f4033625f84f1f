#include "certificate/pdf.hpp"

#include <gtest/gtest.h>

#include <chrono>
#include <filesystem>
#include <fstream>
#include <regex>
#include <thread>

#include "certificate/document.hpp"
#include "certificate/format.hpp"
#include "certificate/signature.hpp"
#include "certificate/testing/support.hpp"

namespace fogrig::certificate {
namespace {

using nlohmann::json;

class PdfTest : public ::testing::Test {
 protected:
  void SetUp() override {
    dir_ = std::filesystem::temp_directory_path() / ("fogrig-cert-" + std::to_string(::getpid()));
    std::filesystem::create_directories(dir_);
  }
  void TearDown() override { std::filesystem::remove_all(dir_); }

  // The PDF's pages as pdftotext -layout reads them back.
  std::vector<std::string> pages_of(const std::string& pdf, const std::string& name) {
    const auto path = (dir_ / name).string();
    std::ofstream(path, std::ios::binary) << pdf;
    int rc = 0;
    const std::string text = testing::run_command("pdftotext -layout " + path + " - 2>&1", &rc);
    EXPECT_EQ(rc, 0) << text;
    std::vector<std::string> pages;
    std::size_t from = 0;
    for (auto p = text.find('\f'); p != std::string::npos; p = text.find('\f', from)) {
      pages.push_back(text.substr(from, p - from));
      from = p + 1;
    }
    return pages;
  }
  std::string info_of(const std::string& pdf, const std::string& name, const std::string& tool) {
    const auto path = (dir_ / name).string();
    std::ofstream(path, std::ios::binary) << pdf;
    return testing::run_command(tool + " " + path + " 2>&1");
  }

  std::filesystem::path dir_;
  StationKey key_ = StationKey::generate();
};

TEST_F(PdfTest, ReadsBackEveryResultAndTheHeaderOnEachPage) {
  const json doc = sign_document(build_certificate(testing::context(), testing::acceptance_record(6)), key_);
  const std::string pdf = render_pdf(doc);
  ASSERT_EQ(pdf.rfind("%PDF-", 0), 0u);
  const auto pages = pages_of(pdf, "small.pdf");
  ASSERT_GE(pages.size(), 2u);
  const std::string n = std::to_string(pages.size());
  for (std::size_t i = 0; i < pages.size(); ++i) {
    EXPECT_NE(pages[i].find("Certificate FRC-rigA-42-20261220T153000Z"), std::string::npos)
        << "page " << i + 1;
    EXPECT_NE(pages[i].find("page " + std::to_string(i + 1) + " of " + n), std::string::npos) << pages[i];
    EXPECT_NE(pages[i].find(kVirtualRigNotice), std::string::npos) << "page " << i + 1;
  }
  std::string all;
  for (const auto& p : pages) all += p;
  for (const auto& m : doc["results"]) {
    const auto f = format_result(m);
    // The row as pdftotext lays it out: requirement … estimate U unit lower upper P verdict.
    const std::regex row(m["requirement"].get<std::string>() + R"(\s+)" + m["parameter"].get<std::string>() +
                         R"(\s+)" + f.estimate + R"(\s+)" + f.uncertainty + R"(\s+)" +
                         m["unit"].get<std::string>() + R"(\s+)" + f.lower + R"(\s+)" + f.upper + R"(\s+)" +
                         f.probability + R"(\s+)" + f.verdict);
    EXPECT_TRUE(std::regex_search(all, row)) << m.dump();
  }
  for (const char* s :
       {"SN-0042", "FOG-4A", "T-1001", "2027-03-31", "Acutrol ACT2000", "fogrig 0.1.0 (git test)",
        "Guarded acceptance", "alice", "unit temperature 24.75 to 25.50", "43.5600", "CONDITIONAL PASS"})
    EXPECT_NE(all.find(s), std::string::npos) << s;
  EXPECT_NE(all.find(std::string(64, 'b')), std::string::npos);  // samples SHA-256 on one line
  EXPECT_NE(all.find(doc["signature"]["value"].get<std::string>().substr(0, 40)), std::string::npos);

  const std::string info = info_of(pdf, "small.pdf", "pdfinfo");
  EXPECT_NE(info.find("(A4)"), std::string::npos) << info;
  EXPECT_NE(info.find("Certificate FRC-rigA-42-20261220T153000Z"), std::string::npos) << info;
  // Plots are vector: the file holds no raster image.
  const std::string images = info_of(pdf, "small.pdf", "pdfimages -list");
  EXPECT_EQ(std::count(images.begin(), images.end(), '\n'), 2) << images;  // the two header lines only
}

// The PDF's creation date is the certificate's issue time, so a stored certificate drawn again
// later (by the rig or by the lab) is the same file, byte for byte.
TEST_F(PdfTest, TheSameDocumentDrawsTheSameBytesAndItsCreationDateIsTheIssueTime) {
  const json doc = sign_document(build_certificate(testing::context(), testing::acceptance_record(6)), key_);
  const std::string first = render_pdf(doc);
  const auto path = (dir_ / "dated.pdf").string();
  std::ofstream(path, std::ios::binary) << first;
  int rc = 0;
  const std::string info = testing::run_command("pdfinfo -isodates " + path + " 2>&1", &rc);
  ASSERT_EQ(rc, 0) << info;
  EXPECT_NE(info.find("2026-12-20T15:30:00"), std::string::npos) << info;
  std::this_thread::sleep_for(std::chrono::milliseconds(1100));  // a clock-dated PDF would differ now
  EXPECT_TRUE(render_pdf(doc) == first);
}

TEST_F(PdfTest, ManyResultsSpanSeveralPagesEachWithTheHeader) {
  const json doc =
      sign_document(build_certificate(testing::context(false), testing::acceptance_record(120)), key_);
  const auto pages = pages_of(render_pdf(doc), "many.pdf");
  ASSERT_GE(pages.size(), 4u);
  const std::string n = std::to_string(pages.size());
  std::string all;
  for (std::size_t i = 0; i < pages.size(); ++i) {
    EXPECT_NE(pages[i].find("Certificate FRC-rigA-42-20261220T153000Z"), std::string::npos)
        << "page " << i + 1;
    EXPECT_NE(pages[i].find("page " + std::to_string(i + 1) + " of " + n), std::string::npos)
        << "page " << i + 1;
    EXPECT_EQ(pages[i].find(kVirtualRigNotice), std::string::npos);  // a real rig: no notice
    all += pages[i];
  }
  // The results table's header row repeats on each page it runs onto.
  std::size_t table_pages = 0;
  for (const auto& p : pages)
    if (p.find("REQ-") != std::string::npos) {
      ++table_pages;
      EXPECT_NE(p.find("Requirement"), std::string::npos);
    }
  EXPECT_GE(table_pages, 2u);
  for (int i = 0; i < 120; ++i) EXPECT_NE(all.find("REQ-" + std::to_string(100 + i)), std::string::npos) << i;
}

}  // namespace
}  // namespace fogrig::certificate
