#include "web/svg_plot.hpp"

#include <fmt/format.h>

#include <algorithm>
#include <cmath>
#include <limits>

namespace fogrig::web {

std::string html_escape(const std::string& s) {
  std::string out;
  out.reserve(s.size());
  for (char c : s) {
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
      default:
        out += c;
    }
  }
  return out;
}

namespace {

constexpr const char* kColors[] = {"#1f77b4", "#d62728", "#2ca02c", "#9467bd", "#ff7f0e", "#8c564b"};

struct Axis {
  bool log = false;
  double lo = std::numeric_limits<double>::infinity(), hi = -std::numeric_limits<double>::infinity();
  bool ok(double v) const { return std::isfinite(v) && (!log || v > 0); }
  double t(double v) const { return log ? std::log10(v) : v; }
  void add(double v) {
    if (!ok(v)) return;
    lo = std::min(lo, t(v));
    hi = std::max(hi, t(v));
  }
  void finish() {
    if (!(lo <= hi)) lo = 0, hi = 1;
    if (hi - lo < 1e-12 * std::max(1.0, std::abs(hi))) {
      const double d = log ? 0.5 : std::max(1e-9, std::abs(hi) * 0.05);
      lo -= d;
      hi += d;
    } else if (!log) {
      const double pad = 0.04 * (hi - lo);
      lo -= pad;
      hi += pad;
    }
  }
  // Tick positions in transformed units.
  std::vector<double> ticks() const {
    std::vector<double> out;
    if (log) {
      for (double d = std::ceil(lo); d <= hi + 1e-9; d += 1) out.push_back(d);
      if (out.size() < 2) out = {lo, hi};
      return out;
    }
    const double raw = (hi - lo) / 5;
    const double mag = std::pow(10, std::floor(std::log10(raw)));
    double step = mag;
    for (double m : {1.0, 2.0, 5.0, 10.0})
      if (raw <= m * mag) {
        step = m * mag;
        break;
      }
    for (double v = std::ceil(lo / step) * step; v <= hi + 1e-9 * step; v += step) out.push_back(v);
    return out;
  }
  std::string label(double tv) const {
    const double v = log ? std::pow(10, tv) : tv;
    return fmt::format("{:.4g}", std::abs(v) < 1e-12 ? 0.0 : v);
  }
};

}  // namespace

