#include "core/backend.h"

#include "core/ax12.h"

namespace bipedlab {

const char* result_name(Result r) {
  switch (r) {
    case Result::kOk:
      return "OK";
    case Result::kError:
      return "ERROR";
    case Result::kDeactivate:
      return "DEACTIVATE";
  }
  return "?";
}

ServoCommand ServoCommand::relaxed() {
  ServoCommand c;
  c.goal_position.fill(ax12::kPositionCenter);
  c.moving_speed.fill(0);
  c.torque_limit.fill(ax12::kMagnitudeMax);
  c.torque_enable.fill(false);
  return c;
}

ServoCommand ServoCommand::hold(const RobotDescription& robot, const JointVector& q) {
  ServoCommand c;
  for (int i = 0; i < kNumJoints; ++i) {
    auto k = static_cast<std::size_t>(i);
    c.goal_position[k] = static_cast<std::uint16_t>(robot.joint(i).position_from_angle(q[i]));
  }
  c.moving_speed.fill(0);
  c.torque_limit.fill(ax12::kMagnitudeMax);
  c.torque_enable.fill(true);
  return c;
}

JointVector joint_angles(const RobotDescription& robot, const RawState& s) {
  JointVector q;
  for (int i = 0; i < kNumJoints; ++i)
    q[i] =
        robot.joint(i).angle_from_position(s.servos[static_cast<std::size_t>(i)].present_position);
  return q;
}

JointVector joint_velocities(const RobotDescription& robot, const RawState& s) {
  JointVector v;
  for (int i = 0; i < kNumJoints; ++i)
    v[i] = robot.joint(i).joint_velocity(
        ax12::speed_rad_s_from_raw(s.servos[static_cast<std::size_t>(i)].present_speed));
  return v;
}

}  // namespace bipedlab
