// The acceptances (storage::AcceptanceStore, docs/api.md "Acceptances"): GET the list and one
// record from the database; POST (judge and store), the station's sheets (GET /api/v1/specs),
// the fleet and the certificates through ApiHooks (the daemon's acceptance and certificate
// services), present only when their hook is set.
#include <fmt/format.h>

#include <limits>
#include <map>

#include "web/api_routes.hpp"
#include "web/body_reader.hpp"
#include "web/run_json.hpp"

namespace fogrig::web {
namespace {

using nlohmann::json;

json num_or_null(const json& m, const char* key) { return m.contains(key) ? m[key] : json(nullptr); }

}  // namespace

nlohmann::json acceptance_summary_json(const storage::AcceptanceRecord& a) {
  return {{"id", a.id},
          {"created_at", a.created_at},
          {"unit_serial", a.unit_serial},
          {"spec", {{"name", a.spec_name}, {"version", a.spec_version}, {"sha256", a.spec_sha256}}},
          {"decision_rule", a.decision_rule},
          {"outcome", a.outcome},
          {"runs", a.runs},
          {"authorised_by", a.authorised_by}};
}

json unit_acceptances_json(const std::vector<storage::AcceptanceRecord>& rows) {
  json list = json::array();
  for (const auto& a : rows)
    list.push_back({{"id", a.id},
                    {"created_at", a.created_at},
                    {"spec", {{"name", a.spec_name}, {"version", a.spec_version}}},
                    {"outcome", a.outcome}});
  // Each (requirement, parameter) over the acceptances, oldest first: the trend to plot.
  json requirements = json::array();
  std::map<std::pair<std::string, std::string>, std::size_t> index;
  for (auto it = rows.rbegin(); it != rows.rend(); ++it) {
    if (!it->record.contains("measurements") || !it->record["measurements"].is_array()) continue;
    for (const auto& m : it->record["measurements"]) {
      const auto key =
          std::make_pair(m.value("requirement", std::string()), m.value("parameter", std::string()));
      auto found = index.find(key);
      if (found == index.end()) {
        found = index.emplace(key, requirements.size()).first;
        requirements.push_back({{"requirement", key.first},
                                {"parameter", key.second},
                                {"unit", m.value("unit", std::string())},
                                {"history", json::array()}});
      }
      requirements[found->second]["history"].push_back(
          {{"acceptance_id", it->id},
           {"created_at", it->created_at},
           {"spec", it->spec_name},
           {"estimate", num_or_null(m, "estimate")},
           {"std_error", num_or_null(m, "std_error")},
           {"expanded_uncertainty", num_or_null(m, "expanded_uncertainty")},
           {"unit", m.value("unit", std::string())},
           {"lower_limit", num_or_null(m, "lower_limit")},
           {"upper_limit", num_or_null(m, "upper_limit")},
           {"verdict", m.value("verdict", std::string())}});
    }
  }
  return {{"acceptances", std::move(list)}, {"requirements", std::move(requirements)}};
}

Response certificate_response(CertificateFile file, const std::string& format) {
  Response resp = Response::text(std::move(file.body), file.content_type);
  resp.headers["Content-Disposition"] = fmt::format(
      "{}; filename=\"{}.{}\"", format == "json" ? "attachment" : "inline", file.certificate_id, format);
  return resp;
}

}  // namespace fogrig::web

