// Issued certificates (docs/certificate.md "Issued certificates"): every signed certificate the
// station issues, kept in the `certificates` table of the run database exactly as it was
// handed out, so the same document can be served again later, by the rig or by the lab store
// it is pushed to, without the station key.
//
// A row holds the certificate id (unique), the acceptance it certifies, its issue time and the
// signed JSON document's exact bytes (2-space indent, trailing newline: what
// GET …/certificate.json returned). A certificate id names its station, acceptance and issue
// second, so issuing the same acceptance twice in one second gives the same id: add() then keeps
// the first document and returns it (one id, one document).
//
// A CertificateStore owns one SQLite connection on the file (migrating it on open, as RunStore
// does); calls serialise on an internal mutex. It takes no DatabaseLock: adding a row is an
// append that is safe beside a running daemon (SQLite's WAL and busy timeout), as `fogrig token`
// is. Errors throw StorageError (storage/storage_error.hpp); an empty id or acceptance id < 1
// throws std::invalid_argument before anything is written.
#pragma once

#include <cstdint>
#include <memory>
#include <optional>
#include <string>
#include <vector>

namespace fogrig::storage {

struct IssuedCertificate {
  std::string certificate_id;  // FRC-<station>-<acceptance>-<YYYYMMDDTHHMMSSZ>
  std::int64_t acceptance_id = 0;
  std::string issued_at;  // ISO 8601 UTC, the document's issued_at
  std::string document;   // the signed JSON's exact bytes
};

class CertificateStore {
 public:
  explicit CertificateStore(const std::string& path);
  ~CertificateStore();
  CertificateStore(const CertificateStore&) = delete;
  CertificateStore& operator=(const CertificateStore&) = delete;

  // Stores the certificate unless one of its id is already stored; returns the stored one.
  IssuedCertificate add(const IssuedCertificate& c);
  std::optional<IssuedCertificate> get(const std::string& certificate_id) const;
  // The certificates of an acceptance, newest first (by issue, then by row).
  std::vector<IssuedCertificate> for_acceptance(std::int64_t acceptance_id) const;
  std::int64_t count() const;

 private:
  struct Impl;
  std::unique_ptr<Impl> impl_;
};

}  // namespace fogrig::storage
