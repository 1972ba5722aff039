// evaluation_panel: the Experiment tab's robustness table — the optimized policy of the last run
// and the initial gait walked over simulated robots × the evaluation suite's conditions
// (jobs/evaluate.h, as `bipedlab --headless evaluate`), a row per condition: the speeds of both,
// the change, and the policy's falls per walking hour, walks without a fall, time to the first
// fall, heading drift and cost of transport. The walks run on a worker thread (both cores); the
// result comes back to the GUI thread as a queued call.
#pragma once

#include <QString>
#include <QWidget>
#include <atomic>
#include <nlohmann/json.hpp>
#include <thread>

class QLabel;
class QPushButton;
class QSpinBox;
class QTableWidget;

namespace bipedlab::ui {

class EvaluationPanel : public QWidget {
  Q_OBJECT

 public:
  explicit EvaluationPanel(QWidget* parent = nullptr);
  ~EvaluationPanel() override;  // stops a running evaluation after its robot in progress

  // the policy file to evaluate (an experiment's policy_optimized.json); empty: none
  void set_policy(const QString& path);
  void set_suite(const QString& path);  // default: resources/eval/robustness.json
  void set_robots(int n);
  // start; false with the reason (no policy, one running, a bad suite or policy file)
  bool start(QString* why);
  bool running() const { return busy_.load(); }
  bool done() const { return !report_.is_null(); }
  const nlohmann::json& report() const { return report_; }  // with its baseline
  QString cell(int row, int col) const;
  int rows() const;
  QString status() const;

 signals:
  void finished(bool ok, const QString& message);

 private:
  void evaluated(nlohmann::json report, QString error);
  void fill_table();

  QString policy_, suite_;
  QSpinBox* robots_ = nullptr;
  QPushButton* start_btn_ = nullptr;
  QLabel* status_ = nullptr;
  QTableWidget* table_ = nullptr;
  std::thread worker_;
  std::atomic<bool> busy_{false}, stop_{false};
  nlohmann::json report_;
};

}  // namespace bipedlab::ui
