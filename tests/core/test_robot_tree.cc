// the robot tree's kinematics and its URDF: rpy of rotations, chained link poses, the document
#include <gtest/gtest.h>

#include <random>

#include "core/robot_tree.h"
#include "core/urdf.h"

namespace bipedlab {
namespace {

Eigen::Matrix3d from_rpy(const Eigen::Vector3d& rpy) {
  return (Eigen::AngleAxisd(rpy.z(), Eigen::Vector3d::UnitZ()) *
          Eigen::AngleAxisd(rpy.y(), Eigen::Vector3d::UnitY()) *
          Eigen::AngleAxisd(rpy.x(), Eigen::Vector3d::UnitX()))
      .toRotationMatrix();
}

TEST(RobotTree, UrdfRpyGivesBackTheRotation) {
  std::mt19937 rng(3);
  std::uniform_real_distribution<double> u(-3.0, 3.0);
  for (int i = 0; i < 500; ++i) {
    const Eigen::Matrix3d r =
        Eigen::Quaterniond(u(rng), u(rng), u(rng), u(rng)).normalized().toRotationMatrix();
    EXPECT_LT((from_rpy(urdf_rpy(r)) - r).norm(), 1e-9);
  }
  EXPECT_LT((from_rpy(urdf_rpy(Eigen::Matrix3d::Identity())) - Eigen::Matrix3d::Identity()).norm(),
            1e-12);
}

RobotTree two_links() {
  RobotTree t;
  t.name = "arm";
  TreeLink base;
  base.name = "base";
  base.mass = 1.0;
  base.inertia = Eigen::Matrix3d::Identity() * 1e-3;
  TreeLink arm;
  arm.name = "arm";
  arm.parent = 0;
  arm.joint = kLElbow;
  arm.joint_name = "l_elbow";
  arm.origin.translation() = Eigen::Vector3d(0, 0, 0.1);
  arm.axis = Eigen::Vector3d::UnitY();
  arm.lower = -1.0;
  arm.upper = 2.0;
  arm.effort = 1.5;
  arm.velocity = 11.9;
  arm.mass = 0.1;
  LinkShape s;
  s.kind = LinkShape::Kind::kCylinder;
  s.size = Eigen::Vector3d(0.01, 0.05, 0);
  arm.shapes.push_back(s);
  TreeLink tip;
  tip.name = "tip";
  tip.parent = 1;
  tip.joint_name = "tip_frame";
  tip.origin.translation() = Eigen::Vector3d(0, 0, -0.05);
  t.links = {base, arm, tip};
  return t;
}

TEST(RobotTree, LinkPosesChainTheHinges) {
  const RobotTree t = two_links();
  JointVector q = JointVector::Zero();
  q[kLElbow] = M_PI / 2;
  const auto p = link_poses(t, q);
  // the tip hangs 5 cm below the elbow at 0 and turns to point along -x at +90° about y
  EXPECT_LT((p[2].translation() - Eigen::Vector3d(-0.05, 0, 0.1)).norm(), 1e-12);
  EXPECT_EQ(t.find("tip"), 2);
  EXPECT_EQ(t.find("nope"), -1);
}

TEST(RobotTree, UrdfHasTheLinksJointsLimitsAndInertias) {
  const std::string u = write_urdf(two_links(), "test");
  EXPECT_NE(u.find("<robot name=\"arm\">"), std::string::npos);
  EXPECT_NE(u.find("<joint name=\"l_elbow\" type=\"revolute\">"), std::string::npos);
  EXPECT_NE(u.find("<limit lower=\"-1\" upper=\"2\" effort=\"1.5\" velocity=\"11.9\"/>"),
            std::string::npos);
  EXPECT_NE(u.find("<joint name=\"tip_frame\" type=\"fixed\">"), std::string::npos);
  EXPECT_NE(u.find("<mass value=\"0.1\"/>"), std::string::npos);
  EXPECT_NE(u.find("<cylinder radius=\"0.01\" length=\"0.05\"/>"), std::string::npos);
  EXPECT_EQ(u.find("<inertial>", u.find("<link name=\"tip\">")), std::string::npos);
}

}  // namespace
}  // namespace bipedlab
