// robot_tree: the robot as a tree of rigid links joined by hinges — what a URDF describes and
// what the MCAP export's transforms move: each link's frame in its parent's at joint angle 0,
// the hinge axis and limits, the link's mass and inertia, and simple geometry. Built from the
// MJCF by sim/robot_tree_mjcf.h; its forward kinematics is here.
#pragma once

#include <Eigen/Core>
#include <Eigen/Geometry>
#include <string>
#include <vector>

#include "core/robot.h"

namespace bipedlab {

struct LinkShape {
  enum class Kind { kBox, kCylinder, kSphere };
  Kind kind = Kind::kBox;
  // box: full extents x, y, z; cylinder: radius, length (along its z axis); sphere: radius (m)
  Eigen::Vector3d size = Eigen::Vector3d::Zero();
  Eigen::Isometry3d origin = Eigen::Isometry3d::Identity();  // in the link frame
  Eigen::Vector4d rgba = Eigen::Vector4d(0.5, 0.5, 0.5, 1.0);
  bool collides = false;  // a collision geometry too (the MJCF geom's contact bits)
};

struct TreeLink {
  std::string name;
  int parent = -1;         // index of the parent link (parents come first); -1: the root
  std::string joint_name;  // the joint to the parent ("" for the root)
  int joint = -1;          // thesis index of the hinge; -1: fixed to the parent
  Eigen::Isometry3d origin = Eigen::Isometry3d::Identity();  // in the parent at angle 0
  Eigen::Vector3d axis = Eigen::Vector3d::UnitZ();           // hinge axis, link frame
  double lower = 0.0, upper = 0.0;                           // joint limits, rad
  double effort = 0.0, velocity = 0.0;                       // N·m, rad/s
  double mass = 0.0;                                         // kg
  Eigen::Vector3d com = Eigen::Vector3d::Zero();             // centre of mass, link frame
  Eigen::Matrix3d inertia = Eigen::Matrix3d::Zero();         // about the com, link axes
  std::vector<LinkShape> shapes;
};

struct RobotTree {
  std::string name;
  std::vector<TreeLink> links;  // links[0] is the root; every parent before its children
  int find(const std::string& link) const;  // index, or -1
};

// one link's pose in its parent's frame for joint angles q
Eigen::Isometry3d link_in_parent(const TreeLink& link, const JointVector& q);
// every link's pose in the root link's frame for joint angles q
std::vector<Eigen::Isometry3d> link_poses(const RobotTree& tree, const JointVector& q);

}  // namespace bipedlab
