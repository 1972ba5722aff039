// Recording and replay in the desktop app: the window records its live session (the frames the
// client receives, the commands it sends) into a session log that rec's reader reads back; a
// log opened in replay mode drives the plots and the 3D view from its frames at the scrub
// bar's position; a log cut short opens to its last valid record and says where it stops; a
// file that is not a log is refused with a clear message.
#include <sys/resource.h>

#include <QAction>
#include <QLabel>
#include <QListWidget>
#include <QPushButton>
#include <QSlider>
#include <QStatusBar>
#include <QTemporaryDir>
#include <QToolButton>
#include <cmath>
#include <csignal>
#include <filesystem>
#include <fstream>

#include "jobs/control_link.h"
#include "jobs/embedded_robot.h"
#include "jobs/recording_link.h"
#include "rec/session_log.h"
#include "rec/session_recorder.h"
#include "tests/ui/util.h"
#include "ui/plot_panel.h"
#include "ui/recording.h"
#include "ui/replay_log.h"
#include "ui/replay_panel.h"
#include "ui/robot_view.h"

using namespace bipedlab;
using bipedlab::test::wait_until;

namespace {
constexpr double kDeg = 180.0 / M_PI;

// everything rec's reader finds in a log
struct ReadBack {
  std::vector<wire::StateFrame> frames;
  std::vector<wire::ModeKind> modes_sent;
  std::vector<std::string> mode_changes_to;
  int server_infos = 0, notes = 0;
  rec::LogStop stop;
  nlohmann::json header;
};
ReadBack read_back(const std::string& path) {
  ReadBack out;
  rec::LogReader r(path);
  out.header = r.header().info;
  rec::LogRecord rec;
  while (r.next(rec)) {
    if (rec.kind() == rec::RecordType::kState) {
      wire::StateFrame f;
      if (f.ParseFromString(rec.payload)) out.frames.push_back(f);
    } else if (rec.kind() == rec::RecordType::kModeCommand) {
      wire::ModeCommand m;
      if (m.ParseFromString(rec.payload)) out.modes_sent.push_back(m.mode());
    } else if (rec.kind() == rec::RecordType::kModeChange) {
      out.mode_changes_to.push_back(nlohmann::json::parse(rec.payload)["to"].get<std::string>());
    } else if (rec.kind() == rec::RecordType::kServerInfo) {
      ++out.server_infos;
    } else if (rec.kind() == rec::RecordType::kNote) {
      ++out.notes;
    }
  }
  out.stop = r.stop();
  return out;
}

// a log of the embedded robot in lockstep (seeded): 50 steps standing, then the gait; an
// episode from step 100 to 250
std::string record_lockstep(const QString& dir) {
  const std::string path = (dir + "/lockstep.blog").toStdString();
  const std::string key = test::test_key();
  EmbeddedRobot robot(key, true, 2);
  net::ClientOptions o;
  o.key = key;
  o.port = robot.port();
  rec::SessionInfo info = rec::SessionInfo::for_robot(robot.robot(), "test_ui_replay");
  info.source = "embedded sim (lockstep, seed 2)";
  info.meta = {{"test", "replayScrub"}};
  rec::SessionRecorder recorder(path, info);
  RecordingLink link(connect_link(o, true), recorder);
  std::string why;
  wire::StateFrame f;
  if (!link.send_mode(wire::MODE_STAND, &why)) qWarning("stand: %s", why.c_str());
  for (int k = 0; k < 300; ++k) {
    if (k == 50 && !link.send_mode(wire::MODE_GAIT, &why)) qWarning("gait: %s", why.c_str());
    if (k == 100 || k == 250) {
      rec::EpisodeMarker m;
      m.event = k == 100 ? rec::EpisodeMarker::Event::kStart : rec::EpisodeMarker::Event::kEnd;
      m.episode = 1;
      if (k == 250) {
        m.reward = 1.5;
        m.steps = 150;
      }
      recorder.episode(m);
    }
    if (!link.step(nullptr, f, &why)) {
      qWarning("step %d: %s", k, why.c_str());
      break;
    }
  }
  recorder.close();
  return path;
}

// a synthetic log (no robot): n frames at 100 Hz whose joint angles encode the frame number
std::string synthetic_log(const QString& dir, int n) {
  const std::string path = (dir + "/synthetic.blog").toStdString();
  const RobotDescription robot = RobotDescription::load(RobotDescription::default_path());
  rec::SessionRecorder r(path, rec::SessionInfo::for_robot(robot, "test_ui_replay"));
  for (int k = 0; k < n; ++k) {
    wire::StateFrame f;
    f.set_time(0.01 * k);
    f.set_cycle(static_cast<std::uint64_t>(k + 1));
    f.set_mode(k < n / 2 ? wire::MODE_STAND : wire::MODE_GAIT);
    for (int i = 0; i < kNumJoints; ++i) {
      auto* s = f.add_servos();
      s->set_angle_rad(0.01 * i + 0.001 * k);
      s->set_responding(true);
    }
    r.state(f);
  }
  r.close();
  return path;
}

// the window shows frame f: the plots' newest joint-angle points and the 3D view's pose
void expect_shows(ui::MainWindow& w, const wire::StateFrame& f) {
  for (int i : {kLKnee, kRHipPitch, kLAnkleRoll}) {
    const QString key = "q/" + QString::fromStdString(w.session()->robot().joint(i).name);
    double t = 0, v = 0;
    QVERIFY2(w.plots()->last_point(key, &t, &v), qPrintable(key));
    QCOMPARE(t, f.time());
    QVERIFY2(std::fabs(v - f.servos(i).angle_rad() * kDeg) < 1e-9, qPrintable(key));
  }
  if (w.view()) {
    const JointVector& q = w.view()->scene().q();
    for (int i = 0; i < kNumJoints; ++i) QCOMPARE(q[i], f.servos(i).angle_rad());
  }
  QCOMPARE(w.latest().cycle(), f.cycle());
}
}  // namespace

