#include "storage/token_store.hpp"

#include <fmt/format.h>

#include <cctype>
#include <chrono>
#include <mutex>
#include <stdexcept>

#include "storage/database.hpp"
#include "storage/schema.hpp"

namespace fogrig::storage {
namespace {

constexpr const char* kTokenColumns = "name, role, sha256, created_at, expires_at, revoked_at, created_by";

TokenRecord read_token(const Statement& st) {
  TokenRecord t;
  t.name = st.column_text(0);
  t.role = st.column_text(1);
  t.sha256 = st.column_text(2);
  t.created_at = st.column_text(3);
  t.expires_at = st.column_text(4);
  t.revoked_at = st.column_text(5);
  t.created_by = st.column_text(6);
  return t;
}

bool digits_at(const std::string& s, std::size_t pos, std::size_t n) {
  if (pos + n > s.size()) return false;
  for (std::size_t i = pos; i < pos + n; ++i)
    if (!std::isdigit(static_cast<unsigned char>(s[i]))) return false;
  return true;
}

int number_at(const std::string& s, std::size_t pos, std::size_t n) { return std::stoi(s.substr(pos, n)); }

std::string cut_text(std::string s) {
  if (s.size() > kAuditTextMax) {
    s.resize(kAuditTextMax);
    while (!s.empty() && (static_cast<unsigned char>(s.back()) & 0xC0) == 0x80) s.pop_back();  // whole UTF-8
    if (!s.empty() && (static_cast<unsigned char>(s.back()) & 0x80)) s.pop_back();
  }
  return s;
}

}  // namespace

std::string normalize_expiry(const std::string& text) {
  if (text.empty()) return {};
  const auto bad = [&] {
    return std::invalid_argument(
        fmt::format("expires must be a date YYYY-MM-DD or a UTC time YYYY-MM-DDTHH:MM:SSZ (got '{}')",
                    text.substr(0, 40)));
  };
  if (!digits_at(text, 0, 4) || text.size() < 10 || text[4] != '-' || !digits_at(text, 5, 2) ||
      text[7] != '-' || !digits_at(text, 8, 2))
    throw bad();
  const std::chrono::year_month_day ymd{std::chrono::year(number_at(text, 0, 4)),
                                        std::chrono::month(static_cast<unsigned>(number_at(text, 5, 2))),
                                        std::chrono::day(static_cast<unsigned>(number_at(text, 8, 2)))};
  if (!ymd.ok()) throw bad();
  if (text.size() == 10) return text + "T00:00:00.000Z";
  // YYYY-MM-DDTHH:MM:SSZ or YYYY-MM-DDTHH:MM:SS.mmmZ
  if (text[10] != 'T' || !digits_at(text, 11, 2) || text.size() < 20 || text[13] != ':' ||
      !digits_at(text, 14, 2) || text[16] != ':' || !digits_at(text, 17, 2))
    throw bad();
  if (number_at(text, 11, 2) > 23 || number_at(text, 14, 2) > 59 || number_at(text, 17, 2) > 59) throw bad();
  std::string millis = "000";
  if (text.size() == 24 && text[19] == '.' && digits_at(text, 20, 3) && text[23] == 'Z')
    millis = text.substr(20, 3);
  else if (!(text.size() == 20 && text[19] == 'Z'))
    throw bad();
  return text.substr(0, 19) + "." + millis + "Z";
}

const char* token_state(const TokenRecord& t, const std::string& now) {
  if (!t.revoked_at.empty()) return "revoked";
  if (!t.expires_at.empty() && t.expires_at <= now) return "expired";
  return "active";
}

struct TokenStore::Impl {
  explicit Impl(const std::string& p) : db(p) { migrate(db); }
  std::mutex mu;
  Database db;

