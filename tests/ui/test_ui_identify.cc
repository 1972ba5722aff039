// The desktop app's identification (the Identify tab, docs/identify.md "From the desktop app") on
// Qt's offscreen platform: the routine recorded on the panel's embedded lockstep robot into a log
// that `identify` accepts, a small fit whose table is the headless identify API's on the same log
// with the same options, Stop during the routine, and bad logs said in one line.
#include <qcustomplot.h>

#include <QFile>
#include <QTabWidget>
#include <QTableWidget>
#include <QTemporaryDir>
#include <fstream>

#include "jobs/embedded_robot.h"
#include "jobs/identify.h"
#include "jobs/identify_log.h"
#include "jobs/identify_output.h"
#include "rec/session_log.h"
#include "sim/mj_model.h"
#include "sim/sim_config.h"
#include "tests/ui/util.h"
#include "ui/identify_panel.h"

using namespace bipedlab;
using bipedlab::test::wait_until;

namespace {
const char* kParams = "strength_scale,speed_lag_s";
constexpr int kEvaluations = 12;

// the headless identify API on `path` with the test's options
IdentifyResult headless_fit(const std::string& path, const RobotDescription& robot) {
  const Routine routine = Routine::load(Routine::default_path(), robot);
  const IdentifyLog log = read_identify_log(path, robot, routine);
  IdentifyOptions opt;
  opt.params = parse_ident_params(kParams);
  opt.max_evaluations = kEvaluations;
  opt.threads = 2;
  opt.seed = 1;
  return identify(log, sim::SimConfig::load(sim::SimConfig::default_path()), robot,
                  sim::RobotModel::load(sim::RobotModel::default_path(), robot), opt);
}

QString cell(QTableWidget* t, int r, int c) {
  return t->item(r, c) ? t->item(r, c)->text() : QString("<none>");
}

// the panel's fit failed with one line naming `what`
void expect_one_line_error(ui::IdentifyPanel* p, const QString& log, const QString& what) {
  QString why;
  QVERIFY2(p->start_identify(log, &why), qPrintable(why));
  QVERIFY(wait_until([&] { return !p->running(); }, 30.0));
  qInfo("identify %s: %s", qPrintable(log), qPrintable(p->status()));
  QVERIFY2(p->status().contains(what), qPrintable(p->status()));
  QVERIFY2(!p->status().contains('\n'), qPrintable(p->status()));
}

// the last mode command and the last frame's mode in a log
std::pair<int, int> last_modes(const QString& path) {
  rec::LogReader r(path.toStdString());
  rec::LogRecord rec;
  int command = -1, frame = -1;
  while (r.next(rec)) {
    if (rec.kind() == rec::RecordType::kModeCommand) {
      wire::ModeCommand m;
      if (m.ParseFromString(rec.payload)) command = m.mode();
    } else if (rec.kind() == rec::RecordType::kState) {
      wire::StateFrame f;
      if (f.ParseFromString(rec.payload)) frame = f.mode();
    }
  }
  return {command, frame};
}
}  // namespace

class IdentifyTests : public QObject {
  Q_OBJECT

 private slots:
  // the routine on the panel's own lockstep robot, then a fit of two parameters with 12
  // simulations: the log is a routine log identify accepts, the tables are the API's result
  void identifyRoutineAndFit() {
    QTemporaryDir dir;
    const QString path = dir.filePath("routine.blog");
    auto w = test::make_window(false);  // the Robot panel on the embedded robot
    ui::IdentifyPanel* p = w->identify_panel();
    QVERIFY(p);
    QCOMPARE(w->tabs()->tabText(2), QString("Identify"));
    QString why;
    QVERIFY2(p->start_routine(path, &why), qPrintable(why));
    QVERIFY(p->running());
    QVERIFY(!p->start_routine(path, &why));  // one job at a time
    QVERIFY(wait_until([&] { return !p->running(); }, 60.0));
    QVERIFY2(p->status().startsWith("routine recorded"), qPrintable(p->status()));
    QCOMPARE(p->last_log(), path);
    const RobotDescription& robot = w->session()->robot();
    const Routine routine = Routine::load(Routine::default_path(), robot);
    const IdentifyLog log = read_identify_log(path.toStdString(), robot, routine);
    QCOMPARE(log.seg_start.size(), routine.segments.size());
    QVERIFY(log.stop.clean);
    // the fit in the panel and through the API
    p->set_params(kParams);
    p->set_evaluations(kEvaluations);
    p->set_threads(2);
    QVERIFY2(p->start_identify(path, &why), qPrintable(why));
    QVERIFY(wait_until([&] { return !p->running(); }, 120.0));
    QVERIFY2(p->have_result(), qPrintable(p->status()));
    QVERIFY2(p->progress_text().endsWith(" simulations"), qPrintable(p->progress_text()));
    const IdentifyResult api = headless_fit(path.toStdString(), robot);
    QCOMPARE(p->params_table()->rowCount(), 2);
    for (int i = 0; i < 2; ++i) {
      const FittedParam& a = api.params[static_cast<std::size_t>(i)];
      const FittedParam& g = p->result().params[static_cast<std::size_t>(i)];
      QCOMPARE(g.fitted, a.fitted);
      QCOMPARE(g.halfwidth, a.halfwidth);
      QCOMPARE(cell(p->params_table(), i, 0), QString(a.param.name));
      QCOMPARE(cell(p->params_table(), i, 1), QString::fromStdString(ident_value_text(a.start)));
      QCOMPARE(cell(p->params_table(), i, 2), QString::fromStdString(ident_fitted_text(a)));
      QCOMPARE(cell(p->params_table(), i, 3),
               QString(a.determined ? "determined" : "POORLY DETERMINED by this routine"));
    }
    QCOMPARE(p->residuals_table()->rowCount(), kSignals + 1);
    for (int s = 0; s < kSignals; ++s) {
      const auto k = static_cast<std::size_t>(s);
      QCOMPARE(cell(p->residuals_table(), s, 0), QString(signal_name(s)));
      QCOMPARE(cell(p->residuals_table(), s, 2), QString::number(api.before.rms[k], 'f', 3));
      QCOMPARE(cell(p->residuals_table(), s, 3), QString::number(api.after.rms[k], 'f', 3));
    }
    QCOMPARE(p->result().evaluations, api.evaluations);
    // the traces: recorded, start values and fit for two joints
    QVERIFY(p->traces_plot());
    QCOMPARE(p->traces_plot()->graphCount(), 6);
    QVERIFY(p->traces_plot()->graph(0)->dataCount() > 1000);
    // the saved fit: the overlay is the API's, the sim.json carries it
    QVERIFY(p->save_overlay(dir.filePath("fit.json"), &why));
    QVERIFY(p->save_sim(dir.filePath("sim-fit.json"), &why));
    std::ifstream of(dir.filePath("fit.json").toStdString()),
        sf(dir.filePath("sim-fit.json").toStdString());
    const nlohmann::json overlay = nlohmann::json::parse(of), sim = nlohmann::json::parse(sf);
    QCOMPARE(overlay, api.overlay);
    QCOMPARE(sim["servo"]["speed_lag_s"], api.overlay["servo"]["speed_lag_s"]);
    QVERIFY(sim["comment"].get<std::string>().find("speed_lag_s") != std::string::npos);
  }

