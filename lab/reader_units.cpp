// lab::LabReader's units and acceptances (lab/reader.hpp): the rig's UnitRecord, RunUnitRecord
// and AcceptanceRecord read back from the lab's mirrors of the rig's tables.
#include <fmt/format.h>

#include <stdexcept>

#include "lab/reader.hpp"
#include "lab/reader_impl.hpp"
#include "storage/storage_error.hpp"

namespace fogrig::lab {
namespace {

using reader_detail::parse_json;
using reader_detail::to_int;

// The columns of a unit row (with its run count on that rig) and of an acceptance row, in the
// order of storage::UnitStore's and storage::AcceptanceStore's reads.
constexpr const char* kUnitColumns =
    "rig_id, serial, part_number, unit_type, hardware_revision, firmware, first_seen, last_seen, "
    "(SELECT count(DISTINCT run_id) FROM run_units l WHERE l.rig_id = units.rig_id AND l.serial = "
    "units.serial)";
constexpr const char* kAcceptanceColumns =
    "id, created_at, unit_serial, spec_name, spec_version, spec_sha256, spec, decision_rule, outcome, runs, "
    "record, authorised_by";

LabUnitRecord read_unit(const PgResult& r, int row) {
  LabUnitRecord u;
  u.rig_id = cell(r, row, 0);
  u.unit.serial = cell(r, row, 1);
  u.unit.part_number = cell(r, row, 2);
  u.unit.unit_type = cell(r, row, 3);
  u.unit.hardware_revision = cell(r, row, 4);
  u.unit.firmware = cell(r, row, 5);
  u.unit.first_seen = cell(r, row, 6);
  u.unit.last_seen = cell(r, row, 7);
  u.unit.runs = to_int(cell(r, row, 8));
  return u;
}

storage::AcceptanceRecord read_acceptance(const PgResult& r, int row, int at) {
  storage::AcceptanceRecord a;
  a.id = to_int(cell(r, row, at + 0));
  a.created_at = cell(r, row, at + 1);
  a.unit_serial = cell(r, row, at + 2);
  a.spec_name = cell(r, row, at + 3);
  a.spec_version = cell(r, row, at + 4);
  a.spec_sha256 = cell(r, row, at + 5);
  a.spec_text = cell(r, row, at + 6);
  a.decision_rule = cell(r, row, at + 7);
  a.outcome = cell(r, row, at + 8);
  const auto runs = parse_json(cell(r, row, at + 9), "acceptances.runs");
  try {
    a.runs = runs.get<std::vector<std::int64_t>>();
  } catch (const nlohmann::json::exception& e) {
    throw storage::StorageError(
        fmt::format("lab store: acceptances.runs is not a list of run ids: {}", e.what()),
        storage::StorageErrorKind::corrupt);
  }
  a.record = parse_json(cell(r, row, at + 10), "acceptances.record");
  a.authorised_by = cell(r, row, at + 11);
  return a;
}

}  // namespace

std::vector<LabUnitRecord> LabReader::units(const std::optional<std::string>& rig) const {
  std::lock_guard lk(impl_->mu);
  const auto r =
      impl_->q(fmt::format("SELECT {} FROM units{} ORDER BY serial COLLATE \"C\", rig_id COLLATE \"C\"",
                           kUnitColumns, rig ? " WHERE rig_id = $1" : ""),
               rig ? std::vector<std::string>{*rig} : std::vector<std::string>{}, "listing units");
  std::vector<LabUnitRecord> out;
  out.reserve(static_cast<std::size_t>(rows(r)));
  for (int i = 0; i < rows(r); ++i) out.push_back(read_unit(r, i));
  return out;
}

std::vector<LabUnitRecord> LabReader::unit(const std::string& serial) const {
  std::lock_guard lk(impl_->mu);
  const auto r = impl_->q(
      fmt::format("SELECT {} FROM units WHERE serial = $1 ORDER BY rig_id COLLATE \"C\"", kUnitColumns),
      {serial}, "reading a unit");
  std::vector<LabUnitRecord> out;
  out.reserve(static_cast<std::size_t>(rows(r)));
  for (int i = 0; i < rows(r); ++i) out.push_back(read_unit(r, i));
  return out;
}

std::vector<LabRunUnitRecord> LabReader::runs_of_unit(const std::string& serial) const {
  std::lock_guard lk(impl_->mu);
  // run_units_by_serial (serial, rig_id, run_id), then each run by its key.
  const auto r = impl_->q(
      "SELECT l.rig_id, l.run_id, l.stream, l.serial, l.unit_name, l.source, r.procedure, r.status, "
      "r.created_at FROM run_units l JOIN runs r ON r.rig_id = l.rig_id AND r.id = l.run_id WHERE l.serial = "
      "$1 "
      "ORDER BY r.created_at DESC, l.rig_id COLLATE \"C\", l.run_id DESC, l.stream",
      {serial}, "reading a unit's runs");
  std::vector<LabRunUnitRecord> out;
  for (int i = 0; i < rows(r); ++i) {
    LabRunUnitRecord l;
    l.rig_id = cell(r, i, 0);
    l.link.run_id = to_int(cell(r, i, 1));
    l.link.stream = static_cast<int>(to_int(cell(r, i, 2)));
    l.link.serial = cell(r, i, 3);
    l.link.unit_name = cell(r, i, 4);
    l.link.source = cell(r, i, 5);
    l.link.procedure = cell(r, i, 6);
    l.link.status = cell(r, i, 7);
    l.link.created_at = cell(r, i, 8);
    out.push_back(std::move(l));
  }
  return out;
}

std::vector<LabAcceptanceRecord> LabReader::acceptances(const LabAcceptanceFilter& f) const {
  if (f.limit < 1 || f.limit > 1000)
    throw std::invalid_argument(fmt::format("limit {} is out of range 1..1000", f.limit));
  std::vector<std::string> params;
  std::string where;
  auto add = [&](const char* column, const std::string& value) {
    params.push_back(value);
    where += fmt::format("{}{} = ${}", where.empty() ? " WHERE " : " AND ", column, params.size());
  };
  if (f.rig) add("rig_id", *f.rig);
  if (f.unit_serial) add("unit_serial", *f.unit_serial);
  if (f.outcome) add("outcome", *f.outcome);
  // With a rig: its primary key (rig_id, id) backwards, the rig's own order. Without:
  // acceptances_by_created_rig (lab schema 3), whose order is exactly this one, read forwards.
  const char* order = f.rig ? "id DESC" : "created_at DESC, rig_id COLLATE \"C\", id DESC";
  std::lock_guard lk(impl_->mu);
  const auto r = impl_->q(fmt::format("SELECT rig_id, {} FROM acceptances{} ORDER BY {} LIMIT {}",
                                      kAcceptanceColumns, where, order, f.limit),
                          params, "listing acceptances");
  std::vector<LabAcceptanceRecord> out;
  out.reserve(static_cast<std::size_t>(rows(r)));
  for (int i = 0; i < rows(r); ++i) out.push_back({cell(r, i, 0), read_acceptance(r, i, 1)});
  return out;
}

std::optional<storage::AcceptanceRecord> LabReader::get_acceptance(const std::string& rig,
                                                                   std::int64_t id) const {
  std::lock_guard lk(impl_->mu);
  const auto r =
      impl_->q(fmt::format("SELECT {} FROM acceptances WHERE rig_id = $1 AND id = $2", kAcceptanceColumns),
               {rig, std::to_string(id)}, "reading an acceptance");
  if (rows(r) == 0) return std::nullopt;
  return read_acceptance(r, 0, 0);
}

namespace {
storage::IssuedCertificate read_certificate(const PgResult& r, int row) {
  return {cell(r, row, 0), reader_detail::to_int(cell(r, row, 1)), cell(r, row, 2), cell(r, row, 3)};
}
}  // namespace

std::vector<storage::IssuedCertificate> LabReader::certificates(const std::string& rig,
                                                                std::int64_t acceptance) const {
  std::lock_guard lk(impl_->mu);
  const auto r = impl_->q(
      "SELECT certificate_id, acceptance_id, issued_at, document FROM certificates WHERE rig_id = $1 AND "
      "acceptance_id = $2 ORDER BY issued_at DESC, id DESC",
      {rig, std::to_string(acceptance)}, "listing an acceptance's certificates");
  std::vector<storage::IssuedCertificate> out;
  out.reserve(static_cast<std::size_t>(rows(r)));
  for (int i = 0; i < rows(r); ++i) out.push_back(read_certificate(r, i));
  return out;
}

std::optional<storage::IssuedCertificate> LabReader::certificate(const std::string& rig,
                                                                 const std::string& certificate_id) const {
  std::lock_guard lk(impl_->mu);
  const auto r = impl_->q(
      "SELECT certificate_id, acceptance_id, issued_at, document FROM certificates WHERE rig_id = $1 AND "
      "certificate_id = $2",
      {rig, certificate_id}, "reading a certificate");
  if (rows(r) == 0) return std::nullopt;
  return read_certificate(r, 0);
}

std::vector<std::string> LabReader::serials_of_part(const std::string& part,
                                                    const std::optional<std::string>& rig) const {
  std::lock_guard lk(impl_->mu);
  std::vector<std::string> params{part};
  if (rig) params.push_back(*rig);
  // units_by_part (part_number, serial "C", rig_id; lab schema 3): an index-only scan in this order.
  const auto r =
      impl_->q(std::string("SELECT DISTINCT serial COLLATE \"C\" FROM units WHERE part_number = $1") +
                   (rig ? " AND rig_id = $2" : "") + " ORDER BY 1",
               params, "listing the units of a part");
  std::vector<std::string> out;
  out.reserve(static_cast<std::size_t>(rows(r)));
  for (int i = 0; i < rows(r); ++i) out.push_back(cell(r, i, 0));
  return out;
}

std::vector<LabAcceptanceRecord> LabReader::acceptances_of_units(
    const std::vector<std::string>& serials, const std::optional<std::string>& rig) const {
  if (serials.empty()) return {};
  // A text[] literal: each serial double-quoted, its backslashes and quotes escaped.
  std::string list = "{";
  for (const auto& s : serials) {
    list += list.size() > 1 ? ",\"" : "\"";
    for (const char c : s) {
      if (c == '\\' || c == '"') list += '\\';
      list += c;
    }
    list += '"';
  }
  list += '}';
  std::vector<std::string> params{list};
  if (rig) params.push_back(*rig);
  std::lock_guard lk(impl_->mu);
  const auto r =
      impl_->q(fmt::format("SELECT rig_id, {} FROM acceptances WHERE unit_serial = ANY($1::text[]){}",
                           kAcceptanceColumns, rig ? " AND rig_id = $2" : ""),
               params, "reading the acceptances of units");
  std::vector<LabAcceptanceRecord> out;
  out.reserve(static_cast<std::size_t>(rows(r)));
  for (int i = 0; i < rows(r); ++i) out.push_back({cell(r, i, 0), read_acceptance(r, i, 1)});
  return out;
}

}  // namespace fogrig::lab
