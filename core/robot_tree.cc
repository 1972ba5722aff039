#include "core/robot_tree.h"

#include <stdexcept>

namespace bipedlab {

int RobotTree::find(const std::string& link) const {
  for (std::size_t i = 0; i < links.size(); ++i)
    if (links[i].name == link) return static_cast<int>(i);
  return -1;
}

Eigen::Isometry3d link_in_parent(const TreeLink& link, const JointVector& q) {
  if (link.joint < 0) return link.origin;
  Eigen::Isometry3d t = link.origin;
  t.rotate(Eigen::AngleAxisd(q[link.joint], link.axis.normalized()));
  return t;
}

std::vector<Eigen::Isometry3d> link_poses(const RobotTree& tree, const JointVector& q) {
  std::vector<Eigen::Isometry3d> poses(tree.links.size(), Eigen::Isometry3d::Identity());
  for (std::size_t i = 0; i < tree.links.size(); ++i) {
    const TreeLink& l = tree.links[i];
    if (l.parent < 0) continue;
    if (static_cast<std::size_t>(l.parent) >= i)
      throw std::logic_error("robot tree: link " + l.name + " comes before its parent");
    poses[i] = poses[static_cast<std::size_t>(l.parent)] * link_in_parent(l, q);
  }
  return poses;
}

}  // namespace bipedlab
