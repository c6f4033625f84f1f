// The CLI over the library: `fogrig keygen`, `fogrig verify` (exit codes, messages) and the
// daemon config's equipment array (fogrigd --config).
#include <gtest/gtest.h>
#include <sys/stat.h>

#include <fstream>

#include "certificate/document.hpp"
#include "certificate/run_info.hpp"
#include "certificate/signature.hpp"
#include "certificate/testing/support.hpp"
#include "storage/testing/support.hpp"

namespace fogrig::certificate {
namespace {

using nlohmann::json;

struct Result {
  int code;
  std::string out;
};

Result cli(const std::string& args) {
  int status = 0;
  const std::string out = testing::run_command(std::string(FOGRIG_CLI) + " " + args + " 2>&1", &status);
  return {WIFEXITED(status) ? WEXITSTATUS(status) : -1, out};
}

void write(const std::string& path, const std::string& text) {
  std::ofstream(path, std::ios::binary) << text;
}

std::string make_db(const storage::testing::TempDir& dir, const std::string& name, int bump_at = -1) {
  const std::string path = dir.file(name);
  storage::RunStore runs(path);
  const auto run = runs.create_run("bias-static", {}, {{"steps", json::array()}}, {}, nullptr, "alice");
  storage::SampleWriter w(path);
  w.open_stream(run, 0, storage::StreamLayout{});
  storage::testing::RealisticStream gen(5);
  for (int i = 0; i < 800; ++i) {
    auto s = gen.next();
    if (i == bump_at) s.temp[1] += 1;
    w.push(run, 0, s);
  }
  w.flush();
  return path;
}

TEST(Cli, KeygenWritesAPrivateKeyOnlyTheOwnerReadsAndRefusesToOverwrite) {
  storage::testing::TempDir dir;
  const std::string key = dir.file("station.pem");
  const auto r = cli("keygen --out " + key);
  ASSERT_EQ(r.code, 0) << r.out;
  EXPECT_NE(r.out.find("public key fingerprint"), std::string::npos) << r.out;
  struct stat st {};
  ASSERT_EQ(::stat(key.c_str(), &st), 0);
  EXPECT_EQ(st.st_mode & 0777, 0600u);
  const auto loaded = StationKey::load(key);
  std::ifstream pub_file(dir.file("station.pub.pem"));
  const std::string pub((std::istreambuf_iterator<char>(pub_file)), {});
  EXPECT_EQ(public_key_from_pem(pub), loaded.public_key());

  const auto again = cli("keygen --out " + key);
  EXPECT_EQ(again.code, 2);
  EXPECT_NE(again.out.find("station.pem: exists (give --force"), std::string::npos) << again.out;
  EXPECT_EQ(StationKey::load(key).public_key(), loaded.public_key());  // untouched
  ::chmod(key.c_str(), 0644);
  ASSERT_EQ(cli("keygen --out " + key + " --force").code, 0);
  ASSERT_EQ(::stat(key.c_str(), &st), 0);
  EXPECT_EQ(st.st_mode & 0777, 0600u);
  EXPECT_NE(StationKey::load(key).public_key(), loaded.public_key());
}

TEST(Cli, VerifyExitCodesAndMessages) {
  storage::testing::TempDir dir;
  const std::string key_path = dir.file("k.pem");
  ASSERT_EQ(cli("keygen --out " + key_path).code, 0);
  const auto key = StationKey::load(key_path);
  const std::string db = make_db(dir, "a.db");
  json cert;
  {
    storage::RunStore runs(db);
    storage::SampleReader reader(db);
    auto ctx = testing::context(false);
    ctx.runs = {run_facts(runs, reader, 1).info};
    auto record = testing::acceptance_record();
    record["runs"] = json::array({1});
    cert = sign_document(build_certificate(ctx, record), key);
  }
  const std::string file = dir.file("cert.json");
  write(file, cert.dump(2));

  auto r = cli("verify --certificate " + file + " --db " + db + " --public-key " + dir.file("k.pub.pem"));
  EXPECT_EQ(r.code, 0) << r.out;
  EXPECT_EQ(r.out.rfind("verified: FRC-rigA-42-20261220T153000Z", 0), 0u) << r.out;

  // One digit of one estimate altered in the file.
  std::string text = cert.dump(2);
  const auto at = text.find("\"estimate\": 0.1234");
  ASSERT_NE(at, std::string::npos);
  text[at + 17] = '5';
  write(dir.file("altered.json"), text);
  r = cli("verify --certificate " + dir.file("altered.json"));
  EXPECT_EQ(r.code, 1) << r.out;
  EXPECT_NE(r.out.find("signature invalid"), std::string::npos) << r.out;

  // The database's samples of run 1 differ by one temperature count.
  const std::string other = make_db(dir, "b.db", 400);
  r = cli("verify --certificate " + file + " --db " + other);
  EXPECT_EQ(r.code, 1) << r.out;
  EXPECT_NE(r.out.find("sample digest of run 1 differs"), std::string::npos) << r.out;

  // Another station's key.
  ASSERT_EQ(cli("keygen --out " + dir.file("other.pem")).code, 0);
  r = cli("verify --certificate " + file + " --public-key " + dir.file("other.pub.pem"));
  EXPECT_EQ(r.code, 1) << r.out;
  EXPECT_NE(r.out.find("another key"), std::string::npos) << r.out;

  // Malformed: not JSON, no signature, a missing database.
  write(dir.file("broken.json"), text.substr(0, text.size() / 2));
  r = cli("verify --certificate " + dir.file("broken.json"));
  EXPECT_EQ(r.code, 2) << r.out;
  EXPECT_NE(r.out.find("malformed certificate JSON"), std::string::npos) << r.out;
  json unsigned_cert = cert;
  unsigned_cert.erase("signature");
  write(dir.file("unsigned.json"), unsigned_cert.dump());
  r = cli("verify --certificate " + dir.file("unsigned.json"));
  EXPECT_EQ(r.code, 2) << r.out;
  EXPECT_NE(r.out.find("signature: missing"), std::string::npos) << r.out;
  r = cli("verify --certificate " + file + " --db " + dir.file("none.db"));
  EXPECT_EQ(r.code, 2) << r.out;
  EXPECT_NE(r.out.find("no such database"), std::string::npos) << r.out;
}

TEST(Cli, DaemonConfigEquipmentErrorsNameTheKey) {
  storage::testing::TempDir dir;
  auto start = [&](const json& config) {
    write(dir.file("d.json"), config.dump());
    int status = 0;
    const std::string out =
        testing::run_command(std::string(FOGRIGD) + " --config " + dir.file("d.json") + " 2>&1", &status);
    return Result{WIFEXITED(status) ? WEXITSTATUS(status) : -1, out};
  };
  const json bad = {
      {"equipment", {{{"kind", "turntable"}, {"serial", "T-1"}, {"calibration_due", "31/12/2026"}}}}};
  auto r = start(bad);
  EXPECT_EQ(r.code, 2) << r.out;
  EXPECT_NE(r.out.find("daemon config: equipment[0].calibration_due: must be a date YYYY-MM-DD"),
            std::string::npos)
      << r.out;
  // A good equipment array is read (the config then fails on the missing device, not on it).
  const json good = {
      {"equipment", {{{"kind", "turntable"}, {"serial", "T-1"}, {"calibration_due", "2027-12-31"}}}}};
  r = start(good);
  EXPECT_EQ(r.code, 2) << r.out;
  EXPECT_NE(r.out.find("daemon config: imu.device: is required"), std::string::npos) << r.out;
}

}  // namespace
}  // namespace fogrig::certificate
