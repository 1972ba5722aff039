// DH kinematics of both support legs: geometry at q = 0, and the geometric Jacobian (eq 4.9,
// 4.13) against finite differences of the forward kinematics at 1000 random configurations
#include <gtest/gtest.h>

#include <random>

#include "core/kinematics.h"
#include "core/robot.h"

using namespace bipedlab;

namespace {
const RobotDescription& robot() {
  static RobotDescription r = RobotDescription::load(RobotDescription::default_path());
  return r;
}

JointVector random_q(std::mt19937& rng) {
  JointVector q;
  for (int i = 0; i < kNumJoints; ++i) {
    const Joint& j = robot().joint(i);
    q[i] = std::uniform_real_distribution<double>(j.min_rad, j.max_rad)(rng);
  }
  return q;
}

// rotation vector of R (axis * angle)
Eigen::Vector3d log_so3(const Eigen::Matrix3d& r) {
  Eigen::AngleAxisd aa(r);
  return aa.axis() * aa.angle();
}
}  // namespace

TEST(Kinematics, StandingStraightGeometry) {
  Kinematics k(robot());
  const LinkLengths& L = robot().links();
  JointVector q = JointVector::Zero();
  for (Side s : {Side::kLeft, Side::kRight}) {
    double lateral = s == Side::kLeft ? -L.L6 : L.L6;
    Eigen::Isometry3d h = k.head_in_foot(q, s);
    EXPECT_TRUE(h.linear().isApprox(Eigen::Matrix3d::Identity(), 1e-12));
    EXPECT_TRUE(h.translation().isApprox(
        Eigen::Vector3d(L.L7, lateral, L.L1 + 2 * L.L3 + L.L4 + L.L5 + L.L8), 1e-12))
        << h.translation().transpose();
    Eigen::Isometry3d c = k.pelvis_in_foot(q, s);
    EXPECT_TRUE(c.translation().isApprox(Eigen::Vector3d(0, lateral, L.L1 + 2 * L.L3 + L.L4 + L.L5),
                                         1e-12));
    Eigen::Isometry3d other = k.swing_foot_in_foot(q, s);
    EXPECT_TRUE(other.translation().isApprox(Eigen::Vector3d(0, 2 * lateral, 0), 1e-12));
    // gravity straight down in the head frame when standing straight (eq 4.14)
    EXPECT_TRUE(k.gravity_in_head(q, s).isApprox(Eigen::Vector3d(0, 0, -9.81), 1e-12));
  }
}

TEST(Kinematics, KneeBendLowersTheHeadAndPitchTiltsIt) {
  Kinematics k(robot());
  JointVector q = JointVector::Zero();
  double h0 = k.head_in_foot(q, Side::kLeft).translation().z();
  q[kLKnee] = 0.6;
  EXPECT_LT(k.head_in_foot(q, Side::kLeft).translation().z(), h0 - 0.01);
  // the right leg's joints do not move the head when standing on the left foot
  JointVector q2 = q;
  q2[kRKnee] = 1.0;
  q2[kRHipPitch] = -0.5;
  EXPECT_TRUE(k.head_in_foot(q, Side::kLeft).isApprox(k.head_in_foot(q2, Side::kLeft), 1e-14));
  // positive ankle pitch (about +y, toes down) leans the body backward over a planted foot
  JointVector q3 = JointVector::Zero();
  q3[kLAnklePitch] = 0.2;
  EXPECT_LT(k.head_in_foot(q3, Side::kLeft).translation().x(), -0.02);
}

TEST(Kinematics, JacobianMatchesFiniteDifferences) {
  Kinematics k(robot());
  std::mt19937 rng(20261213);
  const double h = 1e-6;
  double worst = 0.0;
  for (Side s : {Side::kLeft, Side::kRight}) {
    const LegChain& c = k.chain(s);
    for (int n = 0; n < 1000; ++n) {
      JointVector q = random_q(rng);
      Matrix6 j0 = k.jacobian_foot(q, s);
      Matrix6 jh = k.jacobian_head(q, s);
      Eigen::Isometry3d t = k.head_in_foot(q, s);
      Matrix6 fd0, fdh;
      for (int i = 0; i < 6; ++i) {
        JointVector qp = q, qm = q;
        qp[c.rows[static_cast<std::size_t>(i)].joint] += h;
        qm[c.rows[static_cast<std::size_t>(i)].joint] -= h;
        Eigen::Isometry3d tp = k.head_in_foot(qp, s), tm = k.head_in_foot(qm, s);
        Eigen::Vector3d v = (tp.translation() - tm.translation()) / (2 * h);
        // spatial angular velocity in frame 0: log(R+ R-^T) / 2h
        Eigen::Vector3d w = log_so3(tp.linear() * tm.linear().transpose()) / (2 * h);
        fd0.block<3, 1>(0, i) = v;
        fd0.block<3, 1>(3, i) = w;
        fdh.block<3, 1>(0, i) = t.linear().transpose() * v;
        fdh.block<3, 1>(3, i) = t.linear().transpose() * w;
      }
      double e0 = (j0 - fd0).cwiseAbs().maxCoeff(), eh = (jh - fdh).cwiseAbs().maxCoeff();
      worst = std::max({worst, e0, eh});
      ASSERT_LT(e0, 1e-6) << side_name(s) << " config " << n << "\n" << j0 << "\n\n" << fd0;
      ASSERT_LT(eh, 1e-6) << side_name(s) << " config " << n;
    }
  }
  RecordProperty("worst_abs_error", std::to_string(worst));
}

TEST(Kinematics, HeadTwistIsTheVelocityOfTheHeadFrame) {
  // eq 4.15 against the motion of the head frame over a short time step
  Kinematics k(robot());
  std::mt19937 rng(5);
  for (Side s : {Side::kLeft, Side::kRight}) {
    for (int n = 0; n < 100; ++n) {
      JointVector q = random_q(rng), qd;
      for (int i = 0; i < kNumJoints; ++i) qd[i] = std::normal_distribution<double>(0, 2)(rng);
      const double dt = 1e-6;
      Eigen::Isometry3d a = k.head_in_foot(q - 0.5 * dt * qd, s);
      Eigen::Isometry3d b = k.head_in_foot(q + 0.5 * dt * qd, s);
      Eigen::Isometry3d t = k.head_in_foot(q, s);
      Eigen::Vector3d v = t.linear().transpose() * (b.translation() - a.translation()) / dt;
      Eigen::Vector3d w =
          t.linear().transpose() * log_so3(b.linear() * a.linear().transpose()) / dt;
      Vector6 tw = k.head_twist(q, qd, s);
      EXPECT_LT((tw.head<3>() - v).norm(), 1e-6);
      EXPECT_LT((tw.tail<3>() - w).norm(), 1e-6);
    }
  }
}

TEST(Kinematics, BothLegsAgreeInDoubleSupport) {
  // with both feet flat, the head pose from either leg is consistent with the feet's poses
  Kinematics k(robot());
  std::mt19937 rng(11);
  for (int n = 0; n < 100; ++n) {
    JointVector q = random_q(rng);
    Eigen::Isometry3d l = k.head_in_foot(q, Side::kLeft);
    Eigen::Isometry3d lr = k.swing_foot_in_foot(q, Side::kLeft);
    Eigen::Isometry3d r = k.head_in_foot(q, Side::kRight);
    EXPECT_TRUE((lr * r).isApprox(l, 1e-12));
  }
}
