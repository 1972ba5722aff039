// The desktop app's learning controls on Qt's offscreen platform: "Walk (learned policy)" on the
// embedded sim (external mode, moves, Esc stops), the experiment panel's run on its own
// lockstep robot (to the end, stop, pause, a bad config), and the bus health display.
#include <QDir>
#include <QFile>
#include <QLabel>
#include <QProcess>
#include <QPushButton>
#include <QTabWidget>
#include <QTemporaryDir>
#include <cmath>
#include <fstream>

#include "core/gait.h"
#include "jobs/embedded_robot.h"
#include "jobs/experiment_output.h"
#include "learn/rl_policy.h"
#include "tests/ui/util.h"
#include "ui/evaluation_panel.h"
#include "ui/experiment_panel.h"
#include "ui/policy_walker.h"
#include "ui/servo_table.h"

using namespace bipedlab;
using bipedlab::test::Observer;
using bipedlab::test::wait_until;

namespace {
constexpr double kDeg = M_PI / 180.0;
constexpr double kArmOffset = 15.0 * kDeg;  // the test policy: p0 with the arms raised 15°

// a small policy file: a 21-4-18 network whose output scaler puts its commands within 0.5° of
// p0 with the six arm joints raised by 15° (a pose the robot holds standing), and, if asked, a
// learned actor whose mean adds ≈ 0
InversePolicy small_policy(const RobotDescription& robot, bool with_actor) {
  const Gait gait = Gait::load(Gait::default_path(), robot);
  InversePolicy p;
  p.state = StateSet::kReduced;
  p.net = Mlp({21, 4, kNumJoints}, Activation::kSigmoid);
  p.net.init(7);
  p.input = Standardizer::identity(21);
  p.output = Standardizer::identity(kNumJoints);
  JointVector target = gait.postures[0];
  for (int j = 0; j < 6; ++j) target[j] += kArmOffset;
  p.output.mean = robot.clamp(target);
  p.output.scale = Eigen::VectorXd::Constant(kNumJoints, 0.5 * kDeg);
  if (with_actor) {
    GaussianActor a(47, 6, Eigen::VectorXd::Constant(8, -0.05), Eigen::VectorXd::Constant(8, 0.05),
                    Eigen::VectorXd::Constant(8, 0.01), Standardizer::identity(47));
    a.init(3);
    p.actor = {{"actor", a.to_json()}};
  }
  return p;
}

double arm_raise(const wire::StateFrame& f, const JointVector& p0, bool measured) {
  double m = 0;
  for (int j = 0; j < 6 && j < f.servos_size(); ++j)
    m += ((measured ? f.servos(j).angle_rad() : f.targets_rad(j)) - p0[j]) / 6.0;
  return m;
}

// a light experiment: a 1-cycle recording, a short fit with a loose target, 6 s of learning in
// 2 s episodes (3 points on the curve), 1 s evaluations, two of each
const char* kTinyConfig =
    "{\n"
    "  \"description\": \"the GUI tests' experiment: seconds of everything\",\n"
    "  \"seed\": 3,\n"
    "  \"record\": {\"cycles\": 1, \"runs\": 1},\n"
    "  \"fit\": {\"hidden\": 12, \"augment\": 0, \"mse\": 1000, \"max_epochs\": 300},\n"
    "  \"check_s\": 1,\n"
    "  \"learn\": {\"minutes\": 0.1, \"episode_s\": 2,\n"
    "            \"learner\": {\"cap\": 1, \"actor_hidden\": 8, \"critic_hidden\": 12}},\n"
    "  \"eval\": {\"short_s\": 1, \"long_s\": 1, \"runs\": 2}\n"
    "}";
// the same, long enough to be stopped and paused mid-run
const char* kLongerConfig =
    "{\n"
    "  \"seed\": 3,\n"
    "  \"record\": {\"cycles\": 3, \"runs\": 3},\n"
    "  \"fit\": {\"hidden\": 12, \"augment\": 0, \"mse\": 1000, \"max_epochs\": 300},\n"
    "  \"check_s\": 1,\n"
    "  \"learn\": {\"minutes\": 3, \"episode_s\": 2,\n"
    "            \"learner\": {\"cap\": 1, \"actor_hidden\": 8, \"critic_hidden\": 12}},\n"
    "  \"eval\": {\"short_s\": 1, \"long_s\": 1}\n"
    "}";

QString write_file(const QTemporaryDir& dir, const QString& name, const std::string& text) {
  const QString path = dir.filePath(name);
  std::ofstream(path.toStdString()) << text;
  return path;
}
}  // namespace

