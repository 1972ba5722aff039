// the supervisor's fall protection (predictor and detector, the protective posture at a low
// torque limit within the cycle that fires) and its getup mode (the motion chosen from the
// gravity, refused on the side, ending in p0), on a 10 ms robot clock with perfect servos
#include <gtest/gtest.h>

#include <cmath>

#include "core/ax12.h"
#include "core/supervisor.h"
#include "tests/core/robot_fixture.h"

using namespace bipedlab;

using bipedlab::test::angles;
using bipedlab::test::gait;
using bipedlab::test::max_abs;
using bipedlab::test::robot;

namespace {
constexpr double kDeg = M_PI / 180.0;
constexpr double kDt = kControlPeriod;
constexpr double kUnit = ax12::kDegPerPositionUnit * kDeg;

// the estimate of a robot tilted by `tilt_deg` forward (about the head's y), turning forward at
// `rate_deg_s`
FallSignals tilted(double tilt_deg, double rate_deg_s = 0.0, bool fallen = false) {
  FallSignals s;
  s.valid = true;
  const double a = tilt_deg * kDeg;
  s.gravity = 9.81 * Eigen::Vector3d(std::sin(a), 0.0, -std::cos(a));
  s.ang_vel = Eigen::Vector3d(0.0, rate_deg_s * kDeg, 0.0);
  s.tilt_deg = tilt_deg;
  s.fallen = fallen;
  return s;
}
// lying: face down (the head's x points down), face up, on the left side
FallSignals lying(const Eigen::Vector3d& down) {
  FallSignals s;
  s.valid = true;
  s.gravity = 9.81 * down;
  s.tilt_deg = tilt_of(s.gravity);
  s.fallen = true;
  return s;
}

struct Rig {
  Supervisor sup;
  JointVector measured = gait().postures[0];
  ServoCommand last;
  double t = 0.0;
  explicit Rig(SupervisorConfig cfg = {}) : sup(robot(), gait(), cfg) {}
  ServoCommand step(const FallSignals& s) {
    last = sup.update(t, measured, s);
    measured = angles(last);
    t += kDt;
    return last;
  }
  void run(int n, const FallSignals& s) {
    for (int k = 0; k < n; ++k) step(s);
  }
};

bool all_limits(const ServoCommand& c, std::uint16_t v) {
  for (std::uint16_t l : c.torque_limit)
    if (l != v) return false;
  return true;
}
}  // namespace

TEST(FallProtection, PredictedTiltTurnsTheGravityByTheLeadTimesTheRate) {
  const FallSignals s = tilted(10.0, 100.0);
  EXPECT_NEAR(predicted_tilt_deg(s, 0.0), 10.0, 1e-9);
  EXPECT_NEAR(predicted_tilt_deg(s, 0.2), 30.0, 1e-9);  // 10° + 100°/s · 0.2 s
  EXPECT_NEAR(predicted_tilt_deg(tilted(10.0, -100.0), 0.1), 0.0, 1e-9);
}

TEST(FallProtection, EngagesInTheCycleThePredictorFiresWithTheTorqueLimitAndRamp) {
  SupervisorConfig cfg;
  cfg.protection.torque_limit = 200;
  cfg.protection.speed_rad_s = 4.0;
  Rig r(cfg);
  r.sup.request_mode(Mode::kStand, 0.0);
  r.run(100, tilted(2.0));
  ASSERT_EQ(r.sup.mode(), Mode::kStand);
  ASSERT_TRUE(all_limits(r.last, ax12::kMagnitudeMax));
  // 30° leaning at 150°/s: 52.5° predicted 0.15 s ahead, past 45° — not detected yet
  const JointVector before = r.measured;
  const ServoCommand c = r.step(tilted(30.0, 150.0));
  EXPECT_EQ(r.sup.mode(), Mode::kProtect);
  EXPECT_EQ(r.sup.protections(), 1u);
  EXPECT_EQ(r.sup.status(), "protect: fall predicted");
  EXPECT_TRUE(all_limits(c, 200));
  // the ramp starts where the robot is and moves at the protection's speed
  EXPECT_LE(max_abs(angles(c) - before), 4.0 * kDt + kUnit);
  EXPECT_GT(max_abs(angles(c) - before), 4.0 * kDt - kUnit);
  // and reaches the protective posture, holding it at the low limit while lying
  r.run(100, lying(Eigen::Vector3d::UnitX()));
  EXPECT_LE(max_abs(r.sup.targets() - robot().clamp(cfg.protection.posture)), 1e-12);
  EXPECT_EQ(r.sup.mode(), Mode::kProtect);
  EXPECT_TRUE(all_limits(r.last, 200));
  EXPECT_EQ(r.sup.protections(), 1u);  // counted once
}

