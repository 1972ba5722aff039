#include "ui/identify_panel.h"

#include <qcustomplot.h>

#include <QFileDialog>
#include <QFileInfo>
#include <QFormLayout>
#include <QHBoxLayout>
#include <QHeaderView>
#include <QLabel>
#include <QLineEdit>
#include <QMessageBox>
#include <QMetaObject>
#include <QProgressBar>
#include <QPushButton>
#include <QSpinBox>
#include <QTableWidget>
#include <QVBoxLayout>
#include <algorithm>
#include <fstream>

#include "jobs/identify_output.h"
#include "jobs/identify_recording.h"
#include "jobs/open_robot.h"
#include "jobs/stoppable_link.h"
#include "sim/mj_model.h"
#include "ui/plot_png.h"
#include "ui/recording.h"
#include "ui/session.h"

namespace bipedlab::ui {

namespace {
const char* kWarning =
    "The robot will move for %1 s: it stands, steps and sweeps its arms 40-60° (shoulders and "
    "elbows), squats (knees 30 ± 34°), sways from foot to foot and takes some steps of the "
    "gait.\n\nOn a real robot: check that nothing can be hit by the arms and that it stands "
    "clear on a flat floor. Stop (or Esc) ends it at once; the robot then holds where it is.";

// a job's error as one line (the first of what it says)
QString one_line(const std::string& what) {
  const QString s = QString::fromStdString(what);
  return s.section('\n', 0, 0).trimmed();
}

QTableWidget* make_table(const QStringList& header) {
  auto* t = new QTableWidget(0, header.size());
  t->setHorizontalHeaderLabels(header);
  t->verticalHeader()->setVisible(false);
  t->setEditTriggers(QAbstractItemView::NoEditTriggers);
  t->horizontalHeader()->setSectionResizeMode(QHeaderView::ResizeToContents);
  t->horizontalHeader()->setStretchLastSection(true);
  t->setMinimumHeight(150);
  return t;
}

void set_row(QTableWidget* t, int row, const QStringList& cells) {
  for (int c = 0; c < cells.size(); ++c) t->setItem(row, c, new QTableWidgetItem(cells[c]));
}

// the routine's robot time so far, from its progress (segment, t into it): the stand before, the
// segments, the stand after (0.5 s each)
class RoutineClock {
 public:
  explicit RoutineClock(const Routine& r) : r_(r) {}
  double at(const std::string& seg, double t) {
    if (seg != current_) {
      done_ += duration(current_);
      current_ = seg;
    }
    return done_ + t;
  }
  double total() const { return r_.duration_s() + 1.0; }

