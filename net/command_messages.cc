#include "net/command_messages.h"

namespace bipedlab::net {

wire::ModeCommand mode_command(wire::ModeKind mode) {
  wire::ModeCommand m;
  m.set_mode(mode);
  return m;
}

wire::JointTargets joint_targets(const JointVector& q, double expiry) {
  wire::JointTargets t;
  for (int i = 0; i < kNumJoints; ++i) t.add_q_rad(q[i]);
  t.set_expiry(expiry);
  return t;
}

wire::PostureUpload posture_upload(const JointVector& q) {
  wire::PostureUpload p;
  for (int i = 0; i < kNumJoints; ++i) p.add_q_rad(q[i]);
  return p;
}

wire::GaitUpload gait_upload(const std::string& gait_json) {
  wire::GaitUpload g;
  g.set_json(gait_json);
  return g;
}

wire::FaultRecovery fault_recovery(int joint) {
  wire::FaultRecovery r;
  r.set_all_servos(joint < 0);
  r.set_joint(joint < 0 ? 0u : static_cast<std::uint32_t>(joint));
  return r;
}

wire::LockstepStep lockstep_step(const JointVector* targets, double expiry) {
  wire::LockstepStep st;
  if (targets) *st.mutable_targets() = joint_targets(*targets, expiry);
  st.set_steps(1);
  return st;
}

}  // namespace bipedlab::net
