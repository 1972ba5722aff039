#include "ui/robot_scene.h"

#include <algorithm>

namespace bipedlab::ui {

RobotScene::RobotScene(const RobotDescription& robot)
    : rm_(sim::RobotModel::load(sim::RobotModel::default_path(), robot)),
      model_(mj_copyModel(nullptr, rm_->model())),
      data_(mj_makeData(model_.get())),
      ghost_(mj_makeData(model_.get())) {
  pose(JointVector::Zero());
}

Eigen::Quaterniond RobotScene::orientation_from_gravity(const Eigen::Vector3d& g_imu) {
  // the rotation taking the measured gravity direction onto the world's −z, without yaw
  if (g_imu.norm() < 1e-6) return Eigen::Quaterniond::Identity();
  return Eigen::Quaterniond::FromTwoVectors(g_imu.normalized(), Eigen::Vector3d(0, 0, -1));
}

void RobotScene::place(mjData* d, const JointVector& q, const Eigen::Quaterniond& torso,
                       const Eigen::Vector3d* pos) {
  const mjModel* m = model_.get();
  // the free joint comes first in qpos: position, then the quaternion w x y z
  d->qpos[0] = 0.0;
  d->qpos[1] = 0.0;
  d->qpos[2] = 0.3;
  d->qpos[3] = torso.w();
  d->qpos[4] = torso.x();
  d->qpos[5] = torso.y();
  d->qpos[6] = torso.z();
  rm_->set_joints(d, q);
  mj_kinematics(m, d);
  if (pos) {
    d->qpos[2] = pos->z();
  } else {
    // the lower sole on the floor
    const int ls = rm_->sole_site(Side::kLeft), rs = rm_->sole_site(Side::kRight);
    const double zmin = std::min(d->site_xpos[3 * ls + 2], d->site_xpos[3 * rs + 2]);
    d->qpos[2] -= zmin;
  }
  mj_kinematics(m, d);
}

void RobotScene::pose(const JointVector& q, const Eigen::Quaterniond& torso) {
  q_ = q;
  place(data_.get(), q, torso.normalized(), nullptr);
}

void RobotScene::pose(const wire::StateFrame& f) {
  JointVector q = q_;
  if (f.servos_size() == kNumJoints)
    for (int i = 0; i < kNumJoints; ++i) q[i] = f.servos(i).angle_rad();
  touch_ = {f.touch_left(), f.touch_right()};
  const wire::Estimate& e = f.estimate();
  oriented_ = e.valid();
  Eigen::Quaterniond rot = Eigen::Quaterniond::Identity();
  if (oriented_)
    rot = orientation_from_gravity({e.gravity().x(), e.gravity().y(), e.gravity().z()});
  // the support foot: the estimator's force split, else the only foot touching
  support_ = -1;
  if (oriented_ && e.force_left() + e.force_right() > 1.0)
    support_ = e.force_left() >= e.force_right() ? 0 : 1;
  else if (touch_[0] != touch_[1])
    support_ = touch_[0] ? 0 : 1;
  pose(q, rot);
  // the ghost: the true torso orientation and height, over the drawn robot
  ghost_valid_ = f.has_truth() && f.truth().base_quat_size() == 4;
  if (ghost_valid_) {
    const auto& bq = f.truth().base_quat();
    Eigen::Quaterniond tq(bq.Get(0), bq.Get(1), bq.Get(2), bq.Get(3));
    const Eigen::Vector3d p(0, 0, f.truth().base_pos().z());
    place(ghost_.get(), q, tq.normalized(), &p);
  }
}

}  // namespace bipedlab::ui
