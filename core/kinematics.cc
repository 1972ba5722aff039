#include "core/kinematics.h"

#include <cmath>

namespace bipedlab {

namespace {
constexpr double kHalfPi = 1.57079632679489661923;

// the DH chain of one support leg, derived in docs/robot.md (world axes at q = 0: x forward,
// y left, z up; every MJCF joint axis is +x, +y or +z and the chain runs against it, hence the
// DH z axes point along -x / -y / -z)
LegChain make_chain(const LinkLengths& L, Side side) {
  bool left = side == Side::kLeft;
  const double psi = std::atan2(L.L2, L.L3);   // knee offset angle atan(L2/L3)
  const double link = std::hypot(L.L2, L.L3);  // thigh = shin = sqrt(L2² + L3²)
  LegChain c;
  c.side = side;
  // foot frame 0 → DH frame 1 at q = 0: origin at the ankle, x1 = up, y1 = y, z1 = -x
  Eigen::Matrix3d rb;
  rb << 0, 0, -1, 0, 1, 0, 1, 0, 0;
  c.base.linear() = rb;
  c.base.translation() = Eigen::Vector3d(0, 0, L.L1);
  int ar = left ? kLAnkleRoll : kRAnkleRoll, ap = left ? kLAnklePitch : kRAnklePitch;
  int kn = left ? kLKnee : kRKnee, hp = left ? kLHipPitch : kRHipPitch;
  int hr = left ? kLHipRoll : kRHipRoll, hy = left ? kLHipYaw : kRHipYaw;
  //            alpha      a     theta offset  d  joint
  c.rows[0] = {0.0, 0.0, 0.0, 0.0, ar};            // ankle roll
  c.rows[1] = {kHalfPi, 0.0, -psi, 0.0, ap};       // ankle pitch: q5 - atan(L2/L3)
  c.rows[2] = {0.0, link, 2.0 * psi, 0.0, kn};     // knee: q4 + 2 atan(L2/L3)
  c.rows[3] = {0.0, link, -psi, 0.0, hp};          // hip pitch: q3 - atan(L2/L3)
  c.rows[4] = {-kHalfPi, 0.0, -kHalfPi, 0.0, hr};  // hip roll: q2 - π/2
  c.rows[5] = {kHalfPi, 0.0, 0.0, 0.0, hy};        // hip yaw: q1
  // DH frame 6 at q = 0: x6 = -y, y6 = -x, z6 = -z, origin at the hip roll/pitch axes
  Eigen::Matrix3d r6;
  r6 << 0, -1, 0, -1, 0, 0, 0, 0, -1;
  const double lateral = left ? L.L6 : -L.L6;  // the pelvis lies towards the other leg
  c.tool_head.linear() = r6.transpose();
  c.tool_head.translation() = Eigen::Vector3d(lateral, -L.L7, -(L.L4 + L.L5 + L.L8));
  c.tool_pelvis.linear() = r6.transpose();
  c.tool_pelvis.translation() = Eigen::Vector3d(lateral, 0.0, -(L.L4 + L.L5));
  return c;
}

}  // namespace

Eigen::Isometry3d dh_transform(const DhRow& row, double q) {
  // eq 4.5: ^{i-1}_i T = RotX(α_{i-1}) TransX(a_{i-1}) RotZ(θ_i) TransZ(d_i)
  const double th = q + row.theta_offset;
  const double ct = std::cos(th), st = std::sin(th);
  const double ca = std::cos(row.alpha), sa = std::sin(row.alpha);
  Eigen::Isometry3d t = Eigen::Isometry3d::Identity();
  Eigen::Matrix3d r;
  r << ct, -st, 0, st * ca, ct * ca, -sa, st * sa, ct * sa, ca;
  t.linear() = r;
  t.translation() = Eigen::Vector3d(row.a, -sa * row.d, ca * row.d);
  return t;
}

Kinematics::Kinematics(const RobotDescription& robot) : Kinematics(robot.links()) {}

Kinematics::Kinematics(const LinkLengths& links)
    : left_(make_chain(links, Side::kLeft)), right_(make_chain(links, Side::kRight)) {}

std::array<Eigen::Isometry3d, 7> Kinematics::frames(const JointVector& q, Side support) const {
  const LegChain& c = chain(support);
  std::array<Eigen::Isometry3d, 7> f;
  Eigen::Isometry3d t = c.base;
  for (std::size_t i = 0; i < 6; ++i) {
    t = t * dh_transform(c.rows[i], q[c.rows[i].joint]);
    f[i] = t;
  }
  f[6] = t * c.tool_head;  // eq 4.6: ^0_H T = ^0_1T ^1_2T ... ^6_H T
  return f;
}

Eigen::Isometry3d Kinematics::head_in_foot(const JointVector& q, Side support) const {
  return frames(q, support)[6];
}

Eigen::Isometry3d Kinematics::pelvis_in_foot(const JointVector& q, Side support) const {
  return frames(q, support)[5] * chain(support).tool_pelvis;
}

Eigen::Isometry3d Kinematics::swing_foot_in_foot(const JointVector& q, Side support) const {
  Side other = support == Side::kLeft ? Side::kRight : Side::kLeft;
  // foot_support → head, then head → foot_other (inverse of the other leg's chain)
  return head_in_foot(q, support) * head_in_foot(q, other).inverse();
}

Matrix6 Kinematics::jacobian_foot(const JointVector& q, Side support) const {
  auto f = frames(q, support);
  const Eigen::Vector3d r_h = f[6].translation();
  Matrix6 j;
  for (int i = 0; i < 6; ++i) {
    // eq 4.10: k_i is the z axis of frame i; eq 4.11: r_{i,H} = ^0r_H - ^0r_i
    const Eigen::Vector3d k = f[static_cast<std::size_t>(i)].linear().col(2);
    const Eigen::Vector3d r = r_h - f[static_cast<std::size_t>(i)].translation();
    j.block<3, 1>(0, i) = k.cross(r);  // eq 4.9: linear part k_i × r_{i,H}
    j.block<3, 1>(3, i) = k;           // eq 4.9: angular part k_i
  }
  return j;
}

Matrix6 Kinematics::jacobian_head(const JointVector& q, Side support) const {
  const Eigen::Matrix3d rt = head_in_foot(q, support).linear().transpose();
  Matrix6 j = jacobian_foot(q, support);
  // eq 4.13: ^H J = diag(^0_H R^T, ^0_H R^T) ^0 J
  j.topRows<3>() = rt * j.topRows<3>();
  j.bottomRows<3>() = rt * j.bottomRows<3>();
  return j;
}

Vector6 Kinematics::head_twist(const JointVector& q, const JointVector& qdot, Side support) const {
  const LegChain& c = chain(support);
  Vector6 qd;
  for (int i = 0; i < 6; ++i) qd[i] = qdot[c.rows[static_cast<std::size_t>(i)].joint];
  return jacobian_head(q, support) * qd;  // eq 4.15: Ẋ_KM = ^H J(q_t) q̇_t
}

Eigen::Vector3d Kinematics::gravity_in_head(const JointVector& q, Side support,
                                            const Eigen::Vector3d& g0) const {
  return head_in_foot(q, support).linear().transpose() * g0;  // eq 4.14: g_KM = ^0_H R^T g0
}

}  // namespace bipedlab
