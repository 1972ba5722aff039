// The desktop app as a user starts it — the main window on the embedded robot, nothing clicked:
// its live plots hold only physical values from their first sample (joint angles within the
// robot description's limits, the IMU within the ADIS16360's ranges, ...) and so do their
// axes; Esc sends STOP whichever tab and widget has the focus; and under an X server without a
// window manager the window takes the keyboard focus by itself, so that a real key event
// (xdotool) works before any click.
#include <qcustomplot.h>

#include <QDockWidget>
#include <QProcess>
#include <QSet>
#include <QTabWidget>
#include <cmath>
#include <map>

#include "tests/ui/util.h"
#include "ui/plot_panel.h"

using namespace bipedlab;
using bipedlab::test::Observer;
using bipedlab::test::wait_until;

namespace {
constexpr double kDeg = 180.0 / M_PI;
constexpr double kG = 9.81;
constexpr double kGyroRange = 300.0;     // ADIS16360: ±300 °/s
constexpr double kAccelRange = 18 * kG;  // ADIS16360: ±18 g (m/s²)
constexpr double kJointSlack = 1.0;      // ° a joint may read past its limit (servo units)
constexpr double kMaxSpeed = 10.0;       // m/s: faster than this robot moves, by far

struct Bounds {
  double lo = 0, hi = 0;
};

// the physical range of a series by its key ("q/l_knee", "gyro/x", "velocity_km/z", ...)
Bounds bounds_of(const QString& key, const RobotDescription& robot) {
  const QString kind = key.section('/', 0, 0), name = key.section('/', 1);
  if (kind == "q" || kind == "target") {
    for (int i = 0; i < kNumJoints; ++i)
      if (QString::fromStdString(robot.joint(i).name) == name)
        return {robot.joint(i).min_rad * kDeg - kJointSlack,
                robot.joint(i).max_rad * kDeg + kJointSlack};
  }
  if (kind == "gyro") return {-kGyroRange, kGyroRange};
  if (kind == "accel" || kind.startsWith("gravity")) return {-kAccelRange, kAccelRange};
  // the IMU-only velocity integrates the accelerometer, drift and all: at most its full scale
  // over the minute a series keeps
  if (kind.startsWith("velocity_imu")) return {-kAccelRange * 60, kAccelRange * 60};
  if (kind.startsWith("velocity")) return {-kMaxSpeed, kMaxSpeed};
  if (kind == "touch") return {0.0, 2.2};   // the feet's off / on levels
  if (kind == "phase") return {-1.0, 1.0};  // (F_l − F_r) / (F_l + F_r)
  return {1.0, -1.0};                       // unknown: nothing fits
}

// a sample or a range that is not finite or not within [b.lo, b.hi]: what it is; "" if none
QString outside(const QString& what, double lo, double hi, const Bounds& b) {
  if (std::isfinite(lo) && std::isfinite(hi) && lo >= b.lo && hi <= b.hi) return {};
  return QString("%1: [%2, %3] outside the physical [%4, %5]")
      .arg(what)
      .arg(lo, 0, 'g', 6)
      .arg(hi, 0, 'g', 6)
      .arg(b.lo)
      .arg(b.hi);
}

// every sample of every series: finite and physical. "" or the first one that is not
QString audit_samples(const ui::PlotPanel& plots, const RobotDescription& robot) {
  for (const QString& key : plots.series()) {
    const Bounds b = bounds_of(key, robot);
    const QCPGraph* g = plots.graph(key);
    for (auto it = g->data()->constBegin(); it != g->data()->constEnd(); ++it) {
      const QString bad =
          outside(QString("%1 at t = %2 s").arg(key).arg(it->key), it->value, it->value, b);
      if (!bad.isEmpty()) return bad;
    }
  }
  return {};
}

// every value axis of every page: within the range of what it may show (its series' ranges
// and a margin). "" or the first one that is not
QString audit_axes(const ui::PlotPanel& plots, const RobotDescription& robot) {
  std::map<QCPAxis*, Bounds> axes;
  for (const QString& key : plots.series()) {
    const Bounds b = bounds_of(key, robot);
    Bounds& a = axes.emplace(plots.graph(key)->valueAxis(), b).first->second;
    a.lo = std::min(a.lo, b.lo);
    a.hi = std::max(a.hi, b.hi);
  }
  for (auto& [axis, b] : axes) {
    const double margin = 0.1 * (b.hi - b.lo) + 1.0;
    const Bounds wide{std::min(b.lo - margin, -margin), std::max(b.hi + margin, margin)};
    const QString bad =
        outside("the axis '" + axis->label() + "'", axis->range().lower, axis->range().upper, wide);
    if (!bad.isEmpty()) return bad;
  }
  return {};
}

// audit the plots every 20 ms (the window's tick) for `seconds`, the event loop running; "" or the
// first thing not physical
QString watch(ui::PlotPanel& plots, const RobotDescription& robot, double seconds) {
  QString bad;
  wait_until(
      [&] {
        bad = audit_samples(plots, robot);
        if (bad.isEmpty()) bad = audit_axes(plots, robot);
        return !bad.isEmpty();
      },
      seconds);
  return bad;
}

// the robot's mode in the window's newest frame is `m` (within 10 s)
bool window_sees(ui::MainWindow& w, wire::ModeKind m) {
  return wait_until([&] { return w.have_frame() && w.latest().mode() == m; }, 10);
}

// the widgets of the window that can take the keyboard focus and are shown now
QList<QWidget*> focusable(QWidget* window) {
  QList<QWidget*> out;
  for (QWidget* c : window->findChildren<QWidget*>())
    if (c->window() == window && c->isVisible() && c->isEnabled() &&
        (c->focusPolicy() & Qt::TabFocus))
      out << c;
  return out;
}

// the ways of showing the window's tabs: the centre's tabs, the plot pages, the docks tabbed
// beside the robot panel; each returns a name
std::vector<std::function<QString()>> tab_views(ui::MainWindow& w) {
  std::vector<std::function<QString()>> v;
  for (int i = 0; i < w.tabs()->count(); ++i)
    v.push_back([&w, i] {
      w.tabs()->setCurrentIndex(i);
      return "tab " + w.tabs()->tabText(i);
    });
  for (int p = 0; p < w.plots()->pages(); ++p)
    v.push_back([&w, p] {
      w.tabs()->setCurrentIndex(0);
      w.plots()->show_page(p);
      return QString("plot page %1").arg(p);
    });
  for (QDockWidget* d : w.findChildren<QDockWidget*>())
    v.push_back([d] {
      d->raise();
      return "dock " + d->windowTitle();
    });
  return v;
}

// run an X client (xdotool) to its end; false if it failed
bool run_x(const QStringList& args) { return QProcess::execute(XDOTOOL, args) == 0; }
}  // namespace

