#include "ui/evaluation_panel.h"

#include <QHBoxLayout>
#include <QHeaderView>
#include <QLabel>
#include <QMetaObject>
#include <QPushButton>
#include <QSpinBox>
#include <QTableWidget>
#include <QVBoxLayout>

#include "jobs/evaluate.h"

namespace bipedlab::ui {

namespace {
const QStringList kColumns = {
    "condition",    "optimized cm/s", "initial cm/s",  "change", "falls / h",        "no fall",
    "first fall s", "heading °/min",  "initial °/min", "CoT",    "cm/s until a fall"};

QString num(const nlohmann::json& v, int digits) {
  return v.is_null() ? QString("–") : QString::number(v.get<double>(), 'f', digits);
}

// the policy and its baseline on the same robots, as `evaluate` does
nlohmann::json run_evaluation(const std::string& policy, const std::string& suite, int robots,
                              const std::atomic<bool>* stop) {
  const EvalSuite s = EvalSuite::load(suite);
  EvalOptions o;
  o.robots = robots;
  o.seed = s.seed;
  o.stop = stop;
  return evaluate_with_baseline(policy_subject(policy), s, o);
}
}  // namespace

EvaluationPanel::EvaluationPanel(QWidget* parent)
    : QWidget(parent), suite_(QString::fromStdString(EvalSuite::default_path())) {
  auto* v = new QVBoxLayout(this);
  v->setContentsMargins(0, 0, 0, 0);
  auto* row = new QHBoxLayout();
  start_btn_ = new QPushButton("Evaluate robustness");
  start_btn_->setToolTip(
      "walk the optimized policy and the initial gait over simulated robots × "
      "the suite's conditions (resources/eval/robustness.json)");
  robots_ = new QSpinBox();
  robots_->setRange(1, 100);
  robots_->setValue(3);
  robots_->setPrefix("robots: ");
  status_ = new QLabel("no policy yet: a finished run's optimized policy is evaluated");
  row->addWidget(start_btn_);
  row->addWidget(robots_);
  row->addWidget(status_, 1);
  v->addLayout(row);
  table_ = new QTableWidget(0, int(kColumns.size()));
  table_->setHorizontalHeaderLabels(kColumns);
  table_->horizontalHeader()->setSectionResizeMode(QHeaderView::ResizeToContents);
  table_->setEditTriggers(QAbstractItemView::NoEditTriggers);
  v->addWidget(table_);
  start_btn_->setEnabled(false);
  connect(start_btn_, &QPushButton::clicked, this, [this] {
    QString why;
    if (!start(&why)) status_->setText(why);
  });
}

EvaluationPanel::~EvaluationPanel() {
  stop_.store(true);
  if (worker_.joinable()) worker_.join();
}

void EvaluationPanel::set_policy(const QString& path) {
  policy_ = path;
  start_btn_->setEnabled(!policy_.isEmpty() && !running());
  if (!running())
    status_->setText(policy_.isEmpty() ? QString("no policy") : QString("ready: %1").arg(path));
}

void EvaluationPanel::set_suite(const QString& path) { suite_ = path; }
void EvaluationPanel::set_robots(int n) { robots_->setValue(n); }

bool EvaluationPanel::start(QString* why) {
  if (policy_.isEmpty()) return (*why = "no policy to evaluate: finish a run first"), false;
  if (running()) return (*why = "an evaluation is running"), false;
  if (worker_.joinable()) worker_.join();
  busy_.store(true);
  start_btn_->setEnabled(false);
  status_->setText(QString("evaluating on %1 robots…").arg(robots_->value()));
  worker_ = std::thread(
      [this, p = policy_.toStdString(), s = suite_.toStdString(), n = robots_->value()] {
        nlohmann::json report;
        QString error;
        try {
          report = run_evaluation(p, s, n, &stop_);
        } catch (const std::exception& e) {
          error = e.what();
        }
        QMetaObject::invokeMethod(
            this, [this, report, error] { evaluated(report, error); }, Qt::QueuedConnection);
      });
  return true;
}

void EvaluationPanel::evaluated(nlohmann::json report, QString error) {
  if (worker_.joinable()) worker_.join();
  busy_.store(false);
  start_btn_->setEnabled(!policy_.isEmpty());
  if (!error.isEmpty()) {
    status_->setText("evaluation failed: " + error);
    emit finished(false, error);
    return;
  }
  report_ = std::move(report);
  fill_table();
  const nlohmann::json& all = report_["overall"];
  status_->setText(QString("%1 walks: %2 falls per walking hour, %3 % without a fall (%4 s)")
                       .arg(all["walks"].get<int>())
                       .arg(all["falls_per_hour"].get<double>(), 0, 'f', 2)
                       .arg(100.0 * all["share_without_fall"].get<double>(), 0, 'f', 0)
                       .arg(report_["wall_seconds"].get<double>(), 0, 'f', 0));
  emit finished(true, status_->text());
}

void EvaluationPanel::fill_table() {
  const nlohmann::json& conds = report_["conditions"];
  const nlohmann::json& base = report_["baseline"]["conditions"];
  table_->setRowCount(int(conds.size()));
  for (int r = 0; r < int(conds.size()); ++r) {
    const nlohmann::json& c = conds[std::size_t(r)];
    const nlohmann::json& b = base[std::size_t(r)];
    const double v0 = b["speed_cm_s"].get<double>(), v1 = c["speed_cm_s"].get<double>();
    const QStringList cells = {
        QString::fromStdString(c["name"].get<std::string>()),
        QString("%1 ± %2").arg(v1, 0, 'f', 2).arg(c["speed_se_cm_s"].get<double>(), 0, 'f', 2),
        QString("%1 ± %2").arg(v0, 0, 'f', 2).arg(b["speed_se_cm_s"].get<double>(), 0, 'f', 2),
        v0 != 0.0 ? QString("%1 %").arg(100.0 * (v1 - v0) / std::abs(v0), 0, 'f', 0) : "–",
        num(c["falls_per_hour"], 1),
        QString("%1 %").arg(100.0 * c["share_without_fall"].get<double>(), 0, 'f', 0),
        num(c["first_fall_s"], 1),
        num(c["heading_drift_deg_min"], 1),
        num(b["heading_drift_deg_min"], 1),
        num(c["cost_of_transport"], 2),
        num(c["speed_until_fall_cm_s"], 2)};
    for (int k = 0; k < cells.size(); ++k) table_->setItem(r, k, new QTableWidgetItem(cells[k]));
  }
}

QString EvaluationPanel::cell(int row, int col) const {
  const QTableWidgetItem* i = table_->item(row, col);
  return i ? i->text() : QString();
}

int EvaluationPanel::rows() const { return table_->rowCount(); }
QString EvaluationPanel::status() const { return status_->text(); }

}  // namespace bipedlab::ui
