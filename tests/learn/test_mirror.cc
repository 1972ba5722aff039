// the learner's left-right reflection (learn/mirror.h): the initial gait reflected is its other
// half (p1 ↔ p3, p2 ↔ p4, p0 itself); state and action reflections are involutions, the action
// map commutes with them, bad sizes are refused; TD3 with mirror on trains on reflected samples
// (MuJoCo's kinematics check the joint signs: tests/sim/test_kinematics_vs_mujoco.cc)
#include <gtest/gtest.h>

#include <random>

#include "core/gait.h"
#include "core/observation.h"
#include "learn/action_space.h"
#include "learn/mirror.h"

using namespace bipedlab;

TEST(Mirror, TheInitialGaitReflectedIsItsOtherHalf) {
  const RobotDescription robot = RobotDescription::load(RobotDescription::default_path());
  for (const Joint& j : robot.joints()) {  // the partners of the table are l_ ↔ r_
    const std::string& o = robot.joints()[std::size_t(j.index ^ 1)].name;
    EXPECT_EQ(j.name.substr(2), o.substr(2));
    EXPECT_NE(j.name[0], o[0]);
  }
  const Gait g = Gait::load(Gait::default_path(), robot);
  const int other[5] = {0, 3, 4, 1, 2};
  for (int k = 0; k < 5; ++k)
    EXPECT_LT((mirror_joints(g.postures[k]) - g.postures[other[k]]).cwiseAbs().maxCoeff(), 1e-12)
        << "p" << k;
}

TEST(Mirror, ReflectionsAreInvolutionsAndTheActionMapCommutesWithThem) {
  std::mt19937_64 rng(3);
  std::normal_distribution<double> n(0, 1);
  for (int dim : {learner_state_dim(false), learner_state_dim(true)}) {
    Eigen::VectorXd x(dim);
    for (int i = 0; i < dim; ++i) x[i] = n(rng);
    EXPECT_EQ(mirror_state(mirror_state(x)), x);
    EXPECT_NE(mirror_state(x), x);
  }
  Eigen::VectorXd u(kActionDim);
  for (int i = 0; i < kActionDim; ++i) u[i] = n(rng);
  EXPECT_EQ(mirror_action(mirror_action(u)), u);
  EXPECT_LT((expand_action(mirror_action(u)) - mirror_joints(expand_action(u))).norm(), 1e-15);
  // the state's joint blocks are reflected as the joints are; the feet swap; ψ negates
  Eigen::VectorXd x = Eigen::VectorXd::Zero(learner_state_dim(true));
  x[9 + 10] = 0.3;               // q: l_hip_pitch
  x[9 + kNumJoints + 16] = 0.2;  // qdot: l_ankle_roll
  x[45] = 1.0;                   // left touch
  x[47] = 0.4;                   // ψ
  x[1] = 2.0;                    // gravity y
  x[8] = 0.5;                    // yaw rate
  const Eigen::VectorXd m = mirror_state(x);
  EXPECT_EQ(m[9 + 11], 0.3);
  EXPECT_EQ(m[9 + kNumJoints + 17], -0.2);
  EXPECT_EQ(m[46], 1.0);
  EXPECT_EQ(m[45], 0.0);
  EXPECT_EQ(m[47], -0.4);
  EXPECT_EQ(m[1], -2.0);
  EXPECT_EQ(m[8], -0.5);
}

TEST(Mirror, OtherSizesAreRefused) {
  EXPECT_THROW(mirror_state(Eigen::VectorXd::Zero(21)), std::invalid_argument);
  EXPECT_THROW(mirror_action(Eigen::VectorXd::Zero(6)), std::invalid_argument);
}