class ReplayTests : public QObject {
  Q_OBJECT

 private slots:
  void initTestCase() {
    QCoreApplication::setOrganizationName("BipedLab");
    QCoreApplication::setApplicationName("bipedlab-test");
  }

  // ~1 s of the live embedded sim recorded from the window: frames, the mode sent, the mode
  // change; a write failure mid-recording (a file size limit, as a full disk) is said at once
  // and stops the recording, the log reading back to its last whole record; closing the window
  // closes the log cleanly
  void recordFromApp() {
    QTemporaryDir dir;
    auto w = test::controller_window();
    QVERIFY2(w->session()->controller(), qPrintable(w->session()->message()));
    const QString path = dir.filePath("app.blog");
    QString why;
    QVERIFY2(w->start_recording(path, &why), qPrintable(why));
    QVERIFY(w->recording());
    QVERIFY(!w->start_recording(dir.filePath("again.blog"), &why));  // one at a time
    const double t0 = w->latest().time();
    QTest::mouseClick(w->mode_button(wire::MODE_STAND), Qt::LeftButton);
    QVERIFY(wait_until([&] { return w->latest().mode() == wire::MODE_STAND; }, 10));
    QVERIFY(wait_until([&] { return w->latest().time() > t0 + 1.0; }, 10));
    QTest::qWait(250);  // the indicator is refreshed at 5 Hz
    QVERIFY(w->recording_label()->isVisible());
    const QString ind = w->recording_label()->text();
    QVERIFY2(ind.contains("REC 00:00:0") && ind.contains("records") && ind.contains("kB"),
             qPrintable(ind));
    QVERIFY(w->record_action()->isChecked());
    QVERIFY(w->record_button()->text().contains("Stop recording"));
    QVERIFY(w->stop_recording());
    QVERIFY(!w->recording());
    QVERIFY(!w->recording_label()->isVisible());

    const ReadBack rb = read_back(path.toStdString());
    QVERIFY2(rb.stop.clean, rb.stop.why.c_str());
    QCOMPARE(QString::fromStdString(rb.header["program"].get<std::string>()),
             QString("bipedlab (desktop app)"));
    QVERIFY2(rb.frames.size() >= 60, qPrintable(QString::number(rb.frames.size())));
    QVERIFY(rb.frames.back().time() - rb.frames.front().time() > 0.9);
    for (std::size_t i = 1; i < rb.frames.size(); ++i)
      QVERIFY(rb.frames[i].cycle() > rb.frames[i - 1].cycle());
    QVERIFY(std::find(rb.modes_sent.begin(), rb.modes_sent.end(), wire::MODE_STAND) !=
            rb.modes_sent.end());
    QVERIFY(std::find(rb.mode_changes_to.begin(), rb.mode_changes_to.end(), "stand") !=
            rb.mode_changes_to.end());
    QCOMPARE(rb.server_infos, 1);
    QCOMPARE(rb.notes, 2);  // started, stopped

    // a write failure: the recording stops at once with the reason, the log stays readable
    const QString full = dir.filePath("full.blog");
    QVERIFY2(w->start_recording(full, &why), qPrintable(why));
    struct rlimit old {};
    QCOMPARE(::getrlimit(RLIMIT_FSIZE, &old), 0);
    auto* old_handler = ::signal(SIGXFSZ, SIG_IGN);
    struct rlimit lim = old;
    lim.rlim_cur = static_cast<rlim_t>(std::filesystem::file_size(full.toStdString()) + 30000);
    QCOMPARE(::setrlimit(RLIMIT_FSIZE, &lim), 0);
    const bool failed = wait_until([&] { return !w->recording(); }, 10);
    ::setrlimit(RLIMIT_FSIZE, &old);
    ::signal(SIGXFSZ, old_handler);
    QVERIFY(failed);
    QVERIFY2(
        w->recording_error().contains("cannot write") && w->recording_error().contains("full.blog"),
        qPrintable(w->recording_error()));
    QVERIFY2(w->last_dialog().startsWith("Recording stopped"), qPrintable(w->last_dialog()));
    QVERIFY(w->statusBar()->currentMessage().contains("recording stopped"));
    const ReadBack partial = read_back(full.toStdString());
    QVERIFY(partial.frames.size() > 5);

    // closing the window closes the log cleanly
    const QString last = dir.filePath("closed.blog");
    QVERIFY2(w->start_recording(last, &why), qPrintable(why));
    QTest::qWait(200);
    w.reset();
    const ReadBack closed = read_back(last.toStdString());
    QVERIFY2(closed.stop.clean, closed.stop.why.c_str());
    QVERIFY(!closed.frames.empty());
    QCOMPARE(closed.notes, 2);
  }

