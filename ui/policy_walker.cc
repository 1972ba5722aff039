#include "ui/policy_walker.h"

#include <QMetaObject>
#include <chrono>

namespace bipedlab::ui {

PolicyWalker::PolicyWalker(const RobotDescription& robot, QObject* parent)
    : QObject(parent), robot_(robot), gait_(Gait::load(Gait::default_path(), robot_)) {}

PolicyWalker::~PolicyWalker() {
  stop_.store(true);
  join();
}

void PolicyWalker::join() {
  if (worker_.joinable()) worker_.join();
}

bool PolicyWalker::load(const QString& path, QString* why) {
  try {
    LearnedPolicy lp = LearnedPolicy::load(path.toStdString());
    if (running()) {
      if (why) *why = "a walk is running: stop it before loading another policy";
      return false;
    }
    lp_ = std::move(lp);
    path_ = path;
    have_ = true;
    return true;
  } catch (const std::exception& e) {
    if (why) *why = QString::fromStdString(e.what());
    return false;
  }
}

long long PolicyWalker::steps() const { return link_ ? link_->steps() : 0; }

bool PolicyWalker::start(std::shared_ptr<net::Client> client, QString* why) {
  if (!have_) {
    if (why) *why = "no policy loaded (Robot → Load policy…)";
    return false;
  }
  if (running()) {
    if (why) *why = "the learned policy is already walking";
    return false;
  }
  join();  // the last walk's worker has ended: reap it
  try {
    // the session's client: STOP from the window and the walk's targets go the same way
    inner_ = realtime_link(std::move(client), true);
    if (recording_) inner_ = std::make_unique<CommandRecordingLink>(std::move(inner_), recording_);
  } catch (const std::exception& e) {
    if (why) *why = QString("cannot walk: %1").arg(e.what());
    return false;
  }
  stop_.store(false);
  then_.store(wire::MODE_STOP);
  link_ =
      std::make_unique<StoppableLink>(*inner_, stop_, nullptr, StoppableLink::Follow::kExternal);
  running_.store(true);
  worker_ = std::thread([this] {
    WalkConfig wc;
    wc.duration_s = 24 * 3600.0;  // until stopped
    wc.stand_s = 1.0;
    auto say = [this](const std::string& l) {
      const QString line = QString::fromStdString(l);
      QMetaObject::invokeMethod(
          this, [this, line] { emit progress(line); }, Qt::QueuedConnection);
    };
    const WalkResult r = walk_policy(*link_, robot_, gait_, lp_.policy, wc, say, lp_.residuals());
    // after a stop: the operator's mode once more, after anything this walk sent
    if (stop_.load()) inner_->send_mode(static_cast<wire::ModeKind>(then_.load()), nullptr);
    QString summary = QString("learned policy: walked %1 s, %2 m (%3 cm/s, %4)")
                          .arg(r.duration_s, 0, 'f', 1)
                          .arg(r.distance_m, 0, 'f', 2)
                          .arg(r.speed_cm_s, 0, 'f', 2)
                          .arg(QString::fromStdString(r.speed_source));
    const bool by_operator = r.error.find(kStoppedByOperator) != std::string::npos;
    if (!r.error.empty()) summary += QString(" — %1").arg(QString::fromStdString(r.error));
    const bool ok = r.error.empty() || by_operator;
    running_.store(false);
    QMetaObject::invokeMethod(
        this, [this, summary, ok] { emit finished(summary, ok); }, Qt::QueuedConnection);
  });
  return true;
}

void PolicyWalker::stop(wire::ModeKind then) {
  if (!running()) return;
  then_.store(then);
  stop_.store(true);
}

}  // namespace bipedlab::ui