std::string svg_plot(const std::vector<PlotSeries>& series, const PlotOptions& o) {
  const double L = 70, R = 20, T = 28, B = 42;
  const double W = o.width - L - R, H = o.height - T - B;
  Axis ax{o.log_x}, ay{o.log_y};
  std::size_t points = 0;
  for (const auto& s : series) {
    for (std::size_t i = 0; i < s.x.size() && i < s.y.size(); ++i) {
      if (!ax.ok(s.x[i]) || !ay.ok(s.y[i])) continue;
      ++points;
      ax.add(s.x[i]);
      ay.add(s.y[i]);
      if (i < s.lo.size()) ay.add(s.lo[i]);
      if (i < s.hi.size()) ay.add(s.hi[i]);
    }
  }
  ax.finish();
  ay.finish();
  auto px = [&](double v) { return L + (ax.t(v) - ax.lo) / (ax.hi - ax.lo) * W; };
  auto py = [&](double v) { return T + H - (ay.t(v) - ay.lo) / (ay.hi - ay.lo) * H; };
  std::string svg = fmt::format(
      "<svg class=\"plot\" xmlns=\"http://www.w3.org/2000/svg\" viewBox=\"0 0 {} {}\" width=\"{}\" "
      "height=\"{}\" "
      "font-family=\"sans-serif\" font-size=\"11\">\n",
      o.width, o.height, o.width, o.height);
  svg += fmt::format("<text x=\"{}\" y=\"16\" font-size=\"13\" font-weight=\"bold\">{}</text>\n", L,
                     html_escape(o.title));
  svg += fmt::format("<rect x=\"{}\" y=\"{}\" width=\"{}\" height=\"{}\" fill=\"none\" stroke=\"#444\"/>\n",
                     L, T, W, H);
  for (double t : ax.ticks()) {
    const double x = L + (t - ax.lo) / (ax.hi - ax.lo) * W;
    svg += fmt::format(
        "<line x1=\"{0:.1f}\" y1=\"{1}\" x2=\"{0:.1f}\" y2=\"{2}\" stroke=\"#ddd\"/><text x=\"{0:.1f}\" "
        "y=\"{3}\" "
        "text-anchor=\"middle\">{4}</text>\n",
        x, T, T + H, T + H + 14, ax.label(t));
  }
  for (double t : ay.ticks()) {
    const double y = T + H - (t - ay.lo) / (ay.hi - ay.lo) * H;
    svg += fmt::format(
        "<line x1=\"{0}\" y1=\"{1:.1f}\" x2=\"{2}\" y2=\"{1:.1f}\" stroke=\"#ddd\"/><text x=\"{3}\" "
        "y=\"{4:.1f}\" "
        "text-anchor=\"end\">{5}</text>\n",
        L, y, L + W, L - 4, y + 4, ay.label(t));
  }
  svg += fmt::format("<text x=\"{}\" y=\"{}\" text-anchor=\"middle\">{}</text>\n", L + W / 2, o.height - 6,
                     html_escape(o.x_label));
  svg += fmt::format("<text transform=\"translate(14 {}) rotate(-90)\" text-anchor=\"middle\">{}</text>\n",
                     T + H / 2, html_escape(o.y_label));
  if (points == 0)
    svg += fmt::format("<text x=\"{}\" y=\"{}\" text-anchor=\"middle\" fill=\"#888\">no data</text>\n",
                       L + W / 2, T + H / 2);
  for (std::size_t k = 0; k < series.size(); ++k) {
    const auto& s = series[k];
    const char* color =
        kColors[static_cast<std::size_t>(s.color >= 0 ? s.color : static_cast<int>(k)) % std::size(kColors)];
    std::string line, band_top, band_bottom, bars;
    for (std::size_t i = 0; i < s.x.size() && i < s.y.size(); ++i) {
      if (!ax.ok(s.x[i]) || !ay.ok(s.y[i])) continue;
      line += fmt::format("{:.1f},{:.1f} ", px(s.x[i]), py(s.y[i]));
      if (i < s.lo.size() && i < s.hi.size() && ay.ok(s.lo[i]) && ay.ok(s.hi[i])) {
        if (s.bars)
          bars += fmt::format("M{0:.1f} {1:.1f}V{2:.1f}", px(s.x[i]), py(s.lo[i]), py(s.hi[i]));
        else {
          band_top += fmt::format("{:.1f},{:.1f} ", px(s.x[i]), py(s.hi[i]));
          band_bottom = fmt::format("{:.1f},{:.1f} ", px(s.x[i]), py(s.lo[i])) + band_bottom;
        }
      }
    }
    if (!band_top.empty())
      svg += fmt::format("<polygon points=\"{}{}\" fill=\"{}\" fill-opacity=\"0.18\" stroke=\"none\"/>\n",
                         band_top, band_bottom, color);
    if (!bars.empty()) svg += fmt::format("<path d=\"{}\" stroke=\"{}\" stroke-width=\"1\"/>\n", bars, color);
    if (!line.empty())
      svg += fmt::format("<polyline points=\"{}\" fill=\"none\" stroke=\"{}\" stroke-width=\"1.3\"{}/>\n",
                         line, color, s.dashed ? " stroke-dasharray=\"5 3\"" : "");
    svg += fmt::format(
        "<rect x=\"{0}\" y=\"{1}\" width=\"10\" height=\"3\" fill=\"{2}\"/><text x=\"{3}\" "
        "y=\"{4}\">{5}</text>\n",
        L + W - 110, T + 10 + 14 * k, color, L + W - 96, T + 14 + 14 * k, html_escape(s.name));
  }
  svg += "</svg>\n";
  return svg;
}

}  // namespace fogrig::web
