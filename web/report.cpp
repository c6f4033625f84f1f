#include "web/report.hpp"

#include <fmt/format.h>

#include "web/run_json.hpp"

namespace fogrig::web {

using nlohmann::json;

json run_export_json(const storage::RunStore& store, const storage::SampleReader& reader,
                     const storage::RunRecord& run) {
  json segments = json::array();
  for (const auto& s : store.segments(run.id)) {
    segments.push_back({{"label", s.label},
                        {"kind", s.kind},
                        {"stream", s.stream},
                        {"first_sample", s.first_sample},
                        {"last_sample", s.last_sample < 0 ? json() : json(s.last_sample)},
                        {"conditions", s.conditions}});
  }
  json streams = json::array();
  for (const auto& s : reader.streams(run.id)) streams.push_back(stream_json(s));
  json events = json::array();
  for (std::int64_t after = 0;;) {
    const auto page = store.events(run.id, after, 10000);
    for (const auto& e : page) events.push_back(event_json(e));
    if (page.size() < 10000) break;
    after = page.back().id;
  }
  json results = json::array();
  for (const auto& r : store.results(run.id)) results.push_back(result_json(r));
  json run_j = run_json(run);
  run_j.erase("plan");
  return {{"format", "fogrig-run-export"}, {"version", 1},       {"run", run_j},     {"plan", run.plan},
          {"segments", segments},          {"streams", streams}, {"events", events}, {"results", results}};
}

namespace {

std::string csv_field(const std::string& s) {
  if (s.find_first_of(",\"\r\n") == std::string::npos) return s;
  std::string out = "\"";
  for (char c : s) out += c == '"' ? std::string("\"\"") : std::string(1, c);
  return out + "\"";
}

std::string csv_number(const json& v) {
  return v.is_number() ? fmt::format("{:.10g}", v.get<double>()) : std::string{};
}

std::string csv_text(const json& v) {
  if (v.is_string()) return csv_field(v.get<std::string>());
  if (v.is_null()) return {};
  return csv_field(v.dump());
}

}  // namespace

std::string results_csv(const std::vector<storage::ResultRecord>& results) {
  std::string out = "pipeline,verdict,parameter,estimate,std_error,unit,truth,error\n";
  for (const auto& r : results) {
    const json& res = r.result;
    const std::string pipeline = csv_field(r.pipeline);
    const std::string verdict = res.is_object() ? csv_text(res.value("verdict", json())) : std::string{};
    const json params = res.is_object() ? res.value("parameters", json::array()) : json::array();
    if (!params.is_array() || params.empty()) {
      out += fmt::format("{},{},,,,,,\n", pipeline, verdict);
      continue;
    }
    for (const auto& p : params) {
      if (!p.is_object()) continue;
      const json est = p.value("estimate", json()), truth = p.value("truth", json());
      const std::string error = est.is_number() && truth.is_number()
                                    ? fmt::format("{:.10g}", est.get<double>() - truth.get<double>())
                                    : std::string{};
      out += fmt::format("{},{},{},{},{},{},{},{}\n", pipeline, verdict, csv_text(p.value("name", json())),
                         csv_number(est), csv_number(p.value("std_error", json())),
                         csv_text(p.value("unit", json())), csv_number(truth), error);
    }
  }
  return out;
}

}  // namespace fogrig::web
