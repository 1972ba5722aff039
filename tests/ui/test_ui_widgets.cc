// The desktop app's widgets on Qt's offscreen platform (no GL: the 3D view is left out), each
// checked against what the embedded simulated robot does — seen by an independent observer.
#include <qcustomplot.h>

#include <QCheckBox>
#include <QComboBox>
#include <QDoubleSpinBox>
#include <QElapsedTimer>
#include <QLabel>
#include <QLineEdit>
#include <QPushButton>
#include <QSettings>
#include <QStatusBar>
#include <QTemporaryDir>
#include <QTimer>
#include <cmath>
#include <fstream>

#include "core/ax12.h"
#include "core/gait.h"
#include "core/motion.h"
#include "tests/ui/util.h"
#include "ui/gait_editor.h"
#include "ui/plot_panel.h"
#include "ui/servo_table.h"

using namespace bipedlab;
using bipedlab::test::Observer;
using bipedlab::test::wait_until;

namespace {
double max_abs_diff(const wire::StateFrame& f, const JointVector& q) {
  double m = 0;
  for (int i = 0; i < kNumJoints && i < f.targets_rad_size(); ++i)
    m = std::max(m, std::abs(f.targets_rad(i) - q[i]));
  return m;
}
JointVector targets(const wire::StateFrame& f) {
  JointVector q = JointVector::Zero();
  for (int i = 0; i < kNumJoints && i < f.targets_rad_size(); ++i) q[i] = f.targets_rad(i);
  return q;
}
// the gait is moving: targets change by more than 2° within 0.4 s
bool gait_moving(Observer& obs) {
  if (!obs.wait([](const wire::StateFrame& f) { return f.mode() == wire::MODE_GAIT; }, 10))
    return false;
  const JointVector a = targets(obs.last());
  QTest::qWait(400);
  obs.wait([](const wire::StateFrame&) { return true; }, 1);
  return max_abs_diff(obs.last(), a) > 2.0 * M_PI / 180.0;
}
}  // namespace

class WidgetTests : public QObject {
  Q_OBJECT

 private slots:
  void initTestCase() {
    QCoreApplication::setOrganizationName("BipedLab");
    QCoreApplication::setApplicationName("bipedlab-test");
  }

  // every mode button sends its command: the robot's state says so
  void modeButtons() {
    auto w = test::controller_window();
    QVERIFY2(w->session()->controller(), qPrintable(w->session()->message()));
    Observer obs(w->session()->embedded()->port());
    QVERIFY2(obs.ok(), obs.error().c_str());
    const RobotDescription& robot = w->session()->robot();
    const Gait gait = Gait::load(Gait::default_path(), robot);

    QTest::mouseClick(w->mode_button(wire::MODE_RELAX), Qt::LeftButton);
    QVERIFY(obs.wait(
        [](const wire::StateFrame& f) {
          if (f.mode() != wire::MODE_RELAX) return false;
          for (const auto& s : f.servos())
            if (s.torque_enabled()) return false;
          return true;  // torque off on all servos
        },
        15));

    QTest::mouseClick(w->mode_button(wire::MODE_HOME), Qt::LeftButton);
    QVERIFY(obs.wait(
        [](const wire::StateFrame& f) {
          return f.mode() == wire::MODE_HOME && max_abs_diff(f, JointVector::Zero()) < 1e-3;
        },
        15));

    QTest::mouseClick(w->mode_button(wire::MODE_STAND), Qt::LeftButton);
    const JointVector p0 = gait.postures[0];
    QVERIFY(obs.wait(
        [&](const wire::StateFrame& f) {
          return f.mode() == wire::MODE_STAND && max_abs_diff(f, p0) < 1e-3;
        },
        15));

    QTest::mouseClick(w->mode_button(wire::MODE_GAIT), Qt::LeftButton);
    QVERIFY(gait_moving(obs));

    QTest::mouseClick(w->mode_button(wire::MODE_STOP), Qt::LeftButton);
    QVERIFY(obs.wait([](const wire::StateFrame& f) { return f.mode() == wire::MODE_STOP; }, 10));
    // stop holds: the targets no longer move
    const JointVector held = targets(obs.last());
    QTest::qWait(500);
    obs.wait([](const wire::StateFrame&) { return true; }, 1);
    QVERIFY(max_abs_diff(obs.last(), held) < 1e-6);
    // the window shows the robot's mode
    QVERIFY(wait_until([&] { return w->latest().mode() == wire::MODE_STOP; }, 5));
  }

