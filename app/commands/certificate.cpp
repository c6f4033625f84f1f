// fogrig certificate --db DB --acceptance ID --key KEY.pem --format pdf|html|json --out F
//                    [--config DAEMON.json] [--station-id ID] [--station-name NAME]
//
// Issues the certificate of a stored acceptance (docs/certificate.md): the acceptance record
// (storage/acceptance_store.hpp) joined with what the station knows — each run's procedure,
// plan hash, times, temperatures and raw-samples digest from the database, the station's
// equipment and site from its daemon config (`equipment`, `rig.site`; without --config the site
// the daemon recorded with the runs) — signed with the station
// key (`fogrig keygen`) and written as the signed JSON, or drawn as HTML or PDF. Refuses, naming
// the cause: an unknown acceptance, a run of the record missing from the database, a key that is
// not an Ed25519 private key, a malformed config.
#include <fmt/format.h>

#include <chrono>
#include <filesystem>
#include <fstream>
#include <iostream>
#include <memory>
#include <nlohmann/json.hpp>

#include "app/commands/registry.hpp"
#include "certificate/document.hpp"
#include "certificate/equipment.hpp"
#include "certificate/html.hpp"
#include "certificate/pdf.hpp"
#include "certificate/run_info.hpp"
#include "certificate/signature.hpp"
#include "certificate/version.hpp"
#include "storage/acceptance_store.hpp"
#include "storage/run_store.hpp"
#include "storage/sample_store.hpp"