class ExperimentTests : public QObject {
  Q_OBJECT

 private slots:
  void initTestCase() {
    QCoreApplication::setOrganizationName("BipedLab");
    QCoreApplication::setApplicationName("bipedlab-test");
  }

  // "Walk (learned policy)": enabled once a policy is loaded; the robot enters external mode
  // and moves to what the policy commands; Esc stops it (robot in STOP, the walk ended); F9
  // starts it again and another mode button ends it in that mode
  void learnedPolicyWalk() {
    auto w = test::controller_window();
    QVERIFY2(w->session()->controller(), qPrintable(w->session()->message()));
    Observer obs(w->session()->embedded()->port());
    QVERIFY2(obs.ok(), obs.error().c_str());
    const RobotDescription& robot = w->session()->robot();
    const JointVector p0 = Gait::load(Gait::default_path(), robot).postures[0];
    QPushButton* walk = w->mode_button(wire::MODE_EXTERNAL);
    QVERIFY(walk->text().startsWith("Walk (learned policy)"));
    QVERIFY(!walk->isEnabled());  // no policy yet
    QTemporaryDir dir;
    const QString path = dir.filePath("policy.json");
    small_policy(robot, true).save(path.toStdString());
    QString why;
    QVERIFY2(w->load_policy(path, &why), qPrintable(why));
    QVERIFY(walk->isEnabled());
    QVERIFY(w->policy_label()->text().contains("learned actor"));

    QString ended;  // the walk's end, as the window is told
    connect(w->walker(), &ui::PolicyWalker::finished, this,
            [&](const QString& summary, bool) { ended = summary; });
    QTest::mouseClick(walk, Qt::LeftButton);
    QVERIFY(
        obs.wait([](const wire::StateFrame& f) { return f.mode() == wire::MODE_EXTERNAL; }, 10));
    QVERIFY(w->walker()->running());
    // the policy's targets arrive and the arms follow them
    QVERIFY2(obs.wait(
                 [&](const wire::StateFrame& f) {
                   return f.mode() == wire::MODE_EXTERNAL &&
                          arm_raise(f, p0, false) > 0.8 * kArmOffset &&
                          arm_raise(f, p0, true) > 0.5 * kArmOffset;
                 },
                 10),
             qPrintable(QString("targets %1°, measured %2°")
                            .arg(arm_raise(obs.last(), p0, false) / kDeg)
                            .arg(arm_raise(obs.last(), p0, true) / kDeg)));
    const long long steps = w->walker()->steps();
    QVERIFY2(wait_until([&] { return w->walker()->steps() > steps + 20; }, 5), qPrintable(ended));

    // Esc with the focus in the servo table: STOP at once, the walk ends, the robot holds
    w->servo_table()->setFocus();
    QTest::keyClick(w->servo_table(), Qt::Key_Escape);
    QVERIFY(obs.wait([](const wire::StateFrame& f) { return f.mode() == wire::MODE_STOP; }, 3));
    QVERIFY(wait_until([&] { return !w->walker()->running(); }, 3));
    QTest::qWait(300);
    obs.wait([](const wire::StateFrame&) { return true; }, 1);
    QCOMPARE(int(obs.last().mode()), int(wire::MODE_STOP));

    // F9 walks again; Stand (a mode button) ends the walk in stand
    QTest::qWait(250);  // past STOP's debounce
    QTest::keyClick(w.get(), Qt::Key_F9);
    QVERIFY(
        obs.wait([](const wire::StateFrame& f) { return f.mode() == wire::MODE_EXTERNAL; }, 10));
    QTest::mouseClick(w->mode_button(wire::MODE_STAND), Qt::LeftButton);
    QVERIFY(obs.wait([](const wire::StateFrame& f) { return f.mode() == wire::MODE_STAND; }, 5));
    QVERIFY(wait_until([&] { return !w->walker()->running(); }, 3));
  }

