// mj_model: the MuJoCo model of the robot, loaded once, and the mapping of its joints,
// actuators, sites and sensors to the robot description's thesis indices.
#pragma once

#include <mujoco/mujoco.h>

#include <array>
#include <memory>
#include <string>

#include "core/robot.h"

namespace bipedlab::sim {

struct MjModelDeleter {
  void operator()(mjModel* m) const { mj_deleteModel(m); }
};
struct MjDataDeleter {
  void operator()(mjData* d) const { mj_deleteData(d); }
};
using ModelPtr = std::unique_ptr<mjModel, MjModelDeleter>;
using DataPtr = std::unique_ptr<mjData, MjDataDeleter>;

// the robot's MJCF with its index maps; immutable after load
class RobotModel {
 public:
  // load an MJCF file and map it to the description; throws ConfigError naming the file and
  // what is missing (a joint, actuator, site or sensor) or MuJoCo's own message
  static std::shared_ptr<const RobotModel> load(const std::string& mjcf_path,
                                                const RobotDescription& robot);
  static std::string default_path();

  const mjModel* model() const { return model_.get(); }
  DataPtr make_data() const { return DataPtr(mj_makeData(model_.get())); }
  const std::string& path() const { return path_; }

  int qpos_adr(int joint) const { return qpos_adr_[static_cast<std::size_t>(joint)]; }
  int dof_adr(int joint) const { return dof_adr_[static_cast<std::size_t>(joint)]; }
  int actuator(int joint) const { return actuator_[static_cast<std::size_t>(joint)]; }
  int jnt_id(int joint) const { return jnt_id_[static_cast<std::size_t>(joint)]; }
  int torso_body() const { return torso_body_; }
  int imu_site() const { return imu_site_; }
  int sole_site(Side s) const { return s == Side::kLeft ? l_sole_site_ : r_sole_site_; }
  int sole_geom(Side s) const { return s == Side::kLeft ? l_sole_geom_ : r_sole_geom_; }
  int foot_body(Side s) const { return s == Side::kLeft ? l_foot_body_ : r_foot_body_; }
  int floor_geom() const { return floor_geom_; }
  // start index into sensordata
  int gyro_adr() const { return gyro_adr_; }
  int accel_adr() const { return accel_adr_; }
  int touch_adr(Side s) const { return s == Side::kLeft ? l_touch_adr_ : r_touch_adr_; }
  double total_mass() const;

  // write joint angles (thesis order) into qpos / read them back
  void set_joints(mjData* d, const JointVector& q) const;
  JointVector joints(const mjData* d) const;
  JointVector joint_velocities(const mjData* d) const;

 private:
  ModelPtr model_;
  std::string path_;
  std::array<int, kNumJoints> qpos_adr_{}, dof_adr_{}, actuator_{}, jnt_id_{};
  int torso_body_ = -1, imu_site_ = -1, l_sole_site_ = -1, r_sole_site_ = -1;
  int l_sole_geom_ = -1, r_sole_geom_ = -1, l_foot_body_ = -1, r_foot_body_ = -1;
  int floor_geom_ = -1;
  int gyro_adr_ = -1, accel_adr_ = -1, l_touch_adr_ = -1, r_touch_adr_ = -1;
};

// the pose of a site in the world frame
void site_pose(const mjData* d, int site, Eigen::Matrix3d& rot, Eigen::Vector3d& pos);

}  // namespace bipedlab::sim
