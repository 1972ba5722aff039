// main_window: the desktop application's window — the composition of its panels (the robot
// panel, the servo table, the live plots, the 3D view, the gait editor, the experiment and
// replay panels) and of the controllers that run them: connection, modes, simulation
// controls, recording, replay, the state views and the status bar. A 20 ms timer (tick) drains
// the state feed and refreshes what changed, so the GUI redraws at ≤ 50 Hz whatever the data
// rate; nothing on the GUI thread waits for the network.
#pragma once

#include <QMainWindow>
#include <QTimer>
#include <chrono>
#include <memory>
#include <string>
#include <vector>

#include "ui/connection_controller.h"
#include "ui/feed.h"
#include "ui/mode_controller.h"
#include "ui/recording_controller.h"
#include "ui/replay_controller.h"
#include "ui/session.h"
#include "ui/sim_controls.h"
#include "ui/state_views.h"
#include "ui/status_bar_controller.h"

class QCheckBox;
class QDockWidget;
class QSplitter;
class QTabWidget;

namespace bipedlab::ui {

class ExperimentPanel;
class GaitEditor;
class IdentifyPanel;
class PlotPanel;
class PolicyWalker;
class ReplayPanel;
class RobotView;
class ServoTable;

struct WindowOptions {
  bool persist = true;      // restore and save preferences and the layout (QSettings)
  bool autoconnect = true;  // connect at start with the saved (or given) address
  bool view3d = true;       // the 3D view (when an OpenGL context can be made)
  std::string address;      // overrides the saved address ("" = keep the saved one)
  std::string key_file;     // overrides the saved key file
  bool have_address = false, have_key_file = false;
  std::string replay;  // open this session log in replay mode at start (no live connection)
};

class MainWindow : public QMainWindow {
  Q_OBJECT

 public:
  explicit MainWindow(const WindowOptions& opts = {}, QWidget* parent = nullptr);
  ~MainWindow() override;

  Session* session() { return session_; }
  ServoTable* servo_table() { return table_; }
  PlotPanel* plots() { return plots_; }
  RobotView* view() { return view_; }  // nullptr without OpenGL
  GaitEditor* gait_editor() { return editor_; }
  ExperimentPanel* experiment_panel() { return experiment_; }
  IdentifyPanel* identify_panel() { return identify_; }
  PolicyWalker* walker() { return walker_.get(); }
  QTabWidget* tabs() { return tabs_; }
  // the controllers the window is made of
  ConnectionController* connection_controller() { return connection_.get(); }
  ModeController* mode_controller() { return modes_.get(); }
  SimControls* sim_controls() { return sim_.get(); }
  RecordingController* recording_controller() { return recording_.get(); }
  ReplayController* replay_controller() { return replay_.get(); }
  StatusBarController* status_bar_controller() { return status_.get(); }
  StateViews* state_views() { return views_.get(); }

  // MODE_EXTERNAL: "Walk (learned policy)"
  QPushButton* mode_button(wire::ModeKind m) { return modes_->button(m); }
  QPushButton* learn_button() { return modes_->learn_button(); }
  QLabel* bus_label() { return connection_->bus_label(); }
  QLabel* fault_label() { return connection_->fault_label(); }
  QLabel* policy_label() { return modes_->policy_label(); }
  QLineEdit* address_edit() { return connection_->address_edit(); }
  QLineEdit* key_edit() { return connection_->key_edit(); }
  QComboBox* role_box() { return connection_->role_box(); }
  QCheckBox* take_over_box() { return connection_->take_over_box(); }
  QLabel* link_label() { return connection_->link_label(); }
  // connect with what the connection panel says (while replaying: back to live, which does)
  void connect_robot();
  // send a mode (controller only); STOP from any state
  void send_mode(wire::ModeKind m) { modes_->send_mode(m); }
  void stop() { modes_->stop(); }
  // load a policy file for "Walk (learned policy)"; false with the error naming the field
  bool load_policy(const QString& path, QString* why) { return modes_->load_policy(path, why); }
  // "Walk (learned policy)": walk with the loaded policy (controller only)
  void walk_learned() { modes_->walk_learned(); }
  // "Learn": show the experiment panel and start its run
  void learn();
  // Robot → Identification routine… / Identify…: show the identify panel and ask (its dialogs)
  void identify_routine();
  void identify();

