#include "storage/certificate_store.hpp"

#include <fmt/format.h>

#include <mutex>
#include <stdexcept>

#include "storage/database.hpp"
#include "storage/schema.hpp"

namespace fogrig::storage {
namespace {

constexpr const char* kCertificateColumns = "certificate_id, acceptance_id, issued_at, document";

IssuedCertificate read_certificate(const Statement& st) {
  IssuedCertificate c;
  c.certificate_id = st.column_text(0);
  c.acceptance_id = st.column_int64(1);
  c.issued_at = st.column_text(2);
  c.document = st.column_text(3);
  return c;
}

}  // namespace

struct CertificateStore::Impl {
  explicit Impl(const std::string& p) : db(p) { migrate(db); }
  std::mutex mu;
  Database db;
};

CertificateStore::CertificateStore(const std::string& path) : impl_(std::make_unique<Impl>(path)) {}
CertificateStore::~CertificateStore() = default;

IssuedCertificate CertificateStore::add(const IssuedCertificate& c) {
  if (c.certificate_id.empty()) throw std::invalid_argument("certificate id must not be empty");
  if (c.acceptance_id < 1)
    throw std::invalid_argument(
        fmt::format("certificate {}: acceptance id {} is not positive", c.certificate_id, c.acceptance_id));
  std::lock_guard lock(impl_->mu);
  Transaction tx(impl_->db);
  impl_->db
      .prepare(
          "INSERT INTO certificates(certificate_id, acceptance_id, issued_at, document) VALUES (?, ?, ?, ?) "
          "ON CONFLICT(certificate_id) DO NOTHING")
      .bind(1, c.certificate_id)
      .bind(2, c.acceptance_id)
      .bind(3, c.issued_at)
      .bind(4, c.document)
      .run();
  auto st = impl_->db.prepare(
      fmt::format("SELECT {} FROM certificates WHERE certificate_id = ?", kCertificateColumns));
  st.bind(1, c.certificate_id);
  if (!st.step())
    throw StorageError(
        fmt::format("{}: certificate {} not found after its insert", impl_->db.path(), c.certificate_id),
        StorageErrorKind::corrupt);
  auto stored = read_certificate(st);
  tx.commit();
  return stored;
}

std::optional<IssuedCertificate> CertificateStore::get(const std::string& certificate_id) const {
  std::lock_guard lock(impl_->mu);
  auto st = impl_->db.prepare(
      fmt::format("SELECT {} FROM certificates WHERE certificate_id = ?", kCertificateColumns));
  st.bind(1, certificate_id);
  if (!st.step()) return std::nullopt;
  return read_certificate(st);
}

std::vector<IssuedCertificate> CertificateStore::for_acceptance(std::int64_t acceptance_id) const {
  std::lock_guard lock(impl_->mu);
  auto st = impl_->db.prepare(
      fmt::format("SELECT {} FROM certificates WHERE acceptance_id = ? ORDER BY issued_at DESC, id DESC",
                  kCertificateColumns));
  st.bind(1, acceptance_id);
  std::vector<IssuedCertificate> out;
  while (st.step()) out.push_back(read_certificate(st));
  return out;
}

std::int64_t CertificateStore::count() const {
  std::lock_guard lock(impl_->mu);
  return impl_->db.query_int("SELECT count(*) FROM certificates");
}

}  // namespace fogrig::storage
