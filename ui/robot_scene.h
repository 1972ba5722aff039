// robot_scene: the robot's MuJoCo model (resources/robot/bioloid.xml, the same robot as the
// description) posed from a StateFrame — the measured joint angles, the orientation from the
// estimated gravity (upright without a valid estimate), the lower sole on the floor — and the
// simulator's ground truth as a second pose (the ghost). No OpenGL here: RobotView draws it.
#pragma once

#include <Eigen/Geometry>
#include <array>
#include <memory>

#include "core/robot.h"
#include "net/bipedlab.pb.h"
#include "sim/mj_model.h"

namespace bipedlab::ui {

class RobotScene {
 public:
  explicit RobotScene(const RobotDescription& robot);

  // pose the robot from a frame (and the ghost from its ground truth, when present)
  void pose(const wire::StateFrame& f);
  // pose from joint angles and the torso's orientation (world from torso); the lower sole
  // is put on the floor under the torso
  void pose(const JointVector& q, const Eigen::Quaterniond& torso = Eigen::Quaterniond::Identity());

  const mjModel* model() const { return model_.get(); }
  mjModel* mutable_model() { return model_.get(); }
  mjData* data() { return data_.get(); }
  mjData* ghost() { return ghost_.get(); }
  bool ghost_valid() const { return ghost_valid_; }
  const sim::RobotModel& map() const { return *rm_; }
  const JointVector& q() const { return q_; }
  // touch sensors [left, right]; the support foot: 0 left, 1 right, -1 none or both
  const std::array<bool, 2>& touch() const { return touch_; }
  int support() const { return support_; }
  // the orientation came from a valid estimate (else: drawn upright)
  bool oriented() const { return oriented_; }
  // the torso's orientation, world from torso, from gravity measured in the IMU (torso) frame
  static Eigen::Quaterniond orientation_from_gravity(const Eigen::Vector3d& g_imu);

 private:
  void place(mjData* d, const JointVector& q, const Eigen::Quaterniond& torso,
             const Eigen::Vector3d* pos);

  std::shared_ptr<const sim::RobotModel> rm_;
  sim::ModelPtr model_;  // a copy the renderer may tune (shadow size)
  sim::DataPtr data_, ghost_;
  JointVector q_ = JointVector::Zero();
  std::array<bool, 2> touch_{};
  int support_ = -1;
  bool oriented_ = false, ghost_valid_ = false;
};

}  // namespace bipedlab::ui