  // "Calibrate IMU" starts the robot's calibration procedure, its progress is the supervisor
  // line; STOP aborts it and the status bar says so
  void calibrateButton() {
    auto w = test::controller_window();
    QVERIFY2(w->session()->controller(), qPrintable(w->session()->message()));
    Observer obs(w->session()->embedded()->port());
    QVERIFY2(obs.ok(), obs.error().c_str());
    QTest::qWait(400);  // the window has looked at the robot's state once (5 Hz)
    QPushButton* b = w->mode_button(wire::MODE_CALIBRATE);
    QVERIFY(b);
    QVERIFY(b->text().startsWith("Calibrate IMU"));
    QTest::mouseClick(b, Qt::LeftButton);
    QVERIFY(obs.wait(
        [](const wire::StateFrame& f) {
          return f.mode() == wire::MODE_CALIBRATE && f.calibration().state() == wire::CAL_RUNNING &&
                 f.status().rfind("calibrate ", 0) == 0;
        },
        10));
    QVERIFY(wait_until([&] { return w->latest().mode() == wire::MODE_CALIBRATE; }, 5));
    QTest::mouseClick(w->mode_button(wire::MODE_STOP), Qt::LeftButton);
    QVERIFY(obs.wait(
        [](const wire::StateFrame& f) {
          return f.mode() == wire::MODE_STOP &&
                 f.calibration().text() == "calibration aborted: stop requested";
        },
        10));
    QVERIFY2(
        wait_until([&] { return w->statusBar()->currentMessage().contains("calibration aborted"); },
                   5),
        qPrintable(w->statusBar()->currentMessage() + " | " +
                   QString::fromStdString(w->latest().calibration().text())));
  }

  // F5..F8 are the mode buttons' shortcuts
  void keyboardShortcuts() {
    auto w = test::controller_window();
    QApplication::setActiveWindow(w.get());
    QVERIFY(QTest::qWaitForWindowActive(w.get()));
    Observer obs(w->session()->embedded()->port());
    QVERIFY(obs.ok());
    const std::pair<Qt::Key, wire::ModeKind> keys[] = {{Qt::Key_F5, wire::MODE_RELAX},
                                                       {Qt::Key_F6, wire::MODE_HOME},
                                                       {Qt::Key_F7, wire::MODE_STAND},
                                                       {Qt::Key_F11, wire::MODE_GETUP},
                                                       {Qt::Key_F8, wire::MODE_GAIT}};
    for (const auto& [key, mode] : keys) {
      // getup needs the estimator's gravity (refused without a valid estimate)
      if (key == Qt::Key_F11)
        QVERIFY(obs.wait([](const wire::StateFrame& f) { return f.estimate().valid(); }, 10));
      QTest::keyClick(w->servo_table(), key);
      const wire::ModeKind m = mode;
      QVERIFY2(obs.wait([m](const wire::StateFrame& f) { return f.mode() == m; }, 10),
               qPrintable(QString("key %1").arg(QKeySequence(key).toString())));
    }
  }

