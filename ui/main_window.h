// main_window: the desktop application's window — connection panel, mode buttons (STOP on Esc
// from anywhere), servo table, live plots and the 3D view. A 20 ms timer (tick) drains the
// state feed and refreshes what changed, so the GUI redraws at ≤ 50 Hz whatever the data rate;
// nothing on the GUI thread waits for the network.
#pragma once

#include <QMainWindow>
#include <QPointer>
#include <QTimer>
#include <map>
#include <memory>
#include <string>
#include <vector>

#include "ui/feed.h"
#include "ui/recording.h"
#include "ui/session.h"

class QAction;
class QCheckBox;
class QComboBox;
class QDockWidget;
class QLabel;
class QLineEdit;
class QPushButton;
class QSplitter;
class QTabWidget;

namespace bipedlab::ui {

class ExperimentPanel;
class GaitEditor;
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
  PolicyWalker* walker() { return walker_.get(); }
  QTabWidget* tabs() { return tabs_; }
  // MODE_EXTERNAL: "Walk (learned policy)"
  QPushButton* mode_button(wire::ModeKind m) { return mode_btn_.at(m); }
  QPushButton* learn_button() { return learn_btn_; }
  QLabel* bus_label() { return bus_lbl_; }
  QLabel* fault_label() { return fault_lbl_; }
  QLabel* policy_label() { return policy_lbl_; }
  QLineEdit* address_edit() { return address_; }
  QLineEdit* key_edit() { return key_; }
  QComboBox* role_box() { return role_; }
  QCheckBox* take_over_box() { return force_; }
  QLabel* link_label() { return link_lbl_; }
  // connect with what the connection panel says
  void connect_robot();
  // send a mode (controller only); STOP from any state
  void send_mode(wire::ModeKind m);
  void stop();
  // load a policy file for "Walk (learned policy)"; false with the error naming the field
  bool load_policy(const QString& path, QString* why);
  // "Walk (learned policy)": walk with the loaded policy (controller only)
  void walk_learned();
  // "Learn": show the experiment panel and start its run
  void learn();

  // recording (File → Record session, Ctrl+R): the live session into a session log — every
  // frame the client receives, every command sent (modes, the learned walk's targets, posture,
  // gait uploads, servo writes, sim controls), mode changes and the experiment panel's
  // episodes. false with the reason (the log cannot be created, a replay is open, ...)
  bool start_recording(const QString& path, QString* why);
  // close the log cleanly (flush, sync); false if the log had failed
  bool stop_recording();
  // the Record toggle: a file dialog (default name with the date and time), then record
  void toggle_recording();
  bool recording() const { return recorder_ != nullptr; }
  QString recording_path() const { return rec_path_; }
  // the last recording's failure ("" if none): shown at once in a dialog and the status bar
  QString recording_error() const { return rec_error_; }
  QLabel* recording_label() { return rec_lbl_; }
  QPushButton* record_button() { return rec_btn_; }
  QAction* record_action() { return rec_act_; }

  // replay (File → Open session log…, --replay FILE): the live connection is closed and the
  // log's frames drive the plots, the 3D view and the servo table at the scrub bar's position.
  // false with the reason (not a log, no frames); a dialog says so when `dialog`
  bool open_replay(const QString& path, QString* why, bool dialog = false);
  // back to live (connects as the connection panel says)
  void close_replay();
  bool replaying() const { return replaying_; }
  ReplayPanel* replay_panel() { return replay_; }
  // wall time of the last log opened (reading its index) and of the last replayed position
  // shown (reading its frames, filling the plots, posing the view), ms
  double replay_open_ms() const { return replay_open_ms_; }
  double replay_show_ms() const { return replay_show_ms_; }
  // the text of the last error dialog the window opened (tests)
  QString last_dialog() const { return last_dialog_; }
  bool stale() const { return stale_; }
  const LinkStats& stats() const { return stats_; }
  bool have_frame() const { return have_frame_; }
  const wire::StateFrame& latest() const { return latest_; }
  // GUI-thread time spent in ticks and 3D paints is measured by the benchmark
  long ticks() const { return ticks_; }
  double tick_ms() const { return tick_ms_; }  // wall time in tick(), in total

 protected:
  void closeEvent(QCloseEvent* e) override;
  bool eventFilter(QObject* obj, QEvent* e) override;

 private:
  QWidget* make_robot_panel();
  void make_menus();
  void tick();
  void update_status();
  void update_link();
  void update_policy_label();
  void update_bus();
  void load_settings();
  void save_settings();
  void sim_fault(int joint, int kind, unsigned bits);
  void sim_push(double fx, double fy);
  void sim_reset();
  void recording_failed(const QString& why);
  void update_recording();
  void show_replay(std::size_t index, bool jump);
  void error_dialog(const QString& title, const QString& text);

  WindowOptions opts_;
  Session* session_ = nullptr;
  ServoTable* table_ = nullptr;
  PlotPanel* plots_ = nullptr;
  RobotView* view_ = nullptr;
  GaitEditor* editor_ = nullptr;
  ExperimentPanel* experiment_ = nullptr;
  std::unique_ptr<PolicyWalker> walker_;
  QTabWidget* tabs_ = nullptr;
  QSplitter* split_ = nullptr;
  QLineEdit *address_ = nullptr, *key_ = nullptr;
  QComboBox* role_ = nullptr;
  QCheckBox* force_ = nullptr;
  QCheckBox* ghost_ = nullptr;
  QPushButton *connect_btn_ = nullptr, *take_btn_ = nullptr;
  QLabel *link_lbl_ = nullptr, *msg_lbl_ = nullptr;
  QLabel *rate_lbl_ = nullptr, *lat_lbl_ = nullptr, *drop_lbl_ = nullptr, *time_lbl_ = nullptr;
  QLabel *mode_lbl_ = nullptr, *status_lbl_ = nullptr, *robot_lbl_ = nullptr;
  QLabel *bus_lbl_ = nullptr, *fault_lbl_ = nullptr, *policy_lbl_ = nullptr;
  QPushButton* learn_btn_ = nullptr;
  QLabel *sb_link_ = nullptr, *sb_fps_ = nullptr;
  std::map<wire::ModeKind, QPushButton*> mode_btn_;
  std::vector<QAction*> sim_actions_;
  QDockWidget *robot_dock_ = nullptr, *replay_dock_ = nullptr;
  ReplayPanel* replay_ = nullptr;
  bool replaying_ = false;
  std::size_t shown_index_ = 0;
  bool shown_any_ = false;
  double replay_open_ms_ = 0.0, replay_show_ms_ = 0.0;
  std::chrono::steady_clock::time_point last_tick_{};
  std::shared_ptr<rec::SessionRecorder> recorder_;
  std::chrono::steady_clock::time_point rec_t0_{};
  QString rec_path_, rec_error_, last_dialog_;
  QLabel* rec_lbl_ = nullptr;
  QPushButton* rec_btn_ = nullptr;
  QAction *rec_act_ = nullptr, *open_log_act_ = nullptr, *close_log_act_ = nullptr;
  QTimer timer_;
  std::vector<wire::StateFrame> frames_;
  wire::StateFrame latest_;
  LinkStats stats_;
  bool have_frame_ = false, stale_ = false;
  int shown_mode_ = -1;
  bool cal_seen_ = false;       // a frame's calibration status was looked at
  std::string shown_cal_text_;  // the calibration's end last shown in the status bar
  long ticks_ = 0;
  double tick_ms_ = 0.0;
  std::chrono::steady_clock::time_point last_view_{}, last_stop_{};
};

}  // namespace bipedlab::ui
