#include "ui/recording_controller.h"

#include <QAction>
#include <QDir>
#include <QFileDialog>
#include <QFileInfo>
#include <QLabel>
#include <QMenu>
#include <QPointer>
#include <QPushButton>
#include <QSettings>
#include <QStatusBar>

#include "jobs/experiment_output.h"
#include "ui/experiment_panel.h"
#include "ui/policy_walker.h"
#include "ui/recording.h"
#include "ui/session.h"
#include "ui/status_bar_controller.h"

namespace bipedlab::ui {

namespace {
const QKeySequence kRecordKey(Qt::CTRL | Qt::Key_R);
}  // namespace

RecordingController::RecordingController(QWidget* window, Session* session,
                                         const PolicyWalker* walker, StatusBarController* status,
                                         bool persist)
    : window_(window), session_(session), walker_(walker), status_(status), persist_(persist) {
  // the indicator: first of the status bar's permanent widgets
  label_ = new QLabel();
  label_->setStyleSheet(
      "QLabel { background: #d32f2f; color: white; font-weight: bold; padding: 1px 4px; }");
  label_->setVisible(false);
  status_->bar()->insertPermanentWidget(0, label_);
  button_ = new QPushButton();
  button_->setToolTip(
      "record the live session into a session log (.blog): every frame received, every command "
      "sent, mode changes, the experiment panel's episodes (docs/session-log.md)");
  button_->setFocusPolicy(Qt::TabFocus);
  connect(button_, &QPushButton::clicked, this, &RecordingController::toggle);
}

QAction* RecordingController::add_action(QMenu* file) {
  action_ = file->addAction("&Record session", this, &RecordingController::toggle);
  action_->setCheckable(true);
  action_->setShortcut(kRecordKey);
  action_->setShortcutContext(Qt::ApplicationShortcut);
  return action_;
}

rec::SessionInfo RecordingController::session_info() const {
  // the header: this program, where the robot is, the role, the link and the loaded policy
  rec::SessionInfo info = rec::SessionInfo::for_robot(session_->robot(), "bipedlab (desktop app)");
  const wire::ServerInfo si = session_->server_info();
  info.source = session_->where().toStdString();
  if (!si.backend().empty()) info.source += " — " + si.backend() + " " + si.robot_name();
  info.meta = {{"role", session_->controller() ? "controller" : "observer"},
               {"link", link_name(session_->link())}};
  if (walker_->has_policy()) info.meta["policy"] = walker_->path().toStdString();
  return info;
}

bool RecordingController::start(const QString& path, QString* why) {
  auto refuse = [&](const QString& w) {
    if (why) *why = w;
    return false;
  };
  if (replaying_)
    return refuse("a session log is open for replay: close it (back to live) to record");
  if (recorder_) return refuse(QString("already recording to %1").arg(path_));
  if (path.isEmpty()) return refuse("no file to record to");
  std::shared_ptr<rec::SessionRecorder> r;
  try {
    r = std::make_shared<rec::SessionRecorder>(path.toStdString(), session_info());
  } catch (const std::exception& e) {
    return refuse(QString::fromStdString(e.what()));
  }
  // the log's own thread reports the first failure (full disk, ...): said at once, on the GUI
  // thread; the recording is stopped there (what was written stays readable)
  QPointer<RecordingController> self(this);
  r->writer().on_error([self](const std::string& e) {
    const QString msg = QString::fromStdString(e);
    QMetaObject::invokeMethod(
        self.data(),
        [self, msg] {
          if (self) self->failed(msg);
        },
        Qt::QueuedConnection);
  });
  error_.clear();
  recorder_ = r;
  path_ = path;
  t0_ = std::chrono::steady_clock::now();
  r->note("recording started in the desktop app");
  session_->set_recorder(r);
  refresh();
  status_->say(QString("recording the session to %1").arg(path), 5000);
  return true;
}

bool RecordingController::stop() {
  if (!recorder_) return true;
  session_->set_recorder(nullptr);  // the client's thread and the walk record no more
  std::shared_ptr<rec::SessionRecorder> r = std::move(recorder_);
  recorder_.reset();
  if (r->ok()) r->note("recording stopped in the desktop app");
  const bool ok = r->close();
  const rec::WriterStats st = r->stats();
  if (ok)
    status_->say(QString("recorded %1 frames, %2 records (%3) to %4")
                     .arg(r->frames())
                     .arg(st.records)
                     .arg(QString::fromStdString(byte_size_text(st.bytes_written)))
                     .arg(path_),
                 10000);
  refresh();
  return ok;
}

void RecordingController::failed(const QString& why) {
  if (!recorder_) return;  // stopped already (the handler and the tick both report it)
  const rec::WriterStats st = recorder_->stats();
  error_ = why;
  stop();
  const std::uint64_t kept = st.records > st.lost ? st.records - st.lost : 0;
  status_->error_dialog("Recording stopped",
                        QString("Recording stopped: %1\n\nThe log keeps what was written before: "
                                "%2 (about %3 records; it reads back to its last whole record).")
                            .arg(why)
                            .arg(path_)
                            .arg(kept));
  status_->say(QString("recording stopped: %1").arg(why), 30000);
}

void RecordingController::check() {
  if (recorder_ && !recorder_->ok()) failed(QString::fromStdString(recorder_->error()));
}

void RecordingController::toggle() {
  if (recorder_) {
    stop();
    return;
  }
  refresh();  // the menu item's check follows the recording, not the click
  if (replaying_) {
    status_->say("recording: close the replayed log first (back to live)", 5000);
    return;
  }
  // a file in the directory last used, named by the date and time
  QSettings s;
  QString dir = QDir::home().filePath("bipedlab-sessions");
  if (persist_) dir = s.value("recording/dir", dir).toString();
  QDir().mkpath(dir);
  QString f = QFileDialog::getSaveFileName(
      window_, "Record the session to",
      QDir(dir).filePath(QString::fromStdString(default_recording_name())),
      "Session logs (*.blog)");
  if (f.isEmpty()) return;
  if (!f.endsWith(".blog")) f += ".blog";
  if (persist_) s.setValue("recording/dir", QFileInfo(f).absolutePath());
  QString why;
  if (!start(f, &why)) status_->error_dialog("Cannot record the session", why);
}

void RecordingController::refresh() {
  const bool on = recorder_ != nullptr;
  if (on) {
    const rec::WriterStats st = recorder_->stats();
    const double secs =
        std::chrono::duration<double>(std::chrono::steady_clock::now() - t0_).count();
    label_->setText(QString(" ● %1 ").arg(
        QString::fromStdString(recording_indicator(secs, st.records, st.bytes_written))));
    label_->setToolTip(path_);
  }
  label_->setVisible(on);
  button_->setText(QString("%1   [%2]")
                       .arg(on ? "■ Stop recording" : "● Record…")
                       .arg(kRecordKey.toString(QKeySequence::NativeText)));
  button_->setStyleSheet(on ? "QPushButton { background: #d32f2f; color: white; }" : "");
  button_->setEnabled(!replaying_);
  if (!action_) return;
  action_->setEnabled(!replaying_);
  if (action_->isChecked() != on) action_->setChecked(on);
}

void RecordingController::set_replaying(bool on) {
  replaying_ = on;
  refresh();
}

void RecordingController::mark(ExperimentPanel* panel) {
  // a recording marks the experiment panel's run and its episodes (its own simulated robot:
  // the markers' robot time is the session robot's, the episode's own time is sim_s)
  connect(panel, &ExperimentPanel::started, this, [this, panel](const QString& cfg, int seed) {
    const QString robot = panel->robot_address().isEmpty()
                              ? QString("the panel's own simulated robot")
                              : "the robot at " + panel->robot_address();
    if (recorder_)
      recorder_->note(QString("experiment panel: run of %1 (seed %2) started on %3")
                          .arg(cfg)
                          .arg(seed)
                          .arg(robot)
                          .toStdString());
  });
  connect(panel, &ExperimentPanel::finished, this, [this](bool ok, const QString& msg) {
    if (recorder_)
      recorder_->note(QString("experiment panel: the run ended%1: %2")
                          .arg(ok ? "" : " without a result")
                          .arg(msg)
                          .toStdString());
  });
  connect(panel, &ExperimentPanel::operator_note, this, [this](const QString& text) {
    if (recorder_) recorder_->note("experiment panel: " + text.toStdString());
  });
  connect(panel, &ExperimentPanel::episode_finished, this, [this, panel](const EpisodeRecord& e) {
    if (!recorder_) return;
    rec::EpisodeMarker m = episode_marker(e);
    m.extra["source"] = "experiment panel";
    m.extra["config"] = panel->config_path().toStdString();
    recorder_->episode(m);
  });
}

}  // namespace bipedlab::ui
