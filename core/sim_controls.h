// sim_controls: what only a simulated robot offers — ground truth and test controls — as an
// interface core can name without depending on the simulator. A real backend has none
// (RobotBackend::sim_controls() returns nullptr).
#pragma once

#include <Eigen/Core>
#include <Eigen/Geometry>
#include <array>
#include <cstdint>
#include <string>

#include "core/robot.h"

namespace bipedlab {

// the simulator's truth, for tests and evaluation only: nothing on a learner's or an
// estimator's path may read it
struct GroundTruth {
  double time = 0.0;
  Eigen::Vector3d base_pos = Eigen::Vector3d::Zero();  // torso (pelvis frame C), world
  Eigen::Quaterniond base_quat = Eigen::Quaterniond::Identity();
  Eigen::Vector3d imu_pos = Eigen::Vector3d::Zero();      // world
  Eigen::Vector3d imu_lin_vel = Eigen::Vector3d::Zero();  // IMU site velocity, IMU frame
  Eigen::Vector3d imu_ang_vel = Eigen::Vector3d::Zero();  // IMU frame
  Eigen::Vector3d gravity_imu = Eigen::Vector3d::Zero();  // gravity (9.81 m/s²), IMU frame
  Eigen::Vector3d gyro_true = Eigen::Vector3d::Zero();    // ideal gyro reading (rad/s)
  Eigen::Vector3d accel_true = Eigen::Vector3d::Zero();   // ideal specific force (m/s²)
  std::array<double, 2> foot_force{};  // normal force of each sole on the floor [left, right], N
  int support = -1;                    // foot carrying more weight: 0 left, 1 right, -1 none
  double tilt_deg = 0.0;               // torso tilt from the vertical
  bool fallen = false;                 // tilt beyond the fall threshold, or torso on the floor
  JointVector q = JointVector::Zero();
  JointVector qdot = JointVector::Zero();
};

// a servo fault injected by a test or an experiment
struct ServoFault {
  enum class Kind { kNone, kErrorBits, kOverheat, kSilence };
  Kind kind = Kind::kNone;
  std::uint8_t bits = 0;  // for kErrorBits
};

// a reset's physics against the sim config's (domain randomisation): multipliers of its friction,
// masses and servo strength, and the battery's voltage (0: the config's)
struct PhysicsVariation {
  double friction_scale = 1.0, mass_scale = 1.0, strength_scale = 1.0;
  double voltage = 0.0;
  // the first field outside its range ([0.2, 5]; volts 0 or [6, 14]), or "" when all are in it
  std::string invalid() const {
    auto out = [](double v, double lo, double hi) { return !(v >= lo && v <= hi); };
    if (out(friction_scale, 0.2, 5.0)) return "friction_scale";
    if (out(mass_scale, 0.2, 5.0)) return "mass_scale";
    if (out(strength_scale, 0.2, 5.0)) return "strength_scale";
    if (voltage != 0.0 && out(voltage, 6.0, 14.0)) return "voltage";
    return "";
  }
};

class SimControls {
 public:
  virtual ~SimControls() = default;
  // stand the robot on the floor in its standing posture with a new seed (and the physics given,
  // until the next reset; the config's when none). Throws ConfigError on a variation outside its
  // range (PhysicsVariation::invalid), before anything changes
  virtual void reset(std::uint64_t seed, double settle_s = 0.5,
                     const PhysicsVariation& physics = {}) = 0;
  virtual void set_standing_posture(const JointVector& q) = 0;
  // apply a force (world frame, at the body's centre of mass) for a duration of sim time;
  // throws ConfigError on an unknown body
  virtual void apply_force(const std::string& body, const Eigen::Vector3d& force,
                           double duration_s) = 0;
  virtual void hold_body(const std::string& body, double duration_s) = 0;
  virtual void inject_fault(int joint, const ServoFault& fault) = 0;
  virtual void set_imu_bias(const Eigen::Vector3d& gyro_rad_s,
                            const Eigen::Vector3d& accel_m_s2) = 0;
  // for tests and evaluation only (see GroundTruth)
  virtual const GroundTruth& ground_truth() const = 0;
};

}  // namespace bipedlab
