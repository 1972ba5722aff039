// recording_link: a ControlLink that records the session while it drives the robot — every
// StateFrame a step returns, every mode change, simulator control and external target sent —
// into a rec::SessionRecorder (docs/session-log.md). Wrap any link with it:
//   rec::SessionRecorder recorder(path, rec::SessionInfo::for_robot(robot, "bipedlab walk"));
//   RecordingLink link(std::move(session.link), recorder);
#pragma once

#include <memory>
#include <string>

#include "jobs/control_link.h"
#include "rec/session_recorder.h"

namespace bipedlab {

class RecordingLink : public ControlLink {
 public:
  // the recorder must outlive the link
  RecordingLink(std::unique_ptr<ControlLink> inner, rec::SessionRecorder& recorder);
  bool send_mode(wire::ModeKind m, std::string* why) override;
  bool sim_control(const wire::SimControl& c, std::string* why) override;
  // the targets are recorded with the expiry the links send (the last frame's time + 0.1 s)
  bool step(const JointVector* targets, wire::StateFrame& out, std::string* why) override;
  bool lockstep() const override { return inner_->lockstep(); }
  bool has_truth() const override { return inner_->has_truth(); }
  bool sim_resets() const override { return inner_->sim_resets(); }
  bool start_episode(std::uint64_t seed, const PhysicsVariation* physics,
                     std::string* why) override {
    return inner_->start_episode(seed, physics, why);
  }
  ControlLink& inner() { return *inner_; }

 private:
  std::unique_ptr<ControlLink> inner_;
  rec::SessionRecorder& rec_;
  double last_time_ = 0.0;
};

}  // namespace bipedlab
