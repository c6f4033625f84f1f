#include "service/certificate_service.hpp"

#include <fmt/format.h>

#include <chrono>
#include <ctime>

#include "certificate/html.hpp"
#include "certificate/pdf.hpp"
#include "certificate/run_info.hpp"
#include "certificate/version.hpp"
#include "storage/acceptance_store.hpp"
#include "storage/certificate_store.hpp"
#include "storage/run_store.hpp"
#include "storage/sample_store.hpp"

namespace fogrig::service {
namespace {

using nlohmann::json;

// Coordinates of a site object {name?, lat_deg?, lon_deg?, height_m?} into `site`.
void read_site(const json& s, certificate::Site& site) {
  if (s.contains("name") && s["name"].is_string()) site.name = s["name"].get<std::string>();
  if (s.contains("lat_deg") && s["lat_deg"].is_number()) site.latitude_deg = s["lat_deg"].get<double>();
  if (s.contains("lon_deg") && s["lon_deg"].is_number()) site.longitude_deg = s["lon_deg"].get<double>();
  if (s.contains("height_m") && s["height_m"].is_number()) site.elevation_m = s["height_m"].get<double>();
}

bool site_given(const certificate::Site& s) {
  return !s.name.empty() || s.latitude_deg || s.longitude_deg || s.elevation_m;
}

}  // namespace

UnknownAcceptanceError::UnknownAcceptanceError(std::int64_t id)
    : std::invalid_argument(fmt::format("no such acceptance {}", id)), id_(id) {}

void station_from_config(const json& cfg, Station& station) {
  if (!cfg.is_object()) throw std::invalid_argument("must be a JSON object");
  if (cfg.contains("equipment")) station.equipment = certificate::equipment_from_json(cfg["equipment"]);
  if (cfg.contains("rig") && cfg["rig"].is_object()) {
    const json& rig = cfg["rig"];
    if (rig.contains("name") && rig["name"].is_string() && station.name.empty())
      station.name = rig["name"].get<std::string>();
    if (rig.contains("site") && rig["site"].is_object()) read_site(rig["site"], station.site);
  }
}

std::optional<CertificateFormat> certificate_format(std::string_view name) {
  if (name == "json") return CertificateFormat::json;
  if (name == "html") return CertificateFormat::html;
  if (name == "pdf") return CertificateFormat::pdf;
  return std::nullopt;
}

std::string to_string(CertificateFormat f) {
  switch (f) {
    case CertificateFormat::json:
      return "json";
    case CertificateFormat::html:
      return "html";
    case CertificateFormat::pdf:
      return "pdf";
  }
  return "?";
}

std::string content_type(CertificateFormat f) {
  switch (f) {
    case CertificateFormat::json:
      return "application/json";
    case CertificateFormat::html:
      return "text/html; charset=utf-8";
    case CertificateFormat::pdf:
      return "application/pdf";
  }
  return "application/octet-stream";
}

std::string utc_now() {
  const auto t = std::chrono::system_clock::to_time_t(std::chrono::system_clock::now());
  std::tm tm{};
  gmtime_r(&t, &tm);
  char buf[32];
  std::strftime(buf, sizeof buf, "%Y-%m-%dT%H:%M:%SZ", &tm);
  return buf;
}

json issue_certificate(const std::string& db_path, std::int64_t acceptance_id,
                       const certificate::StationKey& key, const Station& station,
                       const std::string& issued_at) {
  const auto stored = storage::AcceptanceStore(db_path).get(acceptance_id);
  if (!stored) throw UnknownAcceptanceError(acceptance_id);
  certificate::CertificateContext ctx;
  ctx.station_id = station.id;
  ctx.station_name = station.name.empty() ? station.id : station.name;
  ctx.site = station.site;
  ctx.equipment = station.equipment;
  if (const auto it = stored->record.find("equipment");
      it != stored->record.end() && it->is_array() && !it->empty())
    ctx.equipment = certificate::equipment_from_json(*it, "acceptance.equipment");
  ctx.software_version = certificate::software_version();
  ctx.issued_at = issued_at.empty() ? utc_now() : issued_at;
  storage::RunStore runs(db_path);
  storage::SampleReader reader(db_path);
  for (const auto id : stored->runs) {
    const auto run = runs.get_run(id);
    if (!run)
      throw certificate::CertificateError(
          fmt::format("acceptance {}: its run {} is not in {}", acceptance_id, id, db_path));
    // No site from the station: the one the daemon recorded with the run (its rig.site).
    if (!site_given(ctx.site) && run->rig_config.contains("site") && run->rig_config["site"].is_object()) {
      read_site(run->rig_config["site"], ctx.site);
      ctx.site.name.clear();  // as before: coordinates only from the run
    }
    const auto facts = certificate::run_facts(runs, reader, id);
    ctx.runs.push_back(facts.info);
    ctx.virtual_rig = ctx.virtual_rig || facts.virtual_rig;
  }
  json doc = certificate::sign_document(certificate::build_certificate(ctx, stored->record), key);
  storage::IssuedCertificate issued;
  issued.certificate_id = doc.value("certificate_id", std::string());
  issued.acceptance_id = acceptance_id;
  issued.issued_at = ctx.issued_at;
  issued.document = render_certificate(doc, CertificateFormat::json);
  const auto recorded = storage::CertificateStore(db_path).add(issued);
  if (recorded.document == issued.document) return doc;
  return json::parse(recorded.document);  // issued before in this second: the first one
}

std::string render_stored_certificate(const std::string& document, CertificateFormat f) {
  if (f == CertificateFormat::json) return document;
  json doc;
  try {
    doc = json::parse(document);
  } catch (const json::parse_error& e) {
    throw certificate::CertificateError(std::string("a stored certificate is not JSON: ") + e.what());
  }
  return render_certificate(doc, f);
}

std::vector<storage::IssuedCertificate> issued_certificates(const std::string& db_path,
                                                            std::int64_t acceptance_id) {
  if (!storage::AcceptanceStore(db_path).get(acceptance_id)) throw UnknownAcceptanceError(acceptance_id);
  return storage::CertificateStore(db_path).for_acceptance(acceptance_id);
}

std::optional<storage::IssuedCertificate> stored_certificate(const std::string& db_path,
                                                             const std::string& certificate_id) {
  return storage::CertificateStore(db_path).get(certificate_id);
}

json certificate_list_json(const std::vector<storage::IssuedCertificate>& issued) {
  json list = json::array();
  for (const auto& c : issued)
    list.push_back({{"certificate_id", c.certificate_id},
                    {"acceptance_id", c.acceptance_id},
                    {"issued_at", c.issued_at}});
  return list;
}

std::string render_certificate(const json& doc, CertificateFormat f) {
  switch (f) {
    case CertificateFormat::json:
      return doc.dump(2) + "\n";
    case CertificateFormat::html:
      return certificate::render_html(doc);
    case CertificateFormat::pdf:
      return certificate::render_pdf(doc);
  }
  return {};
}

}  // namespace fogrig::service