namespace fogrig::app {
namespace {

using nlohmann::json;

struct CertificateOptions {
  std::string db = "fogrig.db";
  std::int64_t acceptance = 0;
  std::string key;
  std::string format = "pdf";
  std::string out;
  std::string config;
  std::string station_id = "fogrig";
  std::string station_name;
};

std::string now_iso() {
  const auto t = std::chrono::system_clock::to_time_t(std::chrono::system_clock::now());
  std::tm tm{};
  gmtime_r(&t, &tm);
  char buf[32];
  std::strftime(buf, sizeof buf, "%Y-%m-%dT%H:%M:%SZ", &tm);
  return buf;
}

// The station's equipment and site from its daemon config (docs/daemon.md), when given.
void station_from_config(const std::string& path, certificate::CertificateContext& ctx) {
  std::ifstream in(path);
  if (!in) throw CommandError("--config " + path + ": cannot open");
  json cfg;
  try {
    cfg = json::parse(in);
  } catch (const json::parse_error& e) {
    throw CommandError("--config " + path + ": not valid JSON: " + e.what());
  }
  if (!cfg.is_object()) throw CommandError("--config " + path + ": must be a JSON object");
  if (cfg.contains("equipment")) ctx.equipment = certificate::equipment_from_json(cfg["equipment"]);
  if (cfg.contains("rig") && cfg["rig"].is_object()) {
    const json& rig = cfg["rig"];
    if (rig.contains("name") && rig["name"].is_string() && ctx.station_name.empty())
      ctx.station_name = rig["name"].get<std::string>();
    if (rig.contains("site") && rig["site"].is_object()) {
      const json& s = rig["site"];
      if (s.contains("name") && s["name"].is_string()) ctx.site.name = s["name"].get<std::string>();
      if (s.contains("lat_deg") && s["lat_deg"].is_number())
        ctx.site.latitude_deg = s["lat_deg"].get<double>();
      if (s.contains("lon_deg") && s["lon_deg"].is_number())
        ctx.site.longitude_deg = s["lon_deg"].get<double>();
      if (s.contains("height_m") && s["height_m"].is_number())
        ctx.site.elevation_m = s["height_m"].get<double>();
    }
  }
}

int issue(const CertificateOptions& o) {
  if (o.format != "pdf" && o.format != "html" && o.format != "json")
    throw CommandError("--format " + o.format + ": give pdf, html or json");
  if (!std::filesystem::exists(o.db)) throw CommandError("--db " + o.db + ": no database there");
  const auto stored = storage::AcceptanceStore(o.db).get(o.acceptance);
  if (!stored)
    throw CommandError(fmt::format("--acceptance {}: no such acceptance in {}", o.acceptance, o.db));
  try {
    const auto key = certificate::StationKey::load(o.key);
    certificate::CertificateContext ctx;
    ctx.station_id = o.station_id;
    ctx.station_name = o.station_name.empty() ? o.station_id : o.station_name;
    if (!o.config.empty()) station_from_config(o.config, ctx);
    ctx.software_version = certificate::software_version();
    ctx.issued_at = now_iso();
    storage::RunStore runs(o.db);
    storage::SampleReader reader(o.db);
    for (const auto id : stored->runs) {
      const auto run = runs.get_run(id);
      if (!run)
        throw CommandError(fmt::format("acceptance {}: its run {} is not in {}", o.acceptance, id, o.db));
      // No site from --config: the one the daemon recorded with the run (its rig.site).
      if (ctx.site.name.empty() && !ctx.site.latitude_deg && run->rig_config.contains("site") &&
          run->rig_config["site"].is_object()) {
        const json& site = run->rig_config["site"];
        if (site.contains("lat_deg") && site["lat_deg"].is_number())
          ctx.site.latitude_deg = site["lat_deg"].get<double>();
        if (site.contains("lon_deg") && site["lon_deg"].is_number())
          ctx.site.longitude_deg = site["lon_deg"].get<double>();
        if (site.contains("height_m") && site["height_m"].is_number())
          ctx.site.elevation_m = site["height_m"].get<double>();
      }
      const auto facts = certificate::run_facts(runs, reader, id);
      ctx.runs.push_back(facts.info);
      ctx.virtual_rig = ctx.virtual_rig || facts.virtual_rig;
    }
    const json doc = certificate::sign_document(certificate::build_certificate(ctx, stored->record), key);
    std::string bytes;
    if (o.format == "json")
      bytes = doc.dump(2) + "\n";
    else if (o.format == "html")
      bytes = certificate::render_html(doc);
    else
      bytes = certificate::render_pdf(doc);
    std::ofstream out(o.out, std::ios::binary | std::ios::trunc);
    if (!out) throw CommandError("--out " + o.out + ": cannot write");
    out.write(bytes.data(), static_cast<std::streamsize>(bytes.size()));
    if (!out) throw CommandError("--out " + o.out + ": write failed");
    std::cout << fmt::format("certificate {} of acceptance {} ({}, {}) written to {}\n",
                             doc.value("certificate_id", std::string("?")), o.acceptance,
                             stored->record.value("outcome", std::string("?")), o.format, o.out);
    return 0;
  } catch (const certificate::CertificateError& e) {
    throw CommandError(e.what());
  }
}

FOGRIG_COMMAND("certificate", "Issue the signed certificate of a stored acceptance (PDF, HTML or JSON)",
               [](CLI::App& sub) -> CommandAction {
                 auto o = std::make_shared<CertificateOptions>();
                 sub.add_option("--db", o->db, "database file")->capture_default_str();
                 sub.add_option("--acceptance", o->acceptance, "the acceptance id (fogrig acceptances)")
                     ->required()
                     ->check(CLI::PositiveNumber);
                 sub.add_option("--key", o->key, "the station's private key (fogrig keygen)")->required();
                 sub.add_option("--format", o->format, "pdf, html or json")->capture_default_str();
                 sub.add_option("--out", o->out, "the file to write")->required();
                 sub.add_option("--config", o->config, "the station's daemon config: its equipment and site");
                 sub.add_option("--station-id", o->station_id, "the station's id, in the certificate id")
                     ->capture_default_str();
                 sub.add_option("--station-name", o->station_name, "the station's name (default: its id)");
                 return [o] { return issue(*o); };
               });

}  // namespace
}  // namespace fogrig::app