  // the learned walk's link (CommandRecordingLink, on the embedded lockstep robot here): the
  // modes and external targets it sends go into the running recording, with the links' expiry
  // (the last frame's time + 0.1 s); none while no recording runs; frames are left to the client
  void commandRecordingLink() {
    QTemporaryDir dir;
    const std::string path = dir.filePath("targets.blog").toStdString();
    const std::string key = test::test_key();
    EmbeddedRobot robot(key, true, 2);
    net::ClientOptions o;
    o.key = key;
    o.port = robot.port();
    auto slot = std::make_shared<ui::RecorderSlot>();
    ui::CommandRecordingLink link(connect_link(o, true), slot);
    std::string why;
    wire::StateFrame f;
    JointVector q = JointVector::Zero();
    QVERIFY2(link.send_mode(wire::MODE_EXTERNAL, &why), why.c_str());  // not recorded: no log
    QVERIFY2(link.step(&q, f, &why), why.c_str());
    auto rec = std::make_shared<rec::SessionRecorder>(
        path, rec::SessionInfo::for_robot(robot.robot(), "test"));
    slot->set(rec);
    double last = 0.0;
    for (int k = 0; k < 5; ++k) {
      q[kLShoulderPitch] = 0.01 * (k + 1);
      last = f.time();
      QVERIFY2(link.step(&q, f, &why), why.c_str());
    }
    QVERIFY2(link.send_mode(wire::MODE_STOP, &why), why.c_str());
    slot->set(nullptr);
    QVERIFY2(link.step(&q, f, &why), why.c_str());  // not recorded any more
    QVERIFY(rec->close());
    rec::LogReader r(path);
    rec::LogRecord x;
    int targets = 0, modes = 0, frames = 0;
    wire::JointTargets t;
    while (r.next(x)) {
      if (x.kind() == rec::RecordType::kJointTargets) {
        QVERIFY(t.ParseFromString(x.payload));
        ++targets;
        QCOMPARE(t.q_rad_size(), kNumJoints);
        QCOMPARE(t.q_rad(kLShoulderPitch), 0.01 * targets);
      }
      if (x.kind() == rec::RecordType::kModeCommand) {
        wire::ModeCommand m;
        QVERIFY(m.ParseFromString(x.payload));
        QCOMPARE(m.mode(), wire::MODE_STOP);
        ++modes;
      }
      frames += x.kind() == rec::RecordType::kState;
    }
    QCOMPARE(targets, 5);
    QCOMPARE(modes, 1);
    QCOMPARE(frames, 0);
    QVERIFY(std::fabs(t.expiry() - (last + 0.1)) < 1e-9);
  }

