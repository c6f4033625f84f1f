// fogrig verify --certificate F.json [--db DB] [--public-key KEY.pub.pem]
//
// Checks an acceptance certificate (certificate/verify.hpp): its Ed25519 signature over the
// canonical JSON and, with --db, that each run's raw samples still hash to the certificate's
// samples_sha256. --public-key pins the station's key (else the key in the certificate is used,
// which proves the document unaltered since signing but not who signed it; the fingerprint is
// printed). Exit 0 with "verified: …" on stdout; 1 with the reason when a check fails
// ("signature invalid …", "sample digest of run N differs …"); 2 for a file that cannot be
// read as a certificate ("malformed certificate JSON …", a missing field named).
#include "certificate/verify.hpp"

#include <filesystem>
#include <fstream>
#include <iostream>
#include <sstream>

#include "app/commands/registry.hpp"

namespace fogrig::app {
namespace {

struct VerifyOptions {
  std::string certificate;
  std::string db;
  std::string public_key;
};

std::string read_file(const std::string& path, const char* option) {
  std::ifstream f(path, std::ios::binary);
  if (!f) throw CommandError(std::string(option) + " " + path + ": cannot open");
  std::ostringstream s;
  s << f.rdbuf();
  return s.str();
}

int verify(const VerifyOptions& o) {
  try {
    const auto doc = certificate::parse_certificate(read_file(o.certificate, "--certificate"));
    std::optional<certificate::PublicKey> expected;
    if (!o.public_key.empty())
      expected = certificate::public_key_from_pem(read_file(o.public_key, "--public-key"), o.public_key);
    std::unique_ptr<storage::SampleReader> reader;
    if (!o.db.empty()) {
      if (!std::filesystem::exists(o.db)) throw CommandError("--db " + o.db + ": no such database");
      reader = std::make_unique<storage::SampleReader>(o.db);
    }
    const auto outcome = certificate::verify_certificate(doc, reader.get(), expected);
    if (!outcome.ok) {
      std::cerr << "fogrig verify: " << o.certificate << ": " << outcome.message << "\n";
      return 1;
    }
    std::cout << outcome.message << "\n";
    return 0;
  } catch (const certificate::CertificateError& e) {
    throw CommandError(o.certificate + ": " + e.what());
  }
}

CommandAction setup_verify(CLI::App& sub) {
  auto o = std::make_shared<VerifyOptions>();
  sub.add_option("--certificate", o->certificate, "the certificate's JSON file")->required();
  sub.add_option("--db", o->db, "the station's database: recompute each run's samples digest");
  sub.add_option("--public-key", o->public_key,
                 "the station's public key (PEM, fogrig keygen's KEY.pub.pem)");
  return [o] { return verify(*o); };
}

FOGRIG_COMMAND("verify", "Check an acceptance certificate's signature and, with --db, its samples",
               setup_verify);

}  // namespace
}  // namespace fogrig::app
