#include "certificate/equipment.hpp"

#include <stdexcept>

#include "core/json_reader.hpp"

namespace fogrig::certificate {

using nlohmann::json;

namespace {

[[noreturn]] void bad(const std::string& key, const std::string& what) {
  throw std::invalid_argument(key + ": " + what);
}

int digits(std::string_view s, std::size_t from, std::size_t n) {
  int v = 0;
  for (std::size_t i = from; i < from + n; ++i) {
    if (s[i] < '0' || s[i] > '9') return -1;
    v = v * 10 + (s[i] - '0');
  }
  return v;
}

}  // namespace

bool is_iso_date(std::string_view d) {
  if (d.size() != 10 || d[4] != '-' || d[7] != '-') return false;
  const int y = digits(d, 0, 4), m = digits(d, 5, 2), day = digits(d, 8, 2);
  if (y < 1 || m < 1 || m > 12 || day < 1) return false;
  static constexpr int kDays[] = {31, 28, 31, 30, 31, 30, 31, 31, 30, 31, 30, 31};
  const bool leap = (y % 4 == 0 && y % 100 != 0) || y % 400 == 0;
  return day <= kDays[m - 1] + (m == 2 && leap ? 1 : 0);
}

json Equipment::to_json() const {
  json j = {{"kind", kind}, {"model", model}, {"serial", serial}, {"calibration_due", calibration_due}};
  if (!name.empty()) j["name"] = name;
  return j;
}

namespace {

std::vector<Equipment> read_equipment(const json& j, const std::string& key) {
  if (!j.is_array())
    bad(key, "must be an array of {\"kind\", \"model\", \"serial\", \"calibration_due\", \"name\"}");
  std::vector<Equipment> out;
  for (std::size_t i = 0; i < j.size(); ++i) {
    const std::string ik = core::index_path(key, i);
    core::ObjectReader r(j[i], ik);
    Equipment e;
    r.get("kind", e.kind);
    r.get("model", e.model);
    r.get("serial", e.serial);
    r.get("calibration_due", e.calibration_due);
    r.get("name", e.name);
    r.finish();
    if (e.kind.empty()) bad(ik + ".kind", "is required (turntable, chamber, reference, …)");
    if (e.serial.empty()) bad(ik + ".serial", "is required");
    if (e.calibration_due.empty()) bad(ik + ".calibration_due", "is required (YYYY-MM-DD)");
    if (!is_iso_date(e.calibration_due))
      bad(ik + ".calibration_due", "must be a date YYYY-MM-DD (got '" + e.calibration_due + "')");
    for (std::size_t p = 0; p < out.size(); ++p)
      if (out[p].kind == e.kind && out[p].serial == e.serial)
        bad(ik + ".serial", "duplicate " + e.kind + " serial '" + e.serial + "' (also " + key + "[" +
                                std::to_string(p) + "])");
    out.push_back(std::move(e));
  }
  return out;
}

}  // namespace

std::vector<Equipment> equipment_from_json(const json& j, const std::string& key) {
  try {
    return read_equipment(j, key);
  } catch (const core::JsonFieldError& e) {
    // The one place the reader's errors become ours: a wrong type is "must be a string".
    using Kind = core::JsonFieldError::Kind;
    const bool type = e.kind() == Kind::wrong_type || e.kind() == Kind::not_object;
    bad(e.path(), type ? "must be " + e.expected() : e.problem());
  }
}

std::vector<Equipment> overdue_equipment(std::span<const Equipment> items, std::string_view date) {
  if (!is_iso_date(date))
    throw std::invalid_argument("date must be YYYY-MM-DD (got '" + std::string(date) + "')");
  std::vector<Equipment> out;
  for (const auto& e : items) {
    if (!is_iso_date(e.calibration_due))
      throw std::invalid_argument(e.kind + " " + e.serial + ": calibration_due must be YYYY-MM-DD (got '" +
                                  e.calibration_due + "')");
    // Same-width ISO dates order as strings.
    if (e.calibration_due < date) out.push_back(e);
  }
  return out;
}

std::string describe_equipment(std::span<const Equipment> items) {
  std::string out;
  for (const auto& e : items) {
    if (!out.empty()) out += "; ";
    out += e.kind;
    if (!e.model.empty()) out += " " + e.model;
    out += " s/n " + e.serial + " (calibration due " + e.calibration_due + ")";
  }
  return out;
}

}  // namespace fogrig::certificate
