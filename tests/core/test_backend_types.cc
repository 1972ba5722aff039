// the backend's command helpers: a hold command converts angles to registers, relaxed is off
#include <gtest/gtest.h>

#include "core/ax12.h"
#include "core/backend.h"

using namespace bipedlab;

TEST(BackendTypes, HoldAndRelaxed) {
  RobotDescription r = RobotDescription::load(RobotDescription::default_path());
  JointVector q = JointVector::Zero();
  q[kRKnee] = 0.5;
  ServoCommand c = ServoCommand::hold(r, q);
  for (int i = 0; i < kNumJoints; ++i) {
    auto k = static_cast<std::size_t>(i);
    EXPECT_TRUE(c.torque_enable[k]);
    EXPECT_EQ(c.torque_limit[k], 1023);
    EXPECT_EQ(c.goal_position[k], r.joint(i).position_from_angle(q[i]));
  }
  // the right knee is mounted mirrored: a positive angle lowers its position
  EXPECT_LT(c.goal_position[kRKnee], 512);
  ServoCommand off = ServoCommand::relaxed();
  for (bool e : off.torque_enable) EXPECT_FALSE(e);
  RawState s;
  for (int i = 0; i < kNumJoints; ++i)
    s.servos[static_cast<std::size_t>(i)].present_position =
        c.goal_position[static_cast<std::size_t>(i)];
  JointVector back = joint_angles(r, s);
  EXPECT_LT((back - q).cwiseAbs().maxCoeff(), 0.5 * ax12::kDegPerPositionUnit * M_PI / 180 + 1e-12);
  EXPECT_STREQ(result_name(Result::kDeactivate), "DEACTIVATE");
}
