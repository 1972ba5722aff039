// kinematics: the DH model of both legs, from the support foot to the head frame
// (thesis Table 4.1, eqs 4.5-4.13), and the pelvis/CoM frame used by the force split.
#pragma once

#include <Eigen/Core>
#include <Eigen/Geometry>
#include <array>

#include "core/robot.h"

namespace bipedlab {

using Matrix6 = Eigen::Matrix<double, 6, 6>;
using Vector6 = Eigen::Matrix<double, 6, 1>;

// one row of a modified (Craig) DH table: T = RotX(alpha) TransX(a) RotZ(theta) TransZ(d),
// theta = q[joint] + theta_offset
struct DhRow {
  double alpha = 0.0;
  double a = 0.0;
  double theta_offset = 0.0;
  double d = 0.0;
  int joint = 0;  // thesis joint index
};

// the chain of one support leg: base (foot frame 0 → DH frame 1 at q = 0), six DH rows from
// the ankle up to the hip yaw, and fixed tool transforms from the last DH frame
struct LegChain {
  Side side = Side::kLeft;
  Eigen::Isometry3d base = Eigen::Isometry3d::Identity();
  std::array<DhRow, 6> rows{};
  Eigen::Isometry3d tool_head = Eigen::Isometry3d::Identity();
  Eigen::Isometry3d tool_pelvis = Eigen::Isometry3d::Identity();
};

// eq 4.5: the transform of one DH row for joint angle theta
Eigen::Isometry3d dh_transform(const DhRow& row, double q);

class Kinematics {
 public:
  explicit Kinematics(const RobotDescription& robot);
  explicit Kinematics(const LinkLengths& links);

  const LegChain& chain(Side support) const { return support == Side::kLeft ? left_ : right_; }

  // frames 1..6 of the chain in the foot frame 0, then the head frame (index 6)
  std::array<Eigen::Isometry3d, 7> frames(const JointVector& q, Side support) const;
  // eq 4.6: pose of the head frame H in the support foot's frame 0
  Eigen::Isometry3d head_in_foot(const JointVector& q, Side support) const;
  // pose of the pelvis frame C (thesis "CoM (C)") in the support foot's frame 0
  Eigen::Isometry3d pelvis_in_foot(const JointVector& q, Side support) const;
  // pose of the other foot's sole frame in the support foot's frame (both legs' chains)
  Eigen::Isometry3d swing_foot_in_foot(const JointVector& q, Side support) const;

  // eq 4.9-4.11: geometric Jacobian of the head frame in the foot frame 0; rows (v, ω),
  // columns in chain order (ankle roll, ankle pitch, knee, hip pitch, hip roll, hip yaw)
  Matrix6 jacobian_foot(const JointVector& q, Side support) const;
  // eq 4.12-4.13: the same Jacobian expressed in the head frame H
  Matrix6 jacobian_head(const JointVector& q, Side support) const;
  // eq 4.15: (v_KM, ω_KM) of the head frame, in the head frame, from the support leg's q̇
  Vector6 head_twist(const JointVector& q, const JointVector& qdot, Side support) const;
  // eq 4.14: gravity in the head frame, given gravity g0 in the foot frame
  Eigen::Vector3d gravity_in_head(const JointVector& q, Side support,
                                  const Eigen::Vector3d& g0 = Eigen::Vector3d(0, 0, -9.81)) const;

 private:
  LegChain left_, right_;
};

}  // namespace bipedlab
