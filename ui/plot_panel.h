// plot_panel: live plots (QCustomPlot) of the state stream — joint angles, IMU gyro and
// accelerometer, touch sensors and the walking phase, and the estimator's gravity and linear
// velocity as IMU-only / kinematic-model / fused side by side (thesis Figs 4.9, 4.12), with the
// sim's ground truth when it comes. Series are selectable; pause; a 10-60 s window. Frames are
// appended as they are drained; refresh() replots the visible page at most once per call (the
// caller's 20 ms timer: ≤ 50 Hz whatever the data rate).
#pragma once

#include <QStringList>
#include <QWidget>
#include <functional>
#include <vector>

#include "core/estimator.h"
#include "core/robot.h"
#include "net/bipedlab.pb.h"

class QCustomPlot;
class QCPGraph;
class QCPAxisRect;
class QCPRange;
class QCPItemText;
class QCPLegend;
class QCheckBox;
class QHBoxLayout;
class QLabel;
class QSpinBox;
class QTabWidget;
class QToolButton;

namespace bipedlab::ui {

class PlotPanel : public QWidget {
  Q_OBJECT

 public:
  explicit PlotPanel(const RobotDescription& robot, QWidget* parent = nullptr);

  // GUI thread: frames in arrival order; in a replay, `reestimated` (one per frame) fills the
  // re-estimated series (keys "gravity_re/x", "velocity_imu_re/x", ...) drawn over the
  // recorded ones
  void append(const std::vector<wire::StateFrame>& frames,
              const std::vector<Estimate>* reestimated = nullptr);
  // replot the visible page if it has new data and the plots are not paused
  void refresh();
  void clear();

  // frames stopped: say so above the plots
  void set_stale(bool stale);
  void set_paused(bool p);
  bool paused() const;
  void set_window(int seconds);  // 10..60
  int window() const;

  // series: keys like "q/l_knee", "gyro/x", "gravity_km/z"
  QStringList series() const;
  QStringList selected() const;
  void set_selected(const QStringList& keys);
  void set_series_on(const QString& key, bool on);
  bool series_on(const QString& key) const;
  // points held for a series (-1: unknown key)
  int points(const QString& key) const;
  // the newest point of a series; false if it has none
  bool last_point(const QString& key, double* t, double* v) const;
  // the graph drawing a series, its samples and axes (nullptr: unknown key)
  QCPGraph* graph(const QString& key) const;
  // the series of the re-estimated estimates (a replay's "Re-run estimator")
  QStringList reestimate_series() const;
  int pages() const;
  // series drawn on the visible page
  int visible_series() const;
  QCustomPlot* plot(int page) const;
  void show_page(int page);
  // replots done (benchmarks, tests)
  long replots() const { return replots_; }
  double replot_ms() const { return replot_ms_; }  // wall time in refresh(), in total

 signals:
  void selection_changed();

 private:
  struct Series {
    QString key, label;
    int page = 0, rect = 0;
    std::function<bool(const wire::StateFrame&, double&)> value;
    std::function<bool(const Estimate&, double&)> re_value;  // re-estimated series instead
    QCPGraph* graph = nullptr;
    QCPLegend* legend = nullptr;
    bool on = true;
  };
  struct Page {
    QCustomPlot* plot = nullptr;
    std::vector<QCPAxisRect*> rects;
    std::vector<std::pair<double, double>> fixed;  // a fixed value range per rect (lo < hi)
    std::vector<QCPLegend*> legends;
    QCPItemText* note = nullptr;  // "estimate not valid yet"
    bool estimate = false;
    bool dirty = true;
  };
  QHBoxLayout* make_bar();
  void add_joint_page(const RobotDescription& robot);
  void add_imu_page();
  void add_touch_page();
  void add_estimate_page(bool velocity);  // gravity, or velocity
  int add_page(const QString& title, const QStringList& rect_labels, bool estimate);
  void add_series(const QString& key, const QString& label, int page, int rect, const QColor& c,
                  std::function<bool(const wire::StateFrame&, double&)> value, bool on,
                  Qt::PenStyle style = Qt::SolidLine);
  // a page's rect: its value axis fitted to the data of its series within the time window
  void fit_value_axis(int page, int rect, const QCPRange& keys);
  void apply_visibility(Series& s);
  void fill_menu();

  QTabWidget* tabs_ = nullptr;
  QCheckBox* pause_ = nullptr;
  QSpinBox* window_ = nullptr;
  QToolButton* series_btn_ = nullptr;
  QLabel* live_ = nullptr;
  std::vector<Page> pages_;
  std::vector<Series> series_;
  double t_last_ = -1e9;
  double t_valid_ = -1e9;     // robot time of the newest valid estimate
  std::size_t appended_ = 0;  // frames since the last trim
  long replots_ = 0;
  double replot_ms_ = 0.0;
};

}  // namespace bipedlab::ui
