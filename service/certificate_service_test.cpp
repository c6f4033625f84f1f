// service::issue_certificate on a real database: an acceptance stored by run_acceptance is
// issued, signed and verified (signature and samples digest), with the equipment the
// acceptance recorded; an unknown acceptance is refused. The renderers' own output is tested in
// certificate/; here only that each format comes out.
#include "service/certificate_service.hpp"

#include <gtest/gtest.h>
#include <unistd.h>

#include <filesystem>

#include "certificate/verify.hpp"
#include "procedures/pipelines/result.hpp"
#include "service/acceptance_service.hpp"
#include "storage/run_store.hpp"
#include "storage/sample_store.hpp"
#include "storage/testing/support.hpp"

namespace fogrig::service {
namespace {

using nlohmann::json;

class CertificateServiceTest : public ::testing::Test {
 protected:
  void SetUp() override {
    dir_ = std::filesystem::temp_directory_path() /
           ("fogrig_certsvc_" + std::to_string(::getpid()) + "_" +
            ::testing::UnitTest::GetInstance()->current_test_info()->name());
    std::filesystem::remove_all(dir_);
    std::filesystem::create_directories(dir_);
    db_ = (dir_ / "c.db").string();
    storage::RunStore store(db_);
    run_ = store.create_run("noise", json::object(), json::object(),
                            {{"site", {{"lat_deg", 43.6}, {"lon_deg", 1.44}}}}, nullptr, "t");
    store.set_status(run_, storage::RunStatus::running);
    {
      storage::SampleWriter w(db_);
      w.open_stream(run_, 0, storage::StreamLayout{});
      storage::testing::RealisticStream gen(7);
      for (int i = 0; i < 400; ++i) w.push(run_, 0, gen.next());
      w.flush();
    }
    store.set_status(run_, storage::RunStatus::completed);
    pipelines::Result r;
    r.pipeline = "noise";
    r.run = run_;
    for (int g = 1; g <= 4; ++g)
      r.parameters.push_back({"N_g" + std::to_string(g), "deg/rth", 0.005, 0.0001, {}});
    store.put_result(run_, "noise", 1, r.to_json());
  }
  void TearDown() override { std::filesystem::remove_all(dir_); }

  std::int64_t accept(const std::vector<certificate::Equipment>& equipment) {
    AcceptanceRequest q;
    q.db_path = db_;
    q.unit_serial = "SN-7";
    q.spec = parse_sheet_json(
        {{"name", "noise-only"},
         {"version", "1"},
         {"part_numbers", {"FOG-S4-200"}},
         {"procedures", {"noise"}},
         {"decision_rule", "simple"},
         {"requirements", {{{"id", "arw"}, {"parameter", "N_g*"}, {"unit", "deg/rth"}, {"max", 0.01}}}}});
    q.runs = {run_};
    q.authorised_by = "QA";
    q.equipment = equipment;
    q.date = "2026-12-20";
    return run_acceptance(q).stored.id;
  }

