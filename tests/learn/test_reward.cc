// the learning's reward (eqs 5.5-5.9), the speed it pays, the 8-dim action space (§5.4.1) and
// the inverse-prediction policy's control step (eq. 5.10), each against an independent
// computation
#include <gtest/gtest.h>

#include <cmath>

#include "core/backend.h"
#include "learn/action_space.h"
#include "learn/inverse_policy.h"
#include "learn/reward.h"

using namespace bipedlab;

namespace {
RobotDescription robot() {
  return RobotDescription::load(std::string(BIPEDLAB_SOURCE_RESOURCES) + "/robot/bioloid.json");
}
Observation upright(double vx_m_s) {
  Observation o;
  o.gravity = {0, 0, -9.81};
  o.touch = {true, true};
  o.lin_vel = {vx_m_s, 0, 0};
  return o;
}
}  // namespace

TEST(Reward, TermsFollowEqs55To59) {
  RewardConfig w;
  Observation o;
  o.gravity = {0, 0, -9.81};
  o.touch = {true, true};
  EXPECT_NEAR(w.reward(o), 0.0, 1e-12);  // upright, still, double support
  o.lin_vel = {0.02, 0, 0};              // 2 cm/s forward
  EXPECT_NEAR(w.reward(o), 0.2 * 2.0, 1e-9);
  o.lin_vel = {1.0, 0, 0};  // a dive: clipped
  EXPECT_NEAR(w.reward(o), 0.2 * w.v_clip_cm_s, 1e-9);
  o.lin_vel.setZero();
  o.touch = {true, false};
  EXPECT_NEAR(w.reward(o), w.a5, 1e-12);
  o.touch = {true, true};
  o.gravity = {9.81 * std::sin(0.9), 0, -9.81 * std::cos(0.9)};  // tilted beyond 45°
  const double gxy = 9.81 * std::sin(0.9);
  EXPECT_NEAR(w.reward(o), -w.a2 * (gxy - w.g_max) - w.a3 * gxy, 1e-9);
  // ours: the heading turned since the start costs a_heading per radian, either way round
  o.gravity = {0, 0, -9.81};
  EXPECT_NEAR(w.reward(o, 0.0, 0.5), 0.0, 1e-12);  // off by default (the thesis)
  w.a_heading = 0.3;
  EXPECT_NEAR(w.reward(o, 0.0, 0.5), -0.15, 1e-12);
  EXPECT_NEAR(w.reward(o, 0.0, -0.5), -0.15, 1e-12);
}

TEST(Reward, TheSpeedFilterIsAFirstOrderLowPassOfTheForwardEstimate) {
  RewardConfig w;
  w.speed_filter_s = 0.5;
  SpeedFilter f = SpeedFilter::of(w);
  EXPECT_FALSE(f.along_start);
  // the first sample starts the filter; a step from 0 to 3 cm/s then decays as (1 − a)^n
  f.add(upright(0.0));
  const double a = kControlPeriod / (0.5 + kControlPeriod);
  for (int n = 1; n <= 200; ++n) {
    f.add(upright(0.03));
    ASSERT_NEAR(f.cm_s, 3.0 * (1.0 - std::pow(1.0 - a, n)), 1e-9) << n;
  }
  // off (tau 0): the raw estimate
  SpeedFilter raw = SpeedFilter::of(RewardConfig{});
  raw.add(upright(0.02));
  EXPECT_NEAR(raw.cm_s, 2.0, 1e-12);
  // "start": along the heading the walk started with, which a turn moves away from
  w.heading = "start";
  w.speed_filter_s = 0.0;
  SpeedFilter along = SpeedFilter::of(w);
  EXPECT_TRUE(along.along_start);
  Observation turning = upright(0.02);
  turning.ang_vel = {0, 0, 1.0};  // 1 rad/s about the vertical
  for (int k = 0; k < 100; ++k) along.add(turning);
  EXPECT_NEAR(along.heading.heading, 1.0, 0.02);  // 1 s of turning
  EXPECT_LT(along.cm_s, 2.0 * std::cos(0.9));     // the speed along the start heading shrinks
}

TEST(Reward, AStepsRewardIsEq55WithTheFiltersSpeedAndHeading) {
  RewardConfig w;
  w.speed_filter_s = 0.2;
  w.a_heading = 0.5;
  SpeedFilter by_step = SpeedFilter::of(w), by_hand = SpeedFilter::of(w);
  Observation o = upright(0.04);
  o.ang_vel = {0.1, 0.2, 0.3};
  for (int k = 0; k < 20; ++k) {
    const double r = step_reward(w, by_step, o);
    by_hand.add(o);
    ASSERT_EQ(r, w.reward(o, by_hand.cm_s, by_hand.heading.heading)) << k;
  }
}

TEST(ActionSpace, CoupledRollsAndOnlyTheLegsPitch) {
  // the coupled roll outputs move both joints of a pair by the same angle
  Eigen::VectorXd u(8);
  u << 1, 2, 3, 4, 5, 6, 7, 8;
  const JointVector d = expand_action(u);
  EXPECT_EQ(d[8], 7);
  EXPECT_EQ(d[9], 7);
  EXPECT_EQ(d[16], 8);
  EXPECT_EQ(d[17], 8);
  EXPECT_EQ(d[10], 1);
  EXPECT_EQ(d[15], 6);
  EXPECT_EQ(d.head(8).norm(), 0.0);  // arms and hip yaw are not optimized
}
TEST(ActionSpace, EachOutputMovesExactlyItsOwnJoints) {
  // output_joints() and expand_action() are two descriptions of one map: a unit output k moves
  // the joints output_joints()[k] by 1 and nothing else
  ASSERT_EQ(int(output_joints().size()), kActionDim);
  for (int k = 0; k < kActionDim; ++k) {
    const JointVector d = expand_action(Eigen::VectorXd::Unit(kActionDim, k));
    JointVector want = JointVector::Zero();
    for (int j : output_joints()[std::size_t(k)]) want[j] = 1.0;
    EXPECT_EQ(d, want) << "output " << k;
  }
}

TEST(PolicyController, IsThePolicyPlusTheResidualClampedThroughThePdAttractor) {
  const RobotDescription r = robot();
  InversePolicy p;
  p.state = StateSet::kReduced;
  p.net = Mlp({21, 8, 18});
  p.net.init(3);
  p.input = Standardizer::identity(21);
  p.output = Standardizer{Eigen::VectorXd::Constant(18, 0.05), Eigen::VectorXd::Constant(18, 0.4)};
  p.pd.kp = 80;
  p.pd.kv = 15;
  PolicyController control(r, p);
  PdAttractor pd(r, p.pd);
  Observation o = upright(0.01);
  for (int i = 0; i < kNumJoints; ++i) o.q[i] = 0.02 * i - 0.1;
  control.reset(o.q);
  pd.reset(o.q);
  Eigen::VectorXd u(kActionDim);
  u << 0.05, -0.05, 0.08, -0.08, 0.03, -0.03, 0.02, -0.02;
  const JointVector du = expand_action(u);
  for (int k = 0; k < 30; ++k) {
    o.qdot = JointVector::Constant(0.1 * std::sin(k));
    const JointVector want = pd.step(r.clamp(p.act(o, r) + (k % 2 ? du : JointVector::Zero())), o.q,
                                     o.qdot, kControlPeriod);
    const JointVector got = k % 2 ? control.command(o, &du) : control.command(o);
    ASSERT_EQ(got, want) << k;  // the same bits: one implementation for every walk
    ASSERT_TRUE(r.within_limits(got, 1e-9));
    o.q += 0.5 * (got - o.q);
  }
}