TEST(FallProtection, EngagesInTheCycleTheDetectorFires) {
  Rig r;
  r.sup.request_mode(Mode::kGait, 0.0);
  r.run(100, tilted(3.0));
  // the estimator's fall flag, however slowly it tilted
  r.step(tilted(46.0, 0.0, true));
  EXPECT_EQ(r.sup.mode(), Mode::kProtect);
  EXPECT_EQ(r.sup.status(), "protect: fall detected");
  EXPECT_TRUE(all_limits(r.last, SupervisorConfig{}.protection.torque_limit));
}

TEST(FallProtection, NoTriggerAtSmallTiltsOrWhereDisarmed) {
  // walking-sized wobbles: 15° at ±100°/s
  Rig r;
  r.sup.request_mode(Mode::kGait, 0.0);
  for (int k = 0; k < 1000; ++k)
    r.step(tilted(15.0 * std::sin(k * 0.1), 100.0 * std::cos(k * 0.1)));
  EXPECT_EQ(r.sup.mode(), Mode::kGait);
  EXPECT_EQ(r.sup.protections(), 0u);
  // relax, calibrate and getup do not protect; nor does a disabled protection
  for (Mode m : {Mode::kRelax, Mode::kCalibrate}) {
    Rig d;
    d.sup.request_mode(m, 0.0);
    d.run(10, tilted(2.0));
    d.step(tilted(60.0, 200.0, true));
    EXPECT_EQ(d.sup.mode(), m) << mode_name(m);
  }
  SupervisorConfig off;
  off.protection.enabled = false;
  Rig d(off);
  d.sup.request_mode(Mode::kStand, 0.0);
  d.run(10, tilted(2.0));
  d.step(tilted(60.0, 200.0, true));
  EXPECT_EQ(d.sup.mode(), Mode::kStand);
  // an invalid estimate never triggers
  Rig v;
  v.sup.request_mode(Mode::kStand, 0.0);
  v.run(10, FallSignals{});
  EXPECT_EQ(v.sup.mode(), Mode::kStand);
}

TEST(FallProtection, ArmedOnlyOnceUprightSinceTheRequest) {
  Rig r;
  // a stand asked of a robot lying on the floor: no protection until it is upright
  r.sup.request_mode(Mode::kStand, 0.0);
  r.run(50, lying(Eigen::Vector3d::UnitX()));
  EXPECT_EQ(r.sup.mode(), Mode::kStand);
  r.run(60, tilted(3.0));  // stood up by a person (armed after arm_hold_s)
  r.step(tilted(50.0, 0.0, true));
  EXPECT_EQ(r.sup.mode(), Mode::kProtect);
}

TEST(FallProtection, AModeRequestLeavesProtectAtFullTorque) {
  Rig r;
  r.sup.request_mode(Mode::kStand, 0.0);
  r.run(60, tilted(2.0));
  r.step(tilted(50.0, 0.0, true));
  ASSERT_EQ(r.sup.mode(), Mode::kProtect);
  r.run(100, tilted(50.0, 0.0, true));
  ASSERT_EQ(r.sup.mode(), Mode::kProtect);  // holds
  ASSERT_TRUE(r.sup.request_mode(Mode::kStand, r.t));
  const ServoCommand c = r.step(tilted(50.0, 0.0, true));
  EXPECT_EQ(r.sup.mode(), Mode::kStand);
  EXPECT_TRUE(all_limits(c, ax12::kMagnitudeMax));
  // a client may ask for protect itself (the crouch at the low limit), counted as no fall
  ASSERT_TRUE(r.sup.request_mode(Mode::kProtect, r.t));
  r.step(tilted(50.0, 0.0, true));
  EXPECT_EQ(r.sup.status(), "protect: requested");
  EXPECT_EQ(r.sup.protections(), 1u);
  // relax from protect: torque off
  r.sup.request_mode(Mode::kRelax, r.t);
  const ServoCommand off = r.step(tilted(50.0, 0.0, true));
  for (bool on : off.torque_enable) EXPECT_FALSE(on);
}

