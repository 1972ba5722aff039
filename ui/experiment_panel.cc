#include "ui/experiment_panel.h"

#include <qcustomplot.h>

#include <QComboBox>
#include <QDir>
#include <QFileDialog>
#include <QFileInfo>
#include <QFormLayout>
#include <QGridLayout>
#include <QHBoxLayout>
#include <QHeaderView>
#include <QLabel>
#include <QLineEdit>
#include <QMessageBox>
#include <QMetaObject>
#include <QPlainTextEdit>
#include <QProgressBar>
#include <QPushButton>
#include <QSplitter>
#include <QTableWidget>
#include <QToolButton>
#include <QVBoxLayout>
#include <chrono>

#include "jobs/control_link.h"
#include "jobs/embedded_robot.h"
#include "jobs/experiment_output.h"
#include "jobs/open_robot.h"
#include "jobs/operated_link.h"
#include "net/auth.h"
#include "ui/evaluation_panel.h"
#include "ui/operator_prompt.h"
#include "ui/plot_png.h"
#include "ui/policy_walker.h"

namespace bipedlab::ui {

namespace {
const char* kStages[] = {"record", "fit", "check", "learn", "evaluate"};
const QColor kInitial(31, 119, 180), kOptimized(214, 39, 40), kGait(120, 120, 120);

int stage_index(const QString& s) {
  for (int i = 0; i < 5; ++i)
    if (s == kStages[i]) return i;
  return -1;
}

QCustomPlot* make_plot(const QString& title, const QString& x, const QString& y) {
  auto* p = new QCustomPlot();
  p->setMinimumSize(260, 200);
  p->plotLayout()->insertRow(0);
  p->plotLayout()->addElement(0, 0, new QCPTextElement(p, title, QFont("sans", 9, QFont::Bold)));
  p->xAxis->setLabel(x);
  p->yAxis->setLabel(y);
  p->setInteractions(QCP::iRangeDrag | QCP::iRangeZoom);
  QFont f = p->legend->font();
  f.setPointSize(8);
  p->legend->setFont(f);
  return p;
}

void fit_axes(QCustomPlot* p) {
  p->rescaleAxes();
  for (QCPAxis* a : {p->xAxis, p->yAxis}) {
    const QCPRange r = a->range();
    const double pad = r.size() > 0 ? 0.05 * r.size() : 0.5;
    a->setRange(r.lower - pad, r.upper + pad);
  }
  p->replot();
}

QVector<double> vec(const std::vector<double>& v) { return QVector<double>(v.begin(), v.end()); }

QString speed_text(const WalkResult& w) {
  if (!w.ok && w.duration_s <= 0) return "–";
  QString s = QString::number(w.speed_cm_s, 'f', 2);
  if (w.falls > 0) s += QString(" (%1 fall%2)").arg(w.falls).arg(w.falls > 1 ? "s" : "");
  return s;
}

// a result's figure for one kind of walk ("initial_short" ..., its report key's stem): with
// eval.runs > 1 the report's mean ± sd over the walks and their falls summed; else the walk's
QString eval_text(const nlohmann::json& report, const WalkResult& first, const char* kind,
                  const std::string& stem) {
  const auto walks = report.find("eval_walks");
  if (walks == report.end() || !walks->contains(kind) || walks->at(kind).size() < 2)
    return speed_text(first);
  int falls = 0;
  for (const nlohmann::json& w : walks->at(kind)) falls += w.value("falls", 0);
  QString s = QString("%1 ± %2 (%3 walks")
                  .arg(report.value(stem + "_cm_s", 0.0), 0, 'f', 2)
                  .arg(report.value(stem + "_sd_cm_s", 0.0), 0, 'f', 2)
                  .arg(walks->at(kind).size());
  if (falls > 0) s += QString(", %1 fall%2").arg(falls).arg(falls > 1 ? "s" : "");
  return s + ")";
}

// the panel's robot: the embedded simulated robot in lockstep that `bipedlab --headless
// experiment` opens for the same config (its seed and estimator; its IMU calibrated first unless
// the experiment's own stage does it), with its link — or the resident at `address`, which keeps
// its own calibration. A robot without simulator resets gets the operator's prompts (`op`)
struct PanelRobot {
  RobotSpec spec;  // what was opened (learn.tests_beside's twin is its like)
  RobotHandle robot;
  std::unique_ptr<ControlLink>& link = robot.link;
  OperatedLink* operated = nullptr;
  PanelRobot(const ExperimentConfig& cfg, bool calibrate, const std::string& address,
             const std::function<std::unique_ptr<Operator>()>& op, OperatedLink::Note note) {
    spec.client_name = "bipedlab-app-experiment";
    spec.seed = cfg.seed;
    spec.estimator = address.empty() ? cfg.estimator : "";
    spec.connect = address;
    spec.calibrate = address.empty() && calibrate && !cfg.calibrate;
    robot = open_robot(spec);
    if (link->sim_resets()) return;
    auto ol =
        std::make_unique<OperatedLink>(std::move(link), op(), UprightConfig{}, std::move(note));
    ol->set_getup(cfg.getup);
    operated = ol.get();
    link = std::move(ol);
  }
};
}  // namespace

ExperimentPanel::ExperimentPanel(const RobotDescription& robot, QWidget* parent)
    : QWidget(parent), robot_(robot), gait_(Gait::load(Gait::default_path(), robot_)) {
  auto* v = new QVBoxLayout(this);
  auto* form = new QFormLayout();
  // the config: the experiments in resources/experiments, or any file
  auto* cr = new QHBoxLayout();
  config_box_ = new QComboBox();
  config_box_->setToolTip("the experiment config (resources/experiments/*.json, docs/learning.md)");
  const QDir dir(QString::fromStdString(resource_path("experiments")));
  for (const QFileInfo& f : dir.entryInfoList({"*.json"}, QDir::Files, QDir::Name))
    config_box_->addItem(f.fileName(), f.absoluteFilePath());
  auto* browse = new QToolButton();
  browse->setText("…");
  browse->setToolTip("another experiment config file");
  cr->addWidget(config_box_, 1);
  cr->addWidget(browse);
  form->addRow("config", cr);
  auto* orow = new QHBoxLayout();
  out_ = new QLineEdit();
  out_->setToolTip("where the run's report.json, episodes.csv, policies and plots go");
  auto* obrowse = new QToolButton();
  obrowse->setText("…");
  orow->addWidget(out_, 1);
  orow->addWidget(obrowse);
  form->addRow("output", orow);
  auto* br = new QHBoxLayout();
  start_btn_ = new QPushButton("Start");
  start_btn_->setToolTip("record the initial gait, fit, check, learn, evaluate (Learn, F10)");
  pause_btn_ = new QPushButton("Pause");
  pause_btn_->setCheckable(true);
  pause_btn_->setToolTip("hold the run between control steps (the panel's robot waits)");
  stop_btn_ = new QPushButton("Stop");
  stop_btn_->setToolTip("end the run now (nothing is written)");
  br->addWidget(start_btn_);
  br->addWidget(pause_btn_);
  br->addWidget(stop_btn_);
  br->addStretch(1);
  form->addRow(br);
  auto* sr = new QHBoxLayout();
  stage_lbl_ = new QLabel("–");
  stage_lbl_->setMinimumWidth(160);
  bar_ = new QProgressBar();
  bar_->setRange(0, 100);
  bar_->setValue(0);
  sr->addWidget(stage_lbl_);
  sr->addWidget(bar_, 1);
  form->addRow("stage", sr);
  status_lbl_ = new QLabel("–");
  status_lbl_->setWordWrap(true);
  form->addRow("status", status_lbl_);
  robot_addr_ = new QLineEdit();
  robot_addr_->setPlaceholderText("the panel's own simulated robot (lockstep)");
  robot_addr_->setToolTip(
      "empty: the run drives its own embedded simulated robot in lockstep, not the robot of the "
      "Robot panel; HOST:PORT: the resident there (the default key file). A robot without "
      "simulator resets (a real one, --as-hardware) asks you to stand it up before each "
      "episode and after each fall (docs/operator.md)");
  form->addRow("robot", robot_addr_);
  v->addLayout(form);
  prompt_ = new OperatorPromptBar();
  v->addWidget(prompt_);

  // results: learning curve, distance before/after, PCA, speeds; the log below
  auto* split = new QSplitter(Qt::Vertical);
  auto* grid_w = new QWidget();
  auto* grid = new QGridLayout(grid_w);
  grid->setContentsMargins(0, 0, 0, 0);
  curve_ = make_plot("Learning curve (thesis Fig 5.6)", "episode", "average reward per step");
  curve_graph_ = curve_->addGraph();
  curve_graph_->setName("average reward ± std");
  curve_graph_->setPen(QPen(kInitial, 1.6));
  curve_graph_->setScatterStyle(QCPScatterStyle(QCPScatterStyle::ssDisc, kInitial, kInitial, 5));
  curve_bars_ = new QCPErrorBars(curve_->xAxis, curve_->yAxis);
  curve_bars_->setDataPlottable(curve_graph_);
  curve_bars_->setPen(QPen(kInitial.lighter(130)));
  curve_bars_->removeFromLegend();
  dist_ = make_plot("Distance over time: before / after (Figs 5.8-5.9)", "time (s)",
                    "forward distance (m)");
  dist_->legend->setVisible(true);
  dist_->axisRect()->insetLayout()->setInsetAlignment(0, Qt::AlignTop | Qt::AlignLeft);
  pca_ = make_plot("PCA of the recorded states (Fig 5.3)", "state PC1", "state PC2");
  pca_curve_ = new QCPCurve(pca_->xAxis, pca_->yAxis);
  pca_curve_->setLineStyle(QCPCurve::lsNone);  // the runs' orbits, as dots
  pca_curve_->setScatterStyle(
      QCPScatterStyle(QCPScatterStyle::ssDisc, QColor(44, 160, 44), QColor(44, 160, 44), 3));
  speeds_ = new QTableWidget(4, 2);
  speeds_->setHorizontalHeaderLabels({"10 s walk (cm/s)", "60 s walk (cm/s)"});
  speeds_->setVerticalHeaderLabels(
      {"initial gait", "initial policy", "optimized policy", "improvement"});
  speeds_->horizontalHeader()->setSectionResizeMode(QHeaderView::Stretch);
  speeds_->setEditTriggers(QAbstractItemView::NoEditTriggers);
  speeds_->setToolTip(
      "initial gait: the time-indexed gait (gait mode); initial policy: the inverse-prediction "
      "policy; optimized: with the learned actor's mean. Forward speed from the simulator's "
      "ground truth");
  for (int r = 0; r < 4; ++r)
    for (int c = 0; c < 2; ++c) speeds_->setItem(r, c, new QTableWidgetItem("–"));
  auto* speeds_box = new QWidget();
  auto* sv = new QVBoxLayout(speeds_box);
  sv->setContentsMargins(0, 0, 0, 0);
  auto* st = new QLabel("<b>Speed before / after</b>");
  sv->addWidget(st);
  sv->addWidget(speeds_, 1);
  // the robustness of the optimized policy against the initial gait (jobs/evaluate.h)
  sv->addWidget(new QLabel("<b>Robustness: the evaluation suite</b>"));
  evaluation_ = new EvaluationPanel();
  sv->addWidget(evaluation_, 2);
  grid->addWidget(curve_, 0, 0);
  grid->addWidget(dist_, 0, 1);
  grid->addWidget(pca_, 1, 0);
  grid->addWidget(speeds_box, 1, 1);
  grid->setColumnStretch(0, 1);
  grid->setColumnStretch(1, 1);
  grid->setRowStretch(0, 1);
  grid->setRowStretch(1, 1);
  split->addWidget(grid_w);
  log_ = new QPlainTextEdit();
  log_->setReadOnly(true);
  log_->setMaximumBlockCount(5000);
  log_->setFont(QFontDatabase::systemFont(QFontDatabase::FixedFont));
  split->addWidget(log_);
  split->setStretchFactor(0, 5);
  split->setStretchFactor(1, 1);
  split->setSizes({600, 100});
  v->addWidget(split, 1);

  connect(config_box_, QOverload<int>::of(&QComboBox::activated), this, [this](int i) {
    QString why;
    if (!set_config(config_box_->itemData(i).toString(), &why))
      QMessageBox::critical(this, "Invalid experiment config", why);
  });
  connect(browse, &QToolButton::clicked, this, [this] {
    const QString f = QFileDialog::getOpenFileName(this, "Experiment config", config_path_,
                                                   "Experiment (*.json)");
    if (f.isEmpty()) return;
    QString why;
    if (!set_config(f, &why)) QMessageBox::critical(this, "Invalid experiment config", why);
  });
  connect(obrowse, &QToolButton::clicked, this, [this] {
    const QString d = QFileDialog::getExistingDirectory(this, "Output directory", out_->text());
    if (!d.isEmpty()) out_->setText(d);
  });
  connect(start_btn_, &QPushButton::clicked, this, &ExperimentPanel::start_interactive);
  connect(pause_btn_, &QPushButton::toggled, this, &ExperimentPanel::set_paused);
  connect(stop_btn_, &QPushButton::clicked, this, &ExperimentPanel::stop);

  QString why;
  const QString quick = QString::fromStdString(resource_path("experiments/quick.json"));
  if (!set_config(quick, &why)) status_lbl_->setText(why);
  update_buttons();
}

ExperimentPanel::~ExperimentPanel() {
  stop_.store(true);
  pause_.store(false);
  if (worker_.joinable()) worker_.join();
}

bool ExperimentPanel::set_config(const QString& path, QString* why) {
  if (running()) {
    if (why) *why = "a run is in progress: stop it before choosing another config";
    return false;
  }
  try {
    cfg_ = ExperimentConfig::load(path.toStdString());
  } catch (const std::exception& e) {
    const QString err = QString::fromStdString(e.what());
    status_ = err;
    status_lbl_->setText(err);
    if (why) *why = err;
    // the box shows the config in use
    const int keep = config_box_->findData(config_path_);
    if (keep >= 0) config_box_->setCurrentIndex(keep);
    return false;
  }
  const QString old_default =
      config_path_.isEmpty()
          ? QString()
          : QDir::home().filePath("bipedlab-runs/" + QFileInfo(config_path_).baseName());
  config_path_ = path;
  have_config_ = true;
  int i = config_box_->findData(QFileInfo(path).absoluteFilePath());
  if (i < 0) {
    config_box_->addItem(QFileInfo(path).fileName(), QFileInfo(path).absoluteFilePath());
    i = config_box_->count() - 1;
  }
  config_box_->setCurrentIndex(i);
  if (out_->text().isEmpty() || out_->text() == old_default)
    out_->setText(QDir::home().filePath("bipedlab-runs/" + QFileInfo(path).baseName()));
  status_ = QString("config %1: %2 record run(s), %3 min of learning, %4 s / %5 s evaluation")
                .arg(QFileInfo(path).fileName())
                .arg(cfg_.record.runs)
                .arg(cfg_.learn_minutes)
                .arg(cfg_.eval_short_s)
                .arg(cfg_.eval_long_s);
  status_lbl_->setText(status_);
  speeds_->setHorizontalHeaderLabels({QString("%1 s walk (cm/s)").arg(cfg_.eval_short_s),
                                      QString("%1 s walk (cm/s)").arg(cfg_.eval_long_s)});
  if (!busy_.load()) {
    initial_started_ = initial_done_ = false;  // measured again, for these durations
    if (isVisible()) measure_initial_gait();
  }
  return true;
}

void ExperimentPanel::set_out_dir(const QString& dir) { out_->setText(dir); }
QString ExperimentPanel::out_dir() const { return out_->text().trimmed(); }

void ExperimentPanel::reap() {
  if (!busy_.load() && worker_.joinable()) worker_.join();
}

std::function<std::unique_ptr<Operator>()> ExperimentPanel::operator_factory() {
  return [this] { return std::make_unique<GuiOperator>(prompt_, stop_); };
}

OperatedLink::Note ExperimentPanel::operator_notes() {
  return [this](const std::string& text) {
    const QString line = QString::fromStdString(text);
    QMetaObject::invokeMethod(
        this,
        [this, line] {
          log(line);
          emit operator_note(line);
        },
        Qt::QueuedConnection);
  };
}

void ExperimentPanel::set_robot_address(const QString& address) { robot_addr_->setText(address); }

QString ExperimentPanel::robot_address() const { return robot_addr_->text().trimmed(); }

bool ExperimentPanel::prompting() const { return prompt_->prompting(); }

QString ExperimentPanel::prompt_text() const { return prompt_->text(); }

void ExperimentPanel::answer_prompt(bool go) { prompt_->answer(go); }

void ExperimentPanel::showEvent(QShowEvent* e) {
  QWidget::showEvent(e);
  if (!initial_started_ && !busy_.load()) measure_initial_gait();
}

void ExperimentPanel::measure_initial_gait() {
  if (busy_.load() || !have_config_) return;
  reap();
  measuring_ = true;
  const int job = ++job_;
  initial_started_ = true;
  initial_done_ = false;
  stop_.store(false);
  steps_.store(0);
  busy_.store(true);
  const ExperimentConfig cfg = cfg_;
  log(QString("measuring the initial gait (gait mode): %1 s and %2 s walks")
          .arg(cfg.eval_short_s)
          .arg(cfg.eval_long_s));
  const std::string address = robot_address().toStdString();
  worker_ = std::thread([this, cfg, job, address] {
    WalkResult a, b;
    QString err;
    try {
      PanelRobot pr(cfg, false, address, operator_factory(), operator_notes());
      StoppableLink link(*pr.link, stop_, &pause_, StoppableLink::Follow::kNothing, &steps_);
      WalkConfig wc;
      wc.seed = cfg.seed;
      wc.duration_s = cfg.eval_short_s;
      a = walk_gait(link, robot_, gait_, wc);
      wc.duration_s = cfg.eval_long_s;
      if (a.ok) b = walk_gait(link, robot_, gait_, wc);
      if (!a.ok) err = QString::fromStdString(a.error);
      if (a.ok && !b.ok) err = QString::fromStdString(b.error);
    } catch (const std::exception& e) {
      err = e.what();
    }
    busy_.store(false);
    QMetaObject::invokeMethod(
        this, [this, job, a, b, err] { initial_done(job, a, b, err); }, Qt::QueuedConnection);
  });
  update_buttons();
}

void ExperimentPanel::initial_done(int job, WalkResult shorter, WalkResult longer, QString error) {
  if (job != job_) return;  // a measurement that gave way to a run
  measuring_ = false;
  reap();
  update_buttons();
  if (!error.isEmpty()) {
    log("initial gait: " + error);
    return;
  }
  gait_short_ = std::move(shorter);
  gait_long_ = std::move(longer);
  initial_done_ = true;
  log(QString("initial gait: %1 cm/s (%2 s), %3 cm/s (%4 s)")
          .arg(gait_short_.speed_cm_s, 0, 'f', 2)
          .arg(cfg_.eval_short_s)
          .arg(gait_long_.speed_cm_s, 0, 'f', 2)
          .arg(cfg_.eval_long_s));
  show_speeds();
}

bool ExperimentPanel::start(bool overwrite, QString* why) {
  auto refuse = [&](const QString& w) {
    if (why) *why = w;
    return false;
  };
  if (!have_config_) return refuse("no experiment config: choose one");
  if (running()) return refuse("a run is in progress");
  const QString out = out_dir();
  if (out.isEmpty()) return refuse("no output directory: choose one");
  if (holds_previous_run(out.toStdString()) && !overwrite)
    return refuse(QString("%1 holds a previous run (report.json): confirm to overwrite it, or "
                          "choose another output directory")
                      .arg(out));
  if (!QDir().mkpath(out)) return refuse(QString("cannot create the directory %1").arg(out));
  if (busy_.load()) {
    // the initial gait's measurement gives way to the run (measured again at the next show)
    stop_.store(true);
    pause_.store(false);
    if (worker_.joinable()) worker_.join();
    initial_started_ = false;
  }
  reap();
  measuring_ = false;
  ++job_;
  // a fresh run
  stop_.store(false);
  pause_.store(false);
  pause_btn_->setChecked(false);
  steps_.store(0);
  have_result_ = false;
  result_ = ExperimentResult();
  written_.clear();
  curve_graph_->data()->clear();
  curve_bars_->data()->clear();
  curve_->replot();
  log_->clear();
  status_ = "running";
  status_lbl_->setText(QString("running %1 → %2").arg(QFileInfo(config_path_).fileName(), out));
  set_stage("record", 0.0);
  busy_.store(true);
  const ExperimentConfig cfg = cfg_;
  log(QString("experiment %1 (seed %2) → %3").arg(config_path_).arg(cfg.seed).arg(out));
  const std::string address = robot_address().toStdString();
  worker_ = std::thread([this, cfg, address] {
    ExperimentResult r;
    try {
      PanelRobot pr(cfg, true, address, operator_factory(), operator_notes());
      StoppableLink link(*pr.link, stop_, &pause_, StoppableLink::Follow::kNothing, &steps_);
      ExperimentHooks h;
      h.progress = [this](const std::string& l) {
        const QString line = QString::fromStdString(l);
        QMetaObject::invokeMethod(
            this, [this, line] { log(line); }, Qt::QueuedConnection);
      };
      // the fit reports every epoch: post a stage change, or a step of ≥ 1 %, only
      std::string last_stage;
      double last_fraction = -1.0;
      h.stage = [this, last_stage, last_fraction](const std::string& s, double f) mutable {
        if (s == last_stage && f < 1.0 && f - last_fraction < 0.01) return;
        last_stage = s;
        last_fraction = f;
        const QString qs = QString::fromStdString(s);
        QMetaObject::invokeMethod(
            this, [this, qs, f] { set_stage(qs, f); }, Qt::QueuedConnection);
      };
      h.episode = [this](const EpisodeRecord& e) {
        QMetaObject::invokeMethod(
            this, [this, e] { add_episode(e); }, Qt::QueuedConnection);
      };
      h.stop = &stop_;
      h.pause = &pause_;
      h.twin = [spec = pr.spec] { return open_twin(spec); };  // learn.tests_beside
      r = run_experiment(link, robot_, gait_, cfg, h);
      if (pr.operated) r.report["operator"] = operator_report(*pr.operated);
    } catch (const std::exception& e) {
      r.error = e.what();
    }
    auto shared = std::make_shared<ExperimentResult>(std::move(r));
    busy_.store(false);
    QMetaObject::invokeMethod(
        this, [this, shared] { run_done(std::move(*shared)); }, Qt::QueuedConnection);
  });
  update_buttons();
  emit started(config_path_, static_cast<int>(cfg.seed));
  return true;
}

void ExperimentPanel::start_interactive() {
  QString why;
  bool overwrite = false;
  if (holds_previous_run(out_dir().toStdString())) {
    overwrite = QMessageBox::question(
                    this, "Overwrite the previous run?",
                    QString("%1 holds a previous run (report.json). Overwrite it?").arg(out_dir()),
                    QMessageBox::Yes | QMessageBox::No, QMessageBox::No) == QMessageBox::Yes;
    if (!overwrite) return;
  }
  if (!start(overwrite, &why)) QMessageBox::warning(this, "Cannot start the experiment", why);
}

void ExperimentPanel::set_paused(bool on) {
  pause_.store(on && running());
  if (pause_btn_->isChecked() != pause_.load()) pause_btn_->setChecked(pause_.load());
  pause_btn_->setText(pause_.load() ? "Resume" : "Pause");
  if (running()) log(on ? "paused" : "resumed");
  set_stage(stage_, fraction_);
}

void ExperimentPanel::stop() {
  if (!running()) return;
  stop_.store(true);
  pause_.store(false);
  log("stop requested");
}

void ExperimentPanel::log(const QString& line) { log_->appendPlainText(line); }

void ExperimentPanel::set_stage(const QString& stage, double fraction) {
  stage_ = stage;
  fraction_ = fraction;
  const int i = stage_index(stage);
  QString text = i >= 0 ? QString("%1/5 %2").arg(i + 1).arg(stage) : stage;
  if (pause_.load()) text += " (paused)";
  stage_lbl_->setText(text.isEmpty() ? "–" : text);
  bar_->setValue(int(std::lround(100.0 * std::clamp(fraction, 0.0, 1.0))));
}

int ExperimentPanel::progress_percent() const { return bar_->value(); }
QString ExperimentPanel::status() const { return status_lbl_->text(); }
QStringList ExperimentPanel::log_lines() const {
  return log_->toPlainText().split('\n', Qt::SkipEmptyParts);
}
int ExperimentPanel::curve_points() const { return curve_graph_->data()->size(); }
long long ExperimentPanel::robot_steps() const { return steps_.load(); }

void ExperimentPanel::add_episode(const EpisodeRecord& e) {
  curve_graph_->addData(e.episode, e.reward_mean);
  curve_bars_->addData(e.reward_std);
  fit_axes(curve_);
  emit episode_finished(e);
}

void ExperimentPanel::run_done(ExperimentResult r) {
  reap();
  const QString out = out_dir();
  if (!r.ok) {
    const QString err = QString::fromStdString(r.error);
    const bool by_operator = err.contains("stopped by the operator");
    status_lbl_->setText(by_operator ? QString("%1 (nothing written)").arg(err)
                                     : QString("failed: %1").arg(err));
    log(status_lbl_->text());
    set_stage(stage_, fraction_);
    update_buttons();
    emit finished(false, err);
    return;
  }
  nlohmann::json report = r.report;
  report["command"] = "experiment";
  report["host"] = "bipedlab app (experiment panel)";
  report["estimator_config"] = estimator_config_of(cfg_.estimator);  // as the headless run's
  report["config"] = config_path_.toStdString();
  report["out"] = out.toStdString();
  std::vector<std::string> problems;
  const PlotWriter png = [](const PlotSpec& spec, const std::string& path, std::string* why) {
    return save_plot_png(spec, path, why);
  };
  written_.clear();
  for (const std::string& f :
       write_experiment_outputs(r, report, out.toStdString(), png, &problems))
    written_ << QString::fromStdString(f);
  for (const std::string& p : problems) log(QString("not written: %1").arg(p.c_str()));
  result_ = std::move(r);
  have_result_ = true;
  evaluation_->set_policy(QDir(out).filePath("policy_optimized.json"));
  // the PCA of the recorded dataset
  if (result_.dataset.size() > 2) {
    const PcaResult pca = pca_of(result_.dataset);
    QVector<double> x(int(pca.state_pc.rows())), y(x.size());
    for (int i = 0; i < x.size(); ++i) {
      x[i] = pca.state_pc(i, 0);
      y[i] = pca.state_pc(i, 1);
    }
    pca_curve_->setData(x, y);
    if (auto* title = qobject_cast<QCPTextElement*>(pca_->plotLayout()->element(0, 0)))
      title->setText(
          QString("PCA of the recorded states (Fig 5.3)\n%1 states; 2 PCs: %2 % of the variance")
              .arg(x.size())
              .arg(100 * pca.state_var2, 0, 'f', 0));
    fit_axes(pca_);
  }
  show_speeds();
  const auto& j = result_.report;
  status_lbl_->setText(
      QString("done: %1 episodes; %2 s walk %3 → %4 cm/s (%5 %); wrote %6 files to %7")
          .arg(result_.episodes.size())
          .arg(cfg_.eval_short_s)
          .arg(j.value("speed_initial_cm_s", 0.0), 0, 'f', 2)
          .arg(j.value("speed_optimized_cm_s", 0.0), 0, 'f', 2)
          .arg(j.value("improvement_pct", 0.0), 0, 'f', 1)
          .arg(written_.size())
          .arg(out));
  log(status_lbl_->text());
  update_buttons();
  if (!initial_started_ && isVisible()) measure_initial_gait();  // it gave way to the run
  emit finished(true, status_lbl_->text());
}

QString ExperimentPanel::speed_cell(int row, int col) const {
  const QTableWidgetItem* it = speeds_->item(row, col);
  return it ? it->text() : QString();
}

void ExperimentPanel::show_speeds() {
  plot_distance();
  auto set = [&](int row, int col, const QString& t) { speeds_->item(row, col)->setText(t); };
  if (initial_done_) {
    set(0, 0, speed_text(gait_short_));
    set(0, 1, speed_text(gait_long_));
  }
  if (have_result_) {
    const auto& j = result_.report;
    set(1, 0, eval_text(j, result_.initial_short, "initial_short", "speed_initial"));
    set(1, 1, eval_text(j, result_.initial_long, "initial_long", "speed_initial_60s"));
    set(2, 0, eval_text(j, result_.optimized_short, "optimized_short", "speed_optimized"));
    set(2, 1, eval_text(j, result_.optimized_long, "optimized_long", "speed_optimized_60s"));
    set(3, 0, QString("%1 %").arg(j.value("improvement_pct", 0.0), 0, 'f', 1));
    set(3, 1, QString("%1 %").arg(j.value("improvement_60s_pct", 0.0), 0, 'f', 1));
  } else {
    for (int r = 1; r < 4; ++r)
      for (int c = 0; c < 2; ++c) set(r, c, "–");
  }
}

void ExperimentPanel::plot_distance() {
  dist_->clearGraphs();
  auto add = [&](const QString& name, const WalkResult& w, const QPen& pen) {
    QCPGraph* g = dist_->addGraph();
    g->setName(QString("%1 (%2 cm/s)").arg(name).arg(w.speed_cm_s, 0, 'f', 2));
    g->setPen(pen);
    g->setData(vec(w.trace_t), vec(w.trace_x), true);
  };
  if (initial_done_)
    add("initial gait", gait_long_, QPen(kGait, have_result_ ? 1.2 : 1.6, Qt::DashLine));
  if (have_result_) {
    add("initial policy", result_.initial_long, QPen(kInitial, 1.6));
    add("optimized", result_.optimized_long, QPen(kOptimized, 1.6));
  }
  fit_axes(dist_);
}

void ExperimentPanel::update_buttons() {
  const bool run = running();
  const bool measuring = busy_.load() && measuring_;
  start_btn_->setEnabled(!run && have_config_);
  pause_btn_->setEnabled(run);
  stop_btn_->setEnabled(run);
  config_box_->setEnabled(!run);
  out_->setEnabled(!run);
  if (measuring) stage_lbl_->setText("measuring the initial gait");
}

}  // namespace bipedlab::ui