  // recording (File → Record session, Ctrl+R): the live session into a session log
  // (ui/recording_controller.h); false with the reason (the log cannot be created, a replay
  // is open, ...)
  bool start_recording(const QString& path, QString* why) { return recording_->start(path, why); }
  // close the log cleanly (flush, sync); false if the log had failed
  bool stop_recording() { return recording_->stop(); }
  // the Record toggle: a file dialog (default name with the date and time), then record
  void toggle_recording() { recording_->toggle(); }
  bool recording() const { return recording_->recording(); }
  QString recording_path() const { return recording_->path(); }
  // the last recording's failure ("" if none): shown at once in a dialog and the status bar
  QString recording_error() const { return recording_->error(); }
  QLabel* recording_label() { return recording_->label(); }
  QPushButton* record_button() { return recording_->button(); }
  QAction* record_action() { return recording_->action(); }

  // replay (File → Open session log…, --replay FILE): the live connection is closed and the
  // log's frames drive the plots, the 3D view and the servo table at the scrub bar's position.
  // false with the reason (not a log, no frames); a dialog says so when `dialog`
  bool open_replay(const QString& path, QString* why, bool dialog = false) {
    return replay_->open(path, why, dialog);
  }
  // back to live (connects as the connection panel says)
  void close_replay() { replay_->close(); }
  bool replaying() const { return replay_->replaying(); }
  ReplayPanel* replay_panel() { return replay_panel_; }
  // wall time of the last log opened (reading its index) and of the last replayed position
  // shown (reading its frames, filling the plots, posing the view), ms
  double replay_open_ms() const { return replay_->open_ms(); }
  double replay_show_ms() const { return replay_->show_ms(); }
  // the text of the last error dialog the window opened (tests)
  QString last_dialog() const { return status_->last_dialog(); }
  bool stale() const { return views_->stale(); }
  const LinkStats& stats() const { return stats_; }
  bool have_frame() const { return views_->have_frame(); }
  const wire::StateFrame& latest() const { return views_->latest(); }
  // GUI-thread time spent in ticks and 3D paints is measured by the benchmark
  long ticks() const { return ticks_; }
  double tick_ms() const { return tick_ms_; }  // wall time in tick(), in total

 protected:
  void closeEvent(QCloseEvent* e) override;
  // shown: the window takes the keyboard focus (Esc stops the robot before any click)
  void showEvent(QShowEvent* e) override;

 private:
  void make_centre();
  void make_docks();
  QWidget* make_robot_panel();
  QWidget* make_log_box();
  QWidget* make_view_box();
  void make_menus();
  void wire_controllers();
  void wire_panels();
  void wire_gait_editor();
  void start();
  void tick();
  void update_status();
  void update_link();
  void load_settings();
  void save_settings();

  WindowOptions opts_;
  // the session and the learned walk on it
  Session* session_ = nullptr;
  std::unique_ptr<PolicyWalker> walker_;
  // the panels
  ServoTable* table_ = nullptr;
  PlotPanel* plots_ = nullptr;
  RobotView* view_ = nullptr;
  GaitEditor* editor_ = nullptr;
  ExperimentPanel* experiment_ = nullptr;
  IdentifyPanel* identify_ = nullptr;
  ReplayPanel* replay_panel_ = nullptr;
  QTabWidget* tabs_ = nullptr;
  QSplitter* split_ = nullptr;
  QCheckBox* ghost_ = nullptr;
  QDockWidget *robot_dock_ = nullptr, *replay_dock_ = nullptr, *servo_dock_ = nullptr;
  // the controllers (before the panels' widgets go: they point into them)
  std::unique_ptr<StatusBarController> status_;
  std::unique_ptr<ConnectionController> connection_;
  std::unique_ptr<ModeController> modes_;
  std::unique_ptr<SimControls> sim_;
  std::unique_ptr<RecordingController> recording_;
  std::unique_ptr<StateViews> views_;
  std::unique_ptr<ReplayController> replay_;
  // the tick
  QTimer timer_;
  std::vector<wire::StateFrame> frames_;
  LinkStats stats_;
  std::chrono::steady_clock::time_point last_tick_{};
  std::chrono::steady_clock::time_point last_replot_{};  // the tick's last plot refresh
  long ticks_ = 0;
  double tick_ms_ = 0.0;
};

}  // namespace bipedlab::ui
