// Checking a certificate: its signature and, given the database, that the samples it rests on
// still hash the same (`fogrig verify`, docs/certificate.md "Verification").
//
// parse_certificate() reads the file's text; verify_certificate() never throws for a
// certificate that fails (ok = false, the reason in message), only for one it cannot read:
// CertificateError naming the field (malformed JSON, no signature, a run without its digest).
// Database errors propagate as storage::StorageError.
#pragma once

#include <nlohmann/json.hpp>
#include <optional>
#include <string>
#include <string_view>
#include <vector>

#include "certificate/signature.hpp"
#include "storage/sample_store.hpp"

namespace fogrig::certificate {

// The certificate's JSON; CertificateError "malformed certificate JSON: …" with the byte offset,
// or naming a floating-point number not spelled as nlohmann::json writes it (shortest round
// trip): with 17 digits a changed last digit can denote the same double, so such an edit would
// otherwise verify.
nlohmann::json parse_certificate(std::string_view text);

struct VerifyOutcome {
  bool ok = false;
  std::string message;               // first failure, or "verified: <certificate id> …"
  std::vector<std::string> details;  // one line per check done
};

// The signature (against `expected_key` when given), then with `reader` each run's samples
// digest recomputed and compared with the certificate's runs[].samples_sha256. Messages:
// "signature invalid: …", "sample digest of run N differs: certificate …, database …",
// "run N: not in the database".
VerifyOutcome verify_certificate(const nlohmann::json& doc, const storage::SampleReader* reader = nullptr,
                                 const std::optional<PublicKey>& expected_key = {});

}  // namespace fogrig::certificate
