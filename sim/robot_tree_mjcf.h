// robot_tree_mjcf: the robot tree (core/robot_tree.h) read from the loaded MJCF — bodies as
// links, hinges with their ranges and actuators' torque limits, masses and inertias as MuJoCo
// computed them from the MJCF, geoms as boxes, cylinders and spheres — plus fixed links for
// the IMU site (the thesis's head frame H) and the two sole sites (the DH foot frames 0)
#pragma once

#include "core/robot_tree.h"
#include "sim/mj_model.h"

namespace bipedlab::sim {

// throws ConfigError when the model is not a tree of hinges the description knows
RobotTree robot_tree(const RobotModel& model);

}  // namespace bipedlab::sim
