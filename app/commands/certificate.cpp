// fogrig certificate --db DB --acceptance ID --key KEY.pem --format pdf|html|json --out F
//                    [--config DAEMON.json] [--station-id ID] [--station-name NAME]
// fogrig certificate --db DB --acceptance ID --list          # the certificates issued of it
// fogrig certificate --db DB --id CERTIFICATE_ID --format pdf|html|json --out F   # one again, no key
//
// Issues the certificate of a stored acceptance (docs/certificate.md): the acceptance record
// (storage/acceptance_store.hpp) joined with what the station knows — each run's procedure,
// plan hash, times, temperatures and raw-samples digest from the database, the station's
// equipment and site from its daemon config (`equipment`, `rig.site`; without --config the site
// the daemon recorded with the runs) — signed with the station
// key (`fogrig keygen`) and written as the signed JSON, or drawn as HTML or PDF; recorded in the
// database as issued (storage/certificate_store.hpp: the daemon and the lab store serve it again;
// one appended row, no database lock, so it works beside a running daemon). Refuses, naming
// the cause: an unknown acceptance, a run of the record missing from the database, a key that is
// not an Ed25519 private key, a malformed config. The work is service/certificate_service.hpp's
// (the daemon's GET /api/v1/acceptances/{id}/certificate.* issues the same).
#include <fmt/format.h>

#include <filesystem>
#include <fstream>
#include <iostream>
#include <memory>
#include <nlohmann/json.hpp>

#include "app/commands/registry.hpp"
#include "certificate/signature.hpp"
#include "service/certificate_service.hpp"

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
  bool list = false;
  std::string certificate_id;
};

// The certificates issued of the acceptance, newest first, one per line.
int list_issued(const CertificateOptions& o) {
  if (o.acceptance <= 0) throw CommandError("--list: give the --acceptance whose certificates to list");
  try {
    const auto issued = service::issued_certificates(o.db, o.acceptance);
    if (issued.empty()) std::cout << fmt::format("acceptance {}: no certificate issued yet\n", o.acceptance);
    for (const auto& c : issued) std::cout << fmt::format("{}  issued {}\n", c.certificate_id, c.issued_at);
    return 0;
  } catch (const service::UnknownAcceptanceError&) {
    throw CommandError(fmt::format("--acceptance {}: no such acceptance in {}", o.acceptance, o.db));
  }
}

// A certificate issued before, written again as it was handed out (no key: nothing is signed).
int write_stored(const CertificateOptions& o, service::CertificateFormat format) {
  if (o.out.empty()) throw CommandError("--out: required (the file to write)");
  const auto stored = service::stored_certificate(o.db, o.certificate_id);
  if (!stored)
    throw CommandError(
        fmt::format("--id {}: no certificate of that id was issued in {} (fogrig certificate "
                    "--acceptance N --list lists them)",
                    o.certificate_id, o.db));
  try {
    const std::string bytes = service::render_stored_certificate(stored->document, format);
    std::ofstream out(o.out, std::ios::binary | std::ios::trunc);
    if (!out) throw CommandError("--out " + o.out + ": cannot write");
    out.write(bytes.data(), static_cast<std::streamsize>(bytes.size()));
    if (!out) throw CommandError("--out " + o.out + ": write failed");
  } catch (const certificate::CertificateError& e) {
    throw CommandError(e.what());
  }
  std::cout << fmt::format("certificate {} of acceptance {} (issued {}, {}) written to {}\n",
                           stored->certificate_id, stored->acceptance_id, stored->issued_at, o.format, o.out);
  return 0;
}

int issue(const CertificateOptions& o) {
  const auto format = service::certificate_format(o.format);
  if (!format) throw CommandError("--format " + o.format + ": give pdf, html or json");
  if (!std::filesystem::exists(o.db)) throw CommandError("--db " + o.db + ": no database there");
  if (o.list) return list_issued(o);
  if (!o.certificate_id.empty()) return write_stored(o, *format);
  if (o.acceptance <= 0) throw CommandError("--acceptance: required (the acceptance to certify), or --id");
  if (o.key.empty()) throw CommandError("--key: required to issue a certificate (fogrig keygen makes one)");
  if (o.out.empty()) throw CommandError("--out: required (the file to write)");
  service::Station station;
  station.id = o.station_id;
  station.name = o.station_name;
  if (!o.config.empty()) {
    std::ifstream in(o.config);
    if (!in) throw CommandError("--config " + o.config + ": cannot open");
    json cfg;
    try {
      cfg = json::parse(in);
    } catch (const json::parse_error& e) {
      throw CommandError("--config " + o.config + ": not valid JSON: " + e.what());
    }
    try {
      service::station_from_config(cfg, station);
    } catch (const std::invalid_argument& e) {
      throw CommandError("--config " + o.config + ": " + e.what());
    }
  }
  try {
    const auto key = certificate::StationKey::load(o.key);
    const json doc = service::issue_certificate(o.db, o.acceptance, key, station);
    const std::string bytes = service::render_certificate(doc, *format);
    std::ofstream out(o.out, std::ios::binary | std::ios::trunc);
    if (!out) throw CommandError("--out " + o.out + ": cannot write");
    out.write(bytes.data(), static_cast<std::streamsize>(bytes.size()));
    if (!out) throw CommandError("--out " + o.out + ": write failed");
    std::cout << fmt::format(
        "certificate {} of acceptance {} ({}, {}) written to {} and recorded in the database\n",
        doc.value("certificate_id", std::string("?")), o.acceptance,
        doc["acceptance"].value("outcome", std::string("?")), o.format, o.out);
    return 0;
  } catch (const service::UnknownAcceptanceError& e) {
    throw CommandError(fmt::format("--acceptance {}: no such acceptance in {}", o.acceptance, o.db));
  } catch (const certificate::CertificateError& e) {
    throw CommandError(e.what());
  }
}

FOGRIG_COMMAND(
    "certificate",
    "Issue the signed certificate of a stored acceptance (PDF, HTML or JSON); list those issued, or "
    "write one again",
    [](CLI::App& sub) -> CommandAction {
      auto o = std::make_shared<CertificateOptions>();
      sub.add_option("--db", o->db, "database file")->capture_default_str();
      sub.add_option("--acceptance", o->acceptance, "the acceptance id (fogrig acceptances)")
          ->check(CLI::PositiveNumber);
      sub.add_option("--key", o->key, "the station's private key (fogrig keygen): to issue one");
      sub.add_option("--format", o->format, "pdf, html or json")->capture_default_str();
      sub.add_option("--out", o->out, "the file to write");
      sub.add_flag("--list", o->list, "list the certificates issued of --acceptance, newest first");
      sub.add_option("--id", o->certificate_id,
                     "write a certificate issued before (its id, from --list) again, as issued; no key");
      sub.add_option("--config", o->config, "the station's daemon config: its equipment and site");
      sub.add_option("--station-id", o->station_id, "the station's id, in the certificate id")
          ->capture_default_str();
      sub.add_option("--station-name", o->station_name, "the station's name (default: its id)");
      return [o] { return issue(*o); };
    });

}  // namespace
}  // namespace fogrig::app
