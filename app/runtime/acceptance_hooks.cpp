#include "app/runtime/acceptance_hooks.hpp"

#include <memory>
#include <optional>

#include "app/runtime/fleet_report.hpp"
#include "certificate/signature.hpp"
#include "service/acceptance_service.hpp"
#include "service/certificate_service.hpp"
#include "storage/certificate_store.hpp"
#include "web/errors.hpp"

namespace fogrig::app {

using nlohmann::json;

void add_acceptance_hooks(web::ApiHooks& hooks, const DaemonOptions& o) {
  hooks.fleet = [db = o.db_path](const std::string& part, const std::string& requirement,
                                 const std::string& parameter) {
    try {
      return fleet_report(db, FleetQuery{part, requirement, parameter});
    } catch (const std::invalid_argument& e) {  // "part: …", "requirement: …", "parameter: …"
      const std::string what = e.what();
      const auto colon = what.find(':');
      throw web::BadRequest(what, colon == std::string::npos ? std::string("part") : what.substr(0, colon));
    }
  };
  hooks.accept = [db = o.db_path, specs = o.specs_dir,
                  equipment = o.equipment](const web::AcceptanceSubmission& s) {
    try {
      service::AcceptanceRequest q;
      q.db_path = db;
      q.unit_serial = s.unit_serial;
      q.spec = s.spec_sheet.is_null() ? service::load_sheet_by_name(specs, s.spec)
                                      : service::parse_sheet_json(s.spec_sheet);
      q.runs = s.runs;
      q.authorised_by = s.authorised_by;
      q.authorised_token = s.authorised_token;
      q.equipment = equipment;
      return service::run_acceptance(q).stored.record;
    } catch (const service::AcceptanceInputError& e) {
      throw web::BadRequest(e.field() + ": " + e.what(), e.field());
    }
  };
  hooks.list_specs = [specs = o.specs_dir] {
    json list = json::array();
    if (specs.empty()) return list;  // no acceptance.specs_dir: nothing to name
    for (const auto& name : service::sheet_names(specs)) {
      try {
        const auto sheet = service::load_sheet_by_name(specs, name);
        list.push_back({{"name", name},
                        {"sheet_name", sheet.name},
                        {"version", sheet.version},
                        {"description", sheet.description},
                        {"part_numbers", sheet.part_numbers},
                        {"procedures", sheet.procedures},
                        {"decision_rule", acceptance::to_string(sheet.decision_rule)},
                        {"requirements", sheet.requirements.size()}});
      } catch (const service::AcceptanceInputError& e) {
        list.push_back({{"name", name}, {"error", e.what()}});  // listed, so the station sees it
      }
    }
    return list;
  };
  // The certificates issued are served again with or without a key (one may have been removed).
  // The route has checked the acceptance: one store opened, the certificates'.
  hooks.issued_certificates = [db = o.db_path](std::int64_t id) {
    return service::certificate_list_json(storage::CertificateStore(db).for_acceptance(id));
  };
  hooks.stored_certificate = [db = o.db_path](
                                 const std::string& cid,
                                 const std::string& format) -> std::optional<web::CertificateFile> {
    const auto f = service::certificate_format(format);
    if (!f) throw web::BadRequest("format must be json, html or pdf", "format");
    const auto stored = service::stored_certificate(db, cid);
    if (!stored) return std::nullopt;
    try {
      return web::CertificateFile{stored->certificate_id, service::content_type(*f),
                                  service::render_stored_certificate(stored->document, *f)};
    } catch (const certificate::CertificateError& e) {
      throw web::Conflict(e.what());
    }
  };
  if (o.station_key.empty()) return;
  std::shared_ptr<const certificate::StationKey> key;
  try {
    key = std::make_shared<const certificate::StationKey>(certificate::StationKey::load(o.station_key));
  } catch (const certificate::CertificateError& e) {
    throw std::invalid_argument(std::string("daemon config: station.key: ") + e.what());
  }
  service::Station station;
  station.id = o.station_id;
  station.name = o.station_name;
  service::station_from_config(json{{"rig", o.rig_config}}, station);
  station.equipment = o.equipment;
  hooks.certificate = [db = o.db_path, key, station](std::int64_t id, const std::string& format) {
    const auto f = service::certificate_format(format);
    if (!f) throw web::BadRequest("format must be json, html or pdf", "format");
    try {
      const json doc = service::issue_certificate(db, id, *key, station);
      return web::CertificateFile{doc.value("certificate_id", std::string()), service::content_type(*f),
                                  service::render_certificate(doc, *f)};
    } catch (const service::UnknownAcceptanceError& e) {
      throw web::NotFound(e.what(), "id");
    } catch (const certificate::CertificateError& e) {
      // The record cannot be certified as it stands (e.g. nobody authorised it, a run is gone).
      throw web::Conflict(e.what());
    }
  };
}

}  // namespace fogrig::app
