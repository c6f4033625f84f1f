#include "app/commands/acceptance_steps.hpp"

#include <fmt/format.h>
#include <fmt/ranges.h>

#include <algorithm>
#include <chrono>
#include <ctime>
#include <fstream>
#include <set>

#include "acceptance/record.hpp"
#include "app/commands/registry.hpp"
#include "certificate/document.hpp"
#include "certificate/html.hpp"
#include "certificate/pdf.hpp"
#include "certificate/run_info.hpp"
#include "certificate/signature.hpp"
#include "certificate/version.hpp"
#include "storage/acceptance_store.hpp"
#include "storage/run_store.hpp"
#include "storage/sample_store.hpp"
#include "storage/unit_store.hpp"

namespace fogrig::app {

using nlohmann::json;

namespace {

std::vector<acceptance::RunInput> load_runs(const std::string& db, const std::vector<std::int64_t>& ids,
                                            const acceptance::Spec& spec) {
  storage::RunStore store(db);
  std::vector<acceptance::RunInput> runs;
  std::set<std::int64_t> seen;
  for (const auto id : ids) {
    if (!seen.insert(id).second) throw CommandError(fmt::format("run {} is listed twice", id));
    const auto run = store.get_run(id);
    if (!run) throw CommandError(fmt::format("run {} not found in {}", id, db));
    if (!storage::is_final(run->status))
      throw CommandError(
          fmt::format("run {} is {}: judge it once it has ended", id, storage::to_string(run->status)));
    if (std::find(spec.procedures.begin(), spec.procedures.end(), run->procedure) == spec.procedures.end())
      throw CommandError(fmt::format("run {} is a {} run; the sheet {} needs {}", id, run->procedure,
                                     spec.name, fmt::join(spec.procedures, ", ")));
    acceptance::RunInput in;
    in.id = id;
    in.procedure = run->procedure;
    in.status = std::string(storage::to_string(run->status));
    for (const auto& r : store.results(id)) {
      try {
        in.results.push_back(pipelines::Result::from_json(r.result));
      } catch (const std::invalid_argument& e) {
        throw CommandError(fmt::format("run {}: stored {} result: {}", id, r.pipeline, e.what()));
      }
    }
    runs.push_back(std::move(in));
  }
  for (const auto& p : spec.procedures)
    if (std::none_of(runs.begin(), runs.end(), [&](const auto& r) { return r.procedure == p; }))
      throw CommandError(fmt::format("the sheet {} needs a {} run and none was given", spec.name, p));
  return runs;
}

std::string num(const json& v) {
  return v.is_null() ? std::string("-") : fmt::format("{:.6g}", v.get<double>());
}

std::string now_iso() {
  const auto t = std::chrono::system_clock::to_time_t(std::chrono::system_clock::now());
  std::tm tm{};
  gmtime_r(&t, &tm);
  char buf[32];
  std::strftime(buf, sizeof buf, "%Y-%m-%dT%H:%M:%SZ", &tm);
  return buf;
}

}  // namespace

StoredAcceptance judge_and_store(const std::string& db, const acceptance::Spec& spec,
                                 const std::string& serial, const std::vector<std::int64_t>& ids,
                                 const std::string& authorised_by) {
  acceptance::UnitIdentity unit{serial, std::nullopt, std::nullopt};
  if (const auto known = storage::UnitStore(db).get_unit(serial)) {
    if (!known->part_number.empty()) unit.part_number = known->part_number;
    if (!known->firmware.empty()) unit.firmware = known->firmware;
  }
  if (unit.part_number && std::find(spec.part_numbers.begin(), spec.part_numbers.end(), *unit.part_number) ==
                              spec.part_numbers.end())
    throw CommandError(fmt::format("part number {} of unit {}: the sheet {} applies to {}", *unit.part_number,
                                   serial, spec.name, fmt::join(spec.part_numbers, ", ")));
  const auto runs = load_runs(db, ids, spec);
  const acceptance::Assessment a = acceptance::assess(spec, runs);
  storage::NewAcceptance n;
  n.unit_serial = serial;
  n.spec_name = spec.name;
  n.spec_version = spec.version;
  n.spec_sha256 = spec.sha256;
  n.spec_text = spec.text;
  n.decision_rule = acceptance::to_string(spec.decision_rule);
  n.outcome = acceptance::to_string(a.outcome);
  n.runs = ids;
  n.record = acceptance::make_record(spec, unit, ids, a, authorised_by);
  n.authorised_by = authorised_by;
  const storage::AcceptanceRecord stored = storage::AcceptanceStore(db).add(n);
  return {stored.id, a.outcome, stored.record};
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
  if (format != "pdf" && format != "html" && format != "json")
    throw CommandError("certificate format " + format + ": give pdf, html or json");
  const auto stored = storage::AcceptanceStore(db).get(acceptance);
  if (!stored) throw CommandError(fmt::format("acceptance {}: not in {}", acceptance, db));
  try {
    const auto key = certificate::StationKey::load(key_path);
    certificate::CertificateContext ctx;
    ctx.station_id = station_id;
    ctx.station_name = station_id;
    ctx.software_version = certificate::software_version();
    ctx.issued_at = now_iso();
    storage::RunStore runs(db);
    storage::SampleReader reader(db);
    for (const auto id : stored->runs) {
      const auto run = runs.get_run(id);
      if (!run) throw CommandError(fmt::format("acceptance {}: its run {} is not in {}", acceptance, id, db));
      if (!ctx.site.latitude_deg && run->rig_config.contains("site") && run->rig_config["site"].is_object()) {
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
    const std::string bytes = format == "json"   ? doc.dump(2) + "\n"
                              : format == "html" ? certificate::render_html(doc)
                                                 : certificate::render_pdf(doc);
    std::ofstream out(out_path, std::ios::binary | std::ios::trunc);
    if (!out) throw CommandError("certificate: cannot write " + out_path);
    out.write(bytes.data(), static_cast<std::streamsize>(bytes.size()));
    if (!out) throw CommandError("certificate: write failed: " + out_path);
    return doc.value("certificate_id", std::string("?"));
  } catch (const certificate::CertificateError& e) {
    throw CommandError(e.what());
  }
}

}  // namespace fogrig::app