  // STOP on Esc while walking, whichever panel has the focus
  void stopDuringWalk() {
    auto w = test::controller_window();
    QApplication::setActiveWindow(w.get());
    QVERIFY(QTest::qWaitForWindowActive(w.get()));
    Observer obs(w->session()->embedded()->port());
    QVERIFY(obs.ok());
    QWidget* panels[] = {w->servo_table(), w->address_edit(), w->plots(), w->role_box()};
    for (QWidget* p : panels) {
      w->send_mode(wire::MODE_GAIT);
      QVERIFY(gait_moving(obs));
      p->setFocus();
      QTest::keyClick(p, Qt::Key_Escape);
      QVERIFY2(obs.wait([](const wire::StateFrame& f) { return f.mode() == wire::MODE_STOP; }, 10),
               p->metaObject()->className());
      QTest::qWait(300);  // past the double-press guard
    }
  }

  // a fault injected in the sim shows in the servo table, coloured
  void servoFault() {
    auto w = test::controller_window();
    ui::ServoTable* t = w->servo_table();
    const int joint = kLKnee;
    auto fault = [&](wire::SimFault::Kind k, unsigned bits) {
      wire::SimControl c;
      c.mutable_fault()->set_joint(joint);
      c.mutable_fault()->set_kind(k);
      c.mutable_fault()->set_bits(bits);
      QVERIFY(w->session()->send_sim_control(c));
    };
    fault(wire::SimFault::ERROR_BITS, ax12::kErrAngleLimit | ax12::kErrInputVoltage);
    QVERIFY(wait_until(
        [&] {
          const QString e = t->item(joint, ui::ServoTable::kErrors)->text();
          return e.contains("angle limit") && e.contains("input voltage") &&
                 t->warned(joint, ui::ServoTable::kErrors);
        },
        10));
    // the other rows stay clean
    QVERIFY(t->item(kRKnee, ui::ServoTable::kErrors)->text().isEmpty());
    QVERIFY(!t->warned(kRKnee, ui::ServoTable::kErrors));
    fault(wire::SimFault::SILENCE, 0);
    QVERIFY(wait_until(
        [&] { return t->item(joint, ui::ServoTable::kErrors)->text().contains("no answer"); }, 10));
    fault(wire::SimFault::NONE, 0);
    QVERIFY(wait_until(
        [&] {
          return t->item(joint, ui::ServoTable::kErrors)->text().isEmpty() &&
                 !t->warned(joint, ui::ServoTable::kErrors);
        },
        10));
    // the table's first columns: the ID from the robot description, the joint's name
    const Joint& j = w->session()->robot().joint(joint);
    QCOMPARE(t->item(joint, ui::ServoTable::kId)->text(), QString::number(j.id));
    QCOMPARE(t->item(joint, ui::ServoTable::kJoint)->text(), QString::fromStdString(j.name));
    QCOMPARE(t->rowCount(), kNumJoints);
  }

  // the torque checkbox sends a ServoWrite for its joint only
  void torqueCheckbox() {
    auto w = test::controller_window();
    Observer obs(w->session()->embedded()->port());
    QVERIFY(obs.ok());
    w->send_mode(wire::MODE_STAND);
    QVERIFY(obs.wait(
        [](const wire::StateFrame& f) {
          return f.mode() == wire::MODE_STAND && f.servos(kLElbow).torque_enabled();
        },
        10));
    QTableWidgetItem* it = w->servo_table()->item(kLElbow, ui::ServoTable::kTorque);
    it->setCheckState(Qt::Unchecked);  // as a click does
    QVERIFY(obs.wait(
        [](const wire::StateFrame& f) {
          return !f.servos(kLElbow).torque_enabled() && f.servos(kRElbow).torque_enabled();
        },
        10));
    it->setCheckState(Qt::Checked);
    QVERIFY(
        obs.wait([](const wire::StateFrame& f) { return f.servos(kLElbow).torque_enabled(); }, 10));
  }

