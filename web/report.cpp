#include "web/report.hpp"

#include <fmt/format.h>

#include <algorithm>
#include <cmath>
#include <map>

#include "core/units.hpp"
#include "web/run_json.hpp"
#include "web/svg_plot.hpp"

namespace fogrig::web {

using nlohmann::json;

std::vector<storage::SegmentRecord> StoreReportSource::segments(std::int64_t run) const {
  return store_.segments(run);
}
std::vector<storage::EventRecord> StoreReportSource::events(std::int64_t run, std::int64_t after_id,
                                                            int limit) const {
  return store_.events(run, after_id, limit);
}
std::vector<storage::ResultRecord> StoreReportSource::results(std::int64_t run,
                                                              std::optional<int> stream) const {
  return store_.results(run, stream);
}
std::vector<storage::StreamInfo> StoreReportSource::streams(std::int64_t run) const {
  return reader_.streams(run);
}
std::vector<storage::DecimatedPoint> StoreReportSource::decimate(std::int64_t run, int stream,
                                                                 const std::string& channel,
                                                                 std::int64_t from, std::int64_t to,
                                                                 int max_points) const {
  return reader_.decimate(run, stream, channel, from, to, max_points);
}

json run_export_json(const storage::RunStore& store, const storage::SampleReader& reader,
                     const storage::RunRecord& run) {
  return run_export_json(StoreReportSource(store, reader), run);
}

json run_export_json(const ReportSource& source, const storage::RunRecord& run) {
  json segments = json::array();
  for (const auto& s : source.segments(run.id)) {
    segments.push_back({{"label", s.label},
                        {"kind", s.kind},
                        {"stream", s.stream},
                        {"first_sample", s.first_sample},
                        {"last_sample", s.last_sample < 0 ? json() : json(s.last_sample)},
                        {"conditions", s.conditions}});
  }
  json streams = json::array();
  for (const auto& s : source.streams(run.id)) streams.push_back(stream_json(s));
  json events = json::array();
  for (std::int64_t after = 0;;) {
    const auto page = source.events(run.id, after, 10000);
    for (const auto& e : page) events.push_back(event_json(e));
    if (page.size() < 10000) break;
    after = page.back().id;
  }
  json results = json::array();
  for (const auto& r : source.results(run.id, std::nullopt)) results.push_back(result_json(r));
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
  std::string out = "pipeline,verdict,parameter,estimate,std_error,unit,truth,error,stream\n";
  for (const auto& r : results) {
    const json& res = r.result;
    const std::string pipeline = csv_field(r.pipeline);
    const std::string verdict = res.is_object() ? csv_text(res.value("verdict", json())) : std::string{};
    const json params = res.is_object() ? res.value("parameters", json::array()) : json::array();
    if (!params.is_array() || params.empty()) {
      out += fmt::format("{},{},,,,,,,{}\n", pipeline, verdict, r.stream);
      continue;
    }
    for (const auto& p : params) {
      if (!p.is_object()) continue;
      const json est = p.value("estimate", json()), truth = p.value("truth", json());
      const std::string error = est.is_number() && truth.is_number()
                                    ? fmt::format("{:.10g}", est.get<double>() - truth.get<double>())
                                    : std::string{};
      out += fmt::format("{},{},{},{},{},{},{},{},{}\n", pipeline, verdict, csv_text(p.value("name", json())),
                         csv_number(est), csv_number(p.value("std_error", json())),
                         csv_text(p.value("unit", json())), csv_number(truth), error, r.stream);
    }
  }
  return out;
}

double allan_model_dph(const json& c, double tau_s) {
  auto get = [&](const char* k) {
    return c.is_object() && c.contains(k) && c[k].is_number() ? c[k].get<double>() : 0.0;
  };
  const double t = tau_s / 3600.0;  // h
  const double q = get("Q_arcsec") / 3600.0, n = get("N_deg_rth"), b = get("B_dph"), k = get("K_dph_rth"),
               r = get("R_dph_h");
  constexpr double kPi = 3.14159265358979323846;
  return std::sqrt(3 * q * q / (t * t) + n * n / t + 2 * std::log(2.0) / kPi * b * b + k * k * t / 3 +
                   r * r * t * t / 2);
}

namespace {

std::string num(const json& v) {
  return v.is_number() ? fmt::format("{:.6g}", v.get<double>()) : std::string("–");
}

constexpr const char* kStyle = R"(
body{font-family:sans-serif;font-size:13px;margin:24px;color:#222;max-width:1000px}
h1{font-size:20px}h2{font-size:16px;border-bottom:1px solid #ccc;padding-bottom:2px;margin-top:24px}
table{border-collapse:collapse;margin:6px 0}td,th{border:1px solid #ccc;padding:2px 6px;text-align:left;vertical-align:top}
td.n{text-align:right;font-variant-numeric:tabular-nums}th{background:#f2f2f2}
.pass{color:#176a17;font-weight:bold}.fail{color:#b00;font-weight:bold}code{font-size:11px}
svg.plot{display:block;margin:8px 0;max-width:100%;height:auto}
@media print{body{margin:0;max-width:none}h2{page-break-after:avoid}svg.plot,table{page-break-inside:avoid}}
@page{size:A4;margin:15mm}
)";

std::string verdict_html(const std::string& v) {
  const char* cls = v == "pass" ? "pass" : (v == "fail" ? "fail" : "");
  return fmt::format("<span class=\"{}\">{}</span>", cls, html_escape(v.empty() ? "–" : v));
}

void stream_plots(std::string& out, const ReportSource& source, std::int64_t run) {
  const auto streams = source.streams(run);
  for (const auto& info : streams) {
    if (info.stream != 0 || info.samples == 0) continue;
    const auto& l = info.layout;
    for (int c = 0; c < l.rate_channels; ++c) {
      const std::string name =
          c < static_cast<int>(l.channel_names.size()) ? l.channel_names[c] : fmt::format("g{}", c + 1);
      PlotSeries s{name + " mean", {}, {}, {}, {}, false};
      for (const auto& b : source.decimate(run, 0, name, info.first_index, info.last_index, 600)) {
        s.x.push_back(0.5 * static_cast<double>(b.from + b.to) / l.rate_hz);
        s.y.push_back(units::rads_to_dph(b.mean));
        s.lo.push_back(units::rads_to_dph(b.min));
        s.hi.push_back(units::rads_to_dph(b.max));
      }
      out += svg_plot({s}, {fmt::format("Rate {} (min/max band, mean)", name), "time (s)", "rate (°/h)"});
    }
    std::vector<PlotSeries> temps;
    for (int c = 0; c < l.temp_channels; ++c) {
      const std::string name = fmt::format("t{}", c + 1);
      PlotSeries s{name, {}, {}, {}, {}, false};
      for (const auto& b : source.decimate(run, 0, name, info.first_index, info.last_index, 600)) {
        s.x.push_back(0.5 * static_cast<double>(b.from + b.to) / l.rate_hz);
        s.y.push_back(b.mean);
      }
      temps.push_back(std::move(s));
    }
    if (!temps.empty()) out += svg_plot(temps, {"Temperatures", "time (s)", "temperature (°C)"});
  }
}

void allan_plots(std::string& out, const std::vector<storage::ResultRecord>& results) {
  for (const auto& r : results) {
    if (!r.result.is_object()) continue;
    // The noise pipeline's curves: result.diagnostics.gyros.<name>.allan (or result.gyros).
    const json* gyros = nullptr;
    if (r.result.contains("diagnostics") && r.result["diagnostics"].is_object() &&
        r.result["diagnostics"].contains("gyros"))
      gyros = &r.result["diagnostics"]["gyros"];
    else if (r.result.contains("gyros"))
      gyros = &r.result["gyros"];
    if (!gyros || !gyros->is_object()) continue;
    std::vector<PlotSeries> series;
    for (const auto& [gyro, g] : gyros->items()) {
      if (!g.is_object() || !g.contains("allan")) continue;
      const json& a = g["allan"];
      PlotSeries s{gyro, {}, {}, {}, {}, true};
      auto vec = [&](const char* k) {
        std::vector<double> v;
        if (a.contains(k) && a[k].is_array())
          for (const auto& x : a[k]) v.push_back(x.is_number() ? x.get<double>() : std::nan(""));
        return v;
      };
      s.x = vec("tau_s");
      s.y = vec("adev_dph");
      s.lo = vec("ci_lo_dph");
      s.hi = vec("ci_hi_dph");
      const int color = static_cast<int>(series.size());
      s.color = color;
      const auto taus = s.x;
      series.push_back(std::move(s));
      if (g.contains("fit") && g["fit"].is_object() && g["fit"].contains("coefficients") && !taus.empty()) {
        PlotSeries fit{gyro + " fit", {}, {}, {}, {}, false, true, color};
        const double lo = *std::min_element(taus.begin(), taus.end());
        const double hi = *std::max_element(taus.begin(), taus.end());
        for (int i = 0; i <= 40 && lo > 0 && hi > lo; ++i) {
          const double tau = lo * std::pow(hi / lo, i / 40.0);
          fit.x.push_back(tau);
          fit.y.push_back(allan_model_dph(g["fit"]["coefficients"], tau));
        }
        series.push_back(std::move(fit));
      }
    }
    if (!series.empty())
      out += svg_plot(
          series, {fmt::format("Allan deviation ({}) with confidence intervals and the fitted model (dashed)",
                               r.pipeline),
                   "τ (s)", "σ(τ) (°/h)", true, true});
  }
}

void results_tables(std::string& out, const std::vector<storage::ResultRecord>& results) {
  for (const auto& r : results) {
    const json& res = r.result;
    out += fmt::format("<h3>{} — {}</h3>\n", html_escape(r.pipeline),
                       verdict_html(res.is_object() ? res.value("verdict", std::string()) : std::string()));
    if (res.is_object() && res.contains("error"))
      out += fmt::format("<p class=\"fail\">error: {}</p>\n", html_escape(res["error"].dump()));
    const json params = res.is_object() ? res.value("parameters", json::array()) : json::array();
    if (params.is_array() && !params.empty()) {
      out +=
          "<table><tr><th>parameter</th><th>estimate</th><th>± std error</th><th>unit</th><th>injected</th>"
          "<th>error</th></tr>\n";
      for (const auto& p : params) {
        if (!p.is_object()) continue;
        const json est = p.value("estimate", json()), truth = p.value("truth", json());
        std::string err = "–";
        if (est.is_number() && truth.is_number()) {
          const double e = est.get<double>() - truth.get<double>();
          err = truth.get<double>() != 0
                    ? fmt::format("{:+.3g} ({:+.1f} %)", e, 100 * e / truth.get<double>())
                    : fmt::format("{:+.3g}", e);
        }
        out += fmt::format(
            "<tr><td>{}</td><td class=\"n\">{}</td><td class=\"n\">{}</td><td>{}</td><td class=\"n\">{}</td>"
            "<td class=\"n\">{}</td></tr>\n",
            html_escape(p.value("name", std::string("?"))), num(est), num(p.value("std_error", json())),
            html_escape(p.value("unit", std::string())), num(truth), html_escape(err));
      }
      out += "</table>\n";
    }
    const json tests = res.is_object() ? res.value("tests", json::array()) : json::array();
    if (tests.is_array() && !tests.empty()) {
      out +=
          "<table><tr><th>test</th><th>statistic</th><th>critical 5 %</th><th>critical 1 "
          "%</th><th>result</th></tr>\n";
      for (const auto& t : tests) {
        if (!t.is_object()) continue;
        const char* verdict = t.value("significant_1", false)   ? "significant at 1 %"
                              : t.value("significant_5", false) ? "significant at 5 %"
                                                                : "not significant";
        out += fmt::format(
            "<tr><td>{}</td><td class=\"n\">{}</td><td class=\"n\">{}</td><td "
            "class=\"n\">{}</td><td>{}</td></tr>\n",
            html_escape(t.value("name", std::string("?"))), num(t.value("statistic", json())),
            num(t.value("critical_5", json())), num(t.value("critical_1", json())), verdict);
      }
      out += "</table>\n";
    }
  }
}

}  // namespace

std::string run_report_html(const storage::RunStore& store, const storage::SampleReader& reader,
                            const storage::RunRecord& run) {
  return run_report_html(StoreReportSource(store, reader), run);
}

std::string run_report_html(const ReportSource& source, const storage::RunRecord& run) {
  const auto results = source.results(run.id, std::nullopt);
  std::string out = fmt::format(
      "<!doctype html>\n<html lang=\"en\"><head><meta charset=\"utf-8\"><title>fogrig run {} — {}</title>"
      "<style>{}</style></head><body>\n<h1>Run {}: {}</h1>\n",
      run.id, html_escape(run.procedure), kStyle, run.id, html_escape(run.procedure));
  out += "<table>";
  auto row = [&](const char* k, const std::string& v) {
    out += fmt::format("<tr><th>{}</th><td>{}</td></tr>", k, html_escape(v));
  };
  row("status", std::string(storage::to_string(run.status)));
  if (!run.reason.empty()) row("reason", run.reason);
  row("operator", run.operator_name);
  row("created", run.created_at);
  row("started", run.started_at);
  row("ended", run.ended_at);
  row("rig",
      run.sim_config.is_null() ? "real rig" : "virtual rig (simulated: estimates beside the injected truth)");
  row("parameters", run.params.dump());
  out += "</table>\n<h2>Conditions</h2>\n";
  const auto segments = source.segments(run.id);
  if (segments.empty())
    out += "<p>No segments.</p>\n";
  else {
    out += "<table><tr><th>segment</th><th>kind</th><th>samples</th><th>conditions</th></tr>\n";
    for (const auto& s : segments)
      out +=
          fmt::format("<tr><td>{}</td><td>{}</td><td class=\"n\">{}–{}</td><td><code>{}</code></td></tr>\n",
                      html_escape(s.label), html_escape(s.kind), s.first_sample,
                      s.last_sample < 0 ? std::string("open") : std::to_string(s.last_sample),
                      html_escape(s.conditions.dump()));
    out += "</table>\n";
  }
  out += "<h2>Data</h2>\n";
  stream_plots(out, source, run.id);
  // One section per unit when the pipelines judged several streams (a batch on one fixture).
  std::map<int, std::vector<storage::ResultRecord>> by_stream;
  for (const auto& r : results) by_stream[r.stream].push_back(r);
  if (by_stream.size() <= 1) {
    allan_plots(out, results);
    out += "<h2>Results</h2>\n";
    if (results.empty()) out += "<p>No pipeline results.</p>\n";
    results_tables(out, results);
  } else {
    for (const auto& [stream, group] : by_stream) {
      std::string serial;
      for (const auto& r : group)
        if (r.result.is_object() && r.result.contains("unit_serial") && r.result["unit_serial"].is_string())
          serial = r.result["unit_serial"].get<std::string>();
      out += fmt::format("<h2 class=\"unit\">Results: unit {} (stream {})</h2>\n",
                         html_escape(serial.empty() ? "unnamed" : serial), stream);
      allan_plots(out, group);
      results_tables(out, group);
    }
  }
  std::string notes;
  for (std::int64_t after = 0;;) {
    const auto page = source.events(run.id, after, 10000);
    for (const auto& e : page)
      if (e.level == "warning" || e.level == "error")
        notes += fmt::format("<tr><td>{}</td><td>{}</td><td>{}</td><td>{}</td></tr>\n", html_escape(e.time),
                             html_escape(e.level), html_escape(e.source), html_escape(e.message));
    if (page.size() < 10000) break;
    after = page.back().id;
  }
  out += "<h2>Warnings and errors</h2>\n";
  out += notes.empty() ? std::string("<p>None.</p>\n")
                       : "<table><tr><th>time</th><th>level</th><th>source</th><th>message</th></tr>\n" +
                             notes + "</table>\n";
  out += "</body></html>\n";
  return out;
}

}  // namespace fogrig::web
