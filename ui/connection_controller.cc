#include "ui/connection_controller.h"

#include <QCheckBox>
#include <QComboBox>
#include <QFileDialog>
#include <QFormLayout>
#include <QGroupBox>
#include <QHBoxLayout>
#include <QLabel>
#include <QLineEdit>
#include <QPushButton>
#include <QSettings>
#include <QToolButton>
#include <QVBoxLayout>

namespace bipedlab::ui {

ConnectionController::ConnectionController(Session* session, QWidget* window)
    : session_(session), window_(window) {
  box_ = new QGroupBox("Connection");
  QFormLayout* form = make_where();
  make_buttons(form);
  // the message under the form: a wrapped label sizes itself badly inside a form row
  auto* below = new QVBoxLayout();
  msg_lbl_ = new QLabel();
  msg_lbl_->setWordWrap(true);
  msg_lbl_->setSizePolicy(QSizePolicy::Preferred, QSizePolicy::Minimum);
  below->addWidget(msg_lbl_);
  below->addLayout(make_figures());
  auto* outer = new QVBoxLayout();
  outer->addLayout(form);
  outer->addLayout(below);
  box_->setLayout(outer);
}

QFormLayout* ConnectionController::make_where() {
  auto* form = new QFormLayout();
  address_ = new QLineEdit();
  address_->setPlaceholderText("embedded simulated robot");
  address_->setToolTip("HOST:PORT of a bipedlab-resident; empty: start the simulated robot here");
  form->addRow("robot", address_);
  // the key file, typed or picked
  auto* kr = new QHBoxLayout();
  key_ = new QLineEdit();
  key_->setPlaceholderText("~/.config/bipedlab/key");
  key_->setToolTip("the shared key file (64 hex digits, mode 0600)");
  auto* browse = new QToolButton();
  browse->setText("…");
  connect(browse, &QToolButton::clicked, this, [this] {
    const QString f = QFileDialog::getOpenFileName(window_, "Key file", key_->text());
    if (!f.isEmpty()) key_->setText(f);
  });
  kr->addWidget(key_);
  kr->addWidget(browse);
  form->addRow("key file", kr);
  // the role, and whether to take the lease from a live controller
  role_ = new QComboBox();
  role_->addItems({"controller", "observer"});
  role_->setToolTip("the controller commands the robot (one at a time); observers watch");
  force_ = new QCheckBox("take over");
  force_->setToolTip("take the controller lease from a live controller");
  auto* rr = new QHBoxLayout();
  rr->addWidget(role_);
  rr->addWidget(force_);
  form->addRow("role", rr);
  return form;
}

void ConnectionController::make_buttons(QFormLayout* form) {
  auto* br = new QHBoxLayout();
  connect_btn_ = new QPushButton("Connect");
  take_btn_ = new QPushButton("Take over");
  take_btn_->setToolTip("reconnect as the controller, taking the lease");
  br->addWidget(connect_btn_);
  br->addWidget(take_btn_);
  form->addRow(br);
  // Connect while off, failed or replaying; Disconnect otherwise
  connect(connect_btn_, &QPushButton::clicked, this, [this] {
    const Link l = session_->link();
    if (!replay_.isEmpty() || l == Link::kOff || l == Link::kFailed)
      emit connect_requested();
    else
      emit disconnect_requested();
  });
  connect(take_btn_, &QPushButton::clicked, this, [this] {
    want_lease();
    emit connect_requested();
  });
  link_lbl_ = new QLabel();
  link_lbl_->setAlignment(Qt::AlignCenter);
  link_lbl_->setAutoFillBackground(true);
  form->addRow("link", link_lbl_);
}

QFormLayout* ConnectionController::make_figures() {
  auto* form = new QFormLayout();
  rate_lbl_ = new QLabel("–");
  lat_lbl_ = new QLabel("–");
  drop_lbl_ = new QLabel("–");
  time_lbl_ = new QLabel("–");
  robot_lbl_ = new QLabel("–");
  robot_lbl_->setWordWrap(true);
  form->addRow("rate", rate_lbl_);
  form->addRow("latency", lat_lbl_);
  form->addRow("dropped", drop_lbl_);
  form->addRow("robot time", time_lbl_);
  form->addRow("robot", robot_lbl_);
  // the servo bus's counters, and the backend's fault in red under them while there is one
  bus_lbl_ = new QLabel("–");
  bus_lbl_->setWordWrap(true);
  bus_lbl_->setToolTip(
      "the servo bus since the resident started: reads that timed out, checksum errors, status "
      "packets with an error byte, the longest bus cycle (real robot; the sim has no bus)");
  form->addRow("bus", bus_lbl_);
  fault_lbl_ = new QLabel();
  fault_lbl_->setWordWrap(true);
  fault_lbl_->setStyleSheet(
      "QLabel { background: #c62828; color: white; font-weight: bold; padding: 3px; }");
  fault_lbl_->setVisible(false);
  form->addRow(fault_lbl_);
  return form;
}

Endpoint ConnectionController::endpoint() const {
  Endpoint ep;
  ep.address = address_->text().trimmed().toStdString();
  ep.key_file = key_->text().trimmed().toStdString();
  ep.controller = role_->currentIndex() == 0;
  ep.force = force_->isChecked();
  ep.ground_truth = true;
  return ep;
}

void ConnectionController::open() {
  // what is shown stays, marked stale, until the new link brings frames
  session_->open(endpoint());
}

void ConnectionController::want_lease() {
  role_->setCurrentIndex(0);
  force_->setChecked(true);
}

void ConnectionController::set_replay(const QString& path, const QString& robot) {
  replay_ = path;
  if (!path.isEmpty()) robot_lbl_->setText(robot);
}

void ConnectionController::show_link(bool stale) {
  // the link's name on its colour
  const Link l = session_->link();
  QString text = link_name(l);
  QColor col;
  switch (l) {
    case Link::kLive:
      col = stale ? QColor(230, 90, 80) : QColor(140, 210, 140);
      text = session_->controller() ? "live · controller" : "live · observer";
      break;
    case Link::kStarting:
      col = QColor(250, 220, 120);
      break;
    case Link::kRetrying:
      col = QColor(250, 170, 90);
      break;
    case Link::kFailed:
      col = QColor(230, 90, 80);
      break;
    case Link::kOff:
      col = QColor(200, 200, 200);
      break;
  }
  link_lbl_->setText(text);
  QPalette pal = link_lbl_->palette();
  pal.setColor(QPalette::Window, col);
  link_lbl_->setPalette(pal);
  msg_lbl_->setText(session_->message());
  connect_btn_->setText(l == Link::kOff || l == Link::kFailed ? "Connect" : "Disconnect");
  take_btn_->setEnabled(l == Link::kLive && !session_->controller());
  if (l == Link::kLive) {
    const auto info = session_->server_info();
    robot_lbl_->setText(QString("%1 — %2").arg(QString::fromStdString(info.backend()),
                                               QString::fromStdString(info.robot_name())));
    // an emergency stop may have switched the role: the panel says what the session does
    role_->setCurrentIndex(session_->endpoint().controller ? 0 : 1);
  }
  if (replay_.isEmpty()) return;
  // replaying: the log stands in for the link
  if (l != Link::kLive) {
    link_lbl_->setText("replay");
    pal.setColor(QPalette::Window, QColor(144, 202, 249));
    link_lbl_->setPalette(pal);
  }
  msg_lbl_->setText(
      QString("replaying %1 — the live connection is not used (Connect leaves "
              "the replay)%2")
          .arg(replay_)
          .arg(l == Link::kLive ? QString("; %1").arg(session_->message()) : QString()));
  connect_btn_->setText("Connect");
}

void ConnectionController::show_figures(const LinkStats& stats, const wire::StateFrame* latest) {
  if (stats.any) {
    rate_lbl_->setText(QString("%1 Hz").arg(stats.rate_hz, 0, 'f', 0));
    lat_lbl_->setText(QString("%1 ms").arg(stats.latency_ms, 0, 'f', 2));
    drop_lbl_->setText(QString("%1 (gaps %2, server %3)")
                           .arg(stats.gaps + stats.server_dropped + stats.overflowed)
                           .arg(stats.gaps)
                           .arg(stats.server_dropped));
  }
  if (!latest) return;
  time_lbl_->setText(
      QString("%1 s (cycle %2)").arg(latest->time(), 0, 'f', 2).arg(latest->cycle()));
  show_bus(latest->counters());
}

void ConnectionController::show_bus(const wire::Counters& c) {
  QString bus = QString("timeouts %1 · checksum %2 · device errors %3")
                    .arg(c.bus_timeouts())
                    .arg(c.bus_checksum_errors())
                    .arg(c.bus_device_errors());
  if (c.bus_cycle_ms_max() > 0)
    bus += QString(" · longest cycle %1 ms").arg(c.bus_cycle_ms_max(), 0, 'f', 1);
  bus_lbl_->setText(bus);
  // orange once any error was counted
  const bool bad = c.bus_timeouts() + c.bus_checksum_errors() + c.bus_device_errors() > 0;
  bus_lbl_->setStyleSheet(bad ? "color: #b26a00;" : "");
  const QString fault = QString::fromStdString(c.backend_fault());
  if (fault.isEmpty() != fault_lbl_->text().isEmpty() || fault != fault_lbl_->text()) {
    fault_lbl_->setText(fault.isEmpty() ? QString() : QString("⚠ backend fault: %1").arg(fault));
    fault_lbl_->setVisible(!fault.isEmpty());
  }
}

void ConnectionController::load_settings(const QSettings& s) {
  address_->setText(s.value("connection/address").toString());
  key_->setText(s.value("connection/key_file").toString());
  role_->setCurrentIndex(s.value("connection/role", 0).toInt() == 1 ? 1 : 0);
}

void ConnectionController::save_settings(QSettings& s) const {
  s.setValue("connection/address", address_->text().trimmed());
  s.setValue("connection/key_file", key_->text().trimmed());
  s.setValue("connection/role", role_->currentIndex());
}

}  // namespace bipedlab::ui
