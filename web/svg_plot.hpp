// Inline SVG line plots for self-contained HTML reports (web/report.hpp): no script, no external
// file, prints as vectors. Linear or log10 axes, several series, optional vertical error bars
// (confidence intervals) or a min/max band per series, a legend.
#pragma once

#include <string>
#include <vector>

namespace fogrig::web {

struct PlotSeries {
  std::string name;
  std::vector<double> x, y;
  std::vector<double> lo, hi;  // empty, or one per point: error bars (bars=true) or a band
  bool bars = false;
  bool dashed = false;  // e.g. a fitted model beside the measured curve
  int color = -1;       // palette index; -1 = the series' position
};

struct PlotOptions {
  std::string title, x_label, y_label;
  bool log_x = false, log_y = false;
  int width = 760, height = 300;
};

// The <svg> element; non-finite points (and ≤ 0 on a log axis) are left out. An empty plot
// says so in its frame.
std::string svg_plot(const std::vector<PlotSeries>& series, const PlotOptions& options);

// Text escaped for HTML/SVG content and attribute values.
std::string html_escape(const std::string& s);

}  // namespace fogrig::web
