// plot_spec: a plot described as plain data, so headless jobs (no Qt) can say what to draw and
// the ui layer renders it to PNG with QCustomPlot (ui/plot_png.h).
#pragma once

#include <string>
#include <vector>

namespace bipedlab {

struct PlotSeries {
  std::string name;
  std::vector<double> x, y;
  std::vector<double> err;  // optional error bars (± err), same length as y
  enum class Style { kLine, kDots, kLineDots } style = Style::kLine;
};

struct PlotSpec {
  std::string title, x_label, y_label;
  std::vector<PlotSeries> series;
  bool log_y = false;
};

}  // namespace bipedlab