  std::filesystem::path dir_;
  std::string db_;
  std::int64_t run_ = 0;
};

TEST_F(CertificateServiceTest, IssuedCertificateVerifiesAndListsTheRecordedEquipment) {
  const certificate::Equipment table{"turntable", "ACT2000", "T-1001", "2027-03-31", "table A"};
  const auto id = accept({table});
  const auto key = certificate::StationKey::generate();
  Station station;
  station.id = "rigA";
  station.name = "Rig A";
  station.equipment = {{"chamber", "F4T", "C-77", "2027-01-15", ""}};  // not what the acceptance used
  const json doc = issue_certificate(db_, id, key, station, "2026-12-20T15:30:00Z");
  EXPECT_EQ(doc["certificate_id"], "FRC-rigA-" + std::to_string(id) + "-20261220T153000Z");
  ASSERT_EQ(doc["equipment"].size(), 1u) << doc["equipment"];
  EXPECT_EQ(doc["equipment"][0]["serial"], "T-1001");
  storage::SampleReader reader(db_);
  const auto v = certificate::verify_certificate(doc, &reader, key.public_key());
  EXPECT_TRUE(v.ok) << v.message;
  // Another key does not verify it.
  EXPECT_FALSE(
      certificate::verify_certificate(doc, &reader, certificate::StationKey::generate().public_key()).ok);
  EXPECT_EQ(render_certificate(doc, CertificateFormat::json), doc.dump(2) + "\n");
  EXPECT_EQ(render_certificate(doc, CertificateFormat::pdf).substr(0, 5), "%PDF-");
  EXPECT_NE(render_certificate(doc, CertificateFormat::html).find(doc["certificate_id"].get<std::string>()),
            std::string::npos);
}

TEST_F(CertificateServiceTest, ARecordWithoutEquipmentGetsTheStationsAndAnUnknownIdIsRefused) {
  const auto id = accept({});
  const auto key = certificate::StationKey::generate();
  Station station;
  station_from_config(
      json::parse(R"({"rig": {"name": "Rig B", "site": {"name": "Lab 2", "lat_deg": 50.0, "lon_deg": 8.6}},
      "equipment": [{"kind": "chamber", "model": "F4T", "serial": "C-77", "calibration_due": "2027-01-15"}]})"),
      station);
  EXPECT_EQ(station.name, "Rig B");
  EXPECT_EQ(station.site.name, "Lab 2");
  const json doc = issue_certificate(db_, id, key, station);
  ASSERT_EQ(doc["equipment"].size(), 1u);
  EXPECT_EQ(doc["equipment"][0]["serial"], "C-77");
  EXPECT_THROW(issue_certificate(db_, id + 100, key, station), UnknownAcceptanceError);
  Station bad;
  EXPECT_THROW(station_from_config(json::parse(R"({"equipment": [{"kind": "x"}]})"), bad),
               std::invalid_argument);
  EXPECT_EQ(certificate_format("pdf"), CertificateFormat::pdf);
  EXPECT_FALSE(certificate_format("txt"));
  EXPECT_EQ(content_type(CertificateFormat::html), "text/html; charset=utf-8");
}

// Every certificate issued is recorded: listed newest first, served again as the same bytes in
// each format (the PDF's creation date is the issue time), one document per certificate id.
TEST_F(CertificateServiceTest, EachIssuedCertificateIsRecordedAndServedAgainAsTheSameBytes) {
  const auto id = accept({});
  const auto key = certificate::StationKey::generate();
  Station station;
  station.id = "rigA";
  EXPECT_TRUE(issued_certificates(db_, id).empty());
  const json first = issue_certificate(db_, id, key, station, "2026-12-20T15:30:00Z");
  const json second = issue_certificate(db_, id, key, station, "2026-12-21T09:00:00Z");
  const auto issued = issued_certificates(db_, id);
  ASSERT_EQ(issued.size(), 2u);
  EXPECT_EQ(issued[0].certificate_id, second["certificate_id"]);
  EXPECT_EQ(issued[1].certificate_id, first["certificate_id"]);
  EXPECT_EQ(issued[1].issued_at, "2026-12-20T15:30:00Z");
  EXPECT_EQ(certificate_list_json(issued)[1], json({{"certificate_id", first["certificate_id"]},
                                                    {"acceptance_id", id},
                                                    {"issued_at", "2026-12-20T15:30:00Z"}}));
  const auto stored = stored_certificate(db_, first["certificate_id"].get<std::string>());
  ASSERT_TRUE(stored);
  for (const auto f : {CertificateFormat::json, CertificateFormat::html, CertificateFormat::pdf})
    EXPECT_EQ(render_stored_certificate(stored->document, f), render_certificate(first, f)) << to_string(f);
  // A stored certificate verifies as the one handed out did.
  storage::SampleReader reader(db_);
  EXPECT_TRUE(certificate::verify_certificate(json::parse(stored->document), &reader, key.public_key()).ok);
  // Issued again in the same second (the same id): the document recorded first, not a second one.
  Station renamed = station;
  renamed.name = "another name";
  const json again = issue_certificate(db_, id, key, renamed, "2026-12-20T15:30:00Z");
  EXPECT_EQ(again, first);
  EXPECT_EQ(issued_certificates(db_, id).size(), 2u);
  EXPECT_FALSE(stored_certificate(db_, "FRC-rigA-999-20261220T153000Z"));
  EXPECT_THROW(issued_certificates(db_, id + 100), UnknownAcceptanceError);
  EXPECT_THROW(render_stored_certificate("not json", CertificateFormat::pdf), certificate::CertificateError);
}

}  // namespace
}  // namespace fogrig::service