  // a policy file of the wrong shape: refused with the field named, the old policy stays
  void badPolicyFile() {
    auto w = test::make_window(false);
    const RobotDescription& robot = w->session()->robot();
    QTemporaryDir dir;
    QString why;
    // a 21-input network in a file that says "full" (47 inputs)
    InversePolicy p = small_policy(robot, false);
    nlohmann::json j = nlohmann::json::parse([&] {
      const QString path = dir.filePath("ok.json");
      p.save(path.toStdString());
      QFile f(path);
      f.open(QIODevice::ReadOnly);
      return f.readAll().toStdString();
    }());
    QVERIFY2(w->load_policy(dir.filePath("ok.json"), &why), qPrintable(why));
    j["state"] = "full";
    const QString bad = write_file(dir, "bad.json", j.dump());
    QVERIFY(!w->load_policy(bad, &why));
    qInfo("bad policy: %s", qPrintable(why));
    QVERIFY(why.contains("inverse_prediction.net"));
    QVERIFY(why.contains("47"));
    // an actor of the wrong size: it reads the 21-dim reduced state, not the 47-dim full one
    InversePolicy a = small_policy(robot, false);
    GaussianActor small(21, 6, Eigen::VectorXd::Constant(8, -0.05),
                        Eigen::VectorXd::Constant(8, 0.05), Eigen::VectorXd::Constant(8, 0.01),
                        Standardizer::identity(21));
    small.init(3);
    a.actor = {{"actor", small.to_json()}};
    a.save(dir.filePath("bad_actor.json").toStdString());
    QVERIFY(!w->load_policy(dir.filePath("bad_actor.json"), &why));
    qInfo("bad actor: %s", qPrintable(why));
    QVERIFY(why.contains("actor.net.sizes"));
    QVERIFY(why.contains("47"));
    QVERIFY(w->walker()->path().endsWith("ok.json"));
  }

