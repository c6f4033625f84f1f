#include "certificate/document.hpp"

#include <fmt/format.h>

#include <cctype>
#include <cmath>

#include "certificate/signature.hpp"

namespace fogrig::certificate {

using nlohmann::json;

namespace {

[[noreturn]] void reject_field(const std::string& key, const std::string& what) {
  throw CertificateError(key + ": " + what);
}

const json& field(const json& obj, const std::string& parent, const char* name) {
  if (!obj.contains(name)) reject_field(parent + "." + name, "is required");
  return obj.at(name);
}

std::string text(const json& obj, const std::string& parent, const char* name, bool required = true) {
  if (!obj.contains(name) || obj.at(name).is_null()) {
    if (required) reject_field(parent + "." + name, "is required");
    return "";
  }
  if (!obj.at(name).is_string()) reject_field(parent + "." + name, "must be a string");
  return obj.at(name).get<std::string>();
}

// A number or null (one-sided limits, unknown uncertainties); non-finite values become null.
json nullable_number(const json& obj, const std::string& parent, const char* name) {
  if (!obj.contains(name) || obj.at(name).is_null()) return nullptr;
  if (!obj.at(name).is_number()) reject_field(parent + "." + name, "must be a number or null");
  const double v = obj.at(name).get<double>();
  if (!std::isfinite(v)) return nullptr;
  return obj.at(name);
}

json optional_number(const std::optional<double>& v) {
  return v && std::isfinite(*v) ? json(*v) : json(nullptr);
}

bool is_verdict(const std::string& v) {
  return v == "pass" || v == "conditional_pass" || v == "conditional_fail" || v == "fail" || v == "error";
}

json measurement(const json& m, const std::string& key) {
  if (!m.is_object()) reject_field(key, "must be an object");
  json out;
  out["requirement"] = text(m, key, "requirement");
  out["parameter"] = text(m, key, "parameter");
  const json est = nullable_number(m, key, "estimate");
  out["estimate"] = est;
  out["std_error"] = nullable_number(m, key, "std_error");
  out["expanded_uncertainty"] = nullable_number(m, key, "expanded_uncertainty");
  out["unit"] = text(m, key, "unit", false);
  out["lower_limit"] = nullable_number(m, key, "lower_limit");
  out["upper_limit"] = nullable_number(m, key, "upper_limit");
  out["probability_of_conformance"] = nullable_number(m, key, "probability_of_conformance");
  const std::string verdict = text(m, key, "verdict");
  if (!is_verdict(verdict))
    reject_field(
        key + ".verdict",
        "must be one of pass, conditional_pass, conditional_fail, fail, error (got '" + verdict + "')");
  out["verdict"] = verdict;
  if (est.is_null() && verdict != "error")
    reject_field(key + ".estimate", "is required unless the verdict is error");
  return out;
}

json site_json(const Site& s) {
  json j = json::object();
  if (!s.name.empty()) j["name"] = s.name;
  j["latitude_deg"] = optional_number(s.latitude_deg);
  j["longitude_deg"] = optional_number(s.longitude_deg);
  j["elevation_m"] = optional_number(s.elevation_m);
  return j;
}

std::string traceability(bool virtual_rig) {
  if (virtual_rig)
    return "These results were obtained on the virtual rig: the turntable, chamber and unit are simulated, "
           "so no traceability to the SI is claimed. The certificate documents the method and the software "
           "only.";
  return "The results are traceable to the SI through the rig equipment listed, each within its calibration "
         "period on the date of the runs: angle and rate through the turntable, temperature through the "
         "chamber "
         "and the reference units. The Earth-rate and gravity references are computed from the site "
         "coordinates "
         "(WGS-84, Earth rotation rate 7.292115e-5 rad/s). The expanded uncertainties are standard "
         "uncertainties "
         "multiplied by the coverage factor k of the decision rule (GUM, JCGM 100).";
}

}  // namespace

std::string certificate_id(const std::string& station_id, std::int64_t acceptance_id,
                           const std::string& issued_at) {
  if (station_id.empty() || station_id.size() > 64)
    reject_field("context.station_id", "must be 1..64 characters");
  for (const char c : station_id)
    if (!std::isalnum(static_cast<unsigned char>(c)) && c != '_' && c != '-' && c != '.')
      reject_field("context.station_id", "must be A-Z a-z 0-9 _ - . (got '" + station_id + "')");
  if (acceptance_id < 1) reject_field("acceptance.id", "must be a positive integer");
  // YYYY-MM-DDTHH:MM:SS…Z
  const auto& t = issued_at;
  const bool shape = t.size() >= 20 && t[4] == '-' && t[7] == '-' && t[10] == 'T' && t[13] == ':' &&
                     t[16] == ':' && t.back() == 'Z' && is_iso_date(t.substr(0, 10));
  if (!shape)
    reject_field("context.issued_at", "must be ISO 8601 UTC YYYY-MM-DDTHH:MM:SSZ (got '" + issued_at + "')");
  std::string compact;
  for (std::size_t i = 0; i < 19; ++i)
    if (std::isdigit(static_cast<unsigned char>(t[i])))
      compact.push_back(t[i]);
    else if (t[i] == 'T')
      compact.push_back('T');
  if (compact.size() != 15)
    reject_field("context.issued_at", "must be ISO 8601 UTC YYYY-MM-DDTHH:MM:SSZ (got '" + issued_at + "')");
  return fmt::format("FRC-{}-{}-{}Z", station_id, acceptance_id, compact);
}

std::string decision_rule_explanation(const json& rule) {
  if (rule.is_object()) {
    for (const char* k : {"explanation", "description"})
      if (rule.contains(k) && rule.at(k).is_string() && !rule.at(k).get<std::string>().empty())
        return rule.at(k).get<std::string>();
  }
  const std::string name = rule.is_object() && rule.contains("rule") && rule.at("rule").is_string()
                               ? rule.at("rule").get<std::string>()
                               : "";
  const std::string k = rule.is_object() && rule.contains("k") && rule.at("k").is_number()
                            ? fmt::format("{}", rule.at("k").get<double>())
                            : "2";
  if (name == "simple")
    return "Simple acceptance (shared risk, ILAC-G8 \u00a74.2.1): a result passes when its estimate lies "
           "within the "
           "limits and fails otherwise. The expanded uncertainty U (k = " +
           k + ") is reported with each result but does not move the acceptance limits.";
  if (name == "guarded")
    return "Guarded acceptance (ILAC-G8 \u00a74.2.2, guard band w = U, k = " + k +
           "): a result passes when the whole interval estimate \u00b1 U lies within the limits and fails "
           "when the "
           "estimate lies outside them; when the interval straddles a limit the verdict is conditional "
           "(conditional pass with the estimate inside, conditional fail with it outside).";
  if (name == "ilac-g8")
    return "ILAC-G8 decision with the probability of conformance: each result's probability of lying within "
           "the "
           "limits is computed from its estimate and standard uncertainty (normal distribution, U = "
           "k\u00b7u, k = " +
           k +
           "); the verdict is pass or fail when that probability is beyond the rule's thresholds and "
           "conditional "
           "between them.";
  return "Decision rule '" + name + "' (k = " + k + ") as recorded in the acceptance.";
}

json build_certificate(const CertificateContext& ctx, const json& a) {
  if (!a.is_object()) reject_field("acceptance", "must be a JSON object");
  const json& id = field(a, "acceptance", "id");
  if (!id.is_number_integer() && !id.is_number_unsigned())
    reject_field("acceptance.id", "must be an integer");
  const std::int64_t acceptance_id = id.get<std::int64_t>();

  json doc;
  doc["format"] = "fogrig-acceptance-certificate";
  doc["format_version"] = 1;
  doc["certificate_id"] = certificate_id(ctx.station_id, acceptance_id, ctx.issued_at);
  doc["title"] = "Acceptance test certificate";
  doc["issued_at"] = ctx.issued_at;
  doc["issue_date"] = ctx.issued_at.substr(0, 10);
  doc["virtual_rig"] = ctx.virtual_rig;
  if (ctx.virtual_rig) doc["virtual_rig_notice"] = kVirtualRigNotice;

  if (ctx.station_name.empty()) reject_field("context.station_name", "is required");
  doc["station"] = {{"id", ctx.station_id}, {"name", ctx.station_name}, {"site", site_json(ctx.site)}};
  if (ctx.site.name.empty() && (!ctx.site.latitude_deg || !ctx.site.longitude_deg))
    reject_field("context.site", "needs a name or latitude_deg and longitude_deg");

  json eq = json::array();
  for (const auto& e : ctx.equipment) eq.push_back(e.to_json());
  doc["equipment"] = std::move(eq);

  const json& unit = field(a, "acceptance", "unit");
  if (!unit.is_object()) reject_field("acceptance.unit", "must be an object");
  doc["unit"] = {{"serial", text(unit, "acceptance.unit", "serial")},
                 {"part_number", text(unit, "acceptance.unit", "part_number", false)},
                 {"firmware", text(unit, "acceptance.unit", "firmware", false)}};

  const json& spec = field(a, "acceptance", "spec");
  if (!spec.is_object()) reject_field("acceptance.spec", "must be an object");
  const json& version = field(spec, "acceptance.spec", "version");
  if (!version.is_string() && !version.is_number())
    reject_field("acceptance.spec.version", "must be a string or a number");
  const json spec_doc = {{"name", text(spec, "acceptance.spec", "name")},
                         {"version", version},
                         {"sha256", text(spec, "acceptance.spec", "sha256")}};

  std::string authorised =
      ctx.authorised_by.empty() ? text(a, "acceptance", "authorised_by", false) : ctx.authorised_by;
  if (authorised.empty())
    reject_field("acceptance.authorised_by", "is required (nobody authorised the acceptance)");

  const std::string outcome = text(a, "acceptance", "outcome");
  doc["acceptance"] = {{"id", acceptance_id},
                       {"created_at", text(a, "acceptance", "created_at")},
                       {"outcome", outcome},
                       {"spec", spec_doc}};
  doc["authorised_by"] = authorised;
  // The bearer token that posted the acceptance (the API's record of who was signed in), when the
  // record has one: authorised_by is free text, the token is what authenticated the request.
  if (const auto t = a.find("authorised_token");
      t != a.end() && t->is_string() && !t->get<std::string>().empty())
    doc["authorised_token"] = *t;

  // Method and conditions: every run of the record, with what the station recorded of it.
  const json& runs = field(a, "acceptance", "runs");
  if (!runs.is_array() || runs.empty())
    reject_field("acceptance.runs", "must be a non-empty array of run ids");
  json runs_doc = json::array();
  for (std::size_t i = 0; i < runs.size(); ++i) {
    const std::string rk = "acceptance.runs[" + std::to_string(i) + "]";
    if (!runs[i].is_number_integer() && !runs[i].is_number_unsigned()) reject_field(rk, "must be a run id");
    const std::int64_t run = runs[i].get<std::int64_t>();
    const RunInfo* info = nullptr;
    for (const auto& r : ctx.runs)
      if (r.id == run) info = &r;
    if (!info)
      reject_field("context.runs", "has no information on run " + std::to_string(run) + " of the acceptance");
    if (info->samples_sha256.size() != 64)
      reject_field("context.runs[" + std::to_string(run) + "].samples_sha256", "must be 64 hex digits");
    json conditions = info->conditions.is_object() ? info->conditions : json::object();
    conditions["unit_temp_min_c"] = optional_number(info->unit_temp_min_c);
    conditions["unit_temp_max_c"] = optional_number(info->unit_temp_max_c);
    runs_doc.push_back({{"id", run},
                        {"procedure", info->procedure},
                        {"plan_sha256", info->plan_sha256},
                        {"started_at", info->started_at},
                        {"ended_at", info->ended_at},
                        {"conditions", std::move(conditions)},
                        {"samples", info->samples},
                        {"samples_sha256", info->samples_sha256}});
  }
  doc["method"] = {
      {"software_version", ctx.software_version}, {"spec", spec_doc}, {"runs", std::move(runs_doc)}};

  const json& ms = field(a, "acceptance", "measurements");
  if (!ms.is_array()) reject_field("acceptance.measurements", "must be an array");
  json results = json::array();
  for (std::size_t i = 0; i < ms.size(); ++i)
    results.push_back(measurement(ms[i], "acceptance.measurements[" + std::to_string(i) + "]"));
  doc["results"] = std::move(results);

  // The stored record (acceptance/record.hpp) names the rule and gives its coverage factor and
  // conditional-pass policy beside it; an object {"rule", "k", …} is taken as it is.
  json rule = field(a, "acceptance", "decision_rule");
  if (rule.is_string()) {
    json r = {{"rule", rule}};
    if (a.contains("coverage_factor") && a.at("coverage_factor").is_number())
      r["k"] = a.at("coverage_factor");
    if (a.contains("conditional_pass_counts") && a.at("conditional_pass_counts").is_boolean())
      r["conditional_pass_counts"] = a.at("conditional_pass_counts");
    rule = std::move(r);
  }
  if (!rule.is_object()) reject_field("acceptance.decision_rule", "must be a rule name or an object");
  if (!rule.contains("rule") || !rule.at("rule").is_string())
    reject_field("acceptance.decision_rule.rule", "is required (simple, guarded or ilac-g8)");
  json rule_doc = rule;
  rule_doc["explanation"] = decision_rule_explanation(rule);
  doc["decision_rule"] = std::move(rule_doc);
  doc["traceability"] = traceability(ctx.virtual_rig);
  // The document must be serialisable as canonical bytes (UTF-8 strings).
  (void)canonical_bytes(doc);
  return doc;
}

}  // namespace fogrig::certificate