namespace {
// a config with two one-posture motions told apart by the left elbow
SupervisorConfig getup_config() {
  SupervisorConfig cfg;
  Motion::Segment s;
  s.duration_s = 0.5;
  s.q = gait().postures[0];
  s.q[kLElbow] = -60 * kDeg;
  cfg.getup_front.name = "front motion";
  cfg.getup_front.segments = {s};
  s.q[kLElbow] = 60 * kDeg;
  cfg.getup_back.name = "back motion";
  cfg.getup_back.segments = {s};
  return cfg;
}
}  // namespace

TEST(Getup, ChoosesTheMotionFromTheGravityAndEndsInP0) {
  for (const double down : {1.0, -1.0}) {
    Rig r(getup_config());
    const FallSignals lie = lying(Eigen::Vector3d(down, 0.0, 0.0));
    r.run(5, lie);
    std::string why;
    ASSERT_TRUE(r.sup.request_mode(Mode::kGetup, r.t, &why)) << why;
    r.run(30, lie);
    EXPECT_EQ(r.sup.status(), down > 0 ? "getup: front motion" : "getup: back motion");
    // the motion's end: its elbow
    double elbow = 0.0;
    for (int k = 0; k < 30; ++k) {
      r.step(lie);
      if (std::fabs(r.sup.targets()[kLElbow]) > std::fabs(elbow)) elbow = r.sup.targets()[kLElbow];
    }
    EXPECT_NEAR(elbow, -down * 60 * kDeg, 1e-9);
    // then p0, and the verdict from the tilt once settled there
    r.run(300, tilted(3.0));
    EXPECT_LE(max_abs(r.sup.targets() - gait().postures[0]), 1e-12);
    EXPECT_EQ(r.sup.status(), "getup: done");
    EXPECT_EQ(r.sup.mode(), Mode::kGetup);  // holds p0
    EXPECT_EQ(r.sup.protections(), 0u);     // lying is where getup starts: no protection
  }
}

TEST(Getup, FailsWhenStillTiltedAndIsRefusedOnTheSide) {
  Rig r(getup_config());
  r.run(5, lying(Eigen::Vector3d::UnitX()));
  ASSERT_TRUE(r.sup.request_mode(Mode::kGetup, r.t));
  r.run(400, lying(Eigen::Vector3d::UnitX()));
  EXPECT_EQ(r.sup.status(), "getup: failed (still tilted)");
  Rig s(getup_config());
  s.run(5, lying(Eigen::Vector3d::UnitY()));
  std::string why;
  EXPECT_FALSE(s.sup.request_mode(Mode::kGetup, s.t, &why));
  EXPECT_NE(why.find("on its side"), std::string::npos) << why;
  // without an estimate, or without motions, refused too
  Rig n(getup_config());
  n.run(5, FallSignals{});
  EXPECT_FALSE(n.sup.request_mode(Mode::kGetup, n.t, &why));
  Rig e;
  e.run(5, lying(Eigen::Vector3d::UnitX()));
  EXPECT_FALSE(e.sup.request_mode(Mode::kGetup, e.t, &why));
  EXPECT_NE(why.find("no get-up motion"), std::string::npos) << why;
}

TEST(Getup, ClassifiesTheWayTheRobotLies) {
  EXPECT_EQ(classify_lying(Eigen::Vector3d(0, 0, -9.81)), Lying::kUpright);
  EXPECT_EQ(classify_lying(Eigen::Vector3d(9.81, 0.5, 0)), Lying::kFront);
  EXPECT_EQ(classify_lying(Eigen::Vector3d(-9.81, 0.5, 1)), Lying::kBack);
  EXPECT_EQ(classify_lying(Eigen::Vector3d(1, -9.81, 0)), Lying::kSide);
}
