#include "core/fall_protection.h"

#include <Eigen/Geometry>
#include <cmath>

#include "core/estimator.h"

namespace bipedlab {

namespace {
constexpr double kDeg = 3.14159265358979323846 / 180.0;
}

FallSignals fall_signals(const Estimate& e) {
  FallSignals s;
  s.valid = e.valid;
  s.gravity = e.fused.gravity;
  s.ang_vel = e.fused.ang_vel;
  s.tilt_deg = e.tilt_deg;
  s.fallen = e.fallen;
  return s;
}

double tilt_of(const Eigen::Vector3d& gravity) {
  return std::atan2(gravity.head<2>().norm(), -gravity.z()) / kDeg;
}

double predicted_tilt_deg(const FallSignals& s, double lead_s) {
  const double w = s.ang_vel.norm();
  if (w < 1e-9 || lead_s <= 0.0) return tilt_of(s.gravity);
  const Eigen::AngleAxisd turn(-w * lead_s, s.ang_vel / w);
  return tilt_of(turn * s.gravity);
}

JointVector FallProtectionConfig::default_posture() {
  JointVector q = JointVector::Zero();
  // a crouch: the centre of mass lower, the knees taking the fall's first contact
  q[kLHipPitch] = q[kRHipPitch] = -50.0 * kDeg;
  q[kLKnee] = q[kRKnee] = 90.0 * kDeg;
  q[kLAnklePitch] = q[kRAnklePitch] = -40.0 * kDeg;
  // the arms half forward, elbows bent, away from the torso's sides
  q[kLShoulderPitch] = q[kRShoulderPitch] = -45.0 * kDeg;
  q[kLShoulderRoll] = 20.0 * kDeg;
  q[kRShoulderRoll] = -20.0 * kDeg;
  q[kLElbow] = q[kRElbow] = -45.0 * kDeg;
  return q;
}

const char* lying_name(Lying l) {
  switch (l) {
    case Lying::kUpright:
      return "upright";
    case Lying::kFront:
      return "face down";
    case Lying::kBack:
      return "face up";
    case Lying::kSide:
      return "on its side";
  }
  return "?";
}

Lying classify_lying(const Eigen::Vector3d& gravity, double upright_deg) {
  if (tilt_of(gravity) < upright_deg) return Lying::kUpright;
  if (std::fabs(gravity.y()) > std::fabs(gravity.x())) return Lying::kSide;
  return gravity.x() > 0.0 ? Lying::kFront : Lying::kBack;
}

}  // namespace bipedlab
