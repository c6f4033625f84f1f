// fogrig orbit-sim [--config FILE] [--json] [--telemetry-out FILE.csv] [--html FILE]
// Simulates the in-orbit calibration of docs/methods/orbital.md (defaults: the paper's values), runs the
// calibration on the simulated telemetry and prints the result contract (pipeline "orbital")
// with truth and error, the convergence series and the BAIS accuracy table (docs/methods/orbital.md, accuracy
// figures).
#include <algorithm>
#include <chrono>
#include <cstdio>
#include <fstream>
#include <iostream>
#include <nlohmann/json.hpp>
#include <sstream>
#include <string>
#include <vector>

#include "app/commands/registry.hpp"
#include "sim/orbital/orbital_scenario.hpp"

namespace fogrig::app {
namespace {

namespace osim = sim::orbital;  // the scenario, and through it the calibration's names

struct OrbitArgs {
  std::string config;
  bool json = false;
  std::string telemetry_out;
  std::string html;
};

// --html: a self-contained page with inline SVG plots of the convergence series (the full report
// is issue 8's; this is a quick look).
std::string esc(const std::string& s) {
  std::string o;
  for (char c : s) {
    if (c == '<')
      o += "&lt;";
    else if (c == '>')
      o += "&gt;";
    else if (c == '&')
      o += "&amp;";
    else
      o += c;
  }
  return o;
}

struct Line {
  std::string name;
  std::vector<double> x, y;
};

std::string svg_plot(const std::string& title, const std::string& unit, const std::vector<Line>& lines) {
  const double W = 640, H = 260, L = 70, R = 120, T = 24, B = 34;
  double x0 = 1e300, x1 = -1e300, y0 = 1e300, y1 = -1e300;
  for (const auto& l : lines)
    for (std::size_t i = 0; i < l.x.size(); ++i) {
      x0 = std::min(x0, l.x[i]);
      x1 = std::max(x1, l.x[i]);
      y0 = std::min(y0, l.y[i]);
      y1 = std::max(y1, l.y[i]);
    }
  if (!(x1 > x0)) x1 = x0 + 1;
  if (!(y1 > y0)) y1 = y0 + 1;
  const double pad = 0.05 * (y1 - y0);
  y0 -= pad;
  y1 += pad;
  auto px = [&](double x) { return L + (x - x0) / (x1 - x0) * (W - L - R); };
  auto py = [&](double y) { return T + (y1 - y) / (y1 - y0) * (H - T - B); };
  static const char* colors[] = {"#1f77b4", "#d62728", "#2ca02c", "#9467bd", "#ff7f0e", "#8c564b"};
  std::ostringstream o;
  char buf[256];
  o << "<svg xmlns='http://www.w3.org/2000/svg' width='" << W << "' height='" << H
    << "' font-family='sans-serif' font-size='11'>";
  o << "<text x='" << L << "' y='14' font-weight='bold'>" << esc(title) << " (" << esc(unit) << ")</text>";
  o << "<rect x='" << L << "' y='" << T << "' width='" << W - L - R << "' height='" << H - T - B
    << "' fill='none' stroke='#888'/>";
  for (int k = 0; k <= 4; ++k) {
    const double yv = y0 + (y1 - y0) * k / 4.0, xv = x0 + (x1 - x0) * k / 4.0;
    std::snprintf(buf, sizeof buf, "<text x='%g' y='%g' text-anchor='end'>%.4g</text>", L - 4, py(yv) + 4,
                  yv);
    o << buf;
    std::snprintf(buf, sizeof buf, "<text x='%g' y='%g' text-anchor='middle'>%.0f</text>", px(xv), H - B + 14,
                  xv);
    o << buf;
  }
  o << "<text x='" << (W - R + L) / 2 << "' y='" << H - 4 << "' text-anchor='middle'>t, s</text>";
  for (std::size_t li = 0; li < lines.size(); ++li) {
    const char* c = colors[li % 6];
    o << "<polyline fill='none' stroke='" << c << "' stroke-width='1.2' points='";
    for (std::size_t i = 0; i < lines[li].x.size(); ++i) {
      std::snprintf(buf, sizeof buf, "%.1f,%.1f ", px(lines[li].x[i]), py(lines[li].y[i]));
      o << buf;
    }
    o << "'/><text x='" << W - R + 8 << "' y='" << T + 14 * (li + 1) << "' fill='" << c << "'>"
      << esc(lines[li].name) << "</text>";
  }
  o << "</svg>\n";
  return o.str();
}

std::vector<double> vec(const nlohmann::json& j) {
  return j.is_array() ? j.get<std::vector<double>>() : std::vector<double>{};
}

std::string html_report(const pipelines::Result& r) {
  std::ostringstream o;
  o << "<!doctype html><html><head><meta charset='utf-8'><title>fogrig orbit-sim</title>"
       "<style>body{font-family:sans-serif;margin:2em}table{border-collapse:collapse}td,th{border:1px solid "
       "#ccc;"
       "padding:3px 8px;text-align:right}</style></head><body><h1>In-orbit calibration (simulation)</h1>\n<p>"
    << esc(r.verdict)
    << "</p>\n<table><tr><th>name</th><th>unit</th><th>estimate</th><th>truth</th><th>error</"
       "th><th>std_error</th></tr>";
  char buf[512];
  for (const auto& p : r.parameters) {
    std::snprintf(buf, sizeof buf,
                  "<tr><td>%s</td><td>%s</td><td>%.8g</td><td>%.8g</td><td>%.4g</td><td>%.4g</td></tr>",
                  p.name.c_str(), p.unit.c_str(), p.estimate, p.truth.value_or(0.0), p.error().value_or(0.0),
                  p.std_error.value_or(0.0));
    o << buf;
  }
  o << "</table>\n<h2>BAIS accuracy (docs/methods/orbital.md, "
       "accuracy figures)</h2><table><tr><th>figure</th><th>unit</th><th>uncalibrated</th>"
       "<th>in-orbit calibrated</th><th>paper after ground</th><th>paper after in-orbit</th></tr>";
  for (const auto& row : r.diagnostics["accuracy"]) {
    std::snprintf(buf, sizeof buf,
                  "<tr><td>%s</td><td>%s</td><td>%.4g</td><td>%.4g</td><td>%.4g</td><td>%.4g</td></tr>",
                  esc(row["name"].get<std::string>()).c_str(), row["unit"].get<std::string>().c_str(),
                  row["uncalibrated"].get<double>(), row["in_orbit_calibrated"].get<double>(),
                  row["paper_after_ground"].get<double>(), row["paper_after_in_orbit"].get<double>());
    o << buf;
  }
  o << "</table>\n<h2>Convergence</h2>\n";
  const auto& s = r.diagnostics["series"];
  if (s.contains("drift")) {
    const auto t = vec(s["drift"]["t_s"]);
    std::vector<Line> ls;
    for (const char* a : {"x", "y", "z"}) ls.push_back({std::string("drift ") + a, t, vec(s["drift"][a])});
    o << svg_plot("Drift estimate of the observer (figure 7)", "rad/s", ls);
  }
  if (s.contains("sf")) {
    std::vector<Line> ls;
    int i = 1;
    for (const auto& m : s["sf"]["manoeuvres"])
      ls.push_back({"turn " + std::to_string(i++), vec(m["t_s"]), vec(m["k_ppm"])});
    o << svg_plot("Running scale-factor error along each turn axis (figure 8)", "ppm", ls);
  }
  if (s.contains("psi")) {
    const auto t = vec(s["psi"]["t_s"]);
    std::vector<Line> ls;
    for (const char* a : {"x", "y", "z"}) ls.push_back({std::string("psi ") + a, t, vec(s["psi"][a])});
    o << svg_plot("RLS misalignment estimate", "arcsec", ls);
  }
  if (s.contains("attitude_error")) {
    const auto t = vec(s["attitude_error"]["t_s"]);
    o << svg_plot("BAIS attitude error", "arcsec",
                  {{"uncalibrated", t, vec(s["attitude_error"]["uncalibrated"])},
                   {"calibrated", t, vec(s["attitude_error"]["calibrated"])}});
  }
  o << "</body></html>\n";
  return o.str();
}

void print_table(const pipelines::Result& r, double runtime_s) {
  std::printf("%-8s %-7s %16s %16s %14s %12s\n", "name", "unit", "estimate", "truth", "error", "std_error");
  for (const auto& p : r.parameters)
    std::printf("%-8s %-7s %16.8g %16.8g %14.4g %12.4g\n", p.name.c_str(), p.unit.c_str(), p.estimate,
                p.truth.value_or(0.0), p.error().value_or(0.0), p.std_error.value_or(0.0));
  std::printf(
      "\nBAIS accuracy (docs/methods/orbital.md, accuracy figures)          uncalibrated   in-orbit cal.   "
      "paper ground  paper "
      "in-orbit\n");
  for (const auto& row : r.diagnostics["accuracy"])
    std::printf("%-44s %10.4g %14.4g %14.4g %14.4g  %s\n", row["name"].get<std::string>().c_str(),
                row["uncalibrated"].get<double>(), row["in_orbit_calibrated"].get<double>(),
                row["paper_after_ground"].get<double>(), row["paper_after_in_orbit"].get<double>(),
                row["unit"].get<std::string>().c_str());
  const auto& t = r.diagnostics["targets"];
  std::printf(
      "\ntargets: drift %.3g %% of |drift| (<= 1 %%) %s; dK %.3g ppm (<= 20) %s; psi %.3g arcsec (<= 5) %s\n",
      100.0 * t["drift_max_error_fraction_of_norm"].get<double>(),
      t["drift_met"].get<bool>() ? "met" : "MISSED", t["dK_max_error_ppm"].get<double>(),
      t["dK_met"].get<bool>() ? "met" : "MISSED", t["psi_max_error_arcsec"].get<double>(),
      t["psi_met"].get<bool>() ? "met" : "MISSED");
  for (const auto& n : r.diagnostics["notes"]) std::printf("note: %s\n", n.get<std::string>().c_str());
  std::printf("%s\nrun time %.2f s\n", r.verdict.c_str(), runtime_s);
}

int run_orbit_sim(const OrbitArgs& a) {
  nlohmann::json cj = nlohmann::json::object();
  if (!a.config.empty()) {
    std::ifstream in(a.config);
    if (!in) throw CommandError("cannot open --config '" + a.config + "'");
    try {
      cj = nlohmann::json::parse(in);
    } catch (const nlohmann::json::exception& e) {
      throw CommandError(a.config + ": not valid JSON: " + e.what());
    }
  }
  osim::ScenarioConfig cfg;
  try {
    cfg = osim::ScenarioConfig::from_json(cj);
  } catch (const std::invalid_argument& e) {
    throw CommandError(e.what());
  }
  const auto t0 = std::chrono::steady_clock::now();
  const osim::Simulation sim = osim::simulate(cfg);
  osim::OrbitalCalibration cal;
  try {
    cal = osim::calibrate_orbital(sim.telemetry, cfg.analysis);
  } catch (const std::invalid_argument& e) {
    throw CommandError(std::string("calibration failed: ") + e.what());
  }
  pipelines::Result r = osim::evaluate(cfg, sim, cal);
  const double runtime = std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
  r.diagnostics["runtime_s"] = runtime;
  if (!a.telemetry_out.empty()) {
    std::ofstream out(a.telemetry_out);
    if (!out) throw CommandError("cannot write --telemetry-out '" + a.telemetry_out + "'");
    osim::write_telemetry_csv(out, sim.telemetry);
  }
  if (!a.html.empty()) {
    std::ofstream out(a.html);
    if (!out) throw CommandError("cannot write --html '" + a.html + "'");
    out << html_report(r);
  }
  if (a.json)
    std::cout << r.to_json().dump(1) << "\n";
  else
    print_table(r, runtime);
  return 0;
}

CommandAction setup_orbit_sim(CLI::App& sub) {
  auto a = std::make_shared<OrbitArgs>();
  sub.add_option("--config", a->config,
                 "scenario JSON (docs/methods/orbital.md); omitted keys = the paper's values");
  sub.add_flag("--json", a->json, "print the result contract as JSON");
  sub.add_option("--telemetry-out", a->telemetry_out,
                 "also write the simulated telemetry CSV (for analyze orbital)");
  sub.add_option("--html", a->html, "also write a self-contained HTML page with the convergence plots");
  return [a] { return run_orbit_sim(*a); };
}

}  // namespace

FOGRIG_COMMAND("orbit-sim",
               "Simulate the in-orbit calibration against a star tracker (docs/methods/orbital.md)",
               setup_orbit_sim);

}  // namespace fogrig::app
