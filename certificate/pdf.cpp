#include "certificate/pdf.hpp"

#include <cairo-pdf.h>
#include <fmt/format.h>

#include <memory>

#include "certificate/format.hpp"
#include "certificate/pdf_canvas.hpp"
#include "certificate/signature.hpp"

namespace fogrig::certificate {

using nlohmann::json;
using pdf_detail::Canvas;
using pdf_detail::Column;
using pdf_detail::Font;
using pdf_detail::kContentWidth;
using pdf_detail::kMargin;
using pdf_detail::kPageHeight;
using pdf_detail::kPageWidth;

namespace {

const json& pdf_sub(const json& j, const char* k) {
  static const json kNull;
  return j.is_object() && j.contains(k) ? j.at(k) : kNull;
}

std::string pdf_str(const json& j, const char* k) {
  const json& v = pdf_sub(j, k);
  if (v.is_string()) return v.get<std::string>().empty() ? "\u2014" : v.get<std::string>();
  if (v.is_null()) return "\u2014";
  return v.dump();
}

json array_of(const json& j, const char* k) {
  return pdf_sub(j, k).is_array() ? pdf_sub(j, k) : json::array();
}

void running_header(Canvas& cv, const json& c, int page, int total) {
  cairo_t* cr = cv.cr();
  const std::string id = pdf_str(c, "certificate_id");
  cv.set_font(Font::bold, 9);
  cairo_set_source_rgb(cr, 0, 0, 0);
  cv.text_at(kMargin, 30, "Certificate " + id);
  const std::string pg =
      total > 0 ? fmt::format("page {} of {}", page, total) : fmt::format("page {} of ?", page);
  cv.set_font(Font::regular, 9);
  cv.text_at(kMargin + kContentWidth - cv.text_width(pg), 30, pg);
  cairo_set_line_width(cr, 0.6);
  cairo_move_to(cr, kMargin, 35);
  cairo_line_to(cr, kMargin + kContentWidth, 35);
  cairo_stroke(cr);
  if (pdf_sub(c, "virtual_rig") == true) {
    cairo_set_source_rgb(cr, 0.78, 0, 0);
    cairo_rectangle(cr, kMargin, 39, kContentWidth, 15);
    cairo_fill(cr);
    cv.set_font(Font::bold, 9);
    cairo_set_source_rgb(cr, 1, 1, 1);
    const std::string n = pdf_str(c, "virtual_rig_notice");
    cv.text_at(kMargin + (kContentWidth - cv.text_width(n)) / 2, 50, n);
  }
  // Footer.
  cairo_set_source_rgb(cr, 0.3, 0.3, 0.3);
  cairo_move_to(cr, kMargin, kPageHeight - kMargin + 2);
  cairo_line_to(cr, kMargin + kContentWidth, kPageHeight - kMargin + 2);
  cairo_stroke(cr);
  cv.set_font(Font::regular, 7);
  cv.text_at(kMargin, kPageHeight - kMargin + 12,
             pdf_str(c, "title") + " \u2014 " + pdf_str(pdf_sub(c, "station"), "name") + " \u2014 " +
                 pdf_str(pdf_sub(c, "method"), "software_version"));
}

// A plot: one lane per result, the estimate with its ±U bar, its limits as red ticks.
void plot(Canvas& cv, const json& results, const PlotGroup& g) {
  const double lane = 20, left = 150, top = 8, right = 12;
  const double h = top + lane * static_cast<double>(g.rows.size()) + 32;
  cv.ensure(h + 4);
  cairo_t* cr = cv.cr();
  const double y0 = cv.y();
  const auto [lo, hi] = plot_range(results, g.rows);
  const double x0 = kMargin + left, x1 = kMargin + kContentWidth - right;
  auto x = [&, lo = lo, hi = hi](double v) { return x0 + (v - lo) / (hi - lo) * (x1 - x0); };
  const double axis_y = y0 + top + lane * static_cast<double>(g.rows.size()) + 4;
  cairo_set_line_width(cr, 0.4);
  cv.set_font(Font::regular, 7);
  for (int t = 0; t <= 4; ++t) {
    const double v = lo + (hi - lo) * t / 4.0, xv = x(v);
    cairo_set_source_rgb(cr, 0.82, 0.82, 0.82);
    cairo_move_to(cr, xv, y0 + top);
    cairo_line_to(cr, xv, axis_y);
    cairo_stroke(cr);
    cairo_set_source_rgb(cr, 0.1, 0.1, 0.1);
    const std::string label = fmt::format("{:.4g}", v);
    cv.text_at(xv - cv.text_width(label) / 2, axis_y + 10, label);
  }
  cairo_set_source_rgb(cr, 0.2, 0.2, 0.2);
  cairo_set_line_width(cr, 0.8);
  cairo_move_to(cr, x0, axis_y);
  cairo_line_to(cr, x1, axis_y);
  cairo_stroke(cr);
  const std::string unit = g.unit.empty() ? "(no unit)" : g.unit;
  cv.text_at(x1 - cv.text_width(unit), axis_y + 21, unit);
  for (std::size_t i = 0; i < g.rows.size(); ++i) {
    const json& m = results[g.rows[i]];
    const double y = y0 + top + lane * (static_cast<double>(i) + 0.5);
    cv.set_font(Font::regular, 7);
    cairo_set_source_rgb(cr, 0.1, 0.1, 0.1);
    std::string name = m.value("parameter", std::string());
    const auto lines = cv.wrap(name, left - 12, Font::regular, 7);
    cv.text_at(x0 - 8 - cv.text_width(lines.front()), y + 2.5, lines.front());
    cairo_set_source_rgb(cr, 0.8, 0, 0);
    cairo_set_line_width(cr, 1.6);
    for (const char* k : {"lower_limit", "upper_limit"})
      if (pdf_sub(m, k).is_number()) {
        cairo_move_to(cr, x(m.at(k).get<double>()), y - 7);
        cairo_line_to(cr, x(m.at(k).get<double>()), y + 7);
        cairo_stroke(cr);
      }
    const double est = m.at("estimate").get<double>();
    cairo_set_source_rgb(cr, 0, 0.2, 0.4);
    if (pdf_sub(m, "expanded_uncertainty").is_number()) {
      const double u = m.at("expanded_uncertainty").get<double>();
      cairo_set_line_width(cr, 1.2);
      cairo_move_to(cr, x(est - u), y);
      cairo_line_to(cr, x(est + u), y);
      for (const double e : {est - u, est + u}) {
        cairo_move_to(cr, x(e), y - 3);
        cairo_line_to(cr, x(e), y + 3);
      }
      cairo_stroke(cr);
    }
    cairo_arc(cr, x(est), y, 2.6, 0, 6.283185307179586);
    cairo_fill(cr);
  }
  cv.advance(h + 4);
}

void draw(Canvas& cv, const json& c) {
  cv.new_page();
  cv.set_font(Font::bold, 16);
  cairo_set_source_rgb(cv.cr(), 0, 0, 0);
  cv.text_at(kMargin, cv.y() + 16, pdf_str(c, "title"));
  cv.advance(26);
  const json& acc = pdf_sub(c, "acceptance");
  const Column k{"", 110, false, Font::bold}, v{"", kContentWidth - 110};
  auto kv = [&](const std::vector<std::vector<std::string>>& rows) {
    std::vector<Column> cols{k, v};
    cols[0].title = "Item";
    cols[1].title = "Value";
    cv.table(cols, rows, 8);
  };
  kv({{"Certificate id", pdf_str(c, "certificate_id")},
      {"Issued", pdf_str(c, "issued_at")},
      {"Outcome", verdict_label(pdf_str(acc, "outcome"))},
      {"Acceptance", pdf_str(acc, "id") + " (recorded " + pdf_str(acc, "created_at") + ")"}});

  const json& st = pdf_sub(c, "station");
  cv.heading("Station");
  kv({{"Station", pdf_str(st, "name") + " (" + pdf_str(st, "id") + ")"},
      {"Site", site_text(pdf_sub(st, "site"))}});
  cv.heading("Rig equipment");
  std::vector<std::vector<std::string>> eq;
  for (const auto& q : array_of(c, "equipment"))
    eq.push_back({pdf_str(q, "kind") + (q.contains("name") ? " (" + pdf_str(q, "name") + ")" : ""),
                  pdf_str(q, "model"), pdf_str(q, "serial"), pdf_str(q, "calibration_due")});
  cv.table({{"Kind", 100}, {"Model", 200}, {"Serial", 110}, {"Calibration due", kContentWidth - 410}}, eq, 8);

  const json& unit = pdf_sub(c, "unit");
  cv.heading("Unit under test");
  kv({{"Serial number", pdf_str(unit, "serial")},
      {"Part number", pdf_str(unit, "part_number")},
      {"Firmware", pdf_str(unit, "firmware")}});

  const json& method = pdf_sub(c, "method");
  const json& spec = pdf_sub(method, "spec");
  const json runs = array_of(method, "runs");
  cv.heading("Method");
  kv({{"Specification", pdf_str(spec, "name") + " version " + pdf_str(spec, "version")},
      {"Specification SHA-256", pdf_str(spec, "sha256")},
      {"Software", pdf_str(method, "software_version")}});
  std::vector<std::vector<std::string>> rr;
  for (const auto& r : runs)
    rr.push_back(
        {pdf_str(r, "id"), pdf_str(r, "procedure"), pdf_str(r, "started_at"), pdf_str(r, "ended_at")});
  cv.table({{"Run", 40}, {"Procedure", 151}, {"Started", 160}, {"Ended", kContentWidth - 351}}, rr, 8);

  cv.heading("Conditions");
  std::vector<std::vector<std::string>> cr;
  for (const auto& r : runs)
    cr.push_back(
        {pdf_str(r, "id"), site_text(pdf_sub(st, "site")), conditions_text(pdf_sub(r, "conditions"))});
  cv.table({{"Run", 40}, {"Site", 170}, {"Conditions", kContentWidth - 210}}, cr, 8);

  const json& rule = pdf_sub(c, "decision_rule");
  const json results = array_of(c, "results");
  cv.heading("Results");
  std::vector<std::vector<std::string>> res;
  for (const auto& m : results) {
    const auto f = format_result(m);
    res.push_back({pdf_str(m, "requirement"), pdf_str(m, "parameter"), f.estimate, f.uncertainty,
                   pdf_str(m, "unit"), f.lower, f.upper, f.probability, f.verdict});
  }
  cv.table({{"Requirement", 62},
            {"Parameter", 80},
            {"Estimate", 56, true},
            {"U (k = " + pdf_str(rule, "k") + ")", 46, true},
            {"Unit", 42},
            {"Lower limit", 50, true},
            {"Upper limit", 50, true},
            {"P(conf.)", 38, true},
            {"Verdict", kContentWidth - 424}},
           res, 7.5);
  const auto groups = plot_groups(results);
  if (!groups.empty()) {
    cv.paragraph(
        "Each result: the estimate (dot) with its expanded uncertainty \u00b1U (bar) and its limits (red).",
        Font::regular, 8, 2);
    for (const auto& g : groups) plot(cv, results, g);
  }

  cv.heading("Decision rule");
  cv.paragraph(pdf_str(rule, "explanation"));
  cv.heading("Traceability");
  cv.paragraph(pdf_str(c, "traceability"));
  cv.heading("Raw data");
  std::vector<std::vector<std::string>> hashes;
  for (const auto& r : runs) {
    hashes.push_back(
        {pdf_str(r, "id"), "samples (" + pdf_str(r, "samples") + ")", pdf_str(r, "samples_sha256")});
    hashes.push_back({pdf_str(r, "id"), "plan", pdf_str(r, "plan_sha256")});
  }
  cv.table({{"Run", 40}, {"SHA-256 of", 101}, {"SHA-256", kContentWidth - 141, false, Font::mono}}, hashes,
           7.5);

  const json& sig = pdf_sub(c, "signature");
  cv.heading("Authorisation");
  std::vector<Column> cols{{"Item", 110, false, Font::bold},
                           {"Value", kContentWidth - 110, false, Font::mono}};
  std::vector<std::vector<std::string>> rows{{"Authorised by", pdf_str(c, "authorised_by")}};
  if (c.contains("authorised_token"))
    rows.push_back({"Signed in with token", pdf_str(c, "authorised_token")});
  rows.push_back(
      {"Signature", pdf_str(sig, "algorithm") + " (station key, over the canonical JSON document)"});
  rows.push_back({"Station public key", pdf_str(sig, "public_key")});
  rows.push_back({"Signature value", pdf_str(sig, "value")});
  cv.table(cols, rows, 7.5);
  cv.finish();
}

cairo_status_t append(void* closure, const unsigned char* data, unsigned int length) {
  if (closure) static_cast<std::string*>(closure)->append(reinterpret_cast<const char*>(data), length);
  return CAIRO_STATUS_SUCCESS;
}

// One drawing pass into `out` (nullptr: discarded); returns the page count.
int render_pass(const json& c, std::string* out, int total) {
  std::unique_ptr<cairo_surface_t, decltype(&cairo_surface_destroy)> surface(
      cairo_pdf_surface_create_for_stream(append, out, kPageWidth, kPageHeight), &cairo_surface_destroy);
  const std::string id = pdf_str(c, "certificate_id");
  cairo_pdf_surface_set_metadata(surface.get(), CAIRO_PDF_METADATA_TITLE, ("Certificate " + id).c_str());
  cairo_pdf_surface_set_metadata(surface.get(), CAIRO_PDF_METADATA_CREATOR,
                                 pdf_str(pdf_sub(c, "method"), "software_version").c_str());
  // The creation date is the issue time, not the time of drawing: the same document draws the
  // same bytes whenever and wherever it is drawn (a stored certificate served again, the lab).
  if (const std::string issued = pdf_str(c, "issued_at"); !issued.empty())
    cairo_pdf_surface_set_metadata(surface.get(), CAIRO_PDF_METADATA_CREATE_DATE, issued.c_str());
  std::unique_ptr<cairo_t, decltype(&cairo_destroy)> cr(cairo_create(surface.get()), &cairo_destroy);
  const double body_top = pdf_sub(c, "virtual_rig") == true ? 64 : 46;
  Canvas cv(
      cr.get(), [&](Canvas& cnv, int page, int n) { running_header(cnv, c, page, n); }, body_top, total);
  draw(cv, c);
  const int pages = cv.page();
  cr.reset();
  cairo_surface_finish(surface.get());
  if (cairo_surface_status(surface.get()) != CAIRO_STATUS_SUCCESS)
    throw CertificateError(std::string("PDF rendering failed: ") +
                           cairo_status_to_string(cairo_surface_status(surface.get())));
  return pages;
}

}  // namespace

std::string render_pdf(const json& c) {
  const int pages = render_pass(c, nullptr, 0);
  std::string out;
  const int again = render_pass(c, &out, pages);
  if (again != pages) throw CertificateError("PDF rendering: the page count changed between passes");
  return out;
}

}  // namespace fogrig::certificate
