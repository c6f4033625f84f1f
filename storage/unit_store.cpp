#include "storage/unit_store.hpp"

#include <fmt/format.h>

#include <functional>
#include <mutex>
#include <stdexcept>

#include "storage/database.hpp"
#include "storage/schema.hpp"

namespace fogrig::storage {
namespace {

constexpr const char* kUnitColumns =
    "serial, part_number, unit_type, hardware_revision, firmware, first_seen, last_seen, "
    "(SELECT count(DISTINCT run_id) FROM run_units r WHERE r.serial = units.serial)";

UnitRecord read_unit(const Statement& st) {
  UnitRecord u;
  u.serial = st.column_text(0);
  u.part_number = st.column_text(1);
  u.unit_type = st.column_text(2);
  u.hardware_revision = st.column_text(3);
  u.firmware = st.column_text(4);
  u.first_seen = st.column_text(5);
  u.last_seen = st.column_text(6);
  u.runs = st.column_int64(7);
  return u;
}

}  // namespace

UnitRecord make_unit_record(std::string serial, std::string part_number, std::string unit_type,
                            std::string hardware_revision, std::string firmware) {
  UnitRecord u;
  u.serial = std::move(serial);
  u.part_number = std::move(part_number);
  u.unit_type = std::move(unit_type);
  u.hardware_revision = std::move(hardware_revision);
  u.firmware = std::move(firmware);
  return u;
}

struct UnitStore::Impl {
  explicit Impl(const std::string& p) : db(p) { migrate(db); }
  std::mutex mu;
  Database db;

  std::optional<UnitRecord> get(const std::string& serial) {
    auto st = db.prepare(fmt::format("SELECT {} FROM units WHERE serial = ?", kUnitColumns));
    st.bind(1, serial);
    if (!st.step()) return std::nullopt;
    return read_unit(st);
  }

  void upsert(const UnitRecord& u) {
    if (u.serial.empty()) throw std::invalid_argument("unit: serial must not be empty");
    const std::string now = utc_now_iso();
    db.prepare(
          "INSERT INTO units(serial, part_number, unit_type, hardware_revision, firmware, first_seen, "
          "last_seen) "
          "VALUES (?1, ?2, ?3, ?4, ?5, ?6, ?6) ON CONFLICT(serial) DO UPDATE SET "
          "part_number = coalesce(nullif(excluded.part_number, ''), units.part_number), "
          "unit_type = coalesce(nullif(excluded.unit_type, ''), units.unit_type), "
          "hardware_revision = coalesce(nullif(excluded.hardware_revision, ''), units.hardware_revision), "
          "firmware = coalesce(nullif(excluded.firmware, ''), units.firmware), "
          "last_seen = excluded.last_seen")
        .bind(1, u.serial)
        .bind(2, u.part_number)
        .bind(3, u.unit_type)
        .bind(4, u.hardware_revision)
        .bind(5, u.firmware)
        .bind(6, now)
        .run();
  }

  std::vector<RunUnitRecord> links(const std::string& where, const std::string& order,
                                   const std::function<void(Statement&)>& bind) {
    auto st = db.prepare(fmt::format(
        "SELECT l.run_id, l.stream, l.serial, l.unit_name, l.source, r.procedure, r.status, r.created_at "
        "FROM run_units l JOIN runs r ON r.id = l.run_id WHERE {} ORDER BY {}",
        where, order));
    bind(st);
    std::vector<RunUnitRecord> out;
    while (st.step()) {
      RunUnitRecord r;
      r.run_id = st.column_int64(0);
      r.stream = st.column_int(1);
      r.serial = st.column_text(2);
      r.unit_name = st.column_text(3);
      r.source = st.column_text(4);
      r.procedure = st.column_text(5);
      r.status = st.column_text(6);
      r.created_at = st.column_text(7);
      out.push_back(std::move(r));
    }
    return out;
  }
};

UnitStore::UnitStore(const std::string& path) : impl_(std::make_unique<Impl>(path)) {}
UnitStore::~UnitStore() = default;

UnitRecord UnitStore::upsert_unit(const UnitRecord& unit) {
  std::lock_guard lk(impl_->mu);
  Transaction tx(impl_->db);
  impl_->upsert(unit);
  auto stored = impl_->get(unit.serial);
  tx.commit();
  return *stored;
}

void UnitStore::link_run_unit(std::int64_t run, int stream, const std::string& serial,
                              const std::string& unit_name, const std::string& source) {
  if (serial.empty()) throw std::invalid_argument("run unit: serial must not be empty");
  std::lock_guard lk(impl_->mu);
  Database& db = impl_->db;
  Transaction tx(db);
  auto exists = db.prepare("SELECT 1 FROM runs WHERE id = ?");
  exists.bind(1, run);
  if (!exists.step()) throw StorageError(fmt::format("run {} not found", run), StorageErrorKind::not_found);
  if (!impl_->get(serial)) impl_->upsert(make_unit_record(serial));
  db.prepare(
        "INSERT INTO run_units(run_id, stream, serial, unit_name, source) VALUES (?, ?, ?, ?, ?) "
        "ON CONFLICT(run_id, stream) DO UPDATE SET serial = excluded.serial, unit_name = excluded.unit_name, "
        "source = excluded.source")
      .bind(1, run)
      .bind(2, stream)
      .bind(3, serial)
      .bind(4, unit_name)
      .bind(5, source)
      .run();
  tx.commit();
}

std::optional<UnitRecord> UnitStore::get_unit(const std::string& serial) const {
  std::lock_guard lk(impl_->mu);
  return impl_->get(serial);
}

std::vector<UnitRecord> UnitStore::list_units() const {
  std::lock_guard lk(impl_->mu);
  auto st = impl_->db.prepare(fmt::format("SELECT {} FROM units ORDER BY serial", kUnitColumns));
  std::vector<UnitRecord> out;
  while (st.step()) out.push_back(read_unit(st));
  return out;
}

std::vector<RunUnitRecord> UnitStore::runs_of_unit(const std::string& serial) const {
  std::lock_guard lk(impl_->mu);
  return impl_->links("l.serial = ?", "l.run_id DESC, l.stream", [&](Statement& st) { st.bind(1, serial); });
}

std::vector<RunUnitRecord> UnitStore::units_of_run(std::int64_t run) const {
  std::lock_guard lk(impl_->mu);
  return impl_->links("l.run_id = ?", "l.stream", [&](Statement& st) { st.bind(1, run); });
}

}  // namespace fogrig::storage
