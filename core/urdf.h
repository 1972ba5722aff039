// urdf: the robot tree as a URDF document (links with inertials and simple box / cylinder /
// sphere geometry, revolute joints with their limits, fixed joints for the frames without a
// hinge), for ROS tools (check_urdf, rviz, urdf viewers) and Foxglove
#pragma once

#include <string>

#include "core/robot_tree.h"

namespace bipedlab {

// the URDF XML; `source` is named in a comment at the top
std::string write_urdf(const RobotTree& tree, const std::string& source);

// URDF's rpy (fixed axes x, y, z: R = Rz(yaw) Ry(pitch) Rx(roll)) of a rotation
Eigen::Vector3d urdf_rpy(const Eigen::Matrix3d& r);

}  // namespace bipedlab
