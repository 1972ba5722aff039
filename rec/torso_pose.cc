#include "rec/torso_pose.h"

#include <cmath>
#include <stdexcept>

namespace bipedlab::rec {

namespace {

Eigen::Vector3d v3(const wire::Vec3& v) { return Eigen::Vector3d(v.x(), v.y(), v.z()); }

int link(const RobotTree& tree, const char* name) {
  const int i = tree.find(name);
  if (i < 0) throw std::invalid_argument(std::string("robot tree without a link ") + name);
  return i;
}

}  // namespace

TorsoTrack::TorsoTrack(const RobotTree& tree)
    : imu_(link(tree, "imu")), l_sole_(link(tree, "l_sole")), r_sole_(link(tree, "r_sole")) {}

Eigen::Isometry3d TorsoTrack::pose(const wire::StateFrame& f,
                                   const std::vector<Eigen::Isometry3d>& links) {
  Eigen::Isometry3d world = Eigen::Isometry3d::Identity();
  truth_ = f.has_truth() && f.truth().base_quat_size() == 4;
  if (truth_) {
    const wire::GroundTruth& g = f.truth();
    world.linear() =
        Eigen::Quaterniond(g.base_quat(0), g.base_quat(1), g.base_quat(2), g.base_quat(3))
            .normalized()
            .toRotationMatrix();
    world.translation() = v3(g.base_pos());
    return world;
  }
  const wire::Estimate& e = f.estimate();
  const Eigen::Vector3d g = v3(e.gravity());
  if (e.valid() && g.norm() > 1e-6)
    tilt_ = Eigen::Quaterniond::FromTwoVectors(g.normalized(), -Eigen::Vector3d::UnitZ());
  const double dt = started_ ? f.time() - t_ : 0.0;
  started_ = true;
  t_ = f.time();
  const Eigen::Matrix3d head =
      (Eigen::AngleAxisd(yaw_, Eigen::Vector3d::UnitZ()) * tilt_).toRotationMatrix();
  if (e.valid() && dt > 0.0 && dt < 0.1) {
    yaw_ += dt * (head * v3(e.angular_velocity())).z();
    xy_ += dt * (head * v3(e.velocity())).head<2>();
  }
  const Eigen::Matrix3d torso = head * links[static_cast<std::size_t>(imu_)].linear().transpose();
  const int sole = e.force_left() >= e.force_right() ? l_sole_ : r_sole_;
  const Eigen::Vector3d foot = torso * links[static_cast<std::size_t>(sole)].translation();
  world.linear() = torso;
  world.translation() = Eigen::Vector3d(xy_.x(), xy_.y(), -foot.z());
  return world;
}

}  // namespace bipedlab::rec
