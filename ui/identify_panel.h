// identify_panel: identification in the app (docs/identify.md) — the Identify tab. "Identification
// routine…" records the routine (jobs/identify_recording.h, as `identify-routine` does) on the
// app's robot: with the Robot panel on the embedded simulated robot, the panel's own embedded
// robot in lockstep (seed 1, what `identify-routine` without --connect opens); with a resident,
// that resident through the app's own connection (the controller's; Esc and the panel's Stop
// both stop it). "Identify…" fits the simulator to a routine log (jobs/identify.h) and shows
// the parameters (start, fitted ± half-width, determined or not), the residuals before and after
// per signal and the recorded-vs-simulated traces; the fit saves as a sim.json or an overlay.
// Both jobs run on a worker thread; their callbacks come back to the GUI thread as queued calls.
// Stop ends the routine between two control steps (the robot is sent STOP: it holds where it is)
// or the fit after its current generation.
#pragma once

#include <QString>
#include <QWidget>
#include <atomic>
#include <functional>
#include <memory>
#include <thread>

#include "core/gait.h"
#include "core/plot_spec.h"
#include "jobs/control_link.h"
#include "jobs/identify.h"
#include "jobs/identify_routine.h"

class QCustomPlot;
class QLabel;
class QLineEdit;
class QProgressBar;
class QPushButton;
class QSpinBox;
class QTableWidget;
class QVBoxLayout;

namespace bipedlab::ui {

class Session;

class IdentifyPanel : public QWidget {
  Q_OBJECT

 public:
  explicit IdentifyPanel(Session* session, QWidget* parent = nullptr);
  ~IdentifyPanel() override;  // shutdown()

  // record the routine into `path` on the app's robot; false with the reason (a job running, not
  // the controller of the resident)
  bool start_routine(const QString& path, QString* why);
  // the button: where to save, the warning that the robot moves, then start
  void routine_interactive();
  // fit the simulator to the log at `path` with the panel's options; false with the reason (a
  // job running, a bad parameter list)
  bool start_identify(const QString& path, QString* why);
  // the button: which log (the last recording by default), then start
  void identify_interactive();
  // returns at once; the job ends at its next step (routine) or generation (fit)
  void stop();
  // stop and join the worker (the window's end)
  void shutdown();

  // the buttons and the robot line (the Robot panel's address may have changed)
  void refresh();

  // the fit's options: a --params list, --evaluations, --threads
  void set_params(const QString& list);
  void set_evaluations(int n);
  void set_threads(int n);

  bool running() const { return busy_.load(); }
  QString status() const { return status_; }           // one line: the last job's end or error
  QString progress_text() const { return progress_; }  // "arm-sweep: 6.0 / 19.0 s", "14 / 36"
  QString last_log() const { return last_log_; }
  bool have_result() const { return have_result_; }
  const IdentifyResult& result() const { return result_; }
  QTableWidget* params_table() const { return params_tbl_; }
  QTableWidget* residuals_table() const { return resid_tbl_; }
  QCustomPlot* traces_plot() const { return plot_; }
  // the fit as the whole sim.json (`identify --out`) or the merge patch (`--overlay`); false
  // with the reason
  bool save_sim(const QString& path, QString* why) const;
  bool save_overlay(const QString& path, QString* why) const;

 signals:
  void routine_finished(bool ok, const QString& message);
  void identify_finished(bool ok, const QString& message);

 private:
  QWidget* make_controls();
  QWidget* make_results();
  void launch(std::function<void()> job);
  void post(std::function<void()> f);
  void set_progress(const QString& text, double fraction);
  void job_done(const QString& message, bool ok);
  void routine_done(const QString& path, bool ok, const QString& message);
  void identify_done(std::shared_ptr<IdentifyResult> r, PlotSpec plot, const QString& message);
  void show_result(const PlotSpec& plot);
  std::unique_ptr<ControlLink> session_link(QString* why);
  bool save_json(const QString& path, const std::string& text, QString* why) const;

  Session* session_;
  RobotDescription robot_;
  Routine routine_;
  Gait gait_;
  QLineEdit* params_ = nullptr;
  QSpinBox *evals_ = nullptr, *threads_ = nullptr;
  QPushButton *routine_btn_ = nullptr, *identify_btn_ = nullptr, *stop_btn_ = nullptr;
  QPushButton *save_sim_btn_ = nullptr, *save_overlay_btn_ = nullptr;
  QLabel *robot_lbl_ = nullptr, *progress_lbl_ = nullptr, *status_lbl_ = nullptr;
  QProgressBar* bar_ = nullptr;
  QTableWidget *params_tbl_ = nullptr, *resid_tbl_ = nullptr;
  QVBoxLayout* plot_box_ = nullptr;
  QCustomPlot* plot_ = nullptr;

  std::thread worker_;
  std::atomic<bool> busy_{false}, stop_{false};
  QString status_, progress_, last_log_, result_log_;
  IdentifyResult result_;
  bool have_result_ = false;
};

}  // namespace bipedlab::ui
