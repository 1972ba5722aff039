// fall_protection: what the supervisor needs of the estimate to protect the robot in a fall
// and to choose a get-up motion — the tilt, a predicted tilt a lead time ahead, and which way
// the robot lies — as pure functions of the estimated gravity and angular velocity.
#pragma once

#include <Eigen/Core>
#include <cstdint>

#include "core/robot.h"

namespace bipedlab {

struct Estimate;

// the estimate as the supervisor sees it, once per control step (head frame, docs/estimator.md)
struct FallSignals {
  bool valid = false;                                      // the estimator has an estimate
  Eigen::Vector3d gravity = Eigen::Vector3d(0, 0, -9.81);  // fused gravity (m/s², down)
  Eigen::Vector3d ang_vel = Eigen::Vector3d::Zero();       // the calibrated gyro (rad/s)
  double tilt_deg = 0.0;                                   // tilt from the upright
  bool fallen = false;                                     // the estimator's fall detection
};
FallSignals fall_signals(const Estimate& e);

// the tilt (deg) of a head-frame gravity from the upright −z
double tilt_of(const Eigen::Vector3d& gravity);
// the tilt `lead_s` ahead if the angular velocity stays as it is: the gravity turned by
// −ω·lead (a world-fixed vector seen from the rotating head frame)
double predicted_tilt_deg(const FallSignals& s, double lead_s);

struct FallProtectionConfig {
  bool enabled = true;
  // the predictor fires when the tilt lead_s ahead reaches predict_deg (the estimator's own
  // detection, Estimate::fallen, fires it too)
  double lead_s = 0.15;
  double predict_deg = 45.0;
  // armed only once the robot has been upright (tilt below this) since the mode's entry, so
  // that a mode asked of a robot lying on the floor (stand, getup, ...) does not protect at once
  double arm_below_deg = 25.0;
  // ... for this long, with the mode's posture reached (external and stop: at once), so that a
  // robot collapsed in a sitting heap that the mode then straightens is not protected on the way
  double arm_hold_s = 0.5;
  // the protective posture (a crouch, arms forward and bent), reached at speed_rad_s
  JointVector posture = default_posture();
  double speed_rad_s = 6.0;
  // the torque limit (0..1023, 1023 = the servo's full torque) while protecting
  std::uint16_t torque_limit = 250;

  static JointVector default_posture();
};

// which way the robot lies, from the head-frame gravity (x forward, y left, z up at rest)
enum class Lying { kUpright, kFront, kBack, kSide };
const char* lying_name(Lying l);
// upright: tilt below upright_deg; else front / back / side by the gravity's largest
// horizontal component (face down: the head's x points down)
Lying classify_lying(const Eigen::Vector3d& gravity, double upright_deg = 30.0);

}  // namespace bipedlab
