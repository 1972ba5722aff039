#include "jobs/stoppable_link.h"

#include <chrono>
#include <thread>

namespace bipedlab {

const char* const kStoppedByOperator = "stopped by the operator";

bool OperatorSignals::stopped() const {
  while (pause && pause->load() && !(stop && stop->load()))
    std::this_thread::sleep_for(std::chrono::milliseconds(10));
  return stop && stop->load();
}

bool StoppableLink::stopped(std::string* why) const {
  if (!signals_.stopped()) return false;
  if (why) *why = kStoppedByOperator;
  return true;
}

bool StoppableLink::stop_now(std::string* why) const {
  if (!signals_.stop_set()) return false;
  if (why) *why = kStoppedByOperator;
  return true;
}

bool StoppableLink::send_mode(wire::ModeKind m, std::string* why) {
  if (stop_now(why)) return false;
  external_ = false;
  return inner_.send_mode(m, why);
}

bool StoppableLink::sim_control(const wire::SimControl& c, std::string* why) {
  if (stop_now(why)) return false;
  return inner_.sim_control(c, why);
}

bool StoppableLink::step(const JointVector* targets, wire::StateFrame& out, std::string* why) {
  if (stopped(why)) return false;  // waits while paused
  if (!inner_.step(targets, out, why)) return false;
  ++steps_;
  if (counter_) ++*counter_;
  if (follow_) {
    if (out.mode() == wire::MODE_EXTERNAL) {
      external_ = true;
    } else if (external_) {
      if (why) *why = "the robot left external mode (" + out.status() + ")";
      return false;
    }
  }
  return true;
}

}  // namespace bipedlab
