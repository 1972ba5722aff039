// mode_controller: the robot panel's Mode box and the Robot menu's modes — Relax, Home, Stand,
// Walk (F5-F8), Walk (learned policy) (F9) with the policy it walks, Learn (F10), Calibrate IMU
// and STOP (Esc from anywhere: an application-wide shortcut and an application event filter).
// It sends the modes (the controller only), runs the learned walk (PolicyWalker), highlights
// the robot's current mode and shows the supervisor's status and the calibration's end.
#pragma once

#include <QObject>
#include <QString>
#include <chrono>
#include <map>
#include <string>

#include "net/bipedlab.pb.h"

class QGroupBox;
class QLabel;
class QMenu;
class QPushButton;
class QSettings;
class QVBoxLayout;
class QWidget;

namespace bipedlab::ui {

class PolicyWalker;
class Session;
class StatusBarController;

class ModeController : public QObject {
  Q_OBJECT

 public:
  // `window`: STOP's Esc works in its widgets, dialogs and menus
  ModeController(QWidget* window, Session* session, PolicyWalker* walker,
                 StatusBarController* status);
  ~ModeController() override;  // the application's event filter goes

  // the Mode box of the robot panel
  QGroupBox* box() const { return box_; }
  // the Robot menu's modes, STOP, Learn and Load policy…
  void add_actions(QMenu* robot);
  // MODE_EXTERNAL: "Walk (learned policy)"
  QPushButton* button(wire::ModeKind m) const { return buttons_.at(m); }
  QPushButton* learn_button() const { return learn_btn_; }
  QLabel* policy_label() const { return policy_lbl_; }

  // send a mode (controller only); STOP from any state
  void send_mode(wire::ModeKind m);
  void stop();
  // load a policy file for "Walk (learned policy)"; false with the error naming the field
  bool load_policy(const QString& path, QString* why);
  // "Walk (learned policy)": walk with the loaded policy (controller only)
  void walk_learned();
  // the robot's buttons as the lease (and the loaded policy) allow
  void update_buttons();
  // the robot's mode (highlighted), the supervisor's status, the calibration's end
  void show_frame(const wire::StateFrame& f);
  void load_settings(const QSettings& s);
  void save_settings(QSettings& s) const;

 signals:
  // Learn (the button, F10): the experiment panel's run
  void learn_requested();
  // STOP as an observer or without a link: the next connection must take the lease
  void lease_needed();

 protected:
  bool eventFilter(QObject* obj, QEvent* e) override;

 private:
  void make_buttons(QVBoxLayout* v);
  void make_learned(QVBoxLayout* v);
  void make_calibrate(QVBoxLayout* v);
  void show_calibration(const wire::StateFrame& f);
  void update_policy_label();
  void load_dialog();

  QWidget* window_;
  Session* session_;
  PolicyWalker* walker_;
  StatusBarController* status_;
  QGroupBox* box_ = nullptr;
  std::map<wire::ModeKind, QPushButton*> buttons_;
  QPushButton* learn_btn_ = nullptr;
  QLabel *policy_lbl_ = nullptr, *mode_lbl_ = nullptr, *status_lbl_ = nullptr;
  int shown_mode_ = -1;
  bool cal_seen_ = false;       // a frame's calibration status was looked at
  std::string shown_cal_text_;  // the calibration's end last shown in the status bar
  std::chrono::steady_clock::time_point last_stop_{};
};

}  // namespace bipedlab::ui
