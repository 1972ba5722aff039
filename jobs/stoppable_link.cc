#include "jobs/stoppable_link.h"

#include <cctype>
#include <chrono>
#include <thread>

namespace bipedlab {

const char* const kStoppedByOperator = "stopped by the operator";

namespace {
// "external mode", "gait mode": MODE_EXTERNAL's name in words
std::string mode_text(wire::ModeKind m) {
  std::string s = wire::ModeKind_Name(m);
  if (s.rfind("MODE_", 0) == 0) s = s.substr(5);
  for (char& c : s) c = static_cast<char>(std::tolower(static_cast<unsigned char>(c)));
  return s + " mode";
}
}  // namespace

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
  sent_ = m;
  seen_ = false;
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
  const bool follow = follow_ == Follow::kSentMode ||
                      (follow_ == Follow::kExternal && sent_ == wire::MODE_EXTERNAL);
  if (!follow) return true;
  if (out.mode() == sent_) {
    seen_ = true;
  } else if (seen_) {
    if (why) *why = "the robot left " + mode_text(sent_) + " (" + out.status() + ")";
    return false;
  }
  return true;
}

}  // namespace bipedlab
