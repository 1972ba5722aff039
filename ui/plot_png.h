// plot_png: render a PlotSpec (core/plot_spec.h) to a PNG file with QCustomPlot — the plots of
// the headless jobs (training curves, PCA, learning curves). Works without a display: a
// QApplication on Qt's offscreen platform is made if none exists.
#pragma once

#include <string>

#include "core/plot_spec.h"

class QCustomPlot;

namespace bipedlab::ui {

// draws the spec into a fresh plot (its title, axes, series, legend and ranges; a widget of the
// app or the PNG's)
void draw_plot(QCustomPlot& plot, const PlotSpec& spec);

// false with the reason in *why (e.g. the file cannot be written)
bool save_plot_png(const PlotSpec& spec, const std::string& path, std::string* why, int width = 900,
                   int height = 560);

}  // namespace bipedlab::ui
