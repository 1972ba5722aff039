// robot_fixture: what the tests of the robot's modes share — the robot description and the
// initial gait, loaded once, and a servo command's goal positions as joint angles
#pragma once

#include "core/backend.h"
#include "core/gait.h"
#include "core/robot.h"

namespace bipedlab::test {

inline const RobotDescription& robot() {
  static RobotDescription r = RobotDescription::load(RobotDescription::default_path());
  return r;
}
inline const Gait& gait() {
  static Gait g = Gait::load(Gait::default_path(), robot());
  return g;
}
// a command's goal positions as joint angles
inline JointVector angles(const ServoCommand& c) {
  JointVector q;
  for (int i = 0; i < kNumJoints; ++i)
    q[i] = robot().joint(i).angle_from_position(c.goal_position[static_cast<std::size_t>(i)]);
  return q;
}
inline double max_abs(const JointVector& v) { return v.cwiseAbs().maxCoeff(); }

}  // namespace bipedlab::test