  // the plots receive the stream; pause freezes them; the window sets the time span;
  // replots stay at ≤ 50 Hz while frames come at 100 Hz
  void plotsReceiveData() {
    auto w = test::controller_window();
    ui::PlotPanel* p = w->plots();
    QVERIFY(wait_until(
        [&] {
          return p->points("q/l_knee") > 100 && p->points("gyro/x") > 100 &&
                 p->points("accel/z") > 100 && p->points("touch/left") > 100;
        },
        20));
    QCOMPARE(p->points("nonexistent"), -1);
    // the x axis follows the robot's time
    QCPAxis* x = p->plot(0)->axisRect()->axis(QCPAxis::atBottom);
    QVERIFY(wait_until([&] { return std::abs(x->range().upper - w->latest().time()) < 0.5; }, 5));
    QVERIFY(std::abs(x->range().size() - p->window()) < 1e-9);
    p->set_window(10);
    QVERIFY(wait_until([&] { return std::abs(x->range().size() - 10.0) < 1e-9; }, 5));
    // pause: data keeps coming, the picture stays
    p->set_paused(true);
    QTest::qWait(100);
    const double upper = x->range().upper;
    const int n = p->points("q/l_knee");
    QTest::qWait(600);
    QCOMPARE(x->range().upper, upper);
    QVERIFY(p->points("q/l_knee") > n);
    p->set_paused(false);
    QVERIFY(wait_until([&] { return x->range().upper > upper + 0.3; }, 5));
    // series selection
    QVERIFY(!p->series_on("q/l_elbow"));
    p->set_series_on("q/l_elbow", true);
    QVERIFY(p->series_on("q/l_elbow"));
    QVERIFY(p->selected().contains("q/l_elbow"));
    p->set_series_on("q/l_knee", false);
    QVERIFY(!p->selected().contains("q/l_knee"));
    QVERIFY(p->points("q/l_knee") > 0);  // hidden series keep their data
    // coalesced: frames at ~100 Hz, replots at most one per 20 ms tick
    const long r0 = p->replots();
    const std::uint64_t f0 = w->stats().frames;
    QElapsedTimer el;
    el.start();
    QTest::qWait(2000);
    const double s = static_cast<double>(el.elapsed()) / 1000.0;
    const double replot_hz = static_cast<double>(p->replots() - r0) / s;
    const double frame_hz = static_cast<double>(w->stats().frames - f0) / s;
    qInfo("frames %.0f Hz, replots %.0f Hz", frame_hz, replot_hz);
    QVERIFY(frame_hz > 60);
    QVERIFY(replot_hz <= 52);
    QVERIFY(replot_hz > 5);
  }

  // the estimator's series fill as soon as frames carry a valid estimate (synthetic frames:
  // the plots do not care where they come from), truth beside them; none before
  void estimatePlots() {
    const RobotDescription robot = RobotDescription::load(RobotDescription::default_path());
    ui::PlotPanel p(robot);
    p.resize(800, 600);
    p.show();
    std::vector<wire::StateFrame> frames;
    for (int i = 0; i < 100; ++i) {
      wire::StateFrame f;
      f.set_cycle(static_cast<std::uint64_t>(i));
      f.set_time(0.01 * i);
      frames.push_back(f);
    }
    p.append(frames);
    QCOMPARE(p.points("gravity/z"), 0);
    QCOMPARE(p.points("phase"), 0);
    for (auto& f : frames) {
      f.set_time(f.time() + 1.0);
      auto* e = f.mutable_estimate();
      e->set_valid(true);
      e->mutable_gravity_imu()->set_z(-9.7);
      e->mutable_gravity_km()->set_z(-9.8);
      e->mutable_gravity()->set_z(-9.81);
      e->mutable_velocity()->set_x(0.02);
      e->set_phase(0.5);
      f.mutable_truth()->mutable_gravity_imu()->set_z(-9.81);
    }
    p.append(frames);
    for (const char* k :
         {"gravity_imu/z", "gravity_km/z", "gravity/z", "velocity_imu/x", "velocity_km/x",
          "velocity/x", "gravity_truth/z", "velocity_truth/x", "phase"})
      QVERIFY2(p.points(k) == 100, k);
    p.show_page(3);  // gravity
    p.refresh();
    QVERIFY(p.replots() > 0);
  }