  // the panel's run on its own lockstep robot, to the end: one curve point per episode, the
  // speeds, the headless command's files; a second start refuses to overwrite unless asked
  void experimentRuns() {
    auto w = test::make_window(false);
    ui::ExperimentPanel* panel = w->experiment_panel();
    QTemporaryDir dir;
    QString why;
    QVERIFY2(panel->set_config(write_file(dir, "tiny.json", kTinyConfig), &why), qPrintable(why));
    const QString out = dir.filePath("run");
    panel->set_out_dir(out);
    int points_at_end = -1;
    connect(panel, &ui::ExperimentPanel::finished, this,
            [&](bool, const QString&) { points_at_end = panel->curve_points(); });
    // Learn (F10): the panel comes to the front and starts its run
    QCOMPARE(w->tabs()->currentIndex(), 0);
    QApplication::setActiveWindow(w.get());  // shortcuts go to the active window
    QVERIFY(QTest::qWaitForWindowActive(w.get()));
    QTest::keyClick(w.get(), Qt::Key_F10);
    QCOMPARE(w->tabs()->currentIndex(), 1);
    QVERIFY(panel->running());
    QVERIFY(wait_until([&] { return !panel->running() && points_at_end >= 0; }, 120));
    QVERIFY2(panel->done(), qPrintable(panel->status()));
    const ExperimentResult& r = panel->result();
    QVERIFY(r.episodes.size() >= 3);  // 6 s in 2 s episodes
    QCOMPARE(points_at_end, int(r.episodes.size()));
    QCOMPARE(panel->stage(), QString("evaluate"));
    QCOMPARE(panel->progress_percent(), 100);
    QVERIFY2(panel->status().startsWith(QString("done: %1 episodes").arg(r.episodes.size())),
             qPrintable(panel->status()));
    QVERIFY(r.dataset.size() > 50);
    for (const char* f : {"report.json", "episodes.csv", "learning_curve.png", "before_after.png",
                          "pca.png", "policy_initial.json", "policy_optimized.json"})
      QVERIFY2(QFile::exists(QDir(out).filePath(f)), f);
    QCOMPARE(panel->written().size(), 7);
    // the report is the headless command's, with the speeds
    QFile rep(QDir(out).filePath("report.json"));
    QVERIFY(rep.open(QIODevice::ReadOnly));
    const nlohmann::json j = nlohmann::json::parse(rep.readAll().toStdString());
    QCOMPARE(j["episodes"].get<int>(), int(r.episodes.size()));
    QVERIFY(j.contains("speed_optimized_60s_cm_s"));
    // the panel's speeds are the report's means over the two walks of each (eval.runs)
    for (int row : {1, 2})
      for (int col : {0, 1}) {
        const QString cell = panel->speed_cell(row, col);
        QVERIFY2(cell.contains(" ± ") && cell.contains("(2 walks"), qPrintable(cell));
      }
    QCOMPARE(panel->speed_cell(1, 0).section(" (", 0, 0),
             QString("%1 ± %2")
                 .arg(j["speed_initial_cm_s"].get<double>(), 0, 'f', 2)
                 .arg(j["speed_initial_sd_cm_s"].get<double>(), 0, 'f', 2));
    QCOMPARE(panel->speed_cell(2, 1).section(" (", 0, 0),
             QString("%1 ± %2")
                 .arg(j["speed_optimized_60s_cm_s"].get<double>(), 0, 'f', 2)
                 .arg(j["speed_optimized_60s_sd_cm_s"].get<double>(), 0, 'f', 2));
    // the optimized policy walks with its actor through the same loader as Walk (learned)
    QVERIFY2(w->load_policy(QDir(out).filePath("policy_optimized.json"), &why), qPrintable(why));
    QVERIFY(w->walker()->policy().actor);
    // a previous run is not overwritten unless confirmed
    QVERIFY(!panel->start(false, &why));
    QVERIFY(why.contains("previous run"));
    // the initial gait's figures (measured when the panel showed, again after the run)
    QVERIFY(wait_until([&] { return panel->initial_measured(); }, 60));
    QVERIFY(panel->log_lines().filter("initial gait:").size() >= 1);
  }

