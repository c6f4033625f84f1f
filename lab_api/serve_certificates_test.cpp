// The certificates a rig issued, served by the lab as the rig handed them out: two rigs issue
// real signed certificates (service::issue_certificate over acceptances of their own runs, each
// rig with its own station key), the databases are pushed into a throwaway PostgreSQL cluster,
// and the lab's list and every format of every certificate are the rig's bytes; a certificate
// still verifies against the rig's key; one rig's certificate is not another's; the 404s name
// the field.
#include <gtest/gtest.h>

#include <map>
#include <string>
#include <vector>

#include "certificate/signature.hpp"
#include "certificate/testing/support.hpp"
#include "certificate/verify.hpp"
#include "lab/testing/rig_tables.hpp"
#include "lab_api/serve_api.hpp"
#include "lab_api/testing/pushed_lab.hpp"
#include "service/certificate_service.hpp"
#include "storage/acceptance_store.hpp"
#include "storage/sample_store.hpp"

namespace fogrig::lab_api::certificates_test {  // its own namespace: the test sources build as one unity unit
namespace {

using nlohmann::json;
using test_support::body;
using test_support::get;

struct Handed {
  std::string rig;
  std::int64_t acceptance = 0;
  json document;
  std::map<std::string, std::string> bytes;  // format -> what the rig handed out
};

// Stores an acceptance of `run` whose record the certificate can be built from.
std::int64_t add_certifiable_acceptance(const std::string& db, std::int64_t run, const std::string& serial) {
  storage::NewAcceptance n;
  n.unit_serial = serial;
  n.spec_name = "space4-acceptance";
  n.spec_version = "1.2";
  n.spec_sha256 = std::string(64, 'a');
  n.spec_text = "{}";
  n.decision_rule = "guarded";
  n.outcome = "pass";
  n.runs = {run};
  n.record = certificate::testing::acceptance_record(6);
  n.record["runs"] = json::array({run});
  n.record["unit"]["serial"] = serial;
  n.authorised_by = "alice";
  return storage::AcceptanceStore(db).add(n).id;
}

// rig-a: acceptance 1 with two certificates (issued on two days), acceptance 2 with none;
// rig-b: acceptance 1 with one. Every certificate in each format as the rig handed it out.
class LabCertificates : public ::testing::Test {
 protected:
  static void SetUpTestSuite() {
    lab_ = test_support::PushedLab::make({"rig-a", "rig-b"}, [](const test_support::PushedLab::Dbs& dbs) {
      for (const auto& [rig, db] : dbs) {
        keys_.emplace(rig, certificate::StationKey::generate());
        lab_test::RigBuilder rb(db);
        const auto run = rb.add_run(400, false, rig == "rig-a" ? 1 : 2);
        const auto a1 = add_certifiable_acceptance(db, run, "SN-" + rig);
        service::Station station;
        station.id = rig;
        station.site.name = "Lab 2";
        std::vector<std::string> times{"2026-12-20T15:30:00Z"};
        if (rig == "rig-a") {
          times.push_back("2026-12-21T09:00:00Z");
          add_certifiable_acceptance(db, run, "SN-" + rig);  // never certified
        }
        for (const auto& t : times) {
          Handed h{rig, a1, service::issue_certificate(db, a1, keys_.at(rig), station, t), {}};
          for (const auto f : {service::CertificateFormat::json, service::CertificateFormat::html,
                               service::CertificateFormat::pdf})
            h.bytes[service::to_string(f)] = service::render_certificate(h.document, f);
          handed_.push_back(std::move(h));
        }
      }
    });
  }
  static void TearDownTestSuite() {
    lab_.reset();
    handed_.clear();
    keys_.clear();
  }
  void SetUp() override {
    if (!lab_testing::postgres_bin_dir()) GTEST_SKIP() << test_support::kNoPostgres;
    ASSERT_TRUE(lab_) << "the suite's set-up failed (above)";
  }
  static std::string id_of(const Handed& h) { return h.document["certificate_id"].get<std::string>(); }