  // an unreachable robot: a clear message, retrying, and the window keeps ticking
  void unreachableRobot() {
    auto w = test::make_window(false);
    // the GUI thread's responsiveness: the largest gap between 20 ms timer shots
    QElapsedTimer el;
    el.start();
    qint64 last = 0, worst = 0;
    QTimer probe;
    QObject::connect(&probe, &QTimer::timeout, [&] {
      worst = std::max(worst, el.elapsed() - last);
      last = el.elapsed();
    });
    probe.start(20);
    w->address_edit()->setText("127.0.0.1:1");
    w->connect_robot();
    QVERIFY(wait_until(
        [&] {
          return w->session()->link() == ui::Link::kRetrying &&
                 w->session()->message().contains("cannot reach");
        },
        20));
    QVERIFY(wait_until([&] { return w->session()->reconnects() >= 2; }, 20));
    qInfo("message: %s; worst GUI gap %lld ms", qPrintable(w->session()->message()), worst);
    QVERIFY(w->link_label()->text().contains("reconnecting"));
    QVERIFY(worst < 1000);  // never frozen (generous: slow machines)
    QVERIFY(!w->have_frame());
    // a malformed address and a missing key file are refused at once, with the reason
    w->address_edit()->setText("nohost");
    w->connect_robot();
    QCOMPARE(w->session()->link(), ui::Link::kFailed);
    QVERIFY(w->session()->message().contains("expected HOST:PORT"));
    w->address_edit()->setText("");
    w->key_edit()->setText("/nonexistent/key");
    w->connect_robot();
    QCOMPARE(w->session()->link(), ui::Link::kFailed);
    QVERIFY(w->session()->message().contains("/nonexistent/key"));
  }

  // a robot with another key refuses us: said so, and no retrying
  void refusedKey() {
    EmbeddedRobot other(net::random_bytes(32), false);
    auto w = test::make_window(true, false, "127.0.0.1:" + std::to_string(other.port()));
    QVERIFY(wait_until([&] { return w->session()->link() == ui::Link::kFailed; }, 20));
    qInfo("message: %s", qPrintable(w->session()->message()));
    QVERIFY(w->session()->message().contains("authentication failed"));
    QVERIFY(w->session()->message().contains("key file"));
    QVERIFY(!w->have_frame());
  }

  // the robot goes away: the data turns stale, the client reconnects when it is back
  void lostConnection() {
    const std::string key = test::test_key();
    auto robot = std::make_unique<EmbeddedRobot>(key, false);
    const std::uint16_t port = robot->port();
    auto w = test::make_window(true, false, "127.0.0.1:" + std::to_string(port));
    QVERIFY(wait_until([&] { return w->session()->controller() && w->have_frame(); }, 30));
    QVERIFY(wait_until([&] { return !w->stale(); }, 5));
    robot.reset();  // gone
    QVERIFY(wait_until([&] { return w->stale() && w->servo_table()->stale(); }, 10));
    QVERIFY(wait_until(
        [&] {
          return w->session()->link() == ui::Link::kRetrying &&
                 w->session()->message().contains("connection lost");
        },
        15));
    qInfo("message: %s", qPrintable(w->session()->message()));
    robot = std::make_unique<EmbeddedRobot>(key, false, 1, port);  // back on the same port
    QVERIFY(wait_until([&] { return w->session()->link() == ui::Link::kLive && !w->stale(); }, 30));
    QVERIFY(!w->servo_table()->stale());
    QVERIFY(w->session()->controller());
  }

