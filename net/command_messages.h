// command_messages: the controller's command messages, built in one place for both clients
// (net/client.h streams them, net/lockstep_client.h sends them with the next step)
#pragma once

#include <string>

#include "core/robot.h"
#include "net/bipedlab.pb.h"

namespace bipedlab::net {

wire::ModeCommand mode_command(wire::ModeKind mode);
// external mode's targets, never applied after robot time `expiry`
wire::JointTargets joint_targets(const JointVector& q, double expiry);
wire::PostureUpload posture_upload(const JointVector& q);
wire::GaitUpload gait_upload(const std::string& gait_json);
// the operator's fault recovery on `joint` (thesis index; -1: every servo)
wire::FaultRecovery fault_recovery(int joint);
// one lockstep control step, with these external targets if given
wire::LockstepStep lockstep_step(const JointVector* targets, double expiry);

}  // namespace bipedlab::net