  // the Robot panel on a resident (an in-process one in real time, as a robot): the routine
  // runs on it through the window's own connection, in real time, into a log identify accepts
  void identifyRoutineOnResident() {
    QTemporaryDir dir;
    const QString path = dir.filePath("resident.blog");
    EmbeddedRobot resident(test::test_key(), false);
    const std::string address = "127.0.0.1:" + std::to_string(resident.port());
    auto w = test::make_window(true, false, address);
    QVERIFY(wait_until([&] { return w->session()->controller() && w->have_frame(); }, 60.0));
    ui::IdentifyPanel* p = w->identify_panel();
    QString why;
    QVERIFY2(p->start_routine(path, &why), qPrintable(why));
    QVERIFY(wait_until([&] { return p->progress_text().startsWith("squat"); }, 60.0));
    QCOMPARE(w->latest().mode(), wire::MODE_EXTERNAL);  // the window sees the routine
    QVERIFY(wait_until([&] { return !p->running(); }, 60.0));
    QVERIFY2(p->status().startsWith("routine recorded"), qPrintable(p->status()));
    const RobotDescription& robot = w->session()->robot();
    const Routine routine = Routine::load(Routine::default_path(), robot);
    const IdentifyLog log = read_identify_log(path.toStdString(), robot, routine);
    QCOMPARE(log.seg_start.size(), routine.segments.size());
    QCOMPARE(rec::LogReader(path.toStdString()).header().info.value("source", ""), address);
  }

  // Stop mid-routine: it ends at once with "stopped by the operator"; the cut log is refused by
  // identify in one line (a segment missing)
  void identifyRoutineStop() {
    QTemporaryDir dir;
    const QString path = dir.filePath("cut.blog");
    auto w = test::make_window(false);
    ui::IdentifyPanel* p = w->identify_panel();
    QString why;
    QVERIFY2(p->start_routine(path, &why), qPrintable(why));
    QVERIFY(wait_until([&] { return p->progress_text().startsWith("arm-steps"); }, 60.0));
    p->stop();
    QVERIFY(wait_until([&] { return !p->running(); }, 30.0));
    QVERIFY2(p->status() == "stopped by the operator", qPrintable(p->status()));
    QVERIFY(p->last_log().isEmpty());
    // the robot was sent STOP, and held in it, before the link went
    const auto [command, frame] = last_modes(path);
    QCOMPARE(command, int(wire::MODE_STOP));
    QCOMPARE(frame, int(wire::MODE_STOP));
    expect_one_line_error(p, path, "cut.blog");
  }

  // not a log, a missing file, a bad parameter list: one line each, no result, no crash
  void identifyBadLog() {
    QTemporaryDir dir;
    const QString text = dir.filePath("notes.blog");
    std::ofstream(text.toStdString()) << "hello, this is not a session log\n";
    auto w = test::make_window(false);
    ui::IdentifyPanel* p = w->identify_panel();
    expect_one_line_error(p, text, "notes.blog");
    expect_one_line_error(p, dir.filePath("missing.blog"), "missing.blog");
    QVERIFY(!p->have_result());
    p->set_params("strength_scale,no_such_param");
    QString why;
    QVERIFY(!p->start_identify(text, &why));
    QVERIFY2(why.contains("no_such_param") && !why.contains('\n'), qPrintable(why));
    QVERIFY(!p->running());
  }
};

QTEST_MAIN(IdentifyTests)
#include "test_ui_identify.moc"
