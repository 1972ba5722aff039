#include "ui/gui.h"

#include <QApplication>
#include <QDir>
#include <QImage>
#include <QTabWidget>
#include <QTimer>
#include <chrono>
#include <cstdio>
#include <cstdlib>
#include <ctime>
#include <iostream>

#include "ui/experiment_panel.h"
#include "ui/main_window.h"
#include "ui/plot_panel.h"
#include "ui/replay_log.h"
#include "ui/replay_panel.h"
#include "ui/robot_view.h"

namespace bipedlab::ui {

namespace {
bool has_display() {
  const char* qpa = std::getenv("QT_QPA_PLATFORM");
  if (qpa && *qpa) return true;  // the user chose a platform (offscreen, wayland, ...)
  const char* d = std::getenv("DISPLAY");
  const char* w = std::getenv("WAYLAND_DISPLAY");
  return (d && *d) || (w && *w);
}

// CPU time of the calling thread (s)
double thread_cpu_s() {
  timespec ts{};
  clock_gettime(CLOCK_THREAD_CPUTIME_ID, &ts);
  return static_cast<double>(ts.tv_sec) + 1e-9 * static_cast<double>(ts.tv_nsec);
}

// what the GUI thread did over a measured interval
struct Figures {
  double wall = 0, cpu = 0, paint_ms = 0, replot_ms = 0, tick_ms = 0;
  long view_frames = 0, replots = 0, ticks = 0;
  std::uint64_t frames = 0;
  static Figures of(MainWindow& w) {
    Figures f;
    f.wall =
        std::chrono::duration<double>(std::chrono::steady_clock::now().time_since_epoch()).count();
    f.cpu = thread_cpu_s();
    if (w.view()) {
      f.paint_ms = w.view()->paint_ms();
      f.view_frames = w.view()->frames();
    }
    f.replot_ms = w.plots()->replot_ms();
    f.replots = w.plots()->replots();
    f.tick_ms = w.tick_ms();
    f.ticks = w.ticks();
    f.frames = w.stats().frames;
    return f;
  }
};

void print_figures(const Figures& a, const Figures& b, MainWindow& w) {
  const double s = b.wall - a.wall;
  auto per = [](double ms, long n) { return n > 0 ? ms / static_cast<double>(n) : 0.0; };
  std::printf(
      "{\"seconds\": %.2f, \"ui_cpu_share\": %.3f, \"view_fps\": %.1f, "
      "\"view_paint_ms\": %.2f, \"plot_replot_hz\": %.1f, \"plot_replot_ms\": %.2f, "
      "\"tick_hz\": %.1f, \"tick_ms\": %.2f, \"state_rate_hz\": %.1f, "
      "\"plotted_series\": %d}\n",
      s, (b.cpu - a.cpu) / s, static_cast<double>(b.view_frames - a.view_frames) / s,
      per(b.paint_ms - a.paint_ms, b.view_frames - a.view_frames),
      static_cast<double>(b.replots - a.replots) / s,
      per(b.replot_ms - a.replot_ms, b.replots - a.replots),
      static_cast<double>(b.ticks - a.ticks) / s, per(b.tick_ms - a.tick_ms, b.ticks - a.ticks),
      static_cast<double>(b.frames - a.frames) / s, w.plots()->visible_series());
  std::fflush(stdout);
}

// the screenshot run: walk for a while, then grab the whole window
int screenshot(QApplication& app, const GuiOptions& o) {
  WindowOptions wo;
  wo.persist = false;  // a picture of the defaults, and the user's settings stay untouched
  wo.address = o.address;
  wo.have_address = o.have_address;
  wo.key_file = o.key_file;
  wo.have_key_file = o.have_key_file;
  const bool replay = !o.replay.empty();
  if (replay) {
    // a log that does not open is bad input here (the window would show a dialog)
    try {
      ReplayLog log(o.replay);
      if (log.frames() == 0) {
        std::cerr << "bipedlab: --replay: " << o.replay << " holds no state frames" << std::endl;
        return 2;
      }
    } catch (const std::exception& e) {
      std::cerr << "bipedlab: --replay: " << e.what() << std::endl;
      return 2;
    }
    wo.replay = o.replay;
    wo.autoconnect = false;
  }
  MainWindow w(wo);
  if (!o.series.empty())
    w.plots()->set_selected(QString::fromStdString(o.series).split(',', Qt::SkipEmptyParts));
  w.resize(1600, 1000);
  ExperimentPanel* panel = w.experiment_panel();
  const bool experiment = !o.experiment.empty();
  if (experiment) {
    QString why;
    if (!panel->set_config(QString::fromStdString(o.experiment), &why)) {
      std::cerr << "bipedlab: --experiment: " << why.toStdString() << std::endl;
      return 2;
    }
    QString out = QString::fromStdString(o.out);
    if (out.isEmpty()) {
      char tmpl[] = "/tmp/bipedlab-experiment-XXXXXX";
      if (!mkdtemp(tmpl)) {
        std::cerr << "bipedlab: --experiment: cannot make a directory in /tmp" << std::endl;
        return 1;
      }
      out = tmpl;
    }
    panel->set_out_dir(out);
    w.tabs()->setCurrentIndex(1);  // the panel, shown: it measures the initial gait first
  }
  w.show();
  using clk = std::chrono::steady_clock;
  const auto t0 = clk::now();
  clk::time_point walking{};
  bool sent = false, measuring = false, run_started = false, run_failed = false;
  bool run_finished = false;  // the panel showed the run's end
  QObject::connect(panel, &ExperimentPanel::finished,
                   [&](bool, const QString&) { run_finished = true; });
  Figures start;
  int rc = 0;
  bool reestimated = false;
  clk::time_point re_t0 = clk::now();
  if (replay) {
    w.replay_panel()->seek(o.after_s);
    std::cerr << "bipedlab: replay: " << w.replay_panel()->log()->frames() << " frames indexed in "
              << w.replay_open_ms() << " ms; the window at " << o.after_s << " s drawn in "
              << w.replay_show_ms() << " ms" << std::endl;
    QString why;
    // the panel shows how the estimator's re-run compares; the plots overlay it
    w.replay_panel()->start_reestimate(&why);
    re_t0 = clk::now();
    QObject::connect(w.replay_panel(), &ReplayPanel::reestimate_done,
                     [&](bool, const QString& text) {
                       reestimated = true;
                       std::cerr << "bipedlab: replay: estimator re-run in "
                                 << std::chrono::duration<double>(clk::now() - re_t0).count()
                                 << " s: " << text.toStdString() << std::endl;
                     });
  }
  QTimer poll;
  QObject::connect(&poll, &QTimer::timeout, [&] {
    const auto now = clk::now();
    if (replay) {
      // the log at its position, once the 3D view has drawn it and the re-run is in
      const bool ready = reestimated && (!w.view() || w.view()->frames() > 1) &&
                         now - t0 > std::chrono::milliseconds(800);
      if (!ready && now - t0 < std::chrono::seconds(60)) return;
      poll.stop();
      const QImage img = w.grab().toImage();
      if (!img.save(QString::fromStdString(o.screenshot), "PNG")) {
        std::cerr << "bipedlab: screenshot: cannot write " << o.screenshot << std::endl;
        app.exit(1);
        return;
      }
      std::cerr << "bipedlab: screenshot of the replay written to " << o.screenshot << " ("
                << img.width() << "x" << img.height() << ")" << std::endl;
      app.exit(ready ? 0 : 1);
      return;
    }
    if (!sent && w.session()->controller()) {
      w.send_mode(wire::MODE_GAIT);
      sent = true;
      walking = now;
    }
    // the figures: from 1 s after the walk started (the window has settled) to the end
    if (sent && !measuring && now - walking > std::chrono::seconds(1)) {
      measuring = true;
      start = Figures::of(w);
    }
    // the experiment: after the initial gait's figures, the run, to its end
    if (experiment && !run_started && panel->initial_measured()) {
      QString why;
      run_started = true;
      if (!panel->start(true, &why)) {
        std::cerr << "bipedlab: --experiment: " << why.toStdString() << std::endl;
        run_failed = true;
      }
    }
    const bool run_over = !experiment || run_failed || run_finished;
    const bool done = sent && now - walking > std::chrono::duration<double>(o.after_s) &&
                      (!w.view() || w.view()->frames() > 0 || experiment) && run_over;
    const double patience = experiment ? 3600.0 : 30.0;
    const bool give_up = now - t0 > std::chrono::duration<double>(o.after_s + patience);
    if (!done && !give_up) return;
    poll.stop();
    if (!done) {
      std::cerr << "bipedlab: screenshot: the robot never came live ("
                << w.session()->message().toStdString() << "); writing the window anyway"
                << std::endl;
      rc = 1;
    }
    if (o.stats && measuring) print_figures(start, Figures::of(w), w);
    if (experiment) {
      std::cerr << "bipedlab: experiment: " << panel->status().toStdString() << std::endl;
      if (!panel->done()) rc = 1;
    }
    const QImage img = w.grab().toImage();
    if (!img.save(QString::fromStdString(o.screenshot), "PNG")) {
      std::cerr << "bipedlab: screenshot: cannot write " << o.screenshot << std::endl;
      rc = 1;
    } else {
      std::cerr << "bipedlab: screenshot written to " << o.screenshot << " (" << img.width() << "x"
                << img.height() << ")" << std::endl;
    }
    app.exit(rc);
  });
  poll.start(50);
  return app.exec();
}
}  // namespace

int run_gui(int argc, char** argv, const GuiOptions& o) {
  if (!has_display()) {
    std::cerr << "bipedlab: no display (DISPLAY is not set): run it on a desktop, under "
                 "xvfb-run, or use --headless COMMAND (see --help)"
              << std::endl;
    return 1;
  }
  QApplication::setOrganizationName("BipedLab");
  QApplication::setApplicationName("bipedlab");
  QApplication app(argc, argv);
  // what Qt did not take must be ours: anything else is bad input
  const QStringList args = QApplication::arguments();
  for (int i = 1; i < args.size(); ++i) {
    const QString& a = args[i];
    static const QStringList with_value = {"--screenshot", "--after",      "--connect", "--key",
                                           "--series",     "--experiment", "--out",     "--replay"};
    if (with_value.contains(a)) {
      ++i;
      continue;
    }
    if (a == "--stats" || with_value.contains(a.section('=', 0, 0))) continue;
    std::cerr << "bipedlab: unexpected argument '" << a.toStdString() << "' (see --help)"
              << std::endl;
    return 2;
  }
  try {
    if (!o.screenshot.empty()) return screenshot(app, o);
    WindowOptions wo;
    wo.address = o.address;
    wo.have_address = o.have_address;
    wo.key_file = o.key_file;
    wo.have_key_file = o.have_key_file;
    wo.replay = o.replay;
    MainWindow w(wo);
    w.show();
    return app.exec();
  } catch (const std::exception& e) {
    std::cerr << "bipedlab: " << e.what() << std::endl;
    return 1;
  }
}

}  // namespace bipedlab::ui
