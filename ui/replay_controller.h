// replay_controller: replay mode (File → Open session log…, Ctrl+O, --replay FILE) — a session
// log stands in for the live link: the replay panel's position drives the state views (the
// plots get the log's window up to it, the table and the 3D view its frame), the panel's
// re-run of the estimator is drawn over the recorded estimates, and the window says it
// replays (the Replay tab and dock in front, the title). Back to live reconnects.
#pragma once

#include <QObject>
#include <QString>
#include <cstddef>

class QAction;
class QDockWidget;
class QMainWindow;
class QMenu;
class QTabWidget;

namespace bipedlab::ui {

class ReplayPanel;
class StateViews;
class StatusBarController;

// the parts of the window a replay switches
struct ReplayWindow {
  QMainWindow* window = nullptr;       // its title names the log
  QTabWidget* tabs = nullptr;          // tab 0: "Live" / "Replay"
  QDockWidget* replay_dock = nullptr;  // in front while a log is open
  QDockWidget* robot_dock = nullptr;   // in front again when back to live
};

class ReplayController : public QObject {
  Q_OBJECT

 public:
  // `persist`: the directory last opened is remembered (QSettings)
  ReplayController(ReplayPanel* panel, StateViews* views, StatusBarController* status,
                   const ReplayWindow& window, bool persist);

  // open a log in replay mode; false with the reason (not a log, no frames); a dialog says so
  // when `dialog`. The first log closes the live session (leaving_live)
  bool open(const QString& path, QString* why, bool dialog = false);
  // back to live (closed: the window reconnects)
  void close();
  // the Open dialog (the directory last used)
  void open_dialog();
  // File → Open session log…, Close session log
  void add_actions(QMenu* file);
  // every tick while replaying: the re-run's result, playing on by the wall time passed
  void advance(double wall_s);
  bool replaying() const { return replaying_; }
  // the replayed log ("" when live)
  QString path() const;
  // wall time of the last log opened (reading its index) and of the last position shown
  // (reading its frames, filling the plots, posing the view), ms
  double open_ms() const { return open_ms_; }
  double show_ms() const { return show_ms_; }

 signals:
  // a first log opens: the live session stops (recording, learned walk, connection)
  void leaving_live();
  // a log is open; `robot`: its robot and backend, as the connection panel shows them
  void opened(const QString& path, const QString& robot);
  // back to live: the window reconnects
  void closed();
  // a position was shown: the panel's figures follow
  void shown();

 private:
  void show(std::size_t index, bool jump);
  void reestimated(bool ok, const QString& text);
  void hide_reestimate();
  void say_opened(const QString& path, bool dialog);
  QString log_robot() const;

  ReplayPanel* panel_;
  StateViews* views_;
  StatusBarController* status_;
  ReplayWindow win_;
  bool persist_;
  bool replaying_ = false;
  std::size_t shown_index_ = 0;
  bool shown_any_ = false;
  double open_ms_ = 0.0, show_ms_ = 0.0;
  QAction* close_act_ = nullptr;
};

}  // namespace bipedlab::ui