  std::optional<TokenRecord> find(const char* column, const std::string& value) {
    auto st = db.cached(fmt::format("SELECT {} FROM tokens WHERE {} = ?", kTokenColumns, column));
    st->bind(1, value);
    if (!st->step()) return std::nullopt;
    return read_token(*st);
  }
};

TokenStore::TokenStore(const std::string& path) : impl_(std::make_unique<Impl>(path)) {}
TokenStore::~TokenStore() = default;

TokenRecord TokenStore::add(const std::string& name, const std::string& role, const std::string& sha256_hex,
                            const std::string& expires_at, const std::string& created_by) {
  if (name.empty() || name.size() > 64 ||
      name.find_first_not_of("ABCDEFGHIJKLMNOPQRSTUVWXYZabcdefghijklmnopqrstuvwxyz0123456789._@-") !=
          std::string::npos)
    throw std::invalid_argument("name must be 1 to 64 characters of A-Z a-z 0-9 . _ @ -");
  if (role != "viewer" && role != "operator" && role != "admin")
    throw std::invalid_argument(fmt::format("role must be viewer, operator or admin (got '{}')", role));
  if (sha256_hex.size() != 64 || sha256_hex.find_first_not_of("0123456789abcdef") != std::string::npos)
    throw std::invalid_argument("sha256 must be 64 lower-case hex digits");
  TokenRecord t{name, role, sha256_hex, utc_now_iso(), normalize_expiry(expires_at), {}, created_by};
  std::lock_guard lk(impl_->mu);
  if (impl_->find("name", name))
    throw StorageError(fmt::format("a token named '{}' already exists", name), StorageErrorKind::constraint);
  if (impl_->find("sha256", sha256_hex))
    throw StorageError("a token with this secret already exists", StorageErrorKind::constraint);
  impl_->db
      .prepare(
          "INSERT INTO tokens(name, role, sha256, created_at, expires_at, revoked_at, created_by) "
          "VALUES (?, ?, ?, ?, ?, '', ?)")
      .bind(1, t.name)
      .bind(2, t.role)
      .bind(3, t.sha256)
      .bind(4, t.created_at)
      .bind(5, t.expires_at)
      .bind(6, t.created_by)
      .run();
  return t;
}

bool TokenStore::revoke(const std::string& name) {
  std::lock_guard lk(impl_->mu);
  auto st = impl_->db.prepare("UPDATE tokens SET revoked_at = ? WHERE name = ? AND revoked_at = ''");
  st.bind(1, utc_now_iso()).bind(2, name).run();
  if (impl_->db.changes() > 0) return true;
  return impl_->find("name", name).has_value();
}

std::optional<TokenRecord> TokenStore::find_by_name(const std::string& name) const {
  std::lock_guard lk(impl_->mu);
  return impl_->find("name", name);
}

std::optional<TokenRecord> TokenStore::find_by_sha256(const std::string& sha256_hex) const {
  std::lock_guard lk(impl_->mu);
  return impl_->find("sha256", sha256_hex);
}

std::vector<TokenRecord> TokenStore::list() const {
  std::lock_guard lk(impl_->mu);
  auto st = impl_->db.prepare(fmt::format("SELECT {} FROM tokens ORDER BY name", kTokenColumns));
  std::vector<TokenRecord> out;
  while (st.step()) out.push_back(read_token(st));
  return out;
}

struct AuditStore::Impl {
  explicit Impl(const std::string& p) : db(p) { migrate(db); }
  std::mutex mu;
  Database db;
};

AuditStore::AuditStore(const std::string& path) : impl_(std::make_unique<Impl>(path)) {}
AuditStore::~AuditStore() = default;

std::int64_t AuditStore::append(AuditEntry e) {
  if (e.time.empty()) e.time = utc_now_iso();
  std::lock_guard lk(impl_->mu);
  auto st = impl_->db.cached(
      "INSERT INTO audit(time, token, role, client, method, path, summary, status, outcome) "
      "VALUES (?, ?, ?, ?, ?, ?, ?, ?, ?)");
  st->bind(1, e.time)
      .bind(2, cut_text(e.token))
      .bind(3, cut_text(e.role))
      .bind(4, cut_text(e.client))
      .bind(5, cut_text(e.method))
      .bind(6, cut_text(e.path))
      .bind(7, cut_text(e.summary))
      .bind(8, e.status)
      .bind(9, cut_text(e.outcome));
  st->run();
  return impl_->db.last_insert_rowid();
}

std::vector<AuditEntry> AuditStore::list(const AuditFilter& f) const {
  if (f.limit < 1 || f.limit > 1000) throw std::invalid_argument("limit must be 1 to 1000");
  std::lock_guard lk(impl_->mu);
  auto st = impl_->db.prepare(
      "SELECT id, time, token, role, client, method, path, summary, status, outcome FROM audit "
      "WHERE time >= ?1 AND (?2 = '' OR token = ?2) ORDER BY id DESC LIMIT ?3");
  st.bind(1, f.since).bind(2, f.token).bind(3, f.limit);
  std::vector<AuditEntry> out;
  while (st.step()) {
    AuditEntry e;
    e.id = st.column_int64(0);
    e.time = st.column_text(1);
    e.token = st.column_text(2);
    e.role = st.column_text(3);
    e.client = st.column_text(4);
    e.method = st.column_text(5);
    e.path = st.column_text(6);
    e.summary = st.column_text(7);
    e.status = st.column_int(8);
    e.outcome = st.column_text(9);
    out.push_back(std::move(e));
  }
  return out;
}

}  // namespace fogrig::storage
