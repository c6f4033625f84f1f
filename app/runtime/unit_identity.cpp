#include "app/runtime/unit_identity.hpp"

#include <fmt/format.h>
#include <spdlog/spdlog.h>

#include <algorithm>

#include "daq/unit_driver.hpp"
#include "web/errors.hpp"

namespace fogrig::app {

using nlohmann::json;

json identity_reply_json(const daq::IdentityReply& r) {
  return {{"serial", r.serial},
          {"part_number", r.part_number},
          {"hardware_revision", r.hardware_revision},
          {"firmware", r.firmware_string()},
          {"unit_type", daq::unit_driver(r.unit).storage_type},
          {"message", r.describe()}};
}

UnitIdentities::UnitIdentities(const std::string& db_path, std::vector<Unit> units)
    : units_(std::move(units)), store_(db_path), state_(units_.size()) {}

json UnitIdentities::on_identity(std::size_t index, const daq::IdentityReply& reply) {
  // Stored before it is shown: whoever sees the reply (GET /api/v1/rig, check_run waiting for
  // it, then run_units referencing the unit) finds the unit in the units table.
  if (!reply.serial.empty()) {
    try {
      store_.upsert_unit(storage::make_unit_record(reply.serial, reply.part_number,
                                                   daq::unit_driver(reply.unit).storage_type,
                                                   reply.hardware_revision, reply.firmware_string()));
    } catch (const std::exception& e) {
      spdlog::error("{}: could not store the unit's identity: {}", units_.at(index).name, e.what());
    }
  }
  {
    std::lock_guard lk(mu_);
    state_.at(index).last = reply;
    ++state_.at(index).replies;
  }
  cv_.notify_all();
  json j = identity_reply_json(reply);
  j["name"] = units_.at(index).name;
  return j;
}

json UnitIdentities::identity_json(std::size_t index) const {
  std::lock_guard lk(mu_);
  const auto& s = state_.at(index);
  return s.last ? identity_reply_json(*s.last) : json(nullptr);
}

void UnitIdentities::ask_all() {
  for (const auto& u : units_)
    if (u.request_identity) u.request_identity();
}

void UnitIdentities::ask_all_and_wait(std::chrono::milliseconds timeout,
                                      std::chrono::milliseconds known_timeout) {
  const auto now = std::chrono::steady_clock::now();
  std::vector<std::uint64_t> before(units_.size());
  std::vector<std::chrono::steady_clock::time_point> deadline(units_.size());
  std::vector<bool> streaming(units_.size(), true);  // read outside mu_: the link has locks of its own
  for (std::size_t i = 0; i < units_.size(); ++i)
    if (units_[i].frames_received) streaming[i] = units_[i].frames_received() > 0;
  {
    std::lock_guard lk(mu_);
    for (std::size_t i = 0; i < units_.size(); ++i) {
      before[i] = state_[i].replies;
      deadline[i] =
          now + (state_[i].replies > 0 || !streaming[i] ? std::max(timeout, known_timeout) : timeout);
    }
  }
  const auto step = std::max(std::chrono::milliseconds(1), timeout / 3);
  // A unit is settled once it replied or its deadline passed.
  auto settled = [&](std::size_t i, std::chrono::steady_clock::time_point t) {
    return state_[i].replies != before[i] || t >= deadline[i];
  };
  std::unique_lock lk(mu_);
  for (;;) {
    const auto t = std::chrono::steady_clock::now();
    bool all = true;
    auto until = t + step;
    for (std::size_t i = 0; i < units_.size(); ++i) {
      if (settled(i, t)) continue;
      all = false;
      until = std::min(until, deadline[i]);
      lk.unlock();
      if (units_[i].request_identity) units_[i].request_identity();
      lk.lock();
    }
    if (all) return;
    cv_.wait_until(lk, until, [&] {
      for (std::size_t i = 0; i < units_.size(); ++i)
        if (state_[i].replies == before[i]) return false;
      return true;
    });
  }
}

std::vector<UnitIdentities::RunUnit> UnitIdentities::check_run(const json& request, const json& params,
                                                               std::chrono::milliseconds timeout,
                                                               std::chrono::milliseconds known_timeout) {
  // The requested serials, by unit index.
  std::vector<std::optional<std::string>> wanted(units_.size());
  std::vector<std::string> field(units_.size());
  auto index_of = [&](const std::string& name) -> std::optional<std::size_t> {
    for (std::size_t i = 0; i < units_.size(); ++i)
      if (units_[i].name == name) return i;
    return std::nullopt;
  };
  std::size_t selected = 0;  // stream 0: params.unit (the engine checks it), else the primary
  if (params.is_object() && params.contains("unit") && params["unit"].is_string())
    selected = index_of(params["unit"].get<std::string>()).value_or(0);
  auto serial_of = [](const json& v, const std::string& f) {
    if (!v.is_string() || v.get<std::string>().empty())
      throw web::BadRequest(fmt::format("{} must be a non-empty string (a unit's serial number)", f), f);
    return v.get<std::string>();
  };
  if (request.is_object() && request.contains("unit_serials")) {
    const json& m = request["unit_serials"];
    if (!m.is_object())
      throw web::BadRequest("unit_serials must be an object {unit name: serial}", "unit_serials");
    for (const auto& [name, v] : m.items()) {
      const std::string f = "unit_serials." + name;
      const auto i = index_of(name);
      if (!i) {
        std::string names;
        for (const auto& u : units_) names += (names.empty() ? "" : ", ") + u.name;
        throw web::BadRequest(fmt::format("{}: this rig has no unit named '{}' (units: {})", f, name, names),
                              f);
      }
      wanted[*i] = serial_of(v, f);
      field[*i] = f;
    }
  }
  if (request.is_object() && request.contains("unit_serial")) {
    const std::string s = serial_of(request["unit_serial"], "unit_serial");
    if (wanted[selected] && *wanted[selected] != s)
      throw web::BadRequest(fmt::format("unit_serial '{}' and {} '{}' name different serials for unit {}", s,
                                        field[selected], *wanted[selected], units_[selected].name),
                            "unit_serial");
    wanted[selected] = s;
    field[selected] = "unit_serial";
  }

  // Fresh identities: a reply to this ?ID (an older one may be another unit's: swapped since).
  std::vector<std::uint64_t> before(units_.size());
  {
    std::lock_guard lk(mu_);
    for (std::size_t i = 0; i < units_.size(); ++i) before[i] = state_[i].replies;
  }
  ask_all_and_wait(timeout, known_timeout);
  std::vector<std::optional<daq::IdentityReply>> fresh(units_.size());
  {
    std::lock_guard lk(mu_);
    for (std::size_t i = 0; i < units_.size(); ++i)
      if (state_[i].replies != before[i]) fresh[i] = state_[i].last;
  }

  std::vector<RunUnit> out;
  int next_stream = 1;
  for (std::size_t i = 0; i < units_.size(); ++i) {
    RunUnit ru;
    ru.unit = i;
    ru.stream = i == selected ? 0 : next_stream++;
    const bool reported = fresh[i] && !fresh[i]->serial.empty();
    const std::string what = fmt::format("unit {} ({})", units_[i].name, units_[i].device);
    if (reported && wanted[i] && *wanted[i] != fresh[i]->serial)
      throw web::BadRequest(fmt::format("{}: the request names unit serial '{}' but {} reports serial '{}': "
                                        "the wrong unit is on the table",
                                        field[i], *wanted[i], what, fresh[i]->serial),
                            field[i]);
    if (!reported && !wanted[i])
      throw web::BadRequest(fmt::format("{} reports no identity ({}): give its serial number in {}", what,
                                        fresh[i] ? "its ?ID reply has no serial number" : "no reply to ?ID",
                                        i == selected ? "unit_serial" : "unit_serials." + units_[i].name),
                            i == selected ? "unit_serial" : "unit_serials." + units_[i].name);
    ru.serial = reported ? fresh[i]->serial : *wanted[i];
    ru.source = reported ? "reported" : "request";
    out.push_back(std::move(ru));
  }
  return out;
}

void UnitIdentities::link_run(std::int64_t run, const std::vector<RunUnit>& units) {
  for (const auto& ru : units) {
    try {
      store_.link_run_unit(run, ru.stream, ru.serial, units_.at(ru.unit).name, ru.source);
    } catch (const std::exception& e) {
      spdlog::error("run {}: could not record unit {} ({}): {}", run, units_.at(ru.unit).name, ru.serial,
                    e.what());
    }
  }
}

}  // namespace fogrig::app
