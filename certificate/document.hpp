// The acceptance certificate as a JSON document (docs/certificate.md lists every field).
//
// build_certificate() joins an acceptance record (the `acceptances` row as JSON: unit, spec,
// runs, decision rule, outcome, measurements) with what the station knows (CertificateContext:
// who and where it is, its equipment, the software, each run's procedure, plan hash, times,
// conditions and samples digest) into the unsigned document; sign_document() (signature.hpp)
// adds the signature, and the renderers (html.hpp, pdf.hpp) draw the signed document.
//
// Certificate id: "FRC-<station id>-<acceptance id>-<issue time as YYYYMMDDTHHMMSSZ>", e.g.
// FRC-rigA-42-20261220T153000Z: unique as long as a station issues at most one certificate of an
// acceptance per second (and station ids are unique).
//
// Pure: no I/O, no clock (the issue time is in the context). Errors: CertificateError
// (signature.hpp) naming the field, "acceptance.measurements[3].verdict: must be one of …".
#pragma once

#include <cstdint>
#include <nlohmann/json.hpp>
#include <optional>
#include <string>
#include <vector>

#include "certificate/equipment.hpp"

namespace fogrig::certificate {

struct Site {
  std::string name;  // e.g. "Lab 2, Toulouse" (may be empty when coordinates are given)
  std::optional<double> latitude_deg;
  std::optional<double> longitude_deg;
  std::optional<double> elevation_m;
};

// One run an acceptance rests on (run_info.hpp fills it from the database).
struct RunInfo {
  std::int64_t id = 0;
  std::string procedure;
  std::string plan_sha256;  // of the plan's canonical JSON (signature.hpp's form)
  std::string started_at;   // ISO 8601 UTC
  std::string ended_at;
  std::optional<double> unit_temp_min_c;  // the units' temperature sensors over the run
  std::optional<double> unit_temp_max_c;
  nlohmann::json conditions = nlohmann::json::object();  // more conditions (ambient_c, chamber set points…)
  std::string samples_sha256;                            // storage/sample_digest.hpp
  std::int64_t samples = 0;
};

struct CertificateContext {
  std::string station_id;  // [A-Za-z0-9_.-]{1,64}: part of the certificate id
  std::string station_name;
  Site site;
  std::vector<Equipment> equipment;  // the items the acceptance used
  std::string software_version;      // version.hpp's software_version() unless the caller knows better
  bool virtual_rig = false;          // the runs were recorded on the virtual rig (simulated)
  std::vector<RunInfo> runs;         // one per run of the acceptance record
  std::string authorised_by;         // who authorises the issue; empty = the record's authorised_by
  std::string issued_at;             // ISO 8601 UTC "YYYY-MM-DDTHH:MM:SS[.fff]Z"
};

inline constexpr const char* kVirtualRigNotice =
    "VIRTUAL RIG: simulated measurements, not a test of hardware";

// The unsigned certificate document. Throws CertificateError naming the field of the record
// ("acceptance.…") or of the context ("context.…") that is missing or wrong, and when the
// context has no RunInfo for a run of the record.
nlohmann::json build_certificate(const CertificateContext& context, const nlohmann::json& acceptance);

// "FRC-<station>-<acceptance>-<YYYYMMDDTHHMMSSZ>"; CertificateError on a bad station id or time.
std::string certificate_id(const std::string& station_id, std::int64_t acceptance_id,
                           const std::string& issued_at);

// The explanation printed for a decision rule object ({"rule": "simple|guarded|ilac-g8", "k", …}).
std::string decision_rule_explanation(const nlohmann::json& rule);

}  // namespace fogrig::certificate