  static std::unique_ptr<test_support::PushedLab> lab_;
  static std::vector<Handed> handed_;
  static std::map<std::string, certificate::StationKey> keys_;
};
std::unique_ptr<test_support::PushedLab> LabCertificates::lab_;
std::vector<Handed> LabCertificates::handed_;
std::map<std::string, certificate::StationKey> LabCertificates::keys_;

TEST_F(LabCertificates, EveryFormatOfEveryCertificateIsTheRigsBytes) {
  LabApi lab(lab_->options());
  const auto h = lab.handler();
  ASSERT_EQ(handed_.size(), 3u);
  for (const auto& c : handed_) {
    for (const auto& [f, want] : c.bytes) {
      const auto r = get(h, "/api/v1/rigs/" + c.rig + "/certificates/" + id_of(c) + "." + f);
      ASSERT_EQ(r.status, 200) << c.rig << " " << f << ": " << r.body.substr(0, 300);
      EXPECT_TRUE(r.body == want) << c.rig << " " << id_of(c) << "." << f << ": not the rig's bytes";
      EXPECT_EQ(r.content_type, service::content_type(*service::certificate_format(f)));
      EXPECT_EQ(r.headers.at("Content-Disposition"), std::string(f == "json" ? "attachment" : "inline") +
                                                         "; filename=\"" + id_of(c) + "." + f + "\"");
      // The rig serves the same bytes from its own database.
      const auto stored = service::stored_certificate(lab_->db(c.rig), id_of(c));
      ASSERT_TRUE(stored);
      EXPECT_TRUE(service::render_stored_certificate(stored->document, *service::certificate_format(f)) ==
                  want);
    }
    // Read from the lab, the certificate verifies with the rig's key and the rig's samples.
    const auto served =
        json::parse(get(h, "/api/v1/rigs/" + c.rig + "/certificates/" + id_of(c) + ".json").body);
    storage::SampleReader reader(lab_->db(c.rig));
    const auto v = certificate::verify_certificate(served, &reader, keys_.at(c.rig).public_key());
    EXPECT_TRUE(v.ok) << v.message;
  }
}

TEST_F(LabCertificates, TheListsAreTheRigsNewestFirst) {
  LabApi lab(lab_->options());
  const auto h = lab.handler();
  const auto a = get(h, "/api/v1/rigs/rig-a/acceptances/1/certificates");
  ASSERT_EQ(a.status, 200) << a.body;
  EXPECT_EQ(body(a)["rig"], "rig-a");
  EXPECT_EQ(body(a)["issuing"], false) << "the lab never signs";
  EXPECT_EQ(body(a)["certificates"],
            service::certificate_list_json(service::issued_certificates(lab_->db("rig-a"), 1)));
  ASSERT_EQ(body(a)["certificates"].size(), 2u);
  EXPECT_EQ(body(a)["certificates"][0]["issued_at"], "2026-12-21T09:00:00Z");
  EXPECT_EQ(body(a)["certificates"][1]["certificate_id"], "FRC-rig-a-1-20261220T153000Z");
  const auto none = get(h, "/api/v1/rigs/rig-a/acceptances/2/certificates");
  ASSERT_EQ(none.status, 200) << none.body;
  EXPECT_TRUE(body(none)["certificates"].empty());
  EXPECT_EQ(body(get(h, "/api/v1/rigs/rig-b/acceptances/1/certificates"))["certificates"].size(), 1u);
}

TEST_F(LabCertificates, UnknownRigsAcceptancesAndCertificatesAre404sNamingTheField) {
  LabApi lab(lab_->options());
  const auto h = lab.handler();
  const auto field = [&](const std::string& target, int status) {
    const auto r = get(h, target);
    EXPECT_EQ(r.status, status) << target << ": " << r.body;
    return status == 200 ? std::string() : body(r)["error"].value("field", std::string());
  };
  EXPECT_EQ(field("/api/v1/rigs/rig-z/acceptances/1/certificates", 404), "rig");
  EXPECT_EQ(field("/api/v1/rigs/rig-a/acceptances/9/certificates", 404), "id");
  EXPECT_EQ(field("/api/v1/rigs/rig-a/acceptances/0/certificates", 400), "id");
  EXPECT_EQ(field("/api/v1/rigs/bad%20rig/acceptances/1/certificates", 400), "rig");
  EXPECT_EQ(field("/api/v1/rigs/rig-z/certificates/FRC-rig-a-1-20261220T153000Z.pdf", 404), "rig");
  // rig-a's certificate is not rig-b's.
  EXPECT_EQ(field("/api/v1/rigs/rig-b/certificates/FRC-rig-a-1-20261220T153000Z.pdf", 404), "certificate_id");
  EXPECT_EQ(field("/api/v1/rigs/rig-a/certificates/FRC-rig-a-1-20261220T153000Z.pdf", 200), "");
  EXPECT_EQ(get(h, "/api/v1/rigs/rig-a/certificates/FRC-rig-a-1-20261220T153000Z.txt").status, 404);
  EXPECT_EQ(field("/api/v1/rigs/rig-a/certificates/FRC-rig-a-1-20261220T153000Z.pdf?x=1", 400), "x");
}

}  // namespace
}  // namespace fogrig::lab_api::certificates_test
