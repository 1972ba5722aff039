#include "ui/mode_controller.h"

#include <QAction>
#include <QApplication>
#include <QFileDialog>
#include <QFileInfo>
#include <QFormLayout>
#include <QGroupBox>
#include <QKeyEvent>
#include <QLabel>
#include <QMenu>
#include <QMessageBox>
#include <QPushButton>
#include <QSettings>
#include <QShortcut>
#include <QVBoxLayout>

#include "ui/policy_walker.h"
#include "ui/session.h"
#include "ui/status_bar_controller.h"

namespace bipedlab::ui {

namespace {
constexpr Qt::Key kLearnKey = Qt::Key_F10;

struct ModeDef {
  wire::ModeKind mode;
  const char* text;
  Qt::Key key;
  const char* tip;
};
const ModeDef kModes[] = {
    {wire::MODE_RELAX, "Relax", Qt::Key_F5, "torque off on every servo"},
    {wire::MODE_HOME, "Home", Qt::Key_F6, "move to the home posture (all joints 0)"},
    {wire::MODE_STAND, "Stand", Qt::Key_F7, "move to the gait's standing posture p0"},
    {wire::MODE_GAIT, "Walk", Qt::Key_F8, "the initial gait (p0, then p1..p4)"},
    {wire::MODE_EXTERNAL, "Walk (learned policy)", Qt::Key_F9,
     "walk with the loaded policy file (Robot → Load policy…): this app sends the joint targets "
     "every control step (external mode); Esc stops"},
    {wire::MODE_GETUP, "Get up", Qt::Key_F11,
     "stand up from lying face down or face up (the motion chosen from the estimator's gravity; "
     "on its side: refused), then hold p0 (docs/falls.md)"},
    {wire::MODE_STOP, "STOP", Qt::Key_Escape, "hold where the robot is — Esc, from anywhere"},
};

const char* mode_text(int m) {
  switch (m) {
    case wire::MODE_STOP:
      return "stop";
    case wire::MODE_RELAX:
      return "relax";
    case wire::MODE_HOME:
      return "home";
    case wire::MODE_STAND:
      return "stand";
    case wire::MODE_POSTURE:
      return "posture";
    case wire::MODE_GAIT:
      return "walk (gait)";
    case wire::MODE_EXTERNAL:
      return "external (learned policy)";
    case wire::MODE_CALIBRATE:
      return "calibrate IMU";
    case wire::MODE_PROTECT:
      return "fall protection";
    case wire::MODE_GETUP:
      return "get up";
    default:
      break;
  }
  return "?";
}

QString key_text(Qt::Key k) { return QKeySequence(k).toString(QKeySequence::NativeText); }
}  // namespace

ModeController::ModeController(QWidget* window, Session* session, PolicyWalker* walker,
                               StatusBarController* status)
    : window_(window), session_(session), walker_(walker), status_(status) {
  box_ = new QGroupBox("Mode");
  auto* v = new QVBoxLayout(box_);
  make_buttons(v);
  make_calibrate(v);
  // the robot's mode and the supervisor's status line
  mode_lbl_ = new QLabel("–");
  status_lbl_ = new QLabel("–");
  status_lbl_->setWordWrap(true);
  auto* form = new QFormLayout();
  form->addRow("mode", mode_lbl_);
  form->addRow("supervisor", status_lbl_);
  v->addLayout(form);

  // the learned walk says how it goes and how it ended
  connect(walker_, &PolicyWalker::progress, this,
          [this](const QString& l) { status_->say(l, 12000); });
  connect(walker_, &PolicyWalker::finished, this, [this](const QString& summary, bool) {
    status_->say(summary, 20000);
    update_policy_label();
  });
  // STOP: Esc from any panel (an application-wide shortcut), and an application event filter
  // for the widgets that keep Esc for themselves (an open menu, a line edit's completer)
  auto* esc = new QShortcut(QKeySequence(Qt::Key_Escape), window_);
  esc->setContext(Qt::ApplicationShortcut);
  connect(esc, &QShortcut::activated, this, &ModeController::stop);
  qApp->installEventFilter(this);
  update_policy_label();
}

ModeController::~ModeController() { qApp->removeEventFilter(this); }

void ModeController::make_buttons(QVBoxLayout* v) {
  for (const ModeDef& d : kModes) {
    auto* b = new QPushButton(QString("%1   [%2]").arg(d.text, key_text(d.key)));
    b->setToolTip(d.tip);
    b->setFocusPolicy(Qt::TabFocus);
    if (d.mode == wire::MODE_STOP) {
      // STOP stands out: large and red
      b->setMinimumHeight(44);
      b->setStyleSheet(
          "QPushButton { background: #c62828; color: white; font-weight: bold; font-size: 15px; }");
      connect(b, &QPushButton::clicked, this, &ModeController::stop);
    } else {
      const wire::ModeKind m = d.mode;
      connect(b, &QPushButton::clicked, this, [this, m] { send_mode(m); });
    }
    buttons_[d.mode] = b;
    v->addWidget(b);
    if (d.mode == wire::MODE_EXTERNAL) make_learned(v);
  }
}

void ModeController::make_learned(QVBoxLayout* v) {
  // under the learned walk: the policy it walks, and Learn
  policy_lbl_ = new QLabel();
  policy_lbl_->setWordWrap(true);
  policy_lbl_->setStyleSheet("color: #555;");
  v->addWidget(policy_lbl_);
  learn_btn_ = new QPushButton(QString("Learn   [%1]").arg(key_text(kLearnKey)));
  learn_btn_->setToolTip(
      "the experiment panel's run: record, fit, check, learn, evaluate — on the panel's own "
      "simulated robot");
  learn_btn_->setFocusPolicy(Qt::TabFocus);
  connect(learn_btn_, &QPushButton::clicked, this, &ModeController::learn_requested);
  v->addWidget(learn_btn_);
}

void ModeController::make_calibrate(QVBoxLayout* v) {
  // the IMU calibration (a minute standing and tilting in place, then stand): deliberately
  // without a shortcut; STOP (Esc) aborts it
  auto* b = new QPushButton("Calibrate IMU");
  b->setToolTip(
      "gyro bias standing still (30 s), then the accelerometer bias over five static postures; "
      "the robot must be free to tilt and untouched. The resident applies and saves the result");
  b->setFocusPolicy(Qt::TabFocus);
  connect(b, &QPushButton::clicked, this, [this] { send_mode(wire::MODE_CALIBRATE); });
  buttons_[wire::MODE_CALIBRATE] = b;
  v->addWidget(b);
}

void ModeController::add_actions(QMenu* robot) {
  for (const ModeDef& d : kModes) {
    if (d.mode == wire::MODE_STOP) {
      // no shortcut of its own: the application-wide Esc fires it (two would be ambiguous)
      robot->addAction("STOP\tEsc", this, &ModeController::stop);
      continue;
    }
    const wire::ModeKind m = d.mode;
    QAction* a = robot->addAction(d.text, this, [this, m] { send_mode(m); });
    a->setShortcut(QKeySequence(d.key));
    a->setShortcutContext(Qt::ApplicationShortcut);
  }
  QAction* learn =
      robot->addAction("Learn (experiment panel)", this, &ModeController::learn_requested);
  learn->setShortcut(QKeySequence(kLearnKey));
  learn->setShortcutContext(Qt::ApplicationShortcut);
  robot->addAction("Load policy…", this, &ModeController::load_dialog);
}

void ModeController::send_mode(wire::ModeKind m) {
  if (m == wire::MODE_STOP) return stop();
  if (m == wire::MODE_EXTERNAL) return walk_learned();
  if (walker_->running() && session_->controller()) {
    // the walk ends before its next step and sends this mode as its last act
    walker_->stop(m);
    status_->say(QString("ending the learned walk, then %1").arg(mode_text(m)), 3000);
    return;
  }
  if (!session_->send_mode(m))
    status_->say(QString("%1: not the controller (take over to command)").arg(mode_text(m)), 4000);
  else
    status_->say(QString("sent: %1").arg(mode_text(m)), 2000);
}

void ModeController::stop() {
  // one Esc may reach the filter once per widget it propagates through: act once
  walker_->stop(wire::MODE_STOP);  // the learned walk sends no more targets
  const auto now = std::chrono::steady_clock::now();
  if (now - last_stop_ < std::chrono::milliseconds(200)) return;
  last_stop_ = now;
  const bool direct = session_->controller();
  session_->emergency_stop();
  status_->say(direct ? "STOP sent" : "STOP: taking the controller lease to stop the robot", 4000);
  if (!direct) emit lease_needed();
}

bool ModeController::eventFilter(QObject* obj, QEvent* e) {
  // Esc that a widget kept for itself (it accepted the shortcut override) still stops
  if (e->type() == QEvent::KeyPress && static_cast<QKeyEvent*>(e)->key() == Qt::Key_Escape &&
      obj->isWidgetType()) {
    auto* ke = static_cast<QKeyEvent*>(e);
    // a widget of the window, or of a dialog or menu it opened
    bool ours = false;
    for (QObject* o = obj; o && !ours; o = o->parent()) ours = o == window_;
    if (ours && !ke->isAutoRepeat() && ke->modifiers() == Qt::NoModifier) stop();
  }
  return QObject::eventFilter(obj, e);
}

bool ModeController::load_policy(const QString& path, QString* why) {
  if (!walker_->load(path, why)) {
    status_->say(QString("policy: %1").arg(why ? *why : QString()), 8000);
    return false;
  }
  update_policy_label();
  update_buttons();  // the learned walk's button needs a policy
  status_->say(QString("policy loaded: %1").arg(path), 4000);
  return true;
}

void ModeController::load_dialog() {
  const QString f =
      QFileDialog::getOpenFileName(window_, "Policy file", walker_->path(), "Policy (*.json)");
  if (f.isEmpty()) return;
  QString why;
  if (!load_policy(f, &why)) QMessageBox::critical(window_, "Invalid policy file", why);
}

void ModeController::update_policy_label() {
  if (!walker_->has_policy()) {
    policy_lbl_->setText("no policy loaded (Robot → Load policy…)");
    return;
  }
  const LearnedPolicy& lp = walker_->policy();
  policy_lbl_->setText(QString("policy: %1 (%2 state%3)%4")
                           .arg(QFileInfo(walker_->path()).fileName())
                           .arg(state_set_name(lp.policy.state))
                           .arg(lp.actor ? ", + learned actor" : "")
                           .arg(walker_->running() ? " — walking" : ""));
  policy_lbl_->setToolTip(walker_->path());
}

void ModeController::walk_learned() {
  if (!session_->controller()) {
    status_->say("walk (learned policy): not the controller (take over to command)", 4000);
    return;
  }
  QString why;
  if (!walker_->start(session_->shared_client(), &why)) {
    status_->say(QString("walk (learned policy): %1").arg(why), 6000);
    return;
  }
  status_->say(QString("walking with %1 (stand 1 s, then external mode)").arg(walker_->path()),
               4000);
  update_policy_label();
}

void ModeController::update_buttons() {
  // the robot's buttons need the lease; STOP never does
  const bool ctl = session_->controller();
  for (auto& [m, b] : buttons_)
    if (m != wire::MODE_STOP) b->setEnabled(ctl);
  buttons_[wire::MODE_EXTERNAL]->setEnabled(ctl && walker_->has_policy());
}

void ModeController::show_frame(const wire::StateFrame& f) {
  mode_lbl_->setText(mode_text(f.mode()));
  status_lbl_->setText(QString::fromStdString(f.status()));
  show_calibration(f);
  if (shown_mode_ != f.mode()) {
    // the robot's current mode is the highlighted button
    shown_mode_ = f.mode();
    for (auto& [m, b] : buttons_) {
      if (m == wire::MODE_STOP) continue;
      b->setStyleSheet(m == shown_mode_ ? "QPushButton { background: #a5d6a7; font-weight: bold; }"
                                        : "");
    }
  }
}

void ModeController::show_calibration(const wire::StateFrame& f) {
  // the calibration's end (the result, or why it failed) stays in the status bar a while;
  // what the robot reported when the window connected is not news
  const bool cal_end = f.has_calibration() && (f.calibration().state() == wire::CAL_DONE ||
                                               f.calibration().state() == wire::CAL_FAILED);
  const std::string cal_text = cal_end ? f.calibration().text() : std::string();
  if (!cal_seen_) {
    cal_seen_ = true;
    shown_cal_text_ = cal_text;
  } else if (cal_text != shown_cal_text_) {
    shown_cal_text_ = cal_text;
    if (!cal_text.empty()) status_->say(QString::fromStdString(cal_text), 20000);
  }
}

void ModeController::load_settings(const QSettings& s) {
  if (!s.contains("policy/file")) return;
  QString why;
  if (!walker_->load(s.value("policy/file").toString(), &why))
    status_->say(QString("the saved policy did not load: %1").arg(why), 8000);
  update_policy_label();
}

void ModeController::save_settings(QSettings& s) const {
  if (walker_->has_policy()) s.setValue("policy/file", walker_->path());
}

}  // namespace bipedlab::ui
