// the MCAP export's transforms: world → torso from the ground truth or dead-reckoned from the
// estimate and the support leg's kinematics, and each link at the frame's joint angles
#include <gtest/gtest.h>

#include "rec/robot_frames.h"
#include "test_util.h"

namespace bipedlab::rec {
namespace {

// a torso with the IMU 10 cm up, and two legs hinged (pitch) at the hips, soles 20 cm below
RobotTree legs() {
  RobotTree t;
  auto link = [&](const std::string& name, int parent, int joint, const Eigen::Vector3d& at) {
    TreeLink l;
    l.name = name;
    l.parent = parent;
    l.joint = joint;
    l.origin.translation() = at;
    l.axis = Eigen::Vector3d::UnitY();
    t.links.push_back(l);
  };
  link("torso", -1, -1, Eigen::Vector3d::Zero());
  link("l_leg", 0, kLHipPitch, Eigen::Vector3d(0, 0.05, -0.03));
  link("r_leg", 0, kRHipPitch, Eigen::Vector3d(0, -0.05, -0.03));
  link("imu", 0, -1, Eigen::Vector3d(0.0, 0, 0.1));
  link("l_sole", 1, -1, Eigen::Vector3d(0, 0, -0.2));
  link("r_sole", 2, -1, Eigen::Vector3d(0, 0, -0.2));
  return t;
}

TEST(RobotFrames, TheTruthPlacesTheTorso) {
  const RobotTree tree = legs();
  RobotFrames frames(tree);
  const wire::StateFrame f = test::make_frame(7);
  const auto& tfs = frames.at(f, true);
  ASSERT_EQ(tfs.size(), 6u);
  EXPECT_TRUE(frames.from_truth());
  EXPECT_NEAR(tfs[0].pose.translation().x(), f.truth().base_pos().x(), 1e-12);
  EXPECT_NEAR(tfs[0].pose.translation().z(), f.truth().base_pos().z(), 1e-12);
  EXPECT_EQ(*tfs[1].child, "l_leg");
  // the hinge turns the link about y by the joint's angle
  const double q = f.servos(kLHipPitch).angle_rad();
  EXPECT_NEAR(Eigen::AngleAxisd(tfs[1].pose.linear()).angle(), std::abs(q), 1e-9);
}

TEST(RobotFrames, WithoutTruthTheEstimateAndTheSupportLegPlaceIt) {
  const RobotTree tree = legs();
  RobotFrames frames(tree);
  Eigen::Vector3d xy0;
  for (int k = 0; k < 101; ++k) {
    wire::StateFrame f = test::make_frame(std::uint64_t(k), false);
    for (int j = 0; j < f.servos_size(); ++j) f.mutable_servos(j)->set_angle_rad(0.0);
    wire::Estimate* e = f.mutable_estimate();
    e->set_valid(true);
    e->mutable_gravity()->set_x(0);
    e->mutable_gravity()->set_y(0);
    e->mutable_gravity()->set_z(-9.81);
    e->mutable_velocity()->set_x(0.1);  // 10 cm/s forward
    e->mutable_velocity()->set_y(0);
    e->mutable_velocity()->set_z(0);
    e->mutable_angular_velocity()->set_z(0);
    const Eigen::Isometry3d torso = frames.at(f, false)[0].pose;
    EXPECT_FALSE(frames.from_truth());
    EXPECT_NEAR(torso.translation().z(), 0.23, 1e-9);  // the sole on the floor
    if (k == 0) xy0 = torso.translation();
    if (k == 100) {
      EXPECT_NEAR(torso.translation().x() - xy0.x(), 0.1, 1e-6);  // 1 s at 10 cm/s
    }
  }
}

TEST(RobotFrames, ATreeWithoutTheImuOrSolesIsRefused) {
  RobotTree t;
  t.links.push_back(TreeLink{});
  t.links[0].name = "torso";
  EXPECT_THROW(RobotFrames{t}, std::invalid_argument);
}

}  // namespace
}  // namespace bipedlab::rec
