// experiment_panel: the learning pipeline in the app (thesis §5.2-5.5). The operator picks an
// experiment config (resources/experiments/*.json) and an output directory, starts, pauses and
// stops the run, and watches its stage and progress, its log, the learning curve (average
// reward per episode ± std, thesis Fig 5.6) as episodes finish, and at the end the speeds
// before/after (10 s and 60 s walks), the distance over time of both policies (Figs 5.8-5.9)
// and the PCA of the recorded dataset (Fig 5.3). Until a run is done it shows the initial
// gait's run figures, measured once on the panel's robot.
//
// The panel drives its own robot: an embedded simulated robot in lockstep, started for each
// job (jobs/embedded_robot.h), never the robot of the main window's session — or the resident
// at its robot address, where a robot without simulator resets asks the operator to stand it
// up before each episode and after each fall (the prompt bar, Continue F10: docs/operator.md).
// run_experiment (jobs/experiment.h) runs on a worker thread; its callbacks come back to the GUI
// thread as queued calls. A finished run writes the headless command's files
// (jobs/experiment_output.h).
#pragma once

#include <QString>
#include <QWidget>
#include <atomic>
#include <functional>
#include <memory>
#include <thread>

#include "core/gait.h"
#include "jobs/experiment.h"
#include "jobs/operated_link.h"

class QCPErrorBars;
class QCPGraph;
class QCPCurve;
class QComboBox;
class QCustomPlot;
class QLabel;
class QLineEdit;
class QPlainTextEdit;
class QProgressBar;
class QPushButton;
class QTableWidget;

namespace bipedlab::ui {

class EvaluationPanel;
class OperatorPromptBar;

class ExperimentPanel : public QWidget {
  Q_OBJECT

 public:
  explicit ExperimentPanel(const RobotDescription& robot, QWidget* parent = nullptr);
  ~ExperimentPanel() override;  // stops a running job and joins it

  // the config file: loaded and checked now; false with ExperimentConfig's error (it names
  // the key), the previous config stays
  bool set_config(const QString& path, QString* why);
  QString config_path() const { return config_path_; }
  void set_out_dir(const QString& dir);
  QString out_dir() const;

  // start a run; false with the reason (no config, a job running, an output directory that
  // holds a previous run and `overwrite` not given, a directory that cannot be made)
  bool start(bool overwrite, QString* why);
  // the Start button / Learn: start, asking before overwriting a previous run; errors in a
  // dialog
  void start_interactive();
  void set_paused(bool on);
  void stop();  // returns at once; the run ends with "stopped by the operator"

  // a run is in progress (not the initial gait's measurement)
  bool running() const { return busy_.load() && !measuring_; }
  bool paused() const { return pause_.load(); }
  bool done() const { return have_result_; }
  const ExperimentResult& result() const { return result_; }
  QString stage() const { return stage_; }
  int progress_percent() const;
  QString status() const;  // the line under the progress bar (the run's end, or an error)
  QStringList log_lines() const;
  int curve_points() const;       // learning-curve points plotted
  long long robot_steps() const;  // control steps of the panel's robot in the current job
  QStringList written() const { return written_; }  // files of the last finished run
  bool initial_measured() const { return initial_done_; }
  // the speeds table's text (rows: initial gait, initial policy, optimized, improvement; columns:
  // the short and the long walk)
  QString speed_cell(int row, int col) const;
  // measure the initial gait's run figures now (else at the first show)
  void measure_initial_gait();
  // the robustness table of the last run's optimized policy
  EvaluationPanel* evaluation() const { return evaluation_; }
  // the robot of the panel's jobs: "" its own embedded simulated robot (default), HOST:PORT a
  // resident (the default key file); takes effect at the next job
  void set_robot_address(const QString& address);
  QString robot_address() const;
  // a job waits for the operator (the prompt bar shows `prompt_text`); answer_prompt: Continue
  // (true, also F10) or Stop (false)
  bool prompting() const;
  QString prompt_text() const;
  void answer_prompt(bool go);

 signals:
  // a run started (after start() returned true); an episode of its learning stage ended
  // (the session recording marks both); the run ended
  void started(const QString& config_path, int seed);
  void episode_finished(const bipedlab::EpisodeRecord& e);
  void finished(bool ok, const QString& message);
  // an operator prompt or answer (the session recording keeps them as notes)
  void operator_note(const QString& text);

 protected:
  void showEvent(QShowEvent* e) override;

 private:
  void log(const QString& line);
  void set_stage(const QString& stage, double fraction);
  void add_episode(const EpisodeRecord& e);
  void run_done(ExperimentResult r);
  void initial_done(int job, WalkResult shorter, WalkResult longer, QString error);
  void show_speeds();
  void plot_distance();
  void update_buttons();
  void reap();
  // for a job's robot without simulator resets: its operator (the prompt bar) and notes
  std::function<std::unique_ptr<Operator>()> operator_factory();
  OperatedLink::Note operator_notes();

  RobotDescription robot_;
  Gait gait_;
  ExperimentConfig cfg_;
  QString config_path_;
  bool have_config_ = false;
  QComboBox* config_box_ = nullptr;
  QLineEdit* out_ = nullptr;
  QLineEdit* robot_addr_ = nullptr;
  OperatorPromptBar* prompt_ = nullptr;
  QPushButton *start_btn_ = nullptr, *pause_btn_ = nullptr, *stop_btn_ = nullptr;
  QLabel *stage_lbl_ = nullptr, *status_lbl_ = nullptr;
  QProgressBar* bar_ = nullptr;
  QPlainTextEdit* log_ = nullptr;
  QCustomPlot *curve_ = nullptr, *dist_ = nullptr, *pca_ = nullptr;
  QCPGraph* curve_graph_ = nullptr;
  QCPErrorBars* curve_bars_ = nullptr;
  QCPCurve* pca_curve_ = nullptr;
  QTableWidget* speeds_ = nullptr;
  EvaluationPanel* evaluation_ = nullptr;

  std::thread worker_;
  std::atomic<bool> busy_{false}, stop_{false}, pause_{false};  // busy_: a worker runs
  bool measuring_ = false;           // the worker's job is the initial gait's measurement
  int job_ = 0;                      // counts jobs: a stale job's late result is dropped
  std::atomic<long long> steps_{0};  // control steps of the current (or last) job
  QString stage_, status_;
  double fraction_ = 0.0;
  ExperimentResult result_;
  bool have_result_ = false;
  QStringList written_;
  bool initial_started_ = false, initial_done_ = false;
  WalkResult gait_short_, gait_long_;
};

}  // namespace bipedlab::ui
