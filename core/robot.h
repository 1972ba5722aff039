// robot: the robot description — joint table, servo mapping, DH link lengths — loaded once
// from resources/robot/*.json and then only read.
#pragma once

#include <Eigen/Core>
#include <array>
#include <string>
#include <vector>

namespace bipedlab {

constexpr int kNumJoints = 18;
using JointVector = Eigen::Matrix<double, kNumJoints, 1>;

enum class Side { kLeft, kRight };
const char* side_name(Side s);

// the thesis's joint numbering (0-based, even = left, odd = right)
enum JointIndex : int {
  kLShoulderPitch = 0,
  kRShoulderPitch = 1,
  kLShoulderRoll = 2,
  kRShoulderRoll = 3,
  kLElbow = 4,
  kRElbow = 5,
  kLHipYaw = 6,
  kRHipYaw = 7,
  kLHipRoll = 8,
  kRHipRoll = 9,
  kLHipPitch = 10,
  kRHipPitch = 11,
  kLKnee = 12,
  kRKnee = 13,
  kLAnklePitch = 14,
  kRAnklePitch = 15,
  kLAnkleRoll = 16,
  kRAnkleRoll = 17,
};
// canonical joint names by thesis index (the MJCF uses the same names)
extern const std::array<const char*, kNumJoints> kJointNames;

// the joints reflected through the robot's sagittal plane (y → −y): each joint takes its
// partner's angle (l_ ↔ r_), negated on the rolls and yaws, kept on the pitches — the gait
// editor's Mirror, the learner's reflected samples (learn/mirror.h)
JointVector mirror_joints(const JointVector& q);

// one joint and the servo that drives it
struct Joint {
  int index = 0;     // thesis index 0..17
  int id = 1;        // Dynamixel ID on its bus
  std::string name;  // canonical name, e.g. "l_knee"
  Side side = Side::kLeft;
  int bus = 1;           // 1 = right half, 2 = left half
  double min_rad = 0.0;  // joint limits (joint angle, radians)
  double max_rad = 0.0;
  int zero_offset = 0;  // servo units added at the joint's zero (calibration)
  int direction = 1;    // +1: joint angle grows with the servo position, -1: mirrored

  // joint angle (rad) to the goal position register (rounded, clamped to 0..1023)
  int position_from_angle(double rad) const;
  // present position register to joint angle (rad)
  double angle_from_position(int position) const;
  // servo shaft velocity (rad/s, servo sense) to joint velocity and back
  double joint_velocity(double servo_rad_s) const { return direction * servo_rad_s; }
  double servo_velocity(double joint_rad_s) const { return direction * joint_rad_s; }
  // joint angle clamped into the limits
  double clamp(double rad) const;
};

// DH link lengths in metres (thesis Fig 4.1 / Table 4.1; see docs/robot.md for L3 and L6)
struct LinkLengths {
  double L1 = 0.033;   // sole to the ankle axes
  double L2 = 0.015;   // knee's forward offset from the hip-ankle line
  double L3 = 0.0749;  // vertical thigh and shin length (link = sqrt(L2² + L3²) = 76.4 mm)
  double L4 = 0.017;   // hip roll/pitch axes to the hip yaw joint
  double L5 = 0.029;   // hip yaw joint to the pelvis frame C
  double L6 = 0.050;   // lateral offset of each hip from the centre (the wider stance)
  double L7 = 0.008;   // forward offset of the head frame (IMU)
  double L8 = 0.100;   // pelvis frame C up to the head frame (IMU)
};

class RobotDescription {
 public:
  // load and validate a robot file; throws ConfigError naming file, field and expectation
  static RobotDescription load(const std::string& path);
  // the default description shipped in resources/robot/bioloid.json
  static std::string default_path();

  const std::string& name() const { return name_; }
  const std::string& source() const { return source_; }
  // content hash of the file (FNV-1a 64, hex), identifies the description over the wire
  const std::string& hash() const { return hash_; }
  const std::vector<Joint>& joints() const { return joints_; }
  const Joint& joint(int index) const { return joints_.at(static_cast<std::size_t>(index)); }
  // index of a joint by name, or -1
  int find(const std::string& name) const;
  const LinkLengths& links() const { return links_; }
  // servo electrical defaults of the robot
  double nominal_voltage() const { return nominal_voltage_; }
  int temperature_limit() const { return temperature_limit_; }

  // joint angles clamped into their limits
  JointVector clamp(const JointVector& q) const;
  // whether every angle is inside its limits (with a tolerance)
  bool within_limits(const JointVector& q, double tol_rad = 1e-9) const;

 private:
  std::string name_, source_, hash_;
  std::vector<Joint> joints_;
  LinkLengths links_;
  double nominal_voltage_ = 12.0;
  int temperature_limit_ = 70;
};

// installed/searched location of resources (BIPEDLAB_RESOURCES env var, else the source tree)
std::string resource_path(const std::string& relative);

}  // namespace bipedlab