 private:
  double duration(const std::string& seg) const {
    if (seg.empty()) return 0.0;
    for (const RoutineSegment& s : r_.segments)
      if (s.name == seg) return s.duration_s;
    return 0.5;  // a stand
  }
  const Routine& r_;
  std::string current_;
  double done_ = 0.0;
};
}  // namespace

IdentifyPanel::IdentifyPanel(Session* session, QWidget* parent)
    : QWidget(parent),
      session_(session),
      robot_(session->robot()),
      routine_(Routine::load(Routine::default_path(), robot_)),
      gait_(Gait::load(Gait::default_path(), robot_)) {
  auto* v = new QVBoxLayout(this);
  v->addWidget(make_controls());
  v->addWidget(make_results(), 1);
  refresh();
}

IdentifyPanel::~IdentifyPanel() { shutdown(); }

void IdentifyPanel::shutdown() {
  stop_.store(true);
  if (worker_.joinable()) worker_.join();
}

QWidget* IdentifyPanel::make_controls() {
  auto* w = new QWidget();
  auto* form = new QFormLayout(w);
  auto* br = new QHBoxLayout();
  routine_btn_ = new QPushButton("Identification routine…");
  routine_btn_->setToolTip("record the identification routine (19 s: arms, squats, sways, steps)");
  identify_btn_ = new QPushButton("Identify…");
  identify_btn_->setToolTip("fit the simulator to a recorded routine");
  stop_btn_ = new QPushButton("Stop");
  stop_btn_->setToolTip("end the routine (the robot holds where it is) or the fit");
  for (QPushButton* b : {routine_btn_, identify_btn_, stop_btn_}) br->addWidget(b);
  br->addStretch(1);
  form->addRow(br);
  robot_lbl_ = new QLabel();
  robot_lbl_->setWordWrap(true);
  form->addRow("robot", robot_lbl_);
  params_ = new QLineEdit(QString::fromStdString(default_ident_params()));
  params_->setToolTip("the parameters to fit (identify --params, docs/identify.md)");
  form->addRow("parameters", params_);
  auto* opts = new QHBoxLayout();
  evals_ = new QSpinBox();
  evals_->setRange(10, 100000);
  evals_->setValue(240);
  threads_ = new QSpinBox();
  threads_->setRange(1, 64);
  threads_->setValue(2);
  opts->addWidget(evals_);
  opts->addWidget(new QLabel("threads"));
  opts->addWidget(threads_);
  opts->addStretch(1);
  form->addRow("simulations", opts);
  auto* pr = new QHBoxLayout();
  progress_lbl_ = new QLabel("–");
  progress_lbl_->setMinimumWidth(200);
  bar_ = new QProgressBar();
  bar_->setRange(0, 1000);
  pr->addWidget(progress_lbl_);
  pr->addWidget(bar_, 1);
  form->addRow("progress", pr);
  status_lbl_ = new QLabel("–");
  status_lbl_->setWordWrap(true);
  form->addRow("status", status_lbl_);
  connect(routine_btn_, &QPushButton::clicked, this, &IdentifyPanel::routine_interactive);
  connect(identify_btn_, &QPushButton::clicked, this, &IdentifyPanel::identify_interactive);
  connect(stop_btn_, &QPushButton::clicked, this, &IdentifyPanel::stop);
  return w;
}

QWidget* IdentifyPanel::make_results() {
  auto* w = new QWidget();
  auto* v = new QVBoxLayout(w);
  v->setContentsMargins(0, 0, 0, 0);
  auto* tables = new QHBoxLayout();
  params_tbl_ = make_table({"parameter", "start", "fitted ± half-width", "determined"});
  resid_tbl_ = make_table({"signal", "unit", "rms before", "rms after"});
  tables->addWidget(params_tbl_, 3);
  tables->addWidget(resid_tbl_, 2);
  v->addLayout(tables);
  plot_box_ = new QVBoxLayout();
  v->addLayout(plot_box_, 1);
  auto* sr = new QHBoxLayout();
  save_sim_btn_ = new QPushButton("Save sim.json…");
  save_sim_btn_->setToolTip(
      "the whole sim.json with the fitted values (bipedlab-resident "
      "--sim-config, identify --out)");
  save_overlay_btn_ = new QPushButton("Save overlay…");
  save_overlay_btn_->setToolTip(
      "only the fitted values: a merge patch on sim.json (an "
      "evaluation suite's condition, --sim-config)");
  sr->addWidget(save_sim_btn_);
  sr->addWidget(save_overlay_btn_);
  sr->addStretch(1);
  v->addLayout(sr);
  auto save = [this](const QString& what, bool sim) {
    const QString path = QFileDialog::getSaveFileName(this, what, "", "JSON (*.json)");
    QString why;
    if (!path.isEmpty() && !(sim ? save_sim(path, &why) : save_overlay(path, &why)))
      QMessageBox::warning(this, what, why);
  };
  connect(save_sim_btn_, &QPushButton::clicked, this, [save] { save("Save sim.json", true); });
  connect(save_overlay_btn_, &QPushButton::clicked, this, [save] { save("Save overlay", false); });
  return w;
}

void IdentifyPanel::set_params(const QString& list) { params_->setText(list); }
void IdentifyPanel::set_evaluations(int n) { evals_->setValue(n); }
void IdentifyPanel::set_threads(int n) { threads_->setValue(n); }

void IdentifyPanel::post(std::function<void()> f) {
  QMetaObject::invokeMethod(this, std::move(f), Qt::QueuedConnection);
}

void IdentifyPanel::launch(std::function<void()> job) {
  if (worker_.joinable()) worker_.join();  // the last job's worker has ended: reap it
  stop_.store(false);
  busy_.store(true);
  status_ = "–";
  status_lbl_->setText(status_);
  refresh();
  worker_ = std::thread(std::move(job));
}

void IdentifyPanel::stop() { stop_.store(true); }

void IdentifyPanel::set_progress(const QString& text, double fraction) {
  progress_ = text;
  progress_lbl_->setText(text);
  bar_->setValue(static_cast<int>(1000 * std::clamp(fraction, 0.0, 1.0)));
}

void IdentifyPanel::job_done(const QString& message, bool ok) {
  busy_.store(false);
  status_ = message;
  status_lbl_->setText((ok ? "" : "error: ") + message);
  refresh();
}

void IdentifyPanel::refresh() {
  const bool busy = running();
  routine_btn_->setEnabled(!busy);
  identify_btn_->setEnabled(!busy);
  stop_btn_->setEnabled(busy);
  save_sim_btn_->setEnabled(!busy && have_result_);
  save_overlay_btn_->setEnabled(!busy && have_result_);
  const bool resident = !session_->endpoint().address.empty();
  robot_lbl_->setText(
      resident ? QString("the resident at %1, through the app's connection (its controller)")
                     .arg(QString::fromStdString(session_->endpoint().address))
               : QString("the panel's own embedded simulated robot in lockstep (seed 1), as "
                         "identify-routine without --connect"));
}

// ---- the routine ----

std::unique_ptr<ControlLink> IdentifyPanel::session_link(QString* why) {
  if (!session_->controller()) {
    if (why) *why = "not the controller of " + session_->where() + " (take over to command)";
    return nullptr;
  }
  try {
    std::unique_ptr<ControlLink> l = realtime_link(session_->shared_client(), true);
    // the routine's commands go into the app's own recording too, if one runs
    return std::make_unique<CommandRecordingLink>(std::move(l), session_->recording());
  } catch (const std::exception& e) {
    if (why) *why = one_line(e.what());
    return nullptr;
  }
}

bool IdentifyPanel::start_routine(const QString& path, QString* why) {
  if (running()) {
    if (why) *why = "a job is running: stop it first";
    return false;
  }
  std::unique_ptr<ControlLink> link;
  std::string source = session_->endpoint().address;
  if (!source.empty() && !(link = session_link(why))) return false;
  auto held = std::make_shared<std::unique_ptr<ControlLink>>(std::move(link));
  launch([this, held, source, path] {
    QString msg;
    bool ok = false;
    try {
      RobotHandle h;  // the embedded robot's, declared first: its link closes before it
      std::unique_ptr<ControlLink> l = std::move(*held);
      std::string src = source;
      if (!l) {
        RobotSpec spec;  // what identify-routine opens without --connect
        spec.client_name = "bipedlab-app-identify-routine";
        h = open_robot(spec);
        l = std::move(h.link);
        src = h.source;
      }
      RoutineClock clock(routine_);
      const RoutineRecording rr = record_routine(
          std::move(l), src, path.toStdString(), robot_, routine_, gait_,
          [&](const std::string& seg, double t) {
            const double s = clock.at(seg, t), total = clock.total();
            const QString text = QString("%1: %2 / %3 s")
                                     .arg(QString::fromStdString(seg))
                                     .arg(s, 0, 'f', 1)
                                     .arg(total, 0, 'f', 1);
            post([this, text, s, total] { set_progress(text, s / total); });
          },
          &stop_);
      ok = rr.ok();
      msg = ok ? QString("routine recorded: %1 (%2 frames)").arg(path).arg(rr.frames)
               : one_line(rr.stopped ? kStoppedByOperator
                          : rr.ran   ? rr.error
                                     : rr.why);
    } catch (const std::exception& e) {
      msg = one_line(e.what());
    }
    post([this, path, ok, msg] { routine_done(path, ok, msg); });
  });
  return true;
}

void IdentifyPanel::routine_done(const QString& path, bool ok, const QString& message) {
  if (ok) {
    last_log_ = path;
    set_progress("routine done", 1.0);
  }
  job_done(message, ok);
  emit routine_finished(ok, message);
}

void IdentifyPanel::routine_interactive() {
  const QString path = QFileDialog::getSaveFileName(
      this, "Record the identification routine", last_log_.isEmpty() ? "routine.blog" : last_log_,
      "Session logs (*.blog)");
  if (path.isEmpty()) return;
  const auto answer = QMessageBox::warning(
      this, "Identification routine", QString(kWarning).arg(routine_.duration_s() + 1.0, 0, 'f', 0),
      QMessageBox::Ok | QMessageBox::Cancel, QMessageBox::Cancel);
  if (answer != QMessageBox::Ok) return;
  QString why;
  if (!start_routine(path, &why)) job_done(why, false);
}

// ---- the fit ----

bool IdentifyPanel::start_identify(const QString& path, QString* why) {
  if (running()) {
    if (why) *why = "a job is running: stop it first";
    return false;
  }
  IdentifyOptions opt;
  try {
    opt.params = parse_ident_params(params_->text().toStdString());
  } catch (const std::exception& e) {
    if (why) *why = one_line(e.what());
    return false;
  }
  opt.max_evaluations = evals_->value();
  opt.threads = threads_->value();
  opt.seed = 1;
  opt.stop = &stop_;
  opt.simulations = [this](int done, int budget) {
    const QString text = QString("%1 / %2 simulations").arg(done).arg(budget);
    post([this, text, done, budget] { set_progress(text, double(done) / budget); });
  };
  launch([this, opt, path] {
    try {
      const IdentifyLog log = read_identify_log(path.toStdString(), robot_, routine_);
      const sim::SimConfig base = sim::SimConfig::load(sim::SimConfig::default_path());
      const auto model = sim::RobotModel::load(sim::RobotModel::default_path(), robot_);
      auto r = std::make_shared<IdentifyResult>(identify(log, base, robot_, model, opt));
      PlotSpec plot = identify_trace_plot(log, *r, robot_);
      const QString msg = QString("identified from %1: %2 simulations (%3)")
                              .arg(path)
                              .arg(r->evaluations)
                              .arg(QString::fromStdString(r->stop));
      post([this, r, plot, msg, path] {
        result_log_ = path;
        identify_done(r, plot, msg);
      });
    } catch (const std::exception& e) {
      const QString msg = one_line(e.what());
      post([this, msg] { identify_done(nullptr, {}, msg); });
    }
  });
  return true;
}

void IdentifyPanel::identify_done(std::shared_ptr<IdentifyResult> r, PlotSpec plot,
                                  const QString& message) {
  if (r) {
    result_ = std::move(*r);
    have_result_ = true;
    show_result(plot);
  }
  job_done(message, r != nullptr);
  emit identify_finished(r != nullptr, message);
}

void IdentifyPanel::show_result(const PlotSpec& plot) {
  params_tbl_->setRowCount(static_cast<int>(result_.params.size()));
  int row = 0;
  for (const FittedParam& p : result_.params)
    set_row(params_tbl_, row++,
            {p.param.name, QString::fromStdString(ident_value_text(p.start)),
             QString::fromStdString(ident_fitted_text(p)),
             p.determined ? "determined" : "POORLY DETERMINED by this routine"});
  resid_tbl_->setRowCount(kSignals + 1);
  for (int g = 0; g < kSignals; ++g) {
    const auto i = static_cast<std::size_t>(g);
    set_row(resid_tbl_, g,
            {signal_name(g), signal_unit(g), QString::number(result_.before.rms[i], 'f', 3),
             QString::number(result_.after.rms[i], 'f', 3)});
  }
  set_row(resid_tbl_, kSignals,
          {"cost", "", QString::number(result_.before.cost, 'f', 3),
           QString::number(result_.after.cost, 'f', 3)});
  delete plot_;  // a fresh plot for each result (draw_plot builds its layout)
  plot_ = new QCustomPlot();
  plot_->setMinimumSize(400, 260);
  plot_->setInteractions(QCP::iRangeDrag | QCP::iRangeZoom);
  draw_plot(*plot_, plot);
  plot_box_->addWidget(plot_);
  plot_->replot();
}

void IdentifyPanel::identify_interactive() {
  const QString path = QFileDialog::getOpenFileName(this, "Identify from a routine log", last_log_,
                                                    "Session logs (*.blog);;All files (*)");
  if (path.isEmpty()) return;
  QString why;
  if (!start_identify(path, &why)) job_done(why, false);
}

// ---- saving the fit ----

bool IdentifyPanel::save_json(const QString& path, const std::string& text, QString* why) const {
  std::ofstream f(path.toStdString());
  f << text << "\n";
  if (f.flush()) return true;
  if (why) *why = "cannot write " + path;
  return false;
}

bool IdentifyPanel::save_sim(const QString& path, QString* why) const {
  if (!have_result_) {
    if (why) *why = "no fit yet";
    return false;
  }
  return save_json(
      path, fitted_sim_file(nlohmann::json::object(), result_, result_log_.toStdString()).dump(2),
      why);
}

bool IdentifyPanel::save_overlay(const QString& path, QString* why) const {
  if (!have_result_) {
    if (why) *why = "no fit yet";
    return false;
  }
  return save_json(path, result_.overlay.dump(2), why);
}

}  // namespace bipedlab::ui