  // a second window as observer cannot command; take over moves the lease; STOP from the
  // window that lost it takes the lease back and stops the robot
  void observerAndTakeOver() {
    auto w1 = test::controller_window();
    const std::uint16_t port = w1->session()->embedded()->port();
    auto w2 = test::make_window(false, false, "127.0.0.1:" + std::to_string(port));
    w2->role_box()->setCurrentIndex(1);  // observer
    w2->connect_robot();
    QVERIFY(wait_until([&] { return w2->session()->link() == ui::Link::kLive && w2->have_frame(); },
                       30));
    QVERIFY(!w2->session()->controller());
    QVERIFY(!w2->mode_button(wire::MODE_GAIT)->isEnabled());
    QVERIFY(w2->mode_button(wire::MODE_STOP)->isEnabled());
    // asking for the lease while it is held, without take over: refused, with the reason
    w2->role_box()->setCurrentIndex(0);
    w2->take_over_box()->setChecked(false);
    w2->connect_robot();
    QVERIFY(wait_until([&] { return w2->session()->link() == ui::Link::kFailed; }, 20));
    QVERIFY(w2->session()->message().contains("lease"));
    QVERIFY(w1->session()->controller());
    // take over
    w1->send_mode(wire::MODE_GAIT);
    Observer obs(port);
    QVERIFY(obs.ok());
    QVERIFY(gait_moving(obs));
    w2->role_box()->setCurrentIndex(0);
    w2->take_over_box()->setChecked(true);
    w2->connect_robot();
    QVERIFY(wait_until([&] { return w2->session()->controller(); }, 20));
    QVERIFY(wait_until(
        [&] { return !w1->session()->controller() && w1->session()->message().contains("took"); },
        10));
    QVERIFY(!w1->mode_button(wire::MODE_GAIT)->isEnabled());
    // STOP on the window that lost the lease: takes it back and stops
    w2->send_mode(wire::MODE_GAIT);
    QVERIFY(gait_moving(obs));
    QTest::mouseClick(w1->mode_button(wire::MODE_STOP), Qt::LeftButton);
    QVERIFY(obs.wait([](const wire::StateFrame& f) { return f.mode() == wire::MODE_STOP; }, 20));
    QVERIFY(wait_until([&] { return w1->session()->controller(); }, 10));
  }

