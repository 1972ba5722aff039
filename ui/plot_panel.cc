#include "ui/plot_panel.h"

#include <qcustomplot.h>

#include <QCheckBox>
#include <QHBoxLayout>
#include <QLabel>
#include <QMenu>
#include <QSpinBox>
#include <QTabWidget>
#include <QToolButton>
#include <QVBoxLayout>
#include <chrono>
#include <cmath>

namespace bipedlab::ui {

namespace {
constexpr double kDeg = 180.0 / M_PI;
constexpr double kKeepS = 60.5;   // data kept per series: the largest window
constexpr double kMinPad = 0.05;  // value axis margin of a flat series (in its unit: °, m/s, ...)
const QColor kAxis[3] = {QColor(210, 50, 50), QColor(40, 150, 60), QColor(40, 90, 210)};
const QColor kImuOnly(40, 110, 220), kModel(235, 130, 20), kFused(20, 20, 20),
    kTruth(150, 150, 150);
const char* kXyz[3] = {"x", "y", "z"};

double comp(const wire::Vec3& v, int i) { return i == 0 ? v.x() : i == 1 ? v.y() : v.z(); }

// the estimator's vectors by name
const wire::Vec3& est_vec(const wire::Estimate& e, const std::string& which) {
  if (which == "gravity_imu") return e.gravity_imu();
  if (which == "gravity_km") return e.gravity_km();
  if (which == "gravity") return e.gravity();
  if (which == "velocity_imu") return e.velocity_imu();
  if (which == "velocity_km") return e.velocity_km();
  return e.velocity();
}
}  // namespace

PlotPanel::PlotPanel(const RobotDescription& robot, QWidget* parent) : QWidget(parent) {
  // the bar above the pages, the pages as tabs
  auto* top = new QVBoxLayout(this);
  top->setContentsMargins(0, 0, 0, 0);
  top->addLayout(make_bar());
  tabs_ = new QTabWidget();
  top->addWidget(tabs_, 1);
  connect(tabs_, &QTabWidget::currentChanged, this, [this] { refresh(); });
  // the pages and their series
  add_joint_page(robot);
  add_imu_page();
  add_touch_page();
  add_estimate_page(false);
  add_estimate_page(true);
}

QHBoxLayout* PlotPanel::make_bar() {
  // Series (of the visible page), Pause, the window, and the live / stale note
  auto* bar = new QHBoxLayout();
  pause_ = new QCheckBox("Pause");
  pause_->setToolTip("freeze the plots (data keeps coming in)");
  window_ = new QSpinBox();
  window_->setRange(10, 60);
  window_->setValue(20);
  window_->setSuffix(" s");
  window_->setToolTip("time window shown");
  series_btn_ = new QToolButton();
  series_btn_->setText("Series");
  series_btn_->setPopupMode(QToolButton::InstantPopup);
  series_btn_->setMenu(new QMenu(series_btn_));
  series_btn_->setToolTip("choose the series of this page");
  bar->addWidget(series_btn_);
  bar->addWidget(pause_);
  bar->addWidget(new QLabel("window"));
  bar->addWidget(window_);
  bar->addStretch(1);
  live_ = new QLabel();
  live_->setMargin(3);
  bar->addWidget(live_);
  set_stale(false);
  connect(series_btn_->menu(), &QMenu::aboutToShow, this, &PlotPanel::fill_menu);
  // pausing, resuming or a new window redraws every page
  connect(pause_, &QCheckBox::toggled, this, [this] {
    for (auto& p : pages_) p.dirty = true;
  });
  connect(window_, QOverload<int>::of(&QSpinBox::valueChanged), this, [this] {
    for (auto& p : pages_) p.dirty = true;
    refresh();
  });
  return bar;
}

void PlotPanel::add_joint_page(const RobotDescription& robot) {
  // joints: one rect, the leg joints shown by default
  const int pj = add_page("Joints", {"joint angle (°)"}, false);
  for (int i = 0; i < kNumJoints; ++i) {
    const Joint& j = robot.joint(i);
    const QString name = QString::fromStdString(j.name);
    const bool leg = i >= kLHipRoll && i != kLAnkleRoll && i != kRAnkleRoll;
    add_series(
        "q/" + name, name, pj, 0, QColor::fromHsv((i * 360 / kNumJoints * 7) % 360, 200, 200),
        [i](const wire::StateFrame& f, double& v) {
          if (f.servos_size() <= i) return false;
          v = f.servos(i).angle_rad() * kDeg;
          return true;
        },
        leg, i % 2 ? Qt::DashLine : Qt::SolidLine);
  }
  // the supervisor's joint targets, dotted (off by default)
  for (int i = 0; i < kNumJoints; ++i) {
    const QString name = QString::fromStdString(robot.joint(i).name);
    add_series(
        "target/" + name, name + " target", pj, 0,
        QColor::fromHsv((i * 360 / kNumJoints * 7) % 360, 120, 230),
        [i](const wire::StateFrame& f, double& v) {
          if (f.targets_rad_size() <= i) return false;
          v = f.targets_rad(i) * kDeg;
          return true;
        },
        false, Qt::DotLine);
  }
}

void PlotPanel::add_imu_page() {
  // IMU: gyro and accelerometer
  const int pi = add_page("IMU", {"gyro (°/s)", "accelerometer (m/s²)"}, false);
  for (int a = 0; a < 3; ++a) {
    add_series(
        QString("gyro/") + kXyz[a], QString("gyro ") + kXyz[a], pi, 0, kAxis[a],
        [a](const wire::StateFrame& f, double& v) {
          v = comp(f.gyro(), a) * kDeg;
          return true;
        },
        true);
    add_series(
        QString("accel/") + kXyz[a], QString("accel ") + kXyz[a], pi, 1, kAxis[a],
        [a](const wire::StateFrame& f, double& v) {
          v = comp(f.accel(), a);
          return true;
        },
        true);
  }
}

void PlotPanel::add_touch_page() {
  // touch sensors and the walking phase
  const int pt = add_page("Touch / phase", {"touch (on/off)", "walking phase (estimate)"}, false);
  Page& page = pages_[static_cast<std::size_t>(pt)];
  // fixed from the start, not at the first show; the phase is (F_l − F_r) / (F_l + F_r)
  page.fixed = {{-0.2, 2.6}, {-1.05, 1.05}};
  for (std::size_t r = 0; r < page.rects.size(); ++r)
    page.rects[r]->axis(QCPAxis::atLeft)->setRange(page.fixed[r].first, page.fixed[r].second);
  add_series(
      "touch/left", "left foot", pt, 0, kAxis[1],
      [](const wire::StateFrame& f, double& v) {
        v = f.touch_left() ? 2.2 : 1.4;
        return true;
      },
      true);
  add_series(
      "touch/right", "right foot", pt, 0, kAxis[0],
      [](const wire::StateFrame& f, double& v) {
        v = f.touch_right() ? 0.8 : 0.0;
        return true;
      },
      true);
  add_series(
      "phase", "phase", pt, 1, kFused,
      [](const wire::StateFrame& f, double& v) {
        if (!f.estimate().valid()) return false;
        v = f.estimate().phase();
        return true;
      },
      true);
}

void PlotPanel::add_estimate_page(bool velocity) {
  // the estimates: one rect per axis, IMU-only / kinematic model / fused (/ truth)
  const int kind = velocity ? 1 : 0;
  const QString what = velocity ? "velocity" : "gravity";
  const QString unit = velocity ? "m/s" : "m/s²";
  const int pg = add_page(
      velocity ? "Velocity" : "Gravity",
      {what + " x (" + unit + ")", what + " y (" + unit + ")", what + " z (" + unit + ")"}, true);
  const char* suffix[3] = {"_imu", "_km", ""};
  const char* label[3] = {"IMU only", "kinematic model", "fused"};
  const QColor col[3] = {kImuOnly, kModel, kFused};
  for (int a = 0; a < 3; ++a) {
    for (int e = 0; e < 3; ++e) {
      const std::string field = what.toStdString() + suffix[e];
      add_series(
          what + suffix[e] + "/" + kXyz[a], QString(label[e]) + " " + kXyz[a], pg, a, col[e],
          [field, a](const wire::StateFrame& f, double& v) {
            if (!f.estimate().valid()) return false;
            v = comp(est_vec(f.estimate(), field), a);
            return true;
          },
          true);
    }
    // the estimator re-run over a replayed log, over the recorded ones (off until a re-run)
    for (int e = 0; e < 3; ++e) {
      add_series(what + suffix[e] + "_re/" + kXyz[a],
                 QString("re-est. ") + label[e] + " " + kXyz[a], pg, a,
                 col[e].lighter(e == 2 ? 300 : 140), nullptr, false, Qt::DotLine);
      series_.back().re_value = [kind, e, a](const Estimate& x, double& v) {
        if (!x.valid) return false;
        const NavEstimate& c = e == 0 ? x.imu : e == 1 ? x.model : x.fused;
        v = (kind == 0 ? c.gravity : c.lin_vel)[a];
        return true;
      };
      QPen pen = series_.back().graph->pen();
      pen.setWidthF(2.2);
      series_.back().graph->setPen(pen);
    }
    // the sim's truth, dashed
    add_series(
        what + "_truth/" + kXyz[a], QString("truth (sim) ") + kXyz[a], pg, a, kTruth,
        [kind, a](const wire::StateFrame& f, double& v) {
          if (!f.has_truth()) return false;
          v = comp(kind == 0 ? f.truth().gravity_imu() : f.truth().imu_lin_vel(), a);
          return true;
        },
        true, Qt::DashLine);
  }
}

int PlotPanel::add_page(const QString& title, const QStringList& rect_labels, bool estimate) {
  Page p;
  p.plot = new QCustomPlot();
  p.plot->setPlottingHints(QCP::phFastPolylines | QCP::phCacheLabels);
  p.plot->setNotAntialiasedElements(QCP::aeAll);
  p.plot->plotLayout()->clear();
  p.estimate = estimate;
  QCPMarginGroup* margins = new QCPMarginGroup(p.plot);
  for (int r = 0; r < rect_labels.size(); ++r) {
    auto* rect = new QCPAxisRect(p.plot);
    p.plot->plotLayout()->addElement(r, 0, rect);
    rect->axis(QCPAxis::atLeft)->setLabel(rect_labels[r]);
    rect->axis(QCPAxis::atBottom)->setLabel(r + 1 == rect_labels.size() ? "robot time (s)" : "");
    rect->setMarginGroup(QCP::msLeft | QCP::msRight, margins);
    auto* legend = new QCPLegend();
    rect->insetLayout()->addElement(legend, Qt::AlignTop | Qt::AlignLeft);
    legend->setLayer("legend");
    legend->setBrush(QColor(255, 255, 255, 200));
    QFont f = font();
    f.setPointSizeF(f.pointSizeF() * 0.8);
    legend->setFont(f);
    legend->setRowSpacing(-3);
    legend->setFillOrder(QCPLayoutGrid::foColumnsFirst);
    legend->setWrap(3);
    p.rects.push_back(rect);
    p.legends.push_back(legend);
    p.fixed.emplace_back(0.0, 0.0);
  }
  if (estimate) {
    p.note = new QCPItemText(p.plot);
    p.note->setClipAxisRect(p.rects[0]);
    p.note->position->setAxisRect(p.rects[0]);
    p.note->position->setType(QCPItemPosition::ptAxisRectRatio);
    p.note->position->setCoords(0.5, 0.5);
    p.note->setText("no valid estimate yet: the robot's estimator has not produced one");
    p.note->setColor(QColor(120, 120, 120));
  }
  pages_.push_back(p);
  tabs_->addTab(p.plot, title);
  return static_cast<int>(pages_.size()) - 1;
}

void PlotPanel::add_series(const QString& key, const QString& label, int page, int rect,
                           const QColor& c,
                           std::function<bool(const wire::StateFrame&, double&)> value, bool on,
                           Qt::PenStyle style) {
  Page& p = pages_[static_cast<std::size_t>(page)];
  QCPAxisRect* r = p.rects[static_cast<std::size_t>(rect)];
  Series s;
  s.key = key;
  s.label = label;
  s.page = page;
  s.rect = rect;
  s.value = std::move(value);
  s.graph = p.plot->addGraph(r->axis(QCPAxis::atBottom), r->axis(QCPAxis::atLeft));
  s.graph->setName(label);
  // one pixel wide: Qt's raster engine draws such lines (solid or dashed, unantialiased) on its
  // fast path, any wider one through its polygon stroker — most of a replot at 1.2 px
  QPen pen(c);
  pen.setStyle(style);
  pen.setWidthF(1.0);
  s.graph->setPen(pen);
  s.graph->removeFromLegend();
  s.legend = p.legends[static_cast<std::size_t>(rect)];
  s.on = on;
  series_.push_back(s);
  apply_visibility(series_.back());
}

void PlotPanel::apply_visibility(Series& s) {
  s.graph->setVisible(s.on);
  if (s.on)
    s.graph->addToLegend(s.legend);
  else
    s.graph->removeFromLegend(s.legend);
  pages_[static_cast<std::size_t>(s.page)].dirty = true;
}

void PlotPanel::fill_menu() {
  QMenu* m = series_btn_->menu();
  m->clear();
  const int page = tabs_->currentIndex();
  m->addAction("all on", this, [this, page] {
    for (auto& s : series_)
      if (s.page == page && !s.on) set_series_on(s.key, true);
  });
  m->addAction("all off", this, [this, page] {
    for (auto& s : series_)
      if (s.page == page && s.on) set_series_on(s.key, false);
  });
  m->addSeparator();
  for (const auto& s : series_) {
    if (s.page != page) continue;
    QAction* a = m->addAction(s.label);
    a->setCheckable(true);
    a->setChecked(s.on);
    const QString key = s.key;
    connect(a, &QAction::toggled, this, [this, key](bool on) { set_series_on(key, on); });
  }
}

void PlotPanel::append(const std::vector<wire::StateFrame>& frames,
                       const std::vector<Estimate>* reestimated) {
  if (reestimated && reestimated->size() != frames.size()) reestimated = nullptr;
  for (std::size_t i = 0; i < frames.size(); ++i) {
    const wire::StateFrame& f = frames[i];
    const double t = f.time();
    if (t < t_last_ - 1.0) clear();  // the robot restarted: a new time line
    t_last_ = t;
    if (f.estimate().valid()) t_valid_ = t;
    double v;
    for (auto& s : series_) {
      if (s.value ? s.value(f, v) : reestimated && s.re_value((*reestimated)[i], v))
        s.graph->addData(t, v);
    }
  }
  if (frames.empty()) return;
  for (auto& p : pages_) p.dirty = true;
  // keep the last minute of every series (also while paused)
  appended_ += frames.size();
  if (appended_ >= 100) {
    appended_ = 0;
    for (auto& s : series_) s.graph->data()->removeBefore(t_last_ - kKeepS);
  }
}

void PlotPanel::clear() {
  for (auto& s : series_) s.graph->data()->clear();
  t_last_ = t_valid_ = -1e9;
  for (auto& p : pages_) p.dirty = true;
}

void PlotPanel::refresh() {
  if (paused()) return;
  const int cur = tabs_->currentIndex();
  if (cur < 0 || cur >= pages()) return;
  Page& p = pages_[static_cast<std::size_t>(cur)];
  if (!p.dirty) return;
  p.dirty = false;
  const auto t_start = std::chrono::steady_clock::now();
  const double t1 = t_last_ > -1e8 ? t_last_ : 0.0;
  const double t0 = t1 - window_->value();
  for (std::size_t r = 0; r < p.rects.size(); ++r) {
    p.rects[r]->axis(QCPAxis::atBottom)->setRange(t0, t1);
    const auto& fx = p.fixed[r];
    if (fx.first < fx.second) {
      p.rects[r]->axis(QCPAxis::atLeft)->setRange(fx.first, fx.second);
      continue;
    }
    fit_value_axis(cur, static_cast<int>(r), QCPRange(t0, t1));
  }
  if (p.note) p.note->setVisible(t_last_ - t_valid_ > 1.0);
  // draw now, show with the window's next repaint: one flush per tick for every widget
  p.plot->replot(QCustomPlot::rpQueuedRefresh);
  ++replots_;
  replot_ms_ +=
      std::chrono::duration<double, std::milli>(std::chrono::steady_clock::now() - t_start).count();
}

void PlotPanel::fit_value_axis(int page, int rect, const QCPRange& keys) {
  // the value range of the data shown (the rect's series that are on, within the time window)
  // with a margin. It is made from the data alone, never from the axis's previous range: fed
  // back, a margin on the previous range grows it by 10 % at every replot while nothing
  // widens it (no data yet, or a flat one, which QCustomPlot's rescale centres at the current
  // size): a still robot's joints (flat at their servo unit) took it past 1e15 ° in 7 s
  bool any = false;
  QCPRange rg;
  for (const auto& s : series_) {
    if (s.page != page || s.rect != rect || !s.on) continue;
    bool found = false;
    const QCPRange sr = s.graph->getValueRange(found, QCP::sdBoth, keys);
    if (!found) continue;
    if (any)
      rg.expand(sr);
    else
      rg = sr;
    any = true;
  }
  if (!any) return;  // nothing shown: the axis stays as it was
  const double pad = std::max(0.05 * rg.size(), kMinPad);
  pages_[static_cast<std::size_t>(page)]
      .rects[static_cast<std::size_t>(rect)]
      ->axis(QCPAxis::atLeft)
      ->setRange(rg.lower - pad, rg.upper + pad);
}

void PlotPanel::set_stale(bool stale) {
  live_->setText(stale ? " STALE: no frames " : "");
  live_->setStyleSheet(stale ? "QLabel { background: #e65a50; color: white; font-weight: bold; }"
                             : "");
}

void PlotPanel::set_paused(bool p) { pause_->setChecked(p); }
bool PlotPanel::paused() const { return pause_->isChecked(); }
void PlotPanel::set_window(int seconds) { window_->setValue(seconds); }
int PlotPanel::window() const { return window_->value(); }

QStringList PlotPanel::series() const {
  QStringList out;
  for (const auto& s : series_) out << s.key;
  return out;
}

QStringList PlotPanel::selected() const {
  QStringList out;
  for (const auto& s : series_)
    if (s.on) out << s.key;
  return out;
}

void PlotPanel::set_selected(const QStringList& keys) {
  for (auto& s : series_) {
    const bool on = keys.contains(s.key);
    if (on != s.on) {
      s.on = on;
      apply_visibility(s);
    }
  }
  emit selection_changed();
}

void PlotPanel::set_series_on(const QString& key, bool on) {
  for (auto& s : series_) {
    if (s.key != key || s.on == on) continue;
    s.on = on;
    apply_visibility(s);
    emit selection_changed();
  }
  refresh();
}

bool PlotPanel::series_on(const QString& key) const {
  for (const auto& s : series_)
    if (s.key == key) return s.on;
  return false;
}

int PlotPanel::points(const QString& key) const {
  for (const auto& s : series_)
    if (s.key == key) return s.graph->dataCount();
  return -1;
}

bool PlotPanel::last_point(const QString& key, double* t, double* v) const {
  for (const auto& s : series_) {
    if (s.key != key) continue;
    if (s.graph->data()->isEmpty()) return false;
    const auto last = s.graph->data()->constEnd() - 1;
    if (t) *t = last->key;
    if (v) *v = last->value;
    return true;
  }
  return false;
}

QCPGraph* PlotPanel::graph(const QString& key) const {
  for (const auto& s : series_)
    if (s.key == key) return s.graph;
  return nullptr;
}

QStringList PlotPanel::reestimate_series() const {
  QStringList out;
  for (const auto& s : series_)
    if (s.re_value) out << s.key;
  return out;
}

int PlotPanel::visible_series() const {
  int n = 0;
  for (const auto& s : series_) n += s.on && s.page == tabs_->currentIndex();
  return n;
}

int PlotPanel::pages() const { return static_cast<int>(pages_.size()); }
QCustomPlot* PlotPanel::plot(int page) const { return pages_[static_cast<std::size_t>(page)].plot; }
void PlotPanel::show_page(int page) { tabs_->setCurrentIndex(page); }

}  // namespace bipedlab::ui
