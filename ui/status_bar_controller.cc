#include "ui/status_bar_controller.h"

#include <QFileInfo>
#include <QLabel>
#include <QMainWindow>
#include <QMessageBox>
#include <QStatusBar>

#include "ui/robot_view.h"

namespace bipedlab::ui {

StatusBarController::StatusBarController(QMainWindow* window) : window_(window) {
  link_ = new QLabel();
  fps_ = new QLabel();
  bar()->addPermanentWidget(fps_);
  bar()->addPermanentWidget(link_);
}

QStatusBar* StatusBarController::bar() const { return window_->statusBar(); }

void StatusBarController::say(const QString& text, int ms) { bar()->showMessage(text, ms); }

void StatusBarController::error_dialog(const QString& title, const QString& text) {
  last_dialog_ = text;
  // not modal: the window (and STOP) keeps working, a test is not held up
  auto* box = new QMessageBox(QMessageBox::Warning, title, text, QMessageBox::Ok, window_);
  box->setAttribute(Qt::WA_DeleteOnClose);
  box->open();
}

void StatusBarController::show_link(Link link, bool stale, const LinkStats& stats,
                                    const QString& replay, const RobotView* view) {
  // the quality: stale frames, or the live stream's rate and latency
  const bool live = link == Link::kLive && replay.isEmpty();
  QString quality = "–";
  QColor col(200, 200, 200);
  if (stale) {
    quality = "STALE";
    col = QColor(230, 90, 80);
  } else if (live && stats.any) {
    const bool good = stats.rate_hz >= 90 && stats.latency_ms < 20;
    quality = good ? "good" : "degraded";
    col = good ? QColor(140, 210, 140) : QColor(250, 200, 90);
  }
  link_->setText(!replay.isEmpty() ? QString(" replay: %1 ").arg(QFileInfo(replay).fileName())
                                   : QString(" link: %1 · %2 ").arg(link_name(link), quality));
  QPalette pal = link_->palette();
  pal.setColor(QPalette::Window, col);
  link_->setAutoFillBackground(true);
  link_->setPalette(pal);
  if (view) fps_->setText(QString(" 3D: %1 fps ").arg(view->fps(), 0, 'f', 0));
}

}  // namespace bipedlab::ui
