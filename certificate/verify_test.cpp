#include "certificate/verify.hpp"

#include <gtest/gtest.h>

#include "certificate/document.hpp"
#include "certificate/run_info.hpp"
#include "certificate/testing/support.hpp"
#include "core/sha256.hpp"
#include "storage/sample_digest.hpp"
#include "storage/testing/support.hpp"

namespace fogrig::certificate {
namespace {

using nlohmann::json;

// A database with run 1 (bias-static, 1200 samples on stream 0) recorded on the virtual rig;
// `bump` changes one count of sample 600.
std::string make_signed_db(const storage::testing::TempDir& dir, const std::string& name, bool bump = false) {
  const std::string path = dir.file(name);
  storage::RunStore runs(path);
  const auto run = runs.create_run("bias-static", {}, {{"steps", json::array()}}, {{"ambient_c", 21.5}},
                                   {{"seed", 1}}, "alice");
  runs.set_status(run, storage::RunStatus::running);
  const auto seg = runs.begin_segment(run, 0, "hold", "static", 0, {{"chamber_c", 25.0}});
  runs.end_segment(seg, 1199);
  storage::SampleWriter w(path);
  w.open_stream(run, 0, storage::StreamLayout{});
  storage::testing::RealisticStream gen(3);
  for (int i = 0; i < 1200; ++i) {
    auto s = gen.next();
    if (bump && i == 600) s.rate[0] += 1;
    w.push(run, 0, s);
  }
  w.flush();
  runs.set_status(run, storage::RunStatus::completed);
  return path;
}

json certificate_for(const std::string& db, const StationKey& key) {
  storage::RunStore runs(db);
  storage::SampleReader reader(db);
  const auto facts = run_facts(runs, reader, 1);
  auto ctx = testing::context(facts.virtual_rig);
  ctx.runs = {facts.info};
  auto record = testing::acceptance_record();
  record["runs"] = json::array({1});
  return sign_document(build_certificate(ctx, record), key);
}

TEST(Verify, RunFactsFromTheDatabase) {
  storage::testing::TempDir dir;
  const auto db = make_signed_db(dir, "a.db");
  storage::RunStore runs(db);
  storage::SampleReader reader(db);
  const auto facts = run_facts(runs, reader, 1);
  EXPECT_TRUE(facts.virtual_rig);
  EXPECT_EQ(facts.info.procedure, "bias-static");
  EXPECT_EQ(facts.info.samples, 1200);
  EXPECT_EQ(facts.info.samples_sha256, storage::run_samples_digest(reader, 1).sha256);
  EXPECT_EQ(facts.info.plan_sha256, core::sha256_hex(R"({"steps":[]})"));
  ASSERT_TRUE(facts.info.unit_temp_min_c);
  EXPECT_NEAR(*facts.info.unit_temp_min_c, 25.0, 0.05);
  EXPECT_EQ(facts.info.conditions["ambient_c"], 21.5);
  EXPECT_EQ(facts.info.conditions["chamber_c_min"], 25.0);
  EXPECT_EQ(facts.info.conditions["chamber_c_max"], 25.0);
  EXPECT_THROW(run_facts(runs, reader, 99), std::invalid_argument);
}

TEST(Verify, SignatureAndSamplesOfTheDatabase) {
  storage::testing::TempDir dir;
  const auto db = make_signed_db(dir, "a.db");
  const auto key = StationKey::generate();
  const json cert = certificate_for(db, key);

  const auto alone = verify_certificate(cert);
  EXPECT_TRUE(alone.ok) << alone.message;
  EXPECT_EQ(alone.message.rfind("verified: FRC-rigA-42-", 0), 0u) << alone.message;
  EXPECT_NE(alone.message.find("samples not checked"), std::string::npos);

  storage::SampleReader same(db);
  const auto with_db = verify_certificate(cert, &same, key.public_key());
  EXPECT_TRUE(with_db.ok) << with_db.message;
  EXPECT_NE(with_db.message.find("samples of 1 run(s) unchanged"), std::string::npos) << with_db.message;

  // The same run recorded with one count changed: the digest of run 1 differs.
  const auto changed_db = make_signed_db(dir, "b.db", true);
  storage::SampleReader changed(changed_db);
  const auto diff = verify_certificate(cert, &changed);
  EXPECT_FALSE(diff.ok);
  EXPECT_EQ(diff.message.rfind("sample digest of run 1 differs: certificate ", 0), 0u) << diff.message;

  // A database without the run.
  storage::RunStore(dir.file("empty.db"));
  storage::SampleReader empty(dir.file("empty.db"));
  const auto missing = verify_certificate(cert, &empty);
  EXPECT_FALSE(missing.ok);
  EXPECT_NE(missing.message.find("run 1: "), std::string::npos) << missing.message;

  // An altered certificate fails on its signature before any database check.
  json altered = cert;
  altered["results"][0]["estimate"] = 0.1235;
  const auto bad = verify_certificate(altered, &same);
  EXPECT_FALSE(bad.ok);
  EXPECT_EQ(bad.message.rfind("signature invalid", 0), 0u) << bad.message;

  json no_runs = cert;
  no_runs["method"].erase("runs");
  no_runs = sign_document(no_runs, key);
  EXPECT_THROW(verify_certificate(no_runs, &same), CertificateError);
}

}  // namespace
}  // namespace fogrig::certificate
