// robot_frames: the transforms of one recorded frame for Foxglove's 3D panel — world → torso
// (rec/torso_pose.h) and every link in its parent's frame at the frame's joint angles
// (core/robot_tree.h's kinematics)
#pragma once

#include <string>
#include <vector>

#include "core/robot_tree.h"
#include "net/bipedlab.pb.h"
#include "rec/torso_pose.h"

namespace bipedlab::rec {

struct FrameTf {
  const std::string* parent;
  const std::string* child;
  Eigen::Isometry3d pose;  // of child in parent
};

// the joint angles of a frame (thesis order; 0 for servos missing from it)
JointVector frame_joints(const wire::StateFrame& f);

class RobotFrames {
 public:
  explicit RobotFrames(const RobotTree& tree) : tree_(tree), track_(tree) {}
  // world → root and each hinged link in its parent; the fixed links too when `fixed`
  const std::vector<FrameTf>& at(const wire::StateFrame& f, bool fixed);
  const RobotTree& tree() const { return tree_; }
  bool from_truth() const { return track_.from_truth(); }

 private:
  const RobotTree& tree_;
  TorsoTrack track_;
  std::vector<FrameTf> out_;
  const std::string world_ = "world";
};

}  // namespace bipedlab::rec
