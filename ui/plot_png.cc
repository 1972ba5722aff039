#include "ui/plot_png.h"

#include <qcustomplot.h>

#include <QApplication>
#include <algorithm>
#include <cmath>
#include <cstdlib>
#include <limits>
#include <memory>

namespace bipedlab::ui {

namespace {
// a QApplication for rendering, made once on the offscreen platform when the program has none
void ensure_app() {
  if (QApplication::instance()) return;
  if (!std::getenv("QT_QPA_PLATFORM")) setenv("QT_QPA_PLATFORM", "offscreen", 0);
  static int argc = 1;
  static char name[] = "bipedlab";
  static char* argv[] = {name, nullptr};
  static std::unique_ptr<QApplication> app(new QApplication(argc, argv));
}

const QColor kColors[] = {QColor(31, 119, 180), QColor(214, 39, 40),   QColor(44, 160, 44),
                          QColor(255, 127, 14), QColor(148, 103, 189), QColor(140, 86, 75)};
}  // namespace

void draw_plot(QCustomPlot& plot, const PlotSpec& spec) {
  plot.plotLayout()->insertRow(0);
  plot.plotLayout()->addElement(
      0, 0, new QCPTextElement(&plot, QString::fromStdString(spec.title), QFont("sans", 11)));
  plot.xAxis->setLabel(QString::fromStdString(spec.x_label));
  plot.yAxis->setLabel(QString::fromStdString(spec.y_label));
  if (spec.log_y) {
    plot.yAxis->setScaleType(QCPAxis::stLogarithmic);
    plot.yAxis->setTicker(QSharedPointer<QCPAxisTickerLog>(new QCPAxisTickerLog));
  }
  int i = 0;
  // the values' range with their error bars (rescaleAxes() sees the graphs' values only)
  double lo = std::numeric_limits<double>::infinity(), hi = -lo;
  for (const PlotSeries& s : spec.series) {
    const QColor c = kColors[i++ % 6];
    QCPGraph* g = plot.addGraph();
    g->setName(QString::fromStdString(s.name));
    QVector<double> x(int(s.x.size())), y(int(s.y.size()));
    for (int k = 0; k < x.size(); ++k) x[k] = s.x[size_t(k)];
    for (int k = 0; k < y.size(); ++k) y[k] = s.y[size_t(k)];
    g->setData(x, y, true);
    g->setPen(QPen(c, 1.6));
    if (s.style != PlotSeries::Style::kLine)
      g->setScatterStyle(QCPScatterStyle(QCPScatterStyle::ssDisc, c, c, 4));
    if (s.style == PlotSeries::Style::kDots) g->setLineStyle(QCPGraph::lsNone);
    if (!s.err.empty() && s.err.size() == s.y.size()) {
      auto* bars = new QCPErrorBars(plot.xAxis, plot.yAxis);
      bars->setDataPlottable(g);
      QVector<double> e(int(s.err.size()));
      for (int k = 0; k < e.size(); ++k) {
        e[k] = s.err[size_t(k)];
        if (std::isfinite(y[k]) && std::isfinite(e[k])) {
          lo = std::min(lo, y[k] - std::abs(e[k]));
          hi = std::max(hi, y[k] + std::abs(e[k]));
        }
      }
      bars->setData(e);
      bars->setPen(QPen(c.lighter(130)));
      bars->removeFromLegend();
    }
  }
  plot.legend->setVisible(spec.series.size() > 1);
  if (plot.legend->visible()) {
    // the legend in a row of its own under the plot: inside, it hid points and error bars
    plot.plotLayout()->addElement(2, 0, plot.legend);
    plot.legend->setFillOrder(QCPLegend::foColumnsFirst);
    plot.legend->setBorderPen(Qt::NoPen);
    plot.plotLayout()->setRowStretchFactor(2, 0.001);
  }
  plot.rescaleAxes();
  if (!spec.log_y && lo <= hi) {
    const QCPRange r = plot.yAxis->range();
    plot.yAxis->setRange(std::min(r.lower, lo), std::max(r.upper, hi));
  }
  for (QCPAxis* a : {plot.xAxis, plot.yAxis}) {
    const QCPRange r = a->range();
    if (!spec.log_y || a == plot.xAxis)
      a->setRange(r.lower - 0.05 * r.size(), r.upper + 0.05 * r.size());
  }
}

bool save_plot_png(const PlotSpec& spec, const std::string& path, std::string* why, int width,
                   int height) {
  ensure_app();
  QCustomPlot plot;
  plot.resize(width, height);
  draw_plot(plot, spec);
  if (!plot.savePng(QString::fromStdString(path), width, height)) {
    if (why) *why = path + ": cannot write the PNG";
    return false;
  }
  return true;
}

}  // namespace bipedlab::ui
