// connection_controller: the robot panel's Connection box — where to connect (address, key
// file, role, take over), Connect / Disconnect and Take over, and what the link does: its
// state and message, the stream's figures (rate, latency, dropped frames, robot time), the
// robot, the servo bus's health and the backend's fault. While a session log is replayed it
// says so and Connect leaves the replay.
#pragma once

#include <QObject>
#include <QString>

#include "ui/feed.h"
#include "ui/session.h"

class QCheckBox;
class QComboBox;
class QFormLayout;
class QGroupBox;
class QLabel;
class QLineEdit;
class QPushButton;
class QSettings;
class QWidget;

namespace bipedlab::ui {

class ConnectionController : public QObject {
  Q_OBJECT

 public:
  // `window`: the parent of the key file's dialog
  ConnectionController(Session* session, QWidget* window);

  // the Connection box of the robot panel
  QGroupBox* box() const { return box_; }
  // what the panel says: where, with which key, as which role
  Endpoint endpoint() const;
  // start connecting as the panel says (returns at once)
  void open();
  // the next connection asks for the controller lease and takes it
  void want_lease();
  // a session log stands in for the link ("" = live); `robot`: the log's robot, shown
  void set_replay(const QString& path, const QString& robot = {});
  // the link as the session reports it; `stale`: frames stopped while live
  void show_link(bool stale);
  // the stream's figures and, from the newest frame (nullptr: none yet), robot time and bus
  void show_figures(const LinkStats& stats, const wire::StateFrame* latest);
  void load_settings(const QSettings& s);
  void save_settings(QSettings& s) const;

  QLineEdit* address_edit() const { return address_; }
  QLineEdit* key_edit() const { return key_; }
  QComboBox* role_box() const { return role_; }
  QCheckBox* take_over_box() const { return force_; }
  QLabel* link_label() const { return link_lbl_; }
  QLabel* bus_label() const { return bus_lbl_; }
  QLabel* fault_label() const { return fault_lbl_; }

 signals:
  // Connect (or Take over): connect as the panel says; while replaying, leave the replay
  void connect_requested();
  // Disconnect: close the live session
  void disconnect_requested();

 private:
  QFormLayout* make_where();
  void make_buttons(QFormLayout* form);
  QFormLayout* make_figures();
  void show_bus(const wire::Counters& c);

  Session* session_;
  QWidget* window_;
  QString replay_;  // the replayed log ("" = live)
  QGroupBox* box_ = nullptr;
  QLineEdit *address_ = nullptr, *key_ = nullptr;
  QComboBox* role_ = nullptr;
  QCheckBox* force_ = nullptr;
  QPushButton *connect_btn_ = nullptr, *take_btn_ = nullptr;
  QLabel *link_lbl_ = nullptr, *msg_lbl_ = nullptr;
  QLabel *rate_lbl_ = nullptr, *lat_lbl_ = nullptr, *drop_lbl_ = nullptr, *time_lbl_ = nullptr;
  QLabel *robot_lbl_ = nullptr, *bus_lbl_ = nullptr, *fault_lbl_ = nullptr;
};

}  // namespace bipedlab::ui
