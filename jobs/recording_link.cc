#include "jobs/recording_link.h"

namespace bipedlab {

RecordingLink::RecordingLink(std::unique_ptr<ControlLink> inner, rec::SessionRecorder& recorder)
    : inner_(std::move(inner)), rec_(recorder) {}

bool RecordingLink::send_mode(wire::ModeKind m, std::string* why) {
  rec_.mode_command(m);
  return inner_->send_mode(m, why);
}

bool RecordingLink::sim_control(const wire::SimControl& c, std::string* why) {
  rec_.sim_control(c);
  return inner_->sim_control(c, why);
}

bool RecordingLink::step(const JointVector* targets, wire::StateFrame& out, std::string* why) {
  if (targets) rec_.joint_targets(*targets, last_time_ + 0.1);
  if (!inner_->step(targets, out, why)) return false;
  last_time_ = out.time();
  rec_.state(out);
  return true;
}

}  // namespace bipedlab
