// policy_walker: "Walk (learned policy)" — the app as the robot's controller. A worker thread
// walks the robot with a policy file (jobs/learned_policy.h) in MODE_EXTERNAL, one control step
// per state frame: ū = π(x) (+ the learned actor's mean), u = PD(ū) (eq. 5.10), through
// walk_policy (jobs/policy_jobs.h) on a real-time ControlLink over the session's own client. The
// GUI thread never waits for it; stop() returns at once and the worker ends before its next step.
#pragma once

#include <QObject>
#include <QString>
#include <atomic>
#include <memory>
#include <thread>

#include "core/gait.h"
#include "jobs/control_link.h"
#include "jobs/learned_policy.h"
#include "jobs/stoppable_link.h"
#include "ui/recording.h"

namespace bipedlab::ui {

class PolicyWalker : public QObject {
  Q_OBJECT

 public:
  explicit PolicyWalker(const RobotDescription& robot, QObject* parent = nullptr);
  ~PolicyWalker() override;  // stops the walk and joins the worker

  // load a policy file (InversePolicy JSON, optionally with an actor); false with the error
  // naming the file and the field, the previous policy stays
  bool load(const QString& path, QString* why);
  bool has_policy() const { return have_; }
  QString path() const { return path_; }
  const LearnedPolicy& policy() const { return lp_; }

  // start walking through `client` (connected and the controller); false with the reason
  bool start(std::shared_ptr<net::Client> client, QString* why);
  // end the walk (returns at once): the worker stops before its next step and, as its last
  // act, sends `then` (STOP, or the mode the operator chose instead)
  void stop(wire::ModeKind then = wire::MODE_STOP);
  bool running() const { return running_.load(); }
  long long steps() const;  // control steps of the current (or last) walk
  // the session's recording: the walk's commands (its external targets, modes) go into it
  // (CommandRecordingLink) while one runs
  void set_recording(std::shared_ptr<RecorderSlot> slot) { recording_ = std::move(slot); }

 signals:
  void progress(const QString& line);
  // the walk ended: what it did, or why it ended
  void finished(const QString& summary, bool ok);

 private:
  void join();

  RobotDescription robot_;
  Gait gait_;
  LearnedPolicy lp_;
  QString path_;
  bool have_ = false;
  std::thread worker_;
  std::atomic<bool> running_{false}, stop_{false};
  std::atomic<int> then_{wire::MODE_STOP};
  std::shared_ptr<RecorderSlot> recording_;
  // the worker's links, made by start() and kept until the next start (the worker joined)
  std::unique_ptr<ControlLink> inner_;
  std::unique_ptr<StoppableLink> link_;
};

}  // namespace bipedlab::ui