  // stop mid-run ends it with the message (nothing written); pause holds the panel's robot
  void experimentMatchesHeadless() {
    // the panel opens the robot `bipedlab --headless experiment` opens for the same config and
    // seed (open_robot: its estimator, seed and calibration), so both give the same figures; the
    // config names the rolling-contact estimator, which the panel once ignored
    auto w = test::make_window(false);
    ui::ExperimentPanel* panel = w->experiment_panel();
    QTemporaryDir dir;
    std::string text = kTinyConfig;
    const std::string est =
        std::string(BIPEDLAB_SOURCE_RESOURCES) + "/robot/estimator-rolling.json";
    text.replace(text.find("  \"seed\""), 0, "  \"estimator\": \"" + est + "\",\n");
    const QString file = write_file(dir, "rolling.json", text);
    QString why;
    QVERIFY2(panel->set_config(file, &why), qPrintable(why));
    panel->set_out_dir(dir.filePath("gui"));
    bool finished = false;  // the run's end reaches the GUI thread after the worker is done
    connect(panel, &ui::ExperimentPanel::finished, this,
            [&](bool, const QString&) { finished = true; });
    QVERIFY2(panel->start(false, &why), qPrintable(why));
    QVERIFY(wait_until([&] { return finished; }, 120));
    QVERIFY2(panel->done(), qPrintable(panel->status()));
    const nlohmann::json gui = panel->result().report;
    QProcess p;
    p.start(BIPEDLAB_BIN, {"--headless", "experiment", file, "--out", dir.filePath("headless"),
                           "--quiet", "--json"});
    QVERIFY(p.waitForFinished(300000));
    QCOMPARE(p.exitCode(), 0);
    const QList<QByteArray> lines = p.readAllStandardOutput().trimmed().split('\n');
    const nlohmann::json headless = nlohmann::json::parse(lines.back().toStdString());
    QFile rep(dir.filePath("gui/report.json"));
    QVERIFY(rep.open(QIODevice::ReadOnly));
    const nlohmann::json written = nlohmann::json::parse(rep.readAll().toStdString());
    QCOMPARE(QString::fromStdString(written["estimator_config"].get<std::string>()),
             QString::fromStdString(est));
    QCOMPARE(QString::fromStdString(headless["estimator_config"].get<std::string>()),
             QString::fromStdString(est));
    for (const char* k :
         {"speed_initial_cm_s", "speed_optimized_cm_s", "improvement_pct", "speed_initial_60s_cm_s",
          "speed_optimized_60s_cm_s", "episodes", "falls_learning", "falls_eval", "replay_steps",
          "fit_mse", "learning_sim_minutes", "speed_check_cm_s", "tests"})
      QVERIFY2(gui[k] == headless[k],
               qPrintable(QString("%1: the panel's %2, headless %3")
                              .arg(k)
                              .arg(QString::fromStdString(gui[k].dump()))
                              .arg(QString::fromStdString(headless[k].dump()))));
  }

