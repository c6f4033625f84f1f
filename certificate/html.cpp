#include "certificate/html.hpp"

#include <fmt/format.h>

#include "certificate/format.hpp"

namespace fogrig::certificate {

using nlohmann::json;

namespace {

std::string str(const json& j, const char* k) {
  if (!j.is_object() || !j.contains(k)) return "\u2014";
  const json& v = j.at(k);
  if (v.is_string()) return v.get<std::string>().empty() ? "\u2014" : v.get<std::string>();
  if (v.is_null()) return "\u2014";
  return v.dump();
}

std::string e(const std::string& s) { return html_escape(s); }

// A CSS string literal (for margin-box content).
std::string css_string(const std::string& s) {
  std::string out = "\"";
  for (const char c : s) {
    if (c == '"' || c == '\\') out += '\\';
    if (c == '\n') continue;
    out += c;
  }
  return out + "\"";
}

const json& sub(const json& j, const char* k) {
  static const json kNull;
  return j.is_object() && j.contains(k) ? j.at(k) : kNull;
}

// One plot: a lane per result, estimate dot with its ±U bar, limits as red ticks, shared axis.
std::string svg_plot(const json& results, const PlotGroup& g) {
  const double w = 640, lane = 26, left = 190, right = 20, top = 10;
  const double h = top + lane * static_cast<double>(g.rows.size()) + 34;
  const auto [lo, hi] = plot_range(results, g.rows);
  auto x = [&, lo = lo, hi = hi](double v) { return left + (v - lo) / (hi - lo) * (w - left - right); };
  std::string s = fmt::format(
      "<svg class=\"plot\" viewBox=\"0 0 {:.0f} {:.0f}\" width=\"{:.0f}\" height=\"{:.0f}\" "
      "xmlns=\"http://www.w3.org/2000/svg\" role=\"img\" aria-label=\"results in {}\">",
      w, h, w, h, e(g.unit));
  const double axis_y = top + lane * static_cast<double>(g.rows.size()) + 4;
  s += fmt::format("<line x1=\"{:.1f}\" y1=\"{:.1f}\" x2=\"{:.1f}\" y2=\"{:.1f}\" stroke=\"#333\"/>", left,
                   axis_y, w - right, axis_y);
  for (int t = 0; t <= 4; ++t) {
    const double v = lo + (hi - lo) * t / 4.0;
    s += fmt::format(
        "<line x1=\"{0:.1f}\" y1=\"{1:.1f}\" x2=\"{0:.1f}\" y2=\"{2:.1f}\" stroke=\"#ccc\"/>"
        "<text x=\"{0:.1f}\" y=\"{3:.1f}\" font-size=\"10\" text-anchor=\"middle\">{4}</text>",
        x(v), top, axis_y, axis_y + 14, e(fmt::format("{:.4g}", v)));
  }
  s += fmt::format("<text x=\"{:.1f}\" y=\"{:.1f}\" font-size=\"10\" text-anchor=\"end\">{}</text>",
                   w - right, axis_y + 28, e(g.unit.empty() ? "(no unit)" : g.unit));
  for (std::size_t i = 0; i < g.rows.size(); ++i) {
    const json& m = results[g.rows[i]];
    const double y = top + lane * (static_cast<double>(i) + 0.5);
    s += fmt::format("<text x=\"{:.1f}\" y=\"{:.1f}\" font-size=\"10\" text-anchor=\"end\">{}</text>",
                     left - 8, y + 3, e(m.value("parameter", std::string())));
    for (const char* k : {"lower_limit", "upper_limit"})
      if (m.contains(k) && m.at(k).is_number())
        s += fmt::format(
            "<line x1=\"{0:.1f}\" y1=\"{1:.1f}\" x2=\"{0:.1f}\" y2=\"{2:.1f}\" stroke=\"#c00\" "
            "stroke-width=\"2\"/>",
            x(m.at(k).get<double>()), y - 9, y + 9);
    const double est = m.at("estimate").get<double>();
    const json& u = sub(m, "expanded_uncertainty");
    if (u.is_number())
      s += fmt::format(
          "<line x1=\"{:.1f}\" y1=\"{:.1f}\" x2=\"{:.1f}\" y2=\"{:.1f}\" stroke=\"#036\" "
          "stroke-width=\"1.5\"/>",
          x(est - u.get<double>()), y, x(est + u.get<double>()), y);
    s += fmt::format("<circle cx=\"{:.1f}\" cy=\"{:.1f}\" r=\"3.5\" fill=\"#036\"/>", x(est), y);
  }
  return s + "</svg>";
}

constexpr const char* kStyle = R"(
body { font-family: "DejaVu Sans", Arial, sans-serif; font-size: 10pt; color: #111; margin: 0 auto; max-width: 190mm; }
h1 { font-size: 16pt; margin: 4mm 0 1mm; } h2 { font-size: 11.5pt; margin: 5mm 0 1.5mm; border-bottom: 1px solid #999; }
table { border-collapse: collapse; width: 100%; margin: 1mm 0; } th, td { border: 1px solid #bbb; padding: 1mm 1.5mm; text-align: left; vertical-align: top; }
th { background: #eee; } td.num { text-align: right; font-variant-numeric: tabular-nums; white-space: nowrap; }
thead { display: table-header-group; } tr { break-inside: avoid; }
.mono { font-family: "DejaVu Sans Mono", monospace; font-size: 8pt; word-break: break-all; }
.running { position: sticky; top: 0; background: #fff; border-bottom: 1px solid #999; padding: 1mm 0; display: flex; justify-content: space-between; font-size: 9pt; }
.virtual { background: #c00; color: #fff; font-weight: bold; text-align: center; padding: 1mm; }
.verdict-pass { color: #060; font-weight: bold; } .verdict-fail, .verdict-error { color: #b00; font-weight: bold; }
.verdict-conditional_pass, .verdict-conditional_fail { color: #a60; font-weight: bold; }
.plot { display: block; margin: 2mm 0; max-width: 100%; height: auto; break-inside: avoid; }
@media print { .running { display: none; } }
)";

}  // namespace

std::string html_escape(const std::string& s) {
  std::string out;
  out.reserve(s.size());
  for (const char c : s) {
    switch (c) {
      case '&':
        out += "&amp;";
        break;
      case '<':
        out += "&lt;";
        break;
      case '>':
        out += "&gt;";
        break;
      case '"':
        out += "&quot;";
        break;
      case '\'':
        out += "&#39;";
        break;
      default:
        out += c;
    }
  }
  return out;
}

std::string render_html(const json& c) {
  const std::string id = str(c, "certificate_id");
  const bool virt = c.value("virtual_rig", false);
  const std::string notice = virt ? c.value("virtual_rig_notice", std::string("VIRTUAL RIG")) : "";
  std::string h = "<!DOCTYPE html>\n<html lang=\"en\"><head><meta charset=\"utf-8\"><title>Certificate " +
                  e(id) + "</title>\n<style>" + kStyle;
  // Paged media: the certificate id, "page i of n" and the virtual-rig notice on every printed page.
  h += "@page { size: A4; margin: 20mm 15mm 18mm 15mm;\n  @top-left { content: " +
       css_string("Certificate " + id) +
       "; font-size: 9pt; }\n  @bottom-right { content: \"page \" counter(page) \" of \" counter(pages); "
       "font-size: 9pt; }\n"
       "  @bottom-left { content: " +
       css_string(str(c, "title") + " \u2014 " + str(sub(c, "station"), "name")) + "; font-size: 8pt; }\n";
  if (virt)
    h += "  @top-right { content: " + css_string(notice) +
         "; color: #c00; font-weight: bold; font-size: 9pt; }\n";
  h += "}\n</style></head><body>\n";
  h += "<div class=\"running\"><span>Certificate " + e(id) + "</span>" +
       (virt ? "<span class=\"virtual\">" + e(notice) + "</span>" : "") + "</div>\n";
  if (virt) h += "<p class=\"virtual\">" + e(notice) + "</p>\n";
  h += "<h1>" + e(str(c, "title")) + "</h1>\n";
  h += "<table><tr><th>Certificate id</th><td class=\"mono\">" + e(id) + "</td><th>Issued</th><td>" +
       e(str(c, "issued_at")) + "</td></tr>\n";
  const json& acc = sub(c, "acceptance");
  h += "<tr><th>Outcome</th><td class=\"verdict-" + e(str(acc, "outcome")) + "\">" +
       e(verdict_label(str(acc, "outcome"))) + "</td><th>Acceptance</th><td>" + e(str(acc, "id")) + " (" +
       e(str(acc, "created_at")) + ")</td></tr></table>\n";

  const json& st = sub(c, "station");
  h += "<h2>Station</h2><table><tr><th>Station</th><td>" + e(str(st, "name")) + " (" + e(str(st, "id")) +
       ")</td></tr><tr><th>Site</th><td>" + e(site_text(sub(st, "site"))) + "</td></tr></table>\n";
  h += "<h2>Rig equipment</h2><table><thead><tr><th>Kind</th><th>Model</th><th>Serial</th><th>Calibration "
       "due</th></tr></thead>\n";
  for (const auto& q : sub(c, "equipment").is_array() ? sub(c, "equipment") : json::array())
    h += "<tr><td>" + e(str(q, "kind")) + (q.contains("name") ? " (" + e(str(q, "name")) + ")" : "") +
         "</td><td>" + e(str(q, "model")) + "</td><td>" + e(str(q, "serial")) + "</td><td>" +
         e(str(q, "calibration_due")) + "</td></tr>\n";
  h += "</table>\n";

  const json& unit = sub(c, "unit");
  h += "<h2>Unit under test</h2><table><tr><th>Serial number</th><td>" + e(str(unit, "serial")) +
       "</td><th>Part number</th><td>" + e(str(unit, "part_number")) + "</td><th>Firmware</th><td>" +
       e(str(unit, "firmware")) + "</td></tr></table>\n";

  const json& method = sub(c, "method");
  const json& spec = sub(method, "spec");
  h += "<h2>Method</h2><table><tr><th>Specification</th><td>" + e(str(spec, "name")) + " version " +
       e(str(spec, "version")) + "</td></tr><tr><th>Specification SHA-256</th><td class=\"mono\">" +
       e(str(spec, "sha256")) + "</td></tr><tr><th>Software</th><td>" + e(str(method, "software_version")) +
       "</td></tr></table>\n";
  h += "<table><thead><tr><th>Run</th><th>Procedure</th><th>Plan "
       "SHA-256</th><th>Started</th><th>Ended</th></tr></thead>\n";
  const json runs = sub(method, "runs").is_array() ? sub(method, "runs") : json::array();
  for (const auto& r : runs)
    h += "<tr><td>" + e(str(r, "id")) + "</td><td>" + e(str(r, "procedure")) + "</td><td class=\"mono\">" +
         e(str(r, "plan_sha256")) + "</td><td>" + e(str(r, "started_at")) + "</td><td>" +
         e(str(r, "ended_at")) + "</td></tr>\n";
  h += "</table>\n<h2>Conditions</h2><table><thead><tr><th>Run</th><th>Site</th><th>Conditions</th></tr></"
       "thead>\n";
  for (const auto& r : runs)
    h += "<tr><td>" + e(str(r, "id")) + "</td><td>" + e(site_text(sub(st, "site"))) + "</td><td>" +
         e(conditions_text(sub(r, "conditions"))) + "</td></tr>\n";
  h += "</table>\n";

  const json& rule = sub(c, "decision_rule");
  const json results = sub(c, "results").is_array() ? sub(c, "results") : json::array();
  h +=
      "<h2>Results</h2><table><thead><tr><th>Requirement</th><th>Parameter</th><th>Estimate</th><th>U (k = " +
      e(str(rule, "k")) +
      ")</th><th>Unit</th><th>Lower limit</th><th>Upper "
      "limit</th><th>P(conf.)</th><th>Verdict</th></tr></thead>\n";
  for (const auto& m : results) {
    const auto f = format_result(m);
    h += "<tr><td>" + e(str(m, "requirement")) + "</td><td>" + e(str(m, "parameter")) +
         "</td><td class=\"num\">" + e(f.estimate) + "</td><td class=\"num\">" + e(f.uncertainty) +
         "</td><td>" + e(str(m, "unit")) + "</td><td class=\"num\">" + e(f.lower) +
         "</td><td class=\"num\">" + e(f.upper) + "</td><td class=\"num\">" + e(f.probability) +
         "</td><td class=\"verdict-" + e(str(m, "verdict")) + "\">" + e(f.verdict) + "</td></tr>\n";
  }
  h += "</table>\n";
  for (const auto& g : plot_groups(results)) h += svg_plot(results, g) + "\n";

  h += "<h2>Decision rule</h2><p>" + e(str(rule, "explanation")) + "</p>\n";
  h += "<h2>Traceability</h2><p>" + e(str(c, "traceability")) + "</p>\n";
  h += "<h2>Raw data</h2><table><thead><tr><th>Run</th><th>Samples</th><th>SHA-256 of the raw "
       "samples</th></tr></thead>\n";
  for (const auto& r : runs)
    h += "<tr><td>" + e(str(r, "id")) + "</td><td class=\"num\">" + e(str(r, "samples")) +
         "</td><td class=\"mono\">" + e(str(r, "samples_sha256")) + "</td></tr>\n";
  h += "</table>\n";
  const json& sig = sub(c, "signature");
  h += "<h2>Authorisation</h2><table><tr><th>Authorised by</th><td>" + e(str(c, "authorised_by")) +
       "</td></tr>";
  if (c.contains("authorised_token"))
    h += "<tr><th>Signed in with token</th><td>" + e(str(c, "authorised_token")) + "</td></tr>";
  h += "<tr><th>Signature</th><td>" + e(str(sig, "algorithm")) +
       "</td></tr><tr><th>Station public key</th><td class=\"mono\">" + e(str(sig, "public_key")) +
       "</td></tr><tr><th>Signature value</th><td class=\"mono\">" + e(str(sig, "value")) +
       "</td></tr></table>\n";
  if (virt) h += "<p class=\"virtual\">" + e(notice) + "</p>\n";
  h += "</body></html>\n";
  return h;
}

}  // namespace fogrig::certificate