  // a log that cannot be created: refused at once, naming the file
  void recordUnwritable() {
    auto w = test::make_window(false);
    QString why;
    QVERIFY(!w->start_recording("/nonexistent-dir/x.blog", &why));
    QVERIFY2(why.contains("/nonexistent-dir/x.blog"), qPrintable(why));
    QVERIFY(!w->recording());
    QVERIFY(!w->recording_label()->isVisible());
  }

  // the scrub bar drives the plots and the 3D view together from the log's frames (under xvfb:
  // the 3D view is there); step, play, markers, re-run estimator
  void replayScrub() {
    QTemporaryDir dir;
    const std::string path = record_lockstep(dir.path());
    const ReadBack rb = read_back(path);
    QCOMPARE(rb.frames.size(), std::size_t(300));
    auto w = test::make_window(false, true);
    QString why;
    QVERIFY2(w->open_replay(QString::fromStdString(path), &why), qPrintable(why));
    QVERIFY(w->replaying());
    QVERIFY(w->session()->link() == ui::Link::kOff);  // no live connection
    ui::ReplayPanel* p = w->replay_panel();
    QVERIFY(p->scrub_bar()->isVisible());
    QCOMPARE(p->log()->frames(), std::size_t(300));
    const QString head = p->header_label()->text();
    QVERIFY2(head.contains("bioloid") && head.contains("embedded sim (lockstep, seed 2)") &&
                 head.contains("replayScrub"),
             qPrintable(head));
    QVERIFY(p->stop_message().isEmpty());
    if (w->view() == nullptr) qWarning("no 3D view: only the plots are checked");

    // the slider at 2.0 s: the frame of robot time 2.0 s (lockstep: 0.01 s per frame)
    const double t_first = rb.frames.front().time();
    p->slider()->setValue(2000);
    QCOMPARE(p->position(), 2.0);
    const std::size_t i = p->index();
    QVERIFY(std::fabs(rb.frames[i].time() - t_first - 2.0) < 0.0051);
    expect_shows(*w, rb.frames[i]);
    QVERIFY2(p->at_text().contains("gait"), qPrintable(p->at_text()));
    // a jump back into the standing part
    p->seek(0.25);
    expect_shows(*w, rb.frames[p->index()]);
    QVERIFY2(p->at_text().contains("stand"), qPrintable(p->at_text()));
    const std::size_t j = p->index();
    QToolButton* fwd = nullptr;
    for (QToolButton* b : p->scrub_bar()->findChildren<QToolButton*>())
      if (b->toolTip() == "one frame forward") fwd = b;
    QVERIFY(fwd);
    QTest::mouseClick(fwd, Qt::LeftButton);
    QCOMPARE(p->index(), j + 1);
    expect_shows(*w, rb.frames[j + 1]);
    p->step(-1);
    QCOMPARE(p->index(), j);
    expect_shows(*w, rb.frames[j]);

    // the episode markers: a click jumps to the end marker (the frame before it: step 249)
    QListWidget* ml = p->marker_list();
    QCOMPARE(ml->count(), 2);
    QVERIFY(ml->item(1)->text().contains("episode 1 end"));
    ml->scrollToItem(ml->item(1));
    QTest::mouseClick(ml->viewport(), Qt::LeftButton, {}, ml->visualItemRect(ml->item(1)).center());
    QCOMPARE(p->index(), std::size_t(249));
    expect_shows(*w, rb.frames[249]);

    // play at 4x from 0.5 s: the position moves on and the window follows
    p->seek(0.5);
    p->set_speed(4.0);
    p->set_playing(true);
    QVERIFY(wait_until([&] { return p->position() > 1.5; }, 10));
    p->set_playing(false);
    // (past 1.5 s: the frame at or before the position; 150 itself when it stopped just past)
    QVERIFY2(p->index() >= 140, qPrintable(QString::number(p->index())));
    QTest::qWait(50);
    expect_shows(*w, rb.frames[p->index()]);

    // re-run estimator: the re-estimated series over the recorded ones — identical here (the
    // log starts at the robot's first step)
    QTest::mouseClick(p->reestimate_button(), Qt::LeftButton);
    QVERIFY(wait_until([&] { return p->reestimated() != nullptr; }, 20));
    QVERIFY2(p->reestimate_text().contains("identical"), qPrintable(p->reestimate_text()));
    QVERIFY(w->plots()->series_on("gravity_re/x"));
    p->seek(2.5);
    double t = 0, v = 0, tr = 0, vr = 0;
    QVERIFY(w->plots()->last_point("gravity_re/z", &t, &v));
    QVERIFY(w->plots()->last_point("gravity/z", &tr, &vr));
    QCOMPARE(t, rb.frames[p->index()].time());
    QCOMPARE(t, tr);
    QVERIFY(std::fabs(v - vr) < 1e-9);
    QVERIFY(w->plots()->points("velocity_imu_re/y") > 100);

    // back to live
    w->close_replay();
    QVERIFY(!w->replaying());
    QVERIFY(!p->scrub_bar()->isVisible());
  }

