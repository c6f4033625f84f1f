#include "app/commands/acceptance_steps.hpp"

#include <fmt/format.h>

#include <fstream>

#include "app/commands/registry.hpp"
#include "certificate/signature.hpp"
#include "service/acceptance_service.hpp"
#include "service/certificate_service.hpp"

namespace fogrig::app {

using nlohmann::json;

namespace {

std::string num(const json& v) {
  return v.is_null() ? std::string("-") : fmt::format("{:.6g}", v.get<double>());
}

}  // namespace

StoredAcceptance judge_and_store(const std::string& db, const acceptance::Spec& spec,
                                 const std::string& serial, const std::vector<std::int64_t>& ids,
                                 const std::string& authorised_by) {
  service::AcceptanceRequest req;
  req.db_path = db;
  req.unit_serial = serial;
  req.spec = spec;
  req.runs = ids;
  req.authorised_by = authorised_by;
  try {
    const auto r = service::run_acceptance(req);
    return {r.stored.id, r.outcome, r.stored.record};
  } catch (const service::AcceptanceInputError& e) {
    throw CommandError(fmt::format("{}: {}", e.field(), e.what()));
  }
}

void print_acceptance_table(std::ostream& out, const json& rec) {
  out << fmt::format("acceptance {} of unit {} against {} {} ({}, k = {}): {}\n",
                     rec["id"].get<std::int64_t>(), rec["unit"]["serial"].get<std::string>(),
                     rec["spec"]["name"].get<std::string>(), rec["spec"]["version"].get<std::string>(),
                     rec["decision_rule"].get<std::string>(), rec["coverage_factor"].get<double>(),
                     rec["outcome"].get<std::string>());
  out << fmt::format("  {:<28} {:<14} {:>12} {:>11} {:>11} {:>11} {:>11}  {:<14} {:<17} {}\n", "requirement",
                     "parameter", "estimate", "std error", "U", "lower", "upper", "unit", "verdict", "P");
  for (const auto& m : rec["measurements"])
    out << fmt::format("  {:<28} {:<14} {:>12} {:>11} {:>11} {:>11} {:>11}  {:<14} {:<17} {}\n",
                       m["requirement"].get<std::string>(), m["parameter"].get<std::string>(),
                       num(m["estimate"]), num(m["std_error"]), num(m["expanded_uncertainty"]),
                       num(m["lower_limit"]), num(m["upper_limit"]), m["unit"].get<std::string>(),
                       m["verdict"].get<std::string>(),
                       m["probability_of_conformance"].is_null()
                           ? std::string("-")
                           : fmt::format("{:.4f}", m["probability_of_conformance"].get<double>()));
  for (const auto& e : rec["errors"]) out << "  error: " << e.get<std::string>() << "\n";
  if (!rec["not_assessed"].empty()) {
    out << "  not assessed (stop_on_first_fail):";
    for (const auto& id : rec["not_assessed"]) out << " " << id.get<std::string>();
    out << "\n";
  }
}

std::string issue_certificate(const std::string& db, std::int64_t acceptance, const std::string& key_path,
                              const std::string& format, const std::string& out_path,
                              const std::string& station_id) {
  const auto f = service::certificate_format(format);
  if (!f) throw CommandError("certificate format " + format + ": give pdf, html or json");
  try {
    const auto key = certificate::StationKey::load(key_path);
    service::Station station;
    station.id = station_id;
    const json doc = service::issue_certificate(db, acceptance, key, station);
    const std::string bytes = service::render_certificate(doc, *f);
    std::ofstream out(out_path, std::ios::binary | std::ios::trunc);
    if (!out) throw CommandError("certificate: cannot write " + out_path);
    out.write(bytes.data(), static_cast<std::streamsize>(bytes.size()));
    if (!out) throw CommandError("certificate: write failed: " + out_path);
    return doc.value("certificate_id", std::string("?"));
  } catch (const certificate::CertificateError& e) {
    throw CommandError(e.what());
  } catch (const std::invalid_argument& e) {  // UnknownAcceptanceError, a run missing
    throw CommandError(e.what());
  }
}

}  // namespace fogrig::app
