#include "rec/robot_frames.h"

namespace bipedlab::rec {

JointVector frame_joints(const wire::StateFrame& f) {
  JointVector q = JointVector::Zero();
  for (int i = 0; i < kNumJoints && i < f.servos_size(); ++i) q[i] = f.servos(i).angle_rad();
  return q;
}

const std::vector<FrameTf>& RobotFrames::at(const wire::StateFrame& f, bool fixed) {
  const JointVector q = frame_joints(f);
  const std::vector<Eigen::Isometry3d> links = link_poses(tree_, q);
  out_.clear();
  out_.push_back({&world_, &tree_.links[0].name, track_.pose(f, links)});
  for (const TreeLink& l : tree_.links) {
    if (l.parent < 0 || (l.joint < 0 && !fixed)) continue;
    out_.push_back(
        {&tree_.links[static_cast<std::size_t>(l.parent)].name, &l.name, link_in_parent(l, q)});
  }
  return out_;
}

}  // namespace bipedlab::rec