class StartupTests : public QObject {
  Q_OBJECT

 private slots:
  void initTestCase() {
    QCoreApplication::setOrganizationName("BipedLab");
    QCoreApplication::setApplicationName("bipedlab-test");
  }

  // the window as `bipedlab` opens it: every plotted sample and every axis physical from the
  // first frame on, on the Joints page the user sees first, then on each of the others
  void startupPlotsPhysical() {
    ui::MainWindow w{ui::WindowOptions{}};
    w.show();
    const RobotDescription& robot = w.session()->robot();
    QCOMPARE(audit_axes(*w.plots(), robot), QString());
    QVERIFY2(wait_until([&] { return w.have_frame(); }, 60), qPrintable(w.session()->message()));
    QString bad = watch(*w.plots(), robot, 5.0);
    QVERIFY2(bad.isEmpty(), qPrintable("Joints page: " + bad));
    for (int p = 1; p < w.plots()->pages(); ++p) {
      w.plots()->show_page(p);
      bad = watch(*w.plots(), robot, 1.5);
      QVERIFY2(bad.isEmpty(), qPrintable(QString("page %1: %2").arg(p).arg(bad)));
    }
    // the joints were plotted (the audit looked at samples, not at empty series)
    QVERIFY(w.plots()->points("q/l_knee") > 100);
  }

  // Esc sends STOP with the focus in each widget of each tab (QTest's key events go to the
  // focused widget, as the keyboard's do)
  void escFromEveryWidget() {
    auto w = test::controller_window();
    QVERIFY(QTest::qWaitForWindowActive(w.get()));
    QSet<QWidget*> tried;
    for (const auto& show : tab_views(*w)) {
      const QString view = show();
      for (QWidget* c : focusable(w.get())) {
        if (tried.contains(c)) continue;
        tried.insert(c);
        c->setFocus(Qt::TabFocusReason);
        QWidget* focused = QApplication::focusWidget();
        QVERIFY2(focused, qPrintable(view + ": no focus widget"));
        w->send_mode(wire::MODE_STAND);
        QVERIFY(window_sees(*w, wire::MODE_STAND));
        QTest::qWait(210);  // past STOP's double-press guard
        QTest::keyClick(focused, Qt::Key_Escape);
        QVERIFY2(window_sees(*w, wire::MODE_STOP),
                 qPrintable(QString("%1: Esc in a %2 '%3' did not stop")
                                .arg(view, focused->metaObject()->className(),
                                     focused->objectName() + focused->accessibleName())));
      }
    }
    QVERIFY2(tried.size() > 20, qPrintable(QString("only %1 widgets").arg(tried.size())));
  }

  // under an X server without a window manager (xvfb-run), nothing clicked and the pointer
  // off the window: real key events (XTEST) reach it, F8 walks and Esc stops
  void realKeysBeforeClick() {
    QVERIFY(run_x({"mousemove", "--sync", "1915", "1195"}));  // the screen's far corner
    auto w = test::controller_window();
    QVERIFY(w->session()->controller());
    QVERIFY2(QTest::qWaitForWindowActive(w.get()), "the window never took the keyboard focus");
    Observer obs(w->session()->embedded()->port());
    QVERIFY(obs.ok());
    QVERIFY(run_x({"key", "F8"}));
    QVERIFY(obs.wait([](const wire::StateFrame& f) { return f.mode() == wire::MODE_GAIT; }, 10));
    QTest::qWait(300);
    QVERIFY(run_x({"key", "Escape"}));
    QVERIFY(obs.wait([](const wire::StateFrame& f) { return f.mode() == wire::MODE_STOP; }, 10));
  }
};

QTEST_MAIN(StartupTests)
#include "test_ui_startup.moc"
