#include "ui/replay_controller.h"

#include <QAction>
#include <QDir>
#include <QDockWidget>
#include <QFileDialog>
#include <QFileInfo>
#include <QMainWindow>
#include <QMenu>
#include <QSettings>
#include <QTabWidget>
#include <QTimer>
#include <algorithm>
#include <chrono>
#include <vector>

#include "ui/plot_panel.h"
#include "ui/replay_panel.h"
#include "ui/state_views.h"
#include "ui/status_bar_controller.h"

namespace bipedlab::ui {

namespace {
double ms_since(std::chrono::steady_clock::time_point t0) {
  return std::chrono::duration<double, std::milli>(std::chrono::steady_clock::now() - t0).count();
}
}  // namespace

ReplayController::ReplayController(ReplayPanel* panel, StateViews* views,
                                   StatusBarController* status, const ReplayWindow& window,
                                   bool persist)
    : panel_(panel), views_(views), status_(status), win_(window), persist_(persist) {
  connect(panel_, &ReplayPanel::position_changed, this, &ReplayController::show);
  connect(panel_, &ReplayPanel::close_requested, this, &ReplayController::close);
  connect(panel_, &ReplayPanel::reestimate_done, this, &ReplayController::reestimated);
}

void ReplayController::add_actions(QMenu* file) {
  QAction* open = file->addAction("&Open session log…", this, &ReplayController::open_dialog);
  open->setShortcut(QKeySequence::Open);
  close_act_ = file->addAction("&Close session log (back to live)", this, &ReplayController::close);
  close_act_->setEnabled(replaying_);
}

void ReplayController::open_dialog() {
  QSettings s;
  const QString dir =
      persist_ ? s.value("replay/dir", QDir::homePath()).toString() : QDir::homePath();
  const QString f = QFileDialog::getOpenFileName(win_.window, "Open a session log", dir,
                                                 "Session logs (*.blog);;All files (*)");
  if (f.isEmpty()) return;
  if (persist_) s.setValue("replay/dir", QFileInfo(f).absolutePath());
  open(f, nullptr, true);
}

QString ReplayController::path() const { return replaying_ ? panel_->path() : QString(); }

bool ReplayController::open(const QString& path, QString* why, bool dialog) {
  QString err;
  // the panel keeps a previous log when this one does not open
  const bool was = replaying_;
  replaying_ = true;  // the first position is shown as a replay
  const auto t0 = std::chrono::steady_clock::now();
  const bool ok = panel_->open(path, &err);
  open_ms_ = ms_since(t0);
  if (!ok) {
    replaying_ = was;
    if (why) *why = err;
    if (dialog) status_->error_dialog("Cannot open the session log", err);
    status_->say(QString("cannot open the session log: %1").arg(err), 15000);
    return false;
  }
  // a new log: no re-estimated series until its own re-run
  hide_reestimate();
  if (!was) emit leaving_live();  // the live connection is not used while replaying
  views_->set_stale(false);
  // the replay in front: the scrub bar, the Replay dock, the tab and the title
  panel_->scrub_bar()->show();
  win_.replay_dock->raise();
  // a tabified dock raised before the window is shown stays behind: once more when it is
  QTimer::singleShot(0, win_.replay_dock, [this] {
    if (replaying_) win_.replay_dock->raise();
  });
  win_.tabs->setTabText(0, "Replay");
  win_.tabs->setCurrentIndex(0);
  win_.window->setWindowTitle(QString("BipedLab — replay of %1").arg(QFileInfo(path).fileName()));
  say_opened(path, dialog);
  if (close_act_) close_act_->setEnabled(true);
  emit opened(path, log_robot());
  return true;
}

QString ReplayController::log_robot() const {
  const ReplayLog* log = panel_->log();
  const QString robot = QString::fromStdString(log->header().robot_name());
  if (!log->has_server_info()) return QString("%1 (the log's)").arg(robot);
  return QString("%1 — %2 (the log's)")
      .arg(QString::fromStdString(log->server_info().backend()), robot);
}

void ReplayController::say_opened(const QString& path, bool dialog) {
  // a log cut short says where it stops; a whole one how long it took to index
  const QString stop = panel_->stop_message();
  if (!stop.isEmpty()) {
    status_->say(stop, 30000);
    if (dialog) status_->error_dialog("The session log is cut short", stop);
    return;
  }
  status_->say(QString("replaying %1: %2 frames, indexed in %3 ms")
                   .arg(path)
                   .arg(panel_->log()->frames())
                   .arg(open_ms_, 0, 'f', 0),
               8000);
}

void ReplayController::close() {
  if (!replaying_) return;
  panel_->close();
  replaying_ = false;
  shown_any_ = false;
  views_->forget();
  hide_reestimate();
  // the live view in front again
  panel_->scrub_bar()->hide();
  win_.robot_dock->raise();
  win_.tabs->setTabText(0, "Live");
  win_.window->setWindowTitle("BipedLab");
  if (close_act_) close_act_->setEnabled(false);
  emit closed();
}

void ReplayController::advance(double wall_s) {
  panel_->poll();
  panel_->advance(std::min(wall_s, 0.2));
}

void ReplayController::hide_reestimate() {
  PlotPanel* plots = views_->plots();
  for (const QString& k : plots->reestimate_series()) plots->set_series_on(k, false);
}

void ReplayController::reestimated(bool ok, const QString& text) {
  status_->say(QString("re-run estimator: %1").arg(text), 15000);
  if (!ok) return;
  PlotPanel* plots = views_->plots();
  for (const QString& k : plots->reestimate_series()) {
    // the re-estimated series of the estimates the page shows
    const QString recorded = QString(k).replace("_re/", "/");
    plots->set_series_on(k, plots->series_on(recorded));
  }
  show(panel_->index(), true);  // redraw the window with the overlay
}

void ReplayController::show(std::size_t index, bool jump) {
  ReplayLog* log = panel_->log();
  if (!log || index >= log->frames()) return;
  if (!jump && shown_any_ && index == shown_index_) return;
  const auto t0 = std::chrono::steady_clock::now();
  // the next frames in order are appended; anything else redraws the plots' window up to here
  std::size_t first = shown_index_ + 1;
  if (jump || !shown_any_ || index < first) {
    views_->plots()->clear();
    first = log->from(log->index(index).t - views_->plots()->window());
  }
  // the frames (and their re-run estimates) from there to the position
  const Reestimate* re = panel_->reestimated();
  std::vector<wire::StateFrame> frames;
  std::vector<Estimate> est;
  frames.reserve(index + 1 - first);
  std::string why;
  for (std::size_t i = first; i <= index; ++i) {
    wire::StateFrame f;
    if (!log->frame(i, f, &why)) {
      status_->say(QString::fromStdString(why), 10000);
      break;
    }
    frames.push_back(std::move(f));
    if (re) est.push_back(re->estimates[i]);
  }
  if (frames.empty()) return;
  views_->show_replayed(frames, re ? &est : nullptr);
  shown_index_ = first + frames.size() - 1;
  shown_any_ = true;
  panel_->show_frame(views_->latest());
  emit shown();
  show_ms_ = ms_since(t0);
}

}  // namespace bipedlab::ui
