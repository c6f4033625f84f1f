// The unit, acceptance and fleet routes of `fogrig lab serve` (docs/lab.md "One API over the lab"):
// each entry is the rig's own JSON (web/run_json.hpp: unit_json, unit_run_json,
// acceptance_summary_json; an acceptance's record as the rig stored it) with "rig" added, and the
// fleet is acceptance/fleet.hpp over the lab's acceptances of a part's units.
#include <fmt/format.h>

#include <algorithm>
#include <map>
#include <nlohmann/json.hpp>
#include <tuple>

#include "acceptance/fleet.hpp"
#include "lab_api/serve_routes.hpp"
#include "web/run_json.hpp"

namespace fogrig::lab_api::detail {
namespace {

using nlohmann::json;
using web::BadRequest;
using web::NotFound;
using web::PathParams;
using web::Request;
using web::Response;

template <class T>
json with_rig(json j, const T& row) {
  j["rig"] = row.rig_id;
  return j;
}

// The fleet of a part over the lab's acceptances (as the rig's GET /api/v1/fleet over its own
// database). A serial is one unit whichever rig judged it, so its newest acceptance is the newest
// across rigs: fleet_targets() picks the highest id, so it is given each acceptance's rank in
// (created_at, rig, id) order, and each point gets its rig's id back (and "rig") afterwards.
json fleet_json(const lab::LabReader& r, const std::string& part, const std::string& requirement,
                const std::string& parameter, const std::optional<std::string>& rig) {
  const auto serials = r.serials_of_part(part, rig);
  if (serials.empty())
    throw BadRequest(fmt::format("part: no unit of part {} in the lab store{}", part,
                                 rig ? fmt::format(" on rig '{}'", *rig) : std::string()),
                     "part");
  auto rows = r.acceptances_of_units(serials, rig);
  std::sort(rows.begin(), rows.end(),
            [](const lab::LabAcceptanceRecord& a, const lab::LabAcceptanceRecord& b) {
              return std::tie(a.acceptance.created_at, a.rig_id, a.acceptance.id) <
                     std::tie(b.acceptance.created_at, b.rig_id, b.acceptance.id);
            });
  std::vector<acceptance::StoredAcceptance> ranked;
  for (std::size_t i = 0; i < rows.size(); ++i) {
    const auto& a = rows[i].acceptance;
    const auto m = a.record.find("measurements");
    if (!a.record.is_object() || m == a.record.end() || !m->is_array())
      throw web::Conflict(fmt::format("acceptance {} of rig '{}': its record has no measurements array", a.id,
                                      rows[i].rig_id));
    ranked.push_back({a.unit_serial, static_cast<std::int64_t>(i + 1), a.created_at, a.record});
  }
  json targets = json::array();
  for (auto& t : acceptance::fleet_targets(ranked, requirement)) {
    if (!parameter.empty() && t.parameter != parameter) continue;
    std::vector<std::string> rigs;
    for (auto& p : t.points) {
      const auto& row = rows[static_cast<std::size_t>(p.acceptance_id - 1)];
      rigs.push_back(row.rig_id);
      p.acceptance_id = row.acceptance.id;
    }
    json j = acceptance::to_json(acceptance::fleet_stats(t));
    for (std::size_t i = 0; i < rigs.size(); ++i) j["points"][i]["rig"] = rigs[i];
    targets.push_back(std::move(j));
  }
  if (targets.empty() && !requirement.empty())
    throw BadRequest(fmt::format("requirement: no acceptance of part {} judged {}{}", part, requirement,
                                 parameter.empty() ? "" : " / " + parameter),
                     "requirement");
  if (targets.empty() && !parameter.empty())
    throw BadRequest(fmt::format("parameter: no acceptance of part {} judged {}", part, parameter),
                     "parameter");
  return {{"part", part},
          {"units", serials},
          {"acceptances", rows.size()},
          {"targets", std::move(targets)},
          {"rig", rig ? json(*rig) : json()}};
}

// The rig's unit-page acceptances and requirement histories (web::unit_acceptances_json) over a
// unit's acceptances on every rig, newest first: the rig's serialiser is given each acceptance's
// rank as its id (ids of two rigs collide), then each entry gets its rig's id back and "rig".
json unit_acceptances_json(const std::vector<lab::LabAcceptanceRecord>& newest_first) {
  std::vector<storage::AcceptanceRecord> ranked;
  for (std::size_t i = 0; i < newest_first.size(); ++i) {
    ranked.push_back(newest_first[i].acceptance);
    ranked.back().id = static_cast<std::int64_t>(i + 1);
  }
  json j = web::unit_acceptances_json(ranked);
  const auto restore = [&](json& entry, const char* key) {
    const auto& row = newest_first.at(static_cast<std::size_t>(entry.at(key).get<std::int64_t>() - 1));
    entry[key] = row.acceptance.id;
    entry["rig"] = row.rig_id;
  };
  for (auto& a : j["acceptances"]) restore(a, "id");
  for (auto& req : j["requirements"])
    for (auto& h : req["history"]) restore(h, "acceptance_id");
  return j;
}

}  // namespace

void add_unit_routes(web::Router& router, ReaderPool& pool) {
  router.add("GET", "/api/v1/units/{serial}", [&pool](const Request& req, const PathParams& p) {
    req.query.only_keys({});
    const std::string& serial = p.str("serial");
    return Response::json(pool.with([&](const lab::LabReader& r) {
      const auto rows = r.unit(serial);
      if (rows.empty())
        throw NotFound(
            fmt::format("unit {} is not in the lab store (no rig's run or identity reply named it)",
                        serial.substr(0, 80)),
            "serial");
      json rigs = json::array(), runs = json::array(), files = json::array();
      for (const auto& u : rows) rigs.push_back(with_rig(web::unit_json(u.unit), u));
      const auto links = r.runs_of_unit(serial);
      for (const auto& l : links) runs.push_back(with_rig(web::unit_run_json(l.link), l));
      // The calibration files its ground calibrations made (newest run first), from the pushed
      // results of the unit's stream of each run: the rig's calibration_files with "rig", each
      // served by the lab (GET /api/v1/rigs/{rig}/runs/{id}/calibration.json?stream=K).
      for (const auto& l : links)
        for (const auto& res : r.results(l.rig_id, l.link.run_id, l.link.stream))
          if (web::calibration_file_of(res))
            files.push_back({{"run_id", l.link.run_id},
                             {"stream", l.link.stream},
                             {"result_id", res.id},
                             {"created_at", res.created_at},
                             {"href", fmt::format("/api/v1/rigs/{}/runs/{}/calibration.json?stream={}",
                                                  l.rig_id, l.link.run_id, l.link.stream)},
                             {"rig", l.rig_id}});
      lab::LabAcceptanceFilter f;
      f.unit_serial = serial;
      f.limit = 1000;
      json acc = unit_acceptances_json(r.acceptances(f));
      return json{{"serial", serial},
                  {"rigs", rigs},
                  {"runs", runs},
                  {"calibration_files", std::move(files)},
                  {"acceptances", std::move(acc["acceptances"])},
                  {"requirements", std::move(acc["requirements"])}};
    }));
  });
  router.add("GET", "/api/v1/acceptances", [&pool](const Request& req, const PathParams&) {
    const auto& q = req.query;
    q.only_keys({"rig", "unit", "outcome", "limit"});
    lab::LabAcceptanceFilter f;
    f.rig = rig_query(q);
    if (auto unit = q.get("unit"); unit && !unit->empty()) f.unit_serial = *unit;
    if (q.has("outcome")) f.outcome = q.choice("outcome", {"pass", "fail", "error"}, "");
    f.limit = static_cast<int>(q.integer("limit", 1, 1000, 100));
    const auto rows = pool.with([&](const lab::LabReader& r) {
      if (f.rig) require_rig(r, *f.rig);
      return r.acceptances(f);
    });
    json list = json::array();
    for (const auto& a : rows) list.push_back(with_rig(web::acceptance_summary_json(a.acceptance), a));
    return Response::json({{"acceptances", std::move(list)}});
  });
  router.add("GET", "/api/v1/rigs/{rig}/acceptances/{id}", [&pool](const Request& req, const PathParams& p) {
    req.query.only_keys({});
    const auto rig = rig_param(p);
    const auto id = p.id("id");
    json record = pool.with([&](const lab::LabReader& r) {
      auto a = r.get_acceptance(rig, id);
      if (!a) {
        require_rig(r, rig);
        throw NotFound(fmt::format("acceptance {} of rig '{}' does not exist", id, rig), "id");
      }
      return std::move(a->record);
    });
    record["rig"] = rig;
    return Response::json(record);
  });
  router.add("GET", "/api/v1/fleet", [&pool](const Request& req, const PathParams&) {
    const auto& q = req.query;
    q.only_keys({"part", "requirement", "parameter", "rig"});
    const auto part = q.get("part");
    if (!part || part->empty()) throw BadRequest("part: required (the units' part number)", "part");
    const auto rig = rig_query(q);
    return Response::json(pool.with([&](const lab::LabReader& r) {
      if (rig) require_rig(r, *rig);
      return fleet_json(r, *part, q.get_or("requirement", ""), q.get_or("parameter", ""), rig);
    }));
  });
}

}  // namespace fogrig::lab_api::detail