namespace fogrig::web::detail {
namespace {

using nlohmann::json;

storage::AcceptanceRecord require_acceptance(storage::AcceptanceStore& store, std::int64_t id) {
  auto a = store.get(id);
  if (!a) throw NotFound(fmt::format("acceptance {} does not exist", id), "id");
  return std::move(*a);
}

AcceptanceSubmission submission(const json& body) {
  return read_body(body, [](core::ObjectReader& rd) {
    rd.only_keys({"unit_serial", "spec", "spec_sheet", "runs", "authorised_by"});
    AcceptanceSubmission a;
    const json& serial = rd.required("unit_serial");
    if (!serial.is_string() || serial.get<std::string>().empty())
      rd.fail("unit_serial", "must be a non-empty string (the unit's serial number)");
    a.unit_serial = serial.get<std::string>();
    const json* spec = rd.child("spec");
    const json* sheet = rd.child("spec_sheet");
    if ((spec != nullptr) == (sheet != nullptr))
      throw BadRequest("give either spec (a sheet name of the station) or spec_sheet (the sheet itself)",
                       "spec");
    if (spec != nullptr) {
      if (!spec->is_string()) rd.fail("spec", "must be a string (a sheet name)");
      a.spec = spec->get<std::string>();
    } else {
      if (!sheet->is_object()) rd.fail("spec_sheet", "must be an object (a specification sheet)");
      a.spec_sheet = *sheet;
    }
    if (const json* runs = rd.child("runs")) {
      if (!runs->is_array()) rd.fail("runs", "must be an array of run ids");
      for (std::size_t i = 0; i < runs->size(); ++i) {
        const json& id = (*runs)[i];
        if (!id.is_number_integer() || id.get<std::int64_t>() < 1)
          throw BadRequest(fmt::format("runs[{}] must be a positive run id", i), "runs");
        a.runs.push_back(id.get<std::int64_t>());
      }
    }
    rd.get("authorised_by", a.authorised_by);
    return a;
  });
}

}  // namespace

json unit_acceptances_json(storage::AcceptanceStore& store, const std::string& serial) {
  storage::AcceptanceFilter f;
  f.unit_serial = serial;
  f.limit = 1000;
  return web::unit_acceptances_json(store.list(f));  // newest first
}

void add_acceptance_routes(Router& r, const ApiEnv& env) {
  r.add("GET", "/api/v1/acceptances", [env](const Request& req, const PathParams&) {
    req.query.only_keys({"unit", "outcome", "limit"});
    storage::AcceptanceFilter f;
    if (auto unit = req.query.get("unit"); unit && !unit->empty()) f.unit_serial = *unit;
    if (req.query.has("outcome")) f.outcome = req.query.choice("outcome", {"pass", "fail", "error"}, "");
    f.limit = static_cast<int>(req.query.integer("limit", 1, 1000, 100));
    auto stores = env.stores->lease();
    json list = json::array();
    for (const auto& a : stores.acceptances().list(f)) list.push_back(acceptance_summary_json(a));
    return Response::json({{"acceptances", std::move(list)}});
  });
  r.add("GET", "/api/v1/acceptances/{id}", [env](const Request& req, const PathParams& p) {
    req.query.only_keys({});
    auto stores = env.stores->lease();
    return Response::json(require_acceptance(stores.acceptances(), p.id("id")).record);
  });
  if (env.ctx->hooks.accept) {
    r.add("POST", "/api/v1/acceptances", [env](const Request& req, const PathParams&) {
      req.query.only_keys({});
      AcceptanceSubmission sub = submission(json_body(req));
      if (sub.authorised_by.empty()) sub.authorised_by = req.auth_name;  // the token that authorised it
      sub.authorised_token = req.auth_name;  // recorded whatever name the body gives
      const json record = env.ctx->hooks.accept(sub);
      Response resp = Response::json(record, 201);
      if (record.contains("id"))
        resp.headers["Location"] = fmt::format("/api/v1/acceptances/{}", record["id"].dump());
      return resp;
    });
  }
  if (env.ctx->hooks.list_specs) {
    r.add("GET", "/api/v1/specs", [env](const Request& req, const PathParams&) {
      req.query.only_keys({});
      return Response::json({{"specs", env.ctx->hooks.list_specs()}});
    });
  }
  if (env.ctx->hooks.fleet) {
    r.add("GET", "/api/v1/fleet", [env](const Request& req, const PathParams&) {
      req.query.only_keys({"part", "requirement", "parameter"});
      const auto part = req.query.get("part");
      if (!part || part->empty()) throw BadRequest("part: required (the units' part number)", "part");
      return Response::json(env.ctx->hooks.fleet(*part, req.query.get_or("requirement", ""),
                                                 req.query.get_or("parameter", "")));
    });
  }
  if (env.ctx->hooks.certificate) {
    for (const char* format : {"json", "html", "pdf"}) {
      r.add("GET", fmt::format("/api/v1/acceptances/{{id}}/certificate.{}", format),
            [env, f = std::string(format)](const Request& req, const PathParams& p) {
              req.query.only_keys({});
              const std::int64_t id = p.id("id");
              {  // an unknown acceptance is a 404 before anything is signed
                auto stores = env.stores->lease();
                require_acceptance(stores.acceptances(), id);
              }
              return certificate_response(env.ctx->hooks.certificate(id, f), f);
            });
    }
  }
  if (env.ctx->hooks.issued_certificates) {
    r.add("GET", "/api/v1/acceptances/{id}/certificates", [env](const Request& req, const PathParams& p) {
      req.query.only_keys({});
      const std::int64_t id = p.id("id");
      {
        auto stores = env.stores->lease();
        require_acceptance(stores.acceptances(), id);
      }
      // issuing: whether GET …/certificate.* issues a new one here (a station key), so a page
      // can tell without issuing one to find out.
      return Response::json({{"certificates", env.ctx->hooks.issued_certificates(id)},
                             {"issuing", static_cast<bool>(env.ctx->hooks.certificate)}});
    });
  }
  if (env.ctx->hooks.stored_certificate) {
    for (const char* format : {"json", "html", "pdf"}) {
      r.add("GET", fmt::format("/api/v1/certificates/{{certificate_id}}.{}", format),
            [env, f = std::string(format)](const Request& req, const PathParams& p) {
              req.query.only_keys({});
              const std::string& cid = p.str("certificate_id");
              auto file = env.ctx->hooks.stored_certificate(cid, f);
              if (!file)
                throw NotFound(fmt::format("no certificate {} was issued here", cid.substr(0, 120)),
                               "certificate_id");
              return certificate_response(std::move(*file), f);
            });
    }
  }
}

}  // namespace fogrig::web::detail
