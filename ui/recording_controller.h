// recording_controller: File → Record session (Ctrl+R) and the robot panel's Record button —
// the live session into a session log (ui/recording.h, docs/session-log.md): every frame the
// client receives, every command sent, mode changes and the experiment panel's run (notes, an
// episode marker per episode). A red indicator in the status bar while it runs; a log that
// fails (a full disk) stops the recording at once, said in a dialog and the status bar.
#pragma once

#include <QObject>
#include <QString>
#include <chrono>
#include <memory>

#include "rec/session_recorder.h"

class QAction;
class QLabel;
class QMenu;
class QPushButton;
class QWidget;

namespace bipedlab::ui {

class ExperimentPanel;
class PolicyWalker;
class Session;
class StatusBarController;

class RecordingController : public QObject {
  Q_OBJECT

 public:
  // `persist`: the directory last recorded to is remembered (QSettings)
  RecordingController(QWidget* window, Session* session, const PolicyWalker* walker,
                      StatusBarController* status, bool persist);

  // record into `path`; false with the reason (the log cannot be created, a replay is open, ...)
  bool start(const QString& path, QString* why);
  // close the log cleanly (flush, sync); false if the log had failed
  bool stop();
  // the Record toggle: a file dialog (default name with the date and time), then record
  void toggle();
  bool recording() const { return recorder_ != nullptr; }
  QString path() const { return path_; }
  // the last recording's failure ("" if none)
  QString error() const { return error_; }

  // every tick: a log that failed stops the recording at once
  void check();
  // the indicator (5 Hz), the button and the menu item
  void refresh();
  // a replayed log stands in for the live session: nothing to record
  void set_replaying(bool on);
  // the experiment panel's run: a note when it starts and ends, a marker per episode
  void mark(ExperimentPanel* panel);

  // the robot panel's button, the File menu's item, the status bar's indicator
  QPushButton* button() const { return button_; }
  QAction* add_action(QMenu* file);
  QAction* action() const { return action_; }
  QLabel* label() const { return label_; }

 private:
  void failed(const QString& why);
  rec::SessionInfo session_info() const;

  QWidget* window_;
  Session* session_;
  const PolicyWalker* walker_;
  StatusBarController* status_;
  bool persist_;
  bool replaying_ = false;
  std::shared_ptr<rec::SessionRecorder> recorder_;
  std::chrono::steady_clock::time_point t0_{};
  QString path_, error_;
  QLabel* label_ = nullptr;
  QPushButton* button_ = nullptr;
  QAction* action_ = nullptr;
};

}  // namespace bipedlab::ui