  // the gait editor: mirror, files (an invalid one named), send a posture, upload a gait
  void gaitEditor() {
    auto w = test::controller_window();
    ui::GaitEditor* ed = w->gait_editor();
    const RobotDescription& robot = w->session()->robot();
    const Gait initial = Gait::load(Gait::default_path(), robot);
    // the initial gait's p3, p4 are the mirror images of p1, p2
    QVERIFY((mirror_joints(initial.postures[1]) - initial.postures[3]).norm() < 1e-9);
    QVERIFY((mirror_joints(initial.postures[2]) - initial.postures[4]).norm() < 1e-9);
    QVERIFY((mirror_joints(mirror_joints(initial.postures[1])) - initial.postures[1]).norm() <
            1e-12);
    // an invalid file: refused, the error names the field
    QTemporaryDir dir;
    const QString bad = dir.filePath("bad.json");
    {
      std::ofstream f(bad.toStdString());
      f << R"({"format": "bipedlab-gait", "version": 1, "name": "x", "intervals": 20,
              "interval_s": 0.03, "postures_deg": {"p0": {"l_knee": 200}, "p1": {}, "p2": {},
              "p3": {}, "p4": {}}})";
    }
    QString why;
    QVERIFY(!ed->load_file(bad, &why));
    qInfo("invalid gait: %s", qPrintable(why));
    QVERIFY(why.contains("l_knee"));
    QVERIFY(why.contains("limits"));
    // save and load back
    JointVector q2 = ed->posture(2);
    q2[kLElbow] = 20.0 * M_PI / 180.0;
    ed->set_posture(2, q2);
    const QString good = dir.filePath("edited.json");
    QVERIFY(ed->save_file(good, &why));
    QVERIFY(ed->load_file(Gait::default_path().c_str(), &why));
    QVERIFY(std::abs(ed->posture(2)[kLElbow]) < 1e-9);
    QVERIFY2(ed->load_file(good, &why), qPrintable(why));
    QVERIFY(std::abs(ed->posture(2)[kLElbow] - q2[kLElbow]) < 1e-3);
    // send the edited posture: the robot goes to posture mode, towards it
    Observer obs(w->session()->embedded()->port());
    QVERIFY(obs.ok());
    ed->set_current(2);
    QPushButton* send = nullptr;
    for (auto* b : ed->findChildren<QPushButton*>())
      if (b->text() == "Send posture") send = b;
    QVERIFY(send);
    QTest::mouseClick(send, Qt::LeftButton);
    const JointVector target = ed->posture(2);
    QVERIFY(obs.wait(
        [&](const wire::StateFrame& f) {
          return f.mode() == wire::MODE_POSTURE && max_abs_diff(f, target) < 1e-3;
        },
        15));
    // capture the measured posture into p1
    QTest::qWait(1500);  // let the servos get there
    ed->set_current(1);
    for (auto* b : ed->findChildren<QPushButton*>())
      if (b->text() == "Capture") QTest::mouseClick(b, Qt::LeftButton);
    QVERIFY((ed->posture(1) - target).cwiseAbs().maxCoeff() < 4.0 * M_PI / 180.0);
    // upload a gait with the elbows at 30° and walk it
    QVERIFY(ed->load_file(Gait::default_path().c_str(), &why));
    for (int k = 0; k <= Gait::kPostures; ++k) {
      JointVector q = ed->posture(k);
      q[kLElbow] = 30.0 * M_PI / 180.0;
      ed->set_posture(k, q);
    }
    for (auto* b : ed->findChildren<QPushButton*>())
      if (b->text() == "Upload gait") QTest::mouseClick(b, Qt::LeftButton);
    QTest::qWait(200);
    QTest::mouseClick(w->mode_button(wire::MODE_GAIT), Qt::LeftButton);
    QVERIFY(obs.wait(
        [](const wire::StateFrame& f) {
          return f.mode() == wire::MODE_GAIT &&
                 std::abs(f.targets_rad(kLElbow) - 30.0 * M_PI / 180.0) < 1e-3;
        },
        15));
    w->stop();
  }

  // the gait editor on a motion: getup_front.json loaded, one joint of one posture and one
  // posture's duration edited through the widgets, saved: Motion::load reads exactly those
  // edits, everything else as in the shipped file; bad motion files are refused, named
  void motionEditor() {
    const RobotDescription robot = RobotDescription::load(RobotDescription::default_path());
    const std::string front = Motion::resource("getup_front");
    const Motion shipped = Motion::load(front, robot);
    ui::GaitEditor ed(robot);
    QString why;
    QVERIFY2(ed.load_file(QString::fromStdString(front), &why), qPrintable(why));
    QVERIFY(ed.motion().has_value());
    QCOMPARE(ed.count(), static_cast<int>(shipped.segments.size()));
    auto* which = ed.findChild<QComboBox*>();
    auto* knee = ed.findChild<QDoubleSpinBox*>("deg/l_knee");
    auto* duration = ed.findChild<QDoubleSpinBox*>("duration");
    QVERIFY(which && knee && duration);
    QVERIFY(duration->isVisibleTo(&ed));
    QPushButton* upload = nullptr;
    for (auto* b : ed.findChildren<QPushButton*>())
      if (b->text() == "Upload gait") upload = b;
    QVERIFY(upload && !upload->isVisibleTo(&ed));
    // posture 2 (the arms' sweep; the "hold" after it lists no joint): the left knee 0° → 20.5°
    which->setCurrentIndex(2);
    QCOMPARE(knee->value(), 0.0);
    knee->setValue(20.5);
    // posture 5: 0.41 s → 0.55 s
    which->setCurrentIndex(5);
    QCOMPARE(duration->value(), 0.41);
    duration->setValue(0.55);
    QTemporaryDir dir;
    const QString saved = dir.filePath("edited.json");
    QVERIFY2(ed.save_file(saved, &why), qPrintable(why));

    const Motion m = Motion::load(saved.toStdString(), robot);
    QCOMPARE(m.name, shipped.name);
    QCOMPARE(m.comment, shipped.comment);
    QCOMPARE(m.segments.size(), shipped.segments.size());
    QVERIFY(std::abs(m.segments[2].q[kLKnee] - 20.5 * M_PI / 180.0) < 1e-12);
    QVERIFY(m.segments[5].duration_s == 0.55);
    // the rest exactly as shipped (QCOMPARE of doubles would be fuzzy)
    for (std::size_t k = 0; k < m.segments.size(); ++k) {
      QCOMPARE(m.segments[k].comment, shipped.segments[k].comment);
      if (k != 5) QVERIFY(m.segments[k].duration_s == shipped.segments[k].duration_s);
      for (int i = 0; i < kNumJoints; ++i)
        if (k != 2 || i != kLKnee)
          QVERIFY2(m.segments[k].q[i] == shipped.segments[k].q[i],
                   qPrintable(QString("posture %1, joint %2").arg(k).arg(i)));
    }

    // bad files: refused with a one-line error naming the field; the edited motion stays
    const QString bad = dir.filePath("bad.json");
    const auto refused = [&](const char* text, const char* named) {
      std::ofstream(bad.toStdString()) << text;
      QString e;
      if (ed.load_file(bad, &e)) return false;
      qInfo("refused: %s", qPrintable(e));
      return e.contains(named) && !e.contains('\n');
    };
    QVERIFY(refused(R"({"format": "bipedlab-motion", "version": 1, "name": "x",
                        "postures": [{"duration_s": 0.5, "joints_deg": {"l_knee": 200}}]})",
                    "postures[0].joints_deg.l_knee"));
    QVERIFY(refused(R"({"format": "bipedlab-motion", "version": 1, "name": "x",
                        "postures": [{"duration_s": 0, "joints_deg": {}}]})",
                    "postures[0].duration_s"));
    QVERIFY(refused(R"({"format": "bipedlab-dance", "version": 1})", "format"));
    QVERIFY(refused("{not json", "bad.json"));
    QVERIFY(ed.motion().has_value());
    QCOMPARE(ed.motion()->segments[5].duration_s, 0.55);
    // a gait file: back to the gait (five postures, no duration)
    QVERIFY2(ed.load_file(QString::fromStdString(Gait::default_path()), &why), qPrintable(why));
    QVERIFY(!ed.motion().has_value());
    QCOMPARE(ed.count(), Gait::kPostures + 1);
    QVERIFY(!duration->isVisibleTo(&ed));
    QVERIFY(upload->isVisibleTo(&ed));
  }

  // preferences and the layout come back in the next session
  void preferencesPersist() {
    QSettings().clear();
    ui::WindowOptions o;
    o.autoconnect = false;
    o.view3d = false;
    {
      ui::MainWindow w(o);
      w.show();
      QVERIFY(QTest::qWaitForWindowExposed(&w));
      w.resize(1234, 777);
      w.address_edit()->setText("10.1.2.3:7450");
      w.key_edit()->setText("/tmp/some.key");
      w.role_box()->setCurrentIndex(1);
      w.plots()->set_window(45);
      w.plots()->set_selected({"q/l_knee", "gyro/z", "gravity_km/x"});
      QTest::qWait(100);
      w.close();
    }
    ui::MainWindow w(o);
    QCOMPARE(w.address_edit()->text(), QString("10.1.2.3:7450"));
    QCOMPARE(w.key_edit()->text(), QString("/tmp/some.key"));
    QCOMPARE(w.role_box()->currentIndex(), 1);
    QCOMPARE(w.plots()->window(), 45);
    QStringList sel = w.plots()->selected();
    sel.sort();
    QCOMPARE(sel, QStringList({"gravity_km/x", "gyro/z", "q/l_knee"}));
    QCOMPARE(w.size(), QSize(1234, 777));
  }
};

QTEST_MAIN(WidgetTests)
#include "test_ui_widgets.moc"
