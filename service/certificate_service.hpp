// Issuing the certificate of a stored acceptance (docs/certificate.md) as one call: the record
// (storage/acceptance_store.hpp) joined with the station (id, name, site, equipment) and each
// run's facts from the database (certificate/run_info.hpp), signed with the station key, and
// drawn as JSON, HTML or PDF. Used by `fogrig certificate` and the daemon's
// GET /api/v1/acceptances/{id}/certificate.{json,html,pdf}.
//
// Equipment: the items the acceptance recorded (its record's "equipment"); a record without any
// (made before the station listed its equipment) gets the station's list. Site: the station's;
// when it gives neither a name nor coordinates, the site the daemon recorded with the runs.
//
// Storage: opens its own connections on db_path; no lock. Every certificate issued is recorded
// in the database's certificates (storage/certificate_store.hpp) before it is returned, so what
// a caller hands out can be served again (issued_certificates, stored_certificate; the lab store
// it is pushed to serves the same bytes). Thread-safe across calls.
// Errors: UnknownAcceptanceError (no such acceptance), certificate::CertificateError (a run of
// the record missing from the database, a malformed record), storage::StorageError.
#pragma once

#include <cstdint>
#include <nlohmann/json.hpp>
#include <optional>
#include <stdexcept>
#include <string>
#include <string_view>
#include <vector>

#include "certificate/document.hpp"
#include "certificate/signature.hpp"
#include "storage/certificate_store.hpp"

namespace fogrig::service {

struct Station {
  std::string id = "fogrig";  // [A-Za-z0-9_.-]{1,64}: part of the certificate id
  std::string name;           // empty = the id
  certificate::Site site;
  std::vector<certificate::Equipment> equipment;
};

// The station's site, name and equipment from a daemon config object (docs/daemon.md: rig.name,
// rig.site {name, lat_deg, lon_deg, height_m}, equipment); a name already set is kept. Throws
// std::invalid_argument naming the key ("equipment[1].calibration_due: …").
void station_from_config(const nlohmann::json& config, Station& station);

class UnknownAcceptanceError : public std::invalid_argument {
 public:
  explicit UnknownAcceptanceError(std::int64_t id);
  std::int64_t id() const { return id_; }

 private:
  std::int64_t id_;
};

enum class CertificateFormat { json, html, pdf };
// "json" | "html" | "pdf", else nullopt.
std::optional<CertificateFormat> certificate_format(std::string_view name);
std::string to_string(CertificateFormat f);
// "application/json", "text/html; charset=utf-8", "application/pdf".
std::string content_type(CertificateFormat f);

// The signed certificate document of acceptance `acceptance_id`, recorded as issued. issued_at:
// ISO 8601 UTC, empty = now. Issued twice in one second (one certificate id), the document
// recorded first is returned.
nlohmann::json issue_certificate(const std::string& db_path, std::int64_t acceptance_id,
                                 const certificate::StationKey& key, const Station& station,
                                 const std::string& issued_at = {});
// The document's bytes in a format: JSON (2-space indent, trailing newline), HTML or PDF.
std::string render_certificate(const nlohmann::json& signed_document, CertificateFormat f);
// A recorded certificate (its JSON bytes as issued) in a format: the JSON as it was handed out,
// HTML or PDF drawn from it: the bytes render_certificate gave when it was issued.
// Throws certificate::CertificateError when the stored text is not JSON.
std::string render_stored_certificate(const std::string& document, CertificateFormat f);

// The certificates issued of an acceptance, newest first; throws UnknownAcceptanceError when the
// database has no such acceptance.
std::vector<storage::IssuedCertificate> issued_certificates(const std::string& db_path,
                                                            std::int64_t acceptance_id);
// A certificate issued, by its id; nullopt when none of that id was issued here.
std::optional<storage::IssuedCertificate> stored_certificate(const std::string& db_path,
                                                             const std::string& certificate_id);
// The listing of issued certificates in the API's form: [{certificate_id, acceptance_id,
// issued_at}] (the rig's and the lab's GET …/certificates).
nlohmann::json certificate_list_json(const std::vector<storage::IssuedCertificate>& issued);

// The current UTC time as YYYY-MM-DDTHH:MM:SSZ.
std::string utc_now();

}  // namespace fogrig::service
