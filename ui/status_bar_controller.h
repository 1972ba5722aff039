// status_bar_controller: what the window tells the operator — the status bar's line (messages
// that fade after a while), its permanent indicators (the link's quality, the 3D view's frame
// rate) and the error dialogs (never modal: the window and STOP keep working).
#pragma once

#include <QObject>
#include <QString>

#include "ui/feed.h"
#include "ui/session.h"

class QLabel;
class QMainWindow;
class QStatusBar;

namespace bipedlab::ui {

class RobotView;

class StatusBarController : public QObject {
  Q_OBJECT

 public:
  explicit StatusBarController(QMainWindow* window);

  QStatusBar* bar() const;
  // one line in the status bar for `ms` milliseconds
  void say(const QString& text, int ms);
  // a warning dialog that does not block; its text is kept for the tests
  void error_dialog(const QString& title, const QString& text);
  // the text of the last error dialog ("" if none)
  QString last_dialog() const { return last_dialog_; }
  // the link indicator: "link: live · good" (or the replayed log's name) coloured by quality,
  // and the 3D view's frame rate when there is a view
  void show_link(Link link, bool stale, const LinkStats& stats, const QString& replay,
                 const RobotView* view);

 private:
  QMainWindow* window_;
  QLabel *link_ = nullptr, *fps_ = nullptr;
  QString last_dialog_;
};

}  // namespace bipedlab::ui