  void evaluationTable() {
    // the Experiment tab's robustness table: a run's optimized policy and the initial gait over
    // a suite, a row per condition with the report's figures
    QTemporaryDir dir;
    QProcess p;
    p.start(BIPEDLAB_BIN, {"--headless", "experiment", write_file(dir, "tiny.json", kTinyConfig),
                           "--out", dir.filePath("run"), "--quiet"});
    QVERIFY(p.waitForFinished(300000));
    QCOMPARE(p.exitCode(), 0);
    const QString suite = write_file(dir, "suite.json", R"({"conditions": [
        {"name": "nominal", "durations_s": [2]},
        {"name": "slippery", "sim": {"physics": {"friction_scale": 0.6}}, "durations_s": [2]}]})");
    ui::EvaluationPanel panel;
    QString why;
    QVERIFY(!panel.start(&why));
    QVERIFY2(why.contains("no policy"), qPrintable(why));
    panel.set_policy(dir.filePath("run/policy_optimized.json"));
    panel.set_suite(suite);
    panel.set_robots(2);
    bool finished = false, ok = false;
    connect(&panel, &ui::EvaluationPanel::finished, this, [&](bool o, const QString&) {
      finished = true;
      ok = o;
    });
    QVERIFY2(panel.start(&why), qPrintable(why));
    QVERIFY(panel.running());
    QVERIFY(wait_until([&] { return finished; }, 120));
    QVERIFY2(ok, qPrintable(panel.status()));
    const nlohmann::json& r = panel.report();
    QCOMPARE(r["overall"]["walks"].get<int>(), 4);  // 2 robots × 2 conditions
    QCOMPARE(panel.rows(), 2);
    QCOMPARE(panel.cell(1, 0), QString("slippery"));
    for (int row : {0, 1}) {
      const nlohmann::json& c = r["conditions"][std::size_t(row)];
      const nlohmann::json& b = r["baseline"]["conditions"][std::size_t(row)];
      QCOMPARE(panel.cell(row, 1), QString("%1 ± %2")
                                       .arg(c["speed_cm_s"].get<double>(), 0, 'f', 2)
                                       .arg(c["speed_se_cm_s"].get<double>(), 0, 'f', 2));
      QCOMPARE(panel.cell(row, 2), QString("%1 ± %2")
                                       .arg(b["speed_cm_s"].get<double>(), 0, 'f', 2)
                                       .arg(b["speed_se_cm_s"].get<double>(), 0, 'f', 2));
      QCOMPARE(panel.cell(row, 5),
               QString("%1 %").arg(100.0 * c["share_without_fall"].get<double>(), 0, 'f', 0));
      QCOMPARE(panel.cell(row, 10),
               QString::number(c["speed_until_fall_cm_s"].get<double>(), 'f', 2));
    }
    QVERIFY2(panel.status().startsWith("4 walks: "), qPrintable(panel.status()));
  }

  void experimentStopAndPause() {
    auto w = test::make_window(false);
    ui::ExperimentPanel* panel = w->experiment_panel();
    QTemporaryDir dir;
    QString why;
    QVERIFY2(panel->set_config(write_file(dir, "longer.json", kLongerConfig), &why),
             qPrintable(why));
    const QString out = dir.filePath("run");
    panel->set_out_dir(out);
    QVERIFY2(panel->start(false, &why), qPrintable(why));
    QVERIFY(wait_until([&] { return panel->robot_steps() > 100; }, 30));
    panel->set_paused(true);
    QVERIFY(panel->paused());
    QTest::qWait(300);
    const long long held = panel->robot_steps();
    QTest::qWait(1000);
    QCOMPARE(panel->robot_steps(), held);
    QVERIFY(panel->running());
    panel->set_paused(false);
    QVERIFY(wait_until([&] { return panel->robot_steps() > held + 50; }, 20));
    panel->stop();
    QVERIFY(wait_until([&] { return !panel->running(); }, 10));
    QTest::qWait(100);  // the queued end
    QVERIFY2(panel->status().contains("stopped by the operator"), qPrintable(panel->status()));
    QVERIFY(panel->log_lines().last().contains("stopped by the operator"));
    QVERIFY(!panel->done());
    QVERIFY(!QFile::exists(QDir(out).filePath("report.json")));
  }

  // the panel's run on a robot without simulator resets (a hardware-like embedded robot at its
  // robot address): the prompt bar asks before the first episode, F10 continues; a push in a
  // learning episode fells the robot and the fall prompt comes; Continue resumes, the run ends
  // and its report counts the resets
  void operatorPrompts() {
    EmbeddedServing serving;
    serving.as_hardware = true;
    EmbeddedRobot robot(test::test_key(), true, 3, 0, "", nlohmann::json::object(), nullptr,
                        serving);
    auto w = test::make_window(false);
    ui::ExperimentPanel* panel = w->experiment_panel();
    QTemporaryDir dir;
    QString why;
    QVERIFY2(panel->set_config(write_file(dir, "tiny.json", kTinyConfig), &why), qPrintable(why));
    panel->set_out_dir(dir.filePath("run"));
    panel->set_robot_address(QString("127.0.0.1:%1").arg(robot.port()));
    bool finished = false;
    connect(panel, &ui::ExperimentPanel::finished, this,
            [&](bool, const QString&) { finished = true; });
    QVERIFY2(panel->start(false, &why), qPrintable(why));
    QVERIFY(wait_until([&] { return panel->prompting(); }, 60));
    QVERIFY2(panel->prompt_text().startsWith("Episode 1: put the robot at the start"),
             qPrintable(panel->prompt_text()));
    robot.operator_stand_up();
    QApplication::setActiveWindow(w.get());
    QVERIFY(QTest::qWaitForWindowActive(w.get()));
    QTest::keyClick(w.get(), Qt::Key_F10);  // Continue
    QVERIFY(!panel->prompting());
    QVERIFY(panel->running());
    // the test's own hand (no protocol reaches it): a push once the robot is in external mode
    std::function<void(LoopContext&)> push = [&](LoopContext& c) {
      if (c.supervisor.mode() == Mode::kExternal)
        robot.backend().apply_force("torso", Eigen::Vector3d(30, 0, 0), 0.3);
      else
        robot.loop().post(push);
    };
    bool pushed = false, saw_fall = false;
    QVERIFY(wait_until(
        [&] {
          if (!pushed && panel->stage() == "learn" && !panel->prompting()) {
            robot.loop().post(push);
            pushed = true;
          }
          if (panel->prompting()) {
            saw_fall = saw_fall || panel->prompt_text().startsWith("Robot fell: stand it up");
            robot.operator_stand_up();
            panel->answer_prompt(true);
          }
          return finished;
        },
        180));
    QVERIFY2(panel->done(), qPrintable(panel->status()));
    QVERIFY(saw_fall);
    const nlohmann::json op = panel->result().report["operator"];
    QVERIFY(op.is_object());
    qInfo("operator: %s", op.dump().c_str());
    QVERIFY(op["fall_resets"].get<int>() >= 1);
    QCOMPARE(op["resets"].get<int>(),
             op["falls_seen"].get<int>() + op["episode_starts"].get<int>());
    QVERIFY(panel->log_lines().filter("operator prompt (fall)").size() >= 1);
  }

  // a bad config: the error names the key, shown in the panel; the previous config stays
  void badExperimentConfig() {
    auto w = test::make_window(false);
    ui::ExperimentPanel* panel = w->experiment_panel();
    const QString before = panel->config_path();
    QTemporaryDir dir;
    QString why;
    QVERIFY(!panel->set_config(
        write_file(dir, "bad.json",
                   "{\"seed\": 1, \"learn\": {\"minutes\": 3, \"episodes_s\": 2}}"),
        &why));
    qInfo("bad config: %s", qPrintable(why));
    QVERIFY(why.contains("episodes_s"));
    QVERIFY(panel->status().contains("episodes_s"));
    QVERIFY(
        !panel->set_config(write_file(dir, "bad2.json", "{\"eval\": {\"short_s\": -3}}"), &why));
    qInfo("bad config: %s", qPrintable(why));
    QVERIFY(why.contains("short_s"));
    QCOMPARE(panel->config_path(), before);
  }

  // the bus health of the frames: counters shown, a backend fault as a red warning
  void busHealth() {
    auto w = test::make_window(false);
    wire::StateFrame f;
    f.set_cycle(1);
    f.set_time(1.0);
    for (int i = 0; i < kNumJoints; ++i) f.add_servos()->set_responding(true);
    auto* c = f.mutable_counters();
    c->set_bus_timeouts(3);
    c->set_bus_checksum_errors(2);
    c->set_bus_device_errors(1);
    c->set_bus_cycle_ms_max(7.25);
    w->session()->feed()->push(f, std::chrono::steady_clock::now());
    QVERIFY(wait_until([&] { return w->bus_label()->text().contains("timeouts 3"); }, 5));
    QVERIFY(w->bus_label()->text().contains("checksum 2"));
    QVERIFY(w->bus_label()->text().contains("device errors 1"));
    QVERIFY(w->bus_label()->text().contains("7.2 ms") || w->bus_label()->text().contains("7.3 ms"));
    QVERIFY(!w->fault_label()->isVisible());
    c->set_backend_fault("bus /dev/ttyUSB0: no reply from 3 servos");
    f.set_cycle(2);
    w->session()->feed()->push(f, std::chrono::steady_clock::now());
    QVERIFY(wait_until([&] { return w->fault_label()->isVisible(); }, 5));
    QVERIFY(w->fault_label()->text().contains("no reply from 3 servos"));
    QVERIFY(w->fault_label()->styleSheet().contains("#c62828"));  // red
    c->set_backend_fault("");
    f.set_cycle(3);
    w->session()->feed()->push(f, std::chrono::steady_clock::now());
    QVERIFY(wait_until([&] { return !w->fault_label()->isVisible(); }, 5));
  }
};

QTEST_MAIN(ExperimentTests)
#include "test_ui_experiment.moc"
