// convert: between the resident's types and the wire messages.
#pragma once

#include <string>

#include "core/resident_loop.h"
#include "core/robot.h"
#include "core/sim_controls.h"
#include "core/supervisor.h"
#include "net/bipedlab.pb.h"

namespace bipedlab::net {

wire::ModeKind to_wire(Mode m);
Mode from_wire(wire::ModeKind m);
wire::Vec3* set_vec(wire::Vec3* v, const Eigen::Vector3d& x);
Eigen::Vector3d from_vec(const wire::Vec3& v);
// a SimReset's physics (each field 0: the config's, multiplier 1 or its voltage)
PhysicsVariation physics_of(const wire::SimReset& r);

// fill a StateFrame from a loop snapshot; the ground truth only when `with_truth`
void fill_state(const LoopSnapshot& s, const RobotDescription& robot, bool with_truth,
                wire::StateFrame* out);

// 18 finite joint angles from a repeated field; false with the reason otherwise
bool joints_from_wire(const google::protobuf::RepeatedField<double>& q, JointVector& out,
                      std::string* why);

}  // namespace bipedlab::net
