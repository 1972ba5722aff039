// torso_pose: where the torso is in the world, frame after frame, for the MCAP export's
// transforms: the simulator's ground truth when the frame carries it; otherwise dead reckoning
// from the estimate — tilt from the fused gravity, heading and horizontal position integrated
// from the fused angular and linear velocities, height from the kinematics of the support leg
// (the foot with the larger estimated force standing on the floor, z = 0).
#pragma once

#include <Eigen/Geometry>
#include <vector>

#include "core/robot_tree.h"
#include "net/bipedlab.pb.h"

namespace bipedlab::rec {

class TorsoTrack {
 public:
  // throws std::invalid_argument when the tree lacks the imu, l_sole or r_sole link
  explicit TorsoTrack(const RobotTree& tree);
  // the torso's pose in the world at frame f, whose links are at `links` (in the torso frame,
  // link_poses() of the frame's joint angles)
  Eigen::Isometry3d pose(const wire::StateFrame& f, const std::vector<Eigen::Isometry3d>& links);
  bool from_truth() const { return truth_; }

 private:
  int imu_, l_sole_, r_sole_;
  bool started_ = false, truth_ = false;
  double t_ = 0.0, yaw_ = 0.0;
  Eigen::Vector2d xy_ = Eigen::Vector2d::Zero();
  Eigen::Quaterniond tilt_ = Eigen::Quaterniond::Identity();  // the head's, yaw removed
};

}  // namespace bipedlab::rec