  // a log cut inside a record opens to its last valid record and says where it stops
  void truncatedLog() {
    QTemporaryDir dir;
    const std::string path = synthetic_log(dir.path(), 200);
    const auto size = std::filesystem::file_size(path);
    std::filesystem::resize_file(path, size - 40);  // inside the last frame's payload
    auto w = test::make_window(false);
    QString why;
    QVERIFY2(w->open_replay(QString::fromStdString(path), &why), qPrintable(why));
    QVERIFY(w->replaying());
    ui::ReplayPanel* p = w->replay_panel();
    QCOMPARE(p->log()->frames(), std::size_t(199));
    const QString stop = p->stop_message();
    // 199 frames and the two mode changes (→ stand, → gait) before the torn record
    QVERIFY2(stop.contains("stops at byte") && stop.contains("truncated record (payload") &&
                 stop.contains("showing the 201 valid records"),
             qPrintable(stop));
    QVERIFY(w->statusBar()->currentMessage().contains("stops at byte"));
    p->seek(1e9);  // the end: its last valid frame
    QCOMPARE(p->index(), std::size_t(198));
    QCOMPARE(w->latest().cycle(), std::uint64_t(199));
  }

  // files that are not logs: refused with a clear message, nothing changes, no crash
  void notALog() {
    QTemporaryDir dir;
    const QString text = dir.filePath("notes.txt");
    std::ofstream(text.toStdString()) << "hello, this is not a session log\n";
    auto w = test::make_window(false);
    QString why;
    QVERIFY(!w->open_replay(text, &why, true));
    QVERIFY2(why.contains("not a BipedLab session log") && why.contains("notes.txt"),
             qPrintable(why));
    QCOMPARE(w->last_dialog(), why);  // the dialog says it
    QVERIFY(!w->replaying());
    QVERIFY(!w->open_replay(dir.path(), &why));  // a directory
    QVERIFY2(why.contains("directory"), qPrintable(why));
    QVERIFY(!w->open_replay(dir.filePath("missing.blog"), &why));
    QVERIFY2(why.contains("missing.blog"), qPrintable(why));
    // a header-only log: no frames to replay
    const std::string empty = (dir.path() + "/empty.blog").toStdString();
    { rec::SessionRecorder r(empty, rec::SessionInfo::for_robot(w->session()->robot(), "t")); }
    QVERIFY(!w->open_replay(QString::fromStdString(empty), &why));
    QVERIFY2(why.contains("no state frames"), qPrintable(why));
    QVERIFY(!w->replaying());
    // a good log opens after all that
    QVERIFY(w->open_replay(QString::fromStdString(synthetic_log(dir.path(), 20)), &why));
    QVERIFY(w->replaying());
  }
};

QTEST_MAIN(ReplayTests)
#include "test_ui_replay.moc"
