#include "storage/acceptance_store.hpp"

#include <fmt/format.h>

#include <mutex>
#include <stdexcept>

#include "storage/database.hpp"
#include "storage/schema.hpp"

namespace fogrig::storage {
namespace {

constexpr const char* kColumns =
    "id, created_at, unit_serial, spec_name, spec_version, spec_sha256, spec, decision_rule, outcome, runs, "
    "record, "
    "authorised_by";

nlohmann::json parse(const std::string& text, const char* column) {
  try {
    return nlohmann::json::parse(text);
  } catch (const nlohmann::json::exception& e) {
    throw StorageError(fmt::format("stored JSON of column 'acceptances.{}' is invalid: {}", column, e.what()),
                       StorageErrorKind::corrupt);
  }
}

AcceptanceRecord read(const Statement& st) {
  AcceptanceRecord r;
  r.id = st.column_int64(0);
  r.created_at = st.column_text(1);
  r.unit_serial = st.column_text(2);
  r.spec_name = st.column_text(3);
  r.spec_version = st.column_text(4);
  r.spec_sha256 = st.column_text(5);
  r.spec_text = st.column_text(6);
  r.decision_rule = st.column_text(7);
  r.outcome = st.column_text(8);
  r.runs = parse(st.column_text(9), "runs").get<std::vector<std::int64_t>>();
  r.record = parse(st.column_text(10), "record");
  r.authorised_by = st.column_text(11);
  return r;
}

}  // namespace

struct AcceptanceStore::Impl {
  explicit Impl(const std::string& p) : db(p) { migrate(db); }
  std::mutex mu;
  Database db;
};

AcceptanceStore::AcceptanceStore(const std::string& path) : impl_(std::make_unique<Impl>(path)) {}
AcceptanceStore::~AcceptanceStore() = default;

AcceptanceRecord AcceptanceStore::add(const NewAcceptance& a) {
  if (a.outcome != "pass" && a.outcome != "fail" && a.outcome != "error")
    throw std::invalid_argument("acceptance outcome '" + a.outcome + "' is not pass, fail or error");
  if (!a.record.is_object()) throw std::invalid_argument("acceptance record must be a JSON object");
  if (a.unit_serial.empty()) throw std::invalid_argument("acceptance unit serial must not be empty");
  std::lock_guard lock(impl_->mu);
  Transaction tx(impl_->db);
  const std::string now = utc_now_iso();
  auto ins = impl_->db.prepare(
      "INSERT INTO acceptances(created_at, unit_serial, spec_name, spec_version, spec_sha256, spec, "
      "decision_rule, "
      "outcome, runs, record, authorised_by) VALUES (?, ?, ?, ?, ?, ?, ?, ?, ?, '{}', ?)");
  ins.bind(1, now)
      .bind(2, a.unit_serial)
      .bind(3, a.spec_name)
      .bind(4, a.spec_version)
      .bind(5, a.spec_sha256)
      .bind(6, a.spec_text)
      .bind(7, a.decision_rule)
      .bind(8, a.outcome)
      .bind(9, nlohmann::json(a.runs).dump())
      .bind(10, a.authorised_by)
      .run();
  const std::int64_t id = impl_->db.last_insert_rowid();
  nlohmann::json record = a.record;
  record["id"] = id;
  record["created_at"] = now;
  auto upd = impl_->db.prepare("UPDATE acceptances SET record = ? WHERE id = ?");
  upd.bind(1, record.dump()).bind(2, id).run();
  tx.commit();
  AcceptanceRecord r;
  r.id = id;
  r.created_at = now;
  r.unit_serial = a.unit_serial;
  r.spec_name = a.spec_name;
  r.spec_version = a.spec_version;
  r.spec_sha256 = a.spec_sha256;
  r.spec_text = a.spec_text;
  r.decision_rule = a.decision_rule;
  r.outcome = a.outcome;
  r.runs = a.runs;
  r.record = std::move(record);
  r.authorised_by = a.authorised_by;
  return r;
}

std::optional<AcceptanceRecord> AcceptanceStore::get(std::int64_t id) const {
  std::lock_guard lock(impl_->mu);
  auto st = impl_->db.prepare(fmt::format("SELECT {} FROM acceptances WHERE id = ?", kColumns));
  st.bind(1, id);
  if (!st.step()) return std::nullopt;
  return read(st);
}

std::vector<AcceptanceRecord> AcceptanceStore::list(const AcceptanceFilter& f) const {
  if (f.limit < 1 || f.limit > 1000)
    throw std::invalid_argument(fmt::format("acceptance list limit {} outside 1..1000", f.limit));
  std::lock_guard lock(impl_->mu);
  std::string sql = fmt::format("SELECT {} FROM acceptances WHERE 1", kColumns);
  if (f.unit_serial) sql += " AND unit_serial = ?";
  if (f.outcome) sql += " AND outcome = ?";
  sql += " ORDER BY id DESC LIMIT ?";
  auto st = impl_->db.prepare(sql);
  int i = 1;
  if (f.unit_serial) st.bind(i++, *f.unit_serial);
  if (f.outcome) st.bind(i++, *f.outcome);
  st.bind(i, f.limit);
  std::vector<AcceptanceRecord> out;
  while (st.step()) out.push_back(read(st));
  return out;
}

std::int64_t AcceptanceStore::count() const {
  std::lock_guard lock(impl_->mu);
  return impl_->db.query_int("SELECT count(*) FROM acceptances");
}

}  // namespace fogrig::storage
