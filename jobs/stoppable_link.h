// stoppable_link: the operator's stop and pause as a job sees them — polled between control
// steps, one implementation for the experiment (ExperimentHooks) and the app's workers (a
// ControlLink decorator that ends a job at the operator's word)
#pragma once

#include <atomic>
#include <string>

#include "jobs/control_link.h"

namespace bipedlab {

// "stopped by the operator": the error of a job the operator stopped
extern const char* const kStoppedByOperator;

// the operator's signals (either may be null): while pause is set a job holds between control
// steps (in lockstep the robot waits with it); once stop is set it ends
struct OperatorSignals {
  const std::atomic<bool>* stop = nullptr;
  const std::atomic<bool>* pause = nullptr;
  // waits while paused and not stopped; true once stopped
  bool stopped() const;
  // stopped, without waiting
  bool stop_set() const { return stop && stop->load(); }
};

// a ControlLink that ends a job at the operator's word: once `stop` is set, step() and
// send_mode() fail with "stopped by the operator"; while `pause` is set, step() waits (in
// lockstep the robot waits with it). It counts the steps taken (also into `counter`, if given,
// which may be read from any thread). Following the mode (`follow`): a robot that leaves the mode
// the job sent last after entering it (another client, a safe action, the fall protection)
// ends the job too — kExternal only when that mode is external mode, kSentMode whatever it is.
class StoppableLink : public ControlLink {
 public:
  enum class Follow { kNothing, kExternal, kSentMode };
  StoppableLink(ControlLink& inner, const std::atomic<bool>& stop,
                const std::atomic<bool>* pause = nullptr, Follow follow = Follow::kNothing,
                std::atomic<long long>* counter = nullptr)
      : inner_(inner), signals_{&stop, pause}, follow_(follow), counter_(counter) {}
  bool send_mode(wire::ModeKind m, std::string* why) override;
  bool sim_control(const wire::SimControl& c, std::string* why) override;
  bool step(const JointVector* targets, wire::StateFrame& out, std::string* why) override;
  bool lockstep() const override { return inner_.lockstep(); }
  bool has_truth() const override { return inner_.has_truth(); }
  bool sim_resets() const override { return inner_.sim_resets(); }
  bool start_episode(std::uint64_t seed, const PhysicsVariation* physics,
                     std::string* why) override {
    return inner_.start_episode(seed, physics, why);
  }
  long long steps() const { return steps_.load(); }

 private:
  bool stopped(std::string* why) const;   // waits while paused
  bool stop_now(std::string* why) const;  // does not wait
  ControlLink& inner_;
  OperatorSignals signals_;
  Follow follow_;
  std::atomic<long long>* counter_;
  wire::ModeKind sent_ = wire::MODE_STOP;  // the last mode sent (followed once seen)
  bool seen_ = false;                      // the robot was seen in it since it was sent
  std::atomic<long long> steps_{0};
};

}  // namespace bipedlab
