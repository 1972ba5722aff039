// the supervisor: modes, smooth transitions from the measured angles, joint limits, and the
// external mode's watchdog, on a simulated 10 ms robot clock
#include <gtest/gtest.h>

#include <cmath>
#include <functional>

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
// one servo unit in radians
constexpr double kUnit = ax12::kDegPerPositionUnit * kDeg;
// the servo's no-load speed (59 rpm)
constexpr double kServoSpeed = 59.0 * 2.0 * M_PI / 60.0;

const JointVector& p0() { return gait().postures[0]; }

// joint angles as the servos would report them (quantised to a unit)
JointVector quantised(const JointVector& q) {
  JointVector out;
  for (int i = 0; i < kNumJoints; ++i)
    out[i] = robot().joint(i).angle_from_position(robot().joint(i).position_from_angle(q[i]));
  return out;
}
bool all_torque(const ServoCommand& c, bool on) {
  for (bool b : c.torque_enable)
    if (b != on) return false;
  return true;
}
// a posture away from every mode's goal, within the limits
JointVector odd_posture() {
  JointVector q;
  for (int i = 0; i < kNumJoints; ++i) q[i] = (i % 2 ? 1.0 : -1.0) * (5.0 + i) * kDeg;
  q[kLKnee] = 50 * kDeg;
  q[kRKnee] = 45 * kDeg;
  return quantised(robot().clamp(q));
}

// a robot on a 10 ms clock whose servos track every command perfectly (measured = the last
// command, quantised), unless a test overrides the measured angles
struct Rig {
  Supervisor sup;
  JointVector measured;
  ServoCommand last;
  double t = 0.0;
  long long k = 0;
  explicit Rig(const JointVector& start = odd_posture(), SupervisorConfig cfg = {})
      : sup(robot(), gait(), cfg), measured(start) {}
  // one control step at the current time, then the clock advances
  ServoCommand step() {
    t = static_cast<double>(k) * kDt;
    last = sup.update(t, measured);
    measured = angles(last);
    ++k;
    return last;
  }
  // the time of the next step
  double next_t() const { return static_cast<double>(k) * kDt; }
};
}  // namespace

TEST(Supervisor, FirstUpdateOfEveryModeStartsAtTheMeasuredAngles) {
  const double cap = SupervisorConfig{}.transition_speed_rad_s;
  for (const char* name : {"relax", "home", "stand", "posture", "gait", "external", "stop"}) {
    Mode m;
    ASSERT_TRUE(parse_mode(name, m));
    // the very first update ever
    Rig r;
    r.sup.set_posture(JointVector::Constant(0.5));
    ASSERT_TRUE(r.sup.request_mode(m, 0.0));
    const JointVector start = r.measured;
    ServoCommand c = r.step();
    EXPECT_LE(max_abs(angles(c) - start), cap * kDt + kUnit + 1e-12) << name;
    // and the first update after a request, with targets far from the measured angles
    Rig r2(JointVector::Zero());
    r2.sup.request_mode(Mode::kGait, 0.0);
    for (int n = 0; n < 300; ++n) r2.step();
    r2.measured = odd_posture();  // the robot is elsewhere (pushed, lagging)
    ASSERT_GT(max_abs(r2.sup.targets() - r2.measured), 10 * kDeg);
    r2.sup.request_mode(m, r2.next_t());
    c = r2.step();
    EXPECT_LE(max_abs(angles(c) - odd_posture()), cap * kDt + kUnit + 1e-12) << name;
  }
}

TEST(Supervisor, VeryFirstUpdateWithoutARequestHoldsTheMeasuredAngles) {
  Rig r;
  EXPECT_EQ(r.sup.mode(), Mode::kStop);
  const JointVector start = r.measured;
  for (int n = 0; n < 50; ++n) {
    ServoCommand c = r.step();
    ASSERT_TRUE(all_torque(c, true));
    ASSERT_LE(max_abs(angles(c) - start), kUnit / 2 + 1e-12);
  }
}

TEST(Supervisor, ModeChangeRampsAtTheTransitionSpeedThenFollowsTheGaitUncapped) {
  SupervisorConfig cfg;
  cfg.transition_speed_rad_s = 0.5;
  Rig r(JointVector::Zero(), cfg);
  // home → stand → posture → gait: each change ramps at the cap and reaches its goal
  JointVector posture = p0();
  posture[kLElbow] = -60 * kDeg;
  posture[kRShoulderPitch] = 40 * kDeg;
  r.sup.set_posture(posture);
  struct Leg {
    Mode mode;
    JointVector goal;
  };
  for (const Leg& leg : {Leg{Mode::kHome, JointVector::Zero()}, Leg{Mode::kStand, p0()},
                         Leg{Mode::kPosture, posture}, Leg{Mode::kHome, JointVector::Zero()}}) {
    r.sup.request_mode(leg.mode, r.next_t());
    const double t0 = r.next_t();
    JointVector prev = r.measured;
    const double distance = max_abs(leg.goal - prev);
    double reached = -1.0;
    for (int n = 0; n < 1000 && reached < 0; ++n) {
      r.step();
      ASSERT_LE(max_abs(r.sup.targets() - prev), cfg.transition_speed_rad_s * kDt + 1e-12)
          << mode_name(leg.mode) << " at t = " << r.t;
      prev = r.sup.targets();
      if (max_abs(r.sup.targets() - leg.goal) < 1e-12) reached = r.t;
    }
    ASSERT_GE(reached, 0.0) << mode_name(leg.mode);
    // the ramp takes the time the cap allows (the first step starts at the request)
    EXPECT_NEAR(reached - t0, distance / cfg.transition_speed_rad_s, 2 * kDt);
    EXPECT_EQ(r.sup.status(), mode_name(leg.mode));
  }
  // gait: ramped into p0, then the gait's steps are followed as sent (above the cap)
  r.sup.request_mode(Mode::kGait, r.next_t());
  JointVector prev = r.measured;
  double biggest_capped = 0.0, biggest_after = 0.0;
  for (int n = 0; n < 1500; ++n) {
    const bool moving = r.sup.status() != "gait";
    r.step();
    const double d = max_abs(r.sup.targets() - prev);
    prev = r.sup.targets();
    if (moving && r.sup.status() != "gait") biggest_capped = std::max(biggest_capped, d);
    if (!moving) biggest_after = std::max(biggest_after, d);
  }
  EXPECT_EQ(r.sup.status(), "gait");
  EXPECT_LE(biggest_capped, cfg.transition_speed_rad_s * kDt + 1e-12);
  EXPECT_GT(biggest_after, 2 * cfg.transition_speed_rad_s * kDt);  // the cap is lifted
  EXPECT_LE(biggest_after, kServoSpeed * kDt + 1e-12);
}

TEST(Supervisor, GaitReachesP0FirstThenPlaysTheGaitFromThatInstant) {
  Rig r;
  r.sup.request_mode(Mode::kGait, 0.0);
  EXPECT_EQ(r.sup.status(), "gait: moving to p0");
  double t_reached = -1.0;
  for (int n = 0; n < 1000 && t_reached < 0; ++n) {
    r.step();
    if (r.sup.status() == "gait") t_reached = r.t;
  }
  ASSERT_GT(t_reached, 0.3);  // odd_posture is more than 0.3 rad from p0 at 1 rad/s
  EXPECT_EQ(r.last.goal_position, ServoCommand::hold(robot(), p0()).goal_position);
  // 10 s of gait, every command the gait's sample at the time since p0 was reached
  for (int n = 0; n < 1000; ++n) {
    ServoCommand c = r.step();
    ServoCommand want = ServoCommand::hold(robot(), gait().at_time(r.t - t_reached));
    ASSERT_EQ(c.goal_position, want.goal_position) << "t = " << r.t;
    ASSERT_TRUE(all_torque(c, true));
    ASSERT_EQ(c.torque_limit[0], 1023);
    ASSERT_EQ(c.moving_speed[0], 0);
  }
}

TEST(Supervisor, NewGaitTakesEffectAtTheNextEntry) {
  Gait g2 = gait();
  for (auto& p : g2.postures) p[kLElbow] = -30 * kDeg;
  Rig r(p0());
  r.sup.request_mode(Mode::kStand, 0.0);
  for (int n = 0; n < 10; ++n) r.step();
  r.sup.set_gait(g2);
  for (int n = 0; n < 100; ++n) r.step();
  EXPECT_NEAR(r.sup.targets()[kLElbow], p0()[kLElbow], 1e-12);
  r.sup.request_mode(Mode::kStand, r.next_t());
  for (int n = 0; n < 100; ++n) r.step();
  EXPECT_NEAR(r.sup.targets()[kLElbow], -30 * kDeg, 1e-12);
}

TEST(Supervisor, TargetsAreClampedToTheJointLimits) {
  // a posture beyond the limits
  JointVector wild = JointVector::Constant(4.0);
  wild[kLHipYaw] = -3.0;
  wild[kRKnee] = -1.0;
  Rig r(JointVector::Zero());
  r.sup.set_posture(wild);
  r.sup.request_mode(Mode::kPosture, 0.0);
  for (int n = 0; n < 600; ++n) {
    r.step();
    ASSERT_TRUE(robot().within_limits(r.sup.targets())) << "t = " << r.t;
  }
  EXPECT_NEAR(max_abs(r.sup.targets() - robot().clamp(wild)), 0.0, 1e-12);
  EXPECT_EQ(r.sup.status(), "posture");
  // external targets beyond the limits
  r.sup.request_mode(Mode::kExternal, r.next_t());
  for (int n = 0; n < 600; ++n) {
    r.sup.external_targets(-wild, r.next_t() + 0.05, r.next_t());
    r.step();
    ASSERT_TRUE(robot().within_limits(r.sup.targets())) << "t = " << r.t;
  }
  EXPECT_NEAR(max_abs(r.sup.targets() - robot().clamp(-wild)), 0.0, 1e-12);
  // measured angles a little outside the limits are clamped too
  JointVector outside = JointVector::Zero();
  outside[kLKnee] = robot().joint(kLKnee).min_rad - 2 * kDeg;
  Rig r2(outside);
  r2.sup.request_mode(Mode::kStop, 0.0);
  r2.step();
  EXPECT_TRUE(robot().within_limits(r2.sup.targets()));
}

TEST(Supervisor, ExpiredExternalTargetsAreNeverApplied) {
  Rig r(p0());
  r.sup.request_mode(Mode::kExternal, 0.0);
  JointVector a = p0();
  a[kLElbow] = 20 * kDeg;
  JointVector b = p0();
  b[kLElbow] = -20 * kDeg;
  for (int n = 0; n < 100; ++n) {
    r.sup.external_targets(a, r.next_t() + 0.05, r.next_t());
    r.step();
  }
  ASSERT_NEAR(r.sup.targets()[kLElbow], 20 * kDeg, 1e-12);
  ASSERT_EQ(r.sup.status(), "external");
  for (int n = 0; n < 5; ++n) {
    // already expired on arrival
    r.sup.external_targets(b, r.next_t() - 0.001, r.next_t());
    r.step();
    ASSERT_NEAR(r.sup.targets()[kLElbow], 20 * kDeg, 1e-12);
    // valid on arrival, expired by the next update
    r.sup.external_targets(b, r.next_t() - 0.005, r.next_t() - 0.008);
    r.step();
    ASSERT_NEAR(r.sup.targets()[kLElbow], 20 * kDeg, 1e-12);
  }
  // expired targets alone do not keep the controller alive: HOLD
  Rig r2(p0());
  r2.sup.request_mode(Mode::kExternal, 0.0);
  for (int n = 0; n < 30; ++n) {
    r2.sup.external_targets(b, r2.next_t() - 0.001, r2.next_t());
    r2.step();
    ASSERT_NEAR(max_abs(r2.sup.targets() - p0()), 0.0, kUnit);
  }
  EXPECT_TRUE(r2.sup.watchdog_holding());
}

// runs external mode: targets until `silent_from`, then nothing; records when the stages fire
struct WatchdogRun {
  double hold_t = -1.0, safe_t = -1.0;
  JointVector measured_at_hold = JointVector::Zero();
  JointVector targets_at_hold = JointVector::Zero();
};
WatchdogRun run_watchdog(Rig& r, double silent_from, double until,
                         const std::function<void(Rig&)>& each = {}) {
  WatchdogRun w;
  JointVector target = p0();
  target[kLShoulderPitch] = -40 * kDeg;
  while (r.next_t() < until - 1e-9) {
    const double t = r.next_t();
    if (t < silent_from - 1e-9) r.sup.external_targets(target, t + 0.05, t);
    if (each) each(r);
    // the robot lags its targets by a degree: HOLD must take the measured angles
    r.measured = r.measured + JointVector::Constant(0.5 * kDeg);
    const JointVector m = r.measured;
    r.step();
    if (w.hold_t < 0 && r.sup.watchdog_holding()) {
      w.hold_t = r.t;
      w.measured_at_hold = m;
      w.targets_at_hold = r.sup.targets();
    }
    if (w.safe_t < 0 && r.sup.watchdog_safe_action()) w.safe_t = r.t;
  }
  return w;
}

TEST(Supervisor, WatchdogHoldsAtPoint1SecondAndStandsSlowlyAt1Second) {
  // no targets at all: the watchdog's clock starts at the request
  Rig r;
  r.sup.request_mode(Mode::kExternal, 0.0);
  EXPECT_EQ(r.sup.status(), "external: waiting for targets");
  WatchdogRun w = run_watchdog(r, 0.0, 1.5);
  EXPECT_NEAR(w.hold_t, 0.1, 0.01 + 1e-9);
  EXPECT_NEAR(w.safe_t, 1.0, 0.01 + 1e-9);
  EXPECT_NEAR(max_abs(w.targets_at_hold - robot().clamp(w.measured_at_hold)), 0.0, 1e-12);
  EXPECT_EQ(r.sup.status(), "external: stand (watchdog)");
  // HOLD keeps the held posture while the measured angles drift
  Rig r2;
  r2.sup.request_mode(Mode::kExternal, 0.0);
  WatchdogRun w2 = run_watchdog(r2, 0.3, 0.9);
  EXPECT_NEAR(w2.hold_t, 0.4, 0.01 + 1e-9);
  EXPECT_LT(w2.safe_t, 0.0);
  EXPECT_EQ(r2.sup.status(), "external: HOLD (watchdog)");
  EXPECT_NEAR(max_abs(r2.sup.targets() - w2.targets_at_hold), 0.0, 1e-12);
  EXPECT_NEAR(max_abs(w2.targets_at_hold - robot().clamp(w2.measured_at_hold)), 0.0, 1e-12);
  // the safe action: ramp to p0 at the transition speed from where the robot is
  JointVector prev = r2.sup.targets();
  bool safe = false, at_p0 = false;
  for (int n = 0; n < 300; ++n) {
    const JointVector before = r2.measured;
    r2.step();
    if (!r2.sup.watchdog_safe_action()) {
      prev = r2.sup.targets();
      continue;
    }
    // the first step of the safe action starts at the measured angles
    const JointVector& from = safe ? prev : before;
    ASSERT_LE(max_abs(r2.sup.targets() - from), 1.0 * kDt + 1e-12) << "t = " << r2.t;
    safe = true;
    prev = r2.sup.targets();
    at_p0 = at_p0 || max_abs(r2.sup.targets() - p0()) < 1e-12;
  }
  EXPECT_TRUE(r2.sup.watchdog_safe_action());
  EXPECT_TRUE(at_p0);
  EXPECT_TRUE(all_torque(r2.last, true));
}

TEST(Supervisor, WatchdogSafeActionRelaxTurnsTorqueOff) {
  SupervisorConfig cfg;
  cfg.safe_action = SafeAction::kRelax;
  Rig r(odd_posture(), cfg);
  r.sup.request_mode(Mode::kExternal, 0.0);
  WatchdogRun w = run_watchdog(r, 0.2, 1.25);
  EXPECT_NEAR(w.hold_t, 0.3, 0.01 + 1e-9);
  EXPECT_NEAR(w.safe_t, 1.2, 0.01 + 1e-9);
  EXPECT_TRUE(all_torque(r.last, false));
  EXPECT_EQ(r.sup.status(), "external: relax (watchdog)");
  // goals follow the measured angles, so torque on again never jumps
  EXPECT_LE(max_abs(angles(r.last) - r.measured), kUnit);
}

TEST(Supervisor, HeartbeatsAloneKeepTheControllerAlive) {
  Rig r;
  r.sup.request_mode(Mode::kExternal, 0.0);
  WatchdogRun w = run_watchdog(r, 0.5, 3.0, [](Rig& rig) {
    // a heartbeat every 50 ms
    if (rig.k % 5 == 0) rig.sup.heartbeat(rig.next_t());
  });
  EXPECT_LT(w.hold_t, 0.0);
  EXPECT_LT(w.safe_t, 0.0);
  EXPECT_EQ(r.sup.status(), "external");
}

TEST(Supervisor, TargetsAfterAHoldResumeSmoothly) {
  Rig r(p0());
  r.sup.request_mode(Mode::kExternal, 0.0);
  // the targets have been reached (uncapped) when the controller goes silent
  WatchdogRun w = run_watchdog(r, 1.0, 1.3);
  ASSERT_NEAR(w.hold_t, 1.1, 0.01 + 1e-9);
  ASSERT_TRUE(r.sup.watchdog_holding());
  // a far target: ramp from the held posture at the transition speed, then uncapped
  JointVector far = p0();
  far[kLShoulderPitch] = 60 * kDeg;
  far[kRElbow] = -50 * kDeg;
  JointVector prev = r.sup.targets();
  const JointVector held = prev;
  bool first = true, reached = false;
  for (int n = 0; n < 300 && !reached; ++n) {
    r.sup.external_targets(far, r.next_t() + 0.05, r.next_t());
    r.step();
    ASSERT_FALSE(r.sup.watchdog_holding());
    if (first) {
      EXPECT_LE(max_abs(r.sup.targets() - held), 1.0 * kDt + 1e-12);
    }
    first = false;
    ASSERT_LE(max_abs(r.sup.targets() - prev), 1.0 * kDt + 1e-12) << "t = " << r.t;
    prev = r.sup.targets();
    reached = max_abs(prev - far) < 1e-12;
  }
  ASSERT_TRUE(reached);
  EXPECT_EQ(r.sup.status(), "external");
  // followed as sent: a 3° step lands in one update
  JointVector near = far;
  near[kLElbow] += 3 * kDeg;
  r.sup.external_targets(near, r.next_t() + 0.05, r.next_t());
  r.step();
  EXPECT_NEAR(max_abs(r.sup.targets() - near), 0.0, 1e-12);
}

TEST(Supervisor, TargetsAfterTheSafeActionDoNotResume) {
  Rig r;
  r.sup.request_mode(Mode::kExternal, 0.0);
  run_watchdog(r, 0.0, 1.2);
  ASSERT_TRUE(r.sup.watchdog_safe_action());
  JointVector other = p0();
  other[kLElbow] = 45 * kDeg;
  for (int n = 0; n < 400; ++n) {
    r.sup.external_targets(other, r.next_t() + 0.05, r.next_t());
    r.sup.heartbeat(r.next_t());
    r.step();
    ASSERT_TRUE(r.sup.watchdog_safe_action());
  }
  // still standing slowly: at p0, not at the controller's targets
  EXPECT_NEAR(max_abs(r.sup.targets() - p0()), 0.0, 1e-12);
  EXPECT_EQ(r.sup.status(), "external: stand (watchdog)");
  // a new request gives the controller back the robot
  r.sup.request_mode(Mode::kExternal, r.next_t());
  EXPECT_FALSE(r.sup.watchdog_holding());
  for (int n = 0; n < 200; ++n) {
    r.sup.external_targets(other, r.next_t() + 0.05, r.next_t());
    r.step();
  }
  EXPECT_NEAR(max_abs(r.sup.targets() - other), 0.0, 1e-12);
  EXPECT_EQ(r.sup.status(), "external");
}

TEST(Supervisor, ControllerLostHoldsAtOnceAndTheSafeActionFollows) {
  Rig r(p0());
  r.sup.request_mode(Mode::kExternal, 0.0);
  JointVector target = p0();
  target[kLElbow] = 10 * kDeg;
  for (int n = 0; n < 30; ++n) {
    r.sup.external_targets(target, r.next_t() + 0.05, r.next_t());
    r.step();
  }
  const double lost_t = r.next_t() - 0.005;  // between two updates
  r.sup.controller_lost(lost_t);
  EXPECT_TRUE(r.sup.watchdog_holding());
  EXPECT_FALSE(r.sup.watchdog_safe_action());
  EXPECT_EQ(r.sup.status(), "external: HOLD (watchdog)");
  // the next update holds the measured angles
  r.measured = r.measured + JointVector::Constant(1.0 * kDeg);
  const JointVector m = robot().clamp(r.measured);
  r.step();
  EXPECT_NEAR(max_abs(r.sup.targets() - m), 0.0, 1e-12);
  // the safe action at lost_t + watchdog_safe_s - watchdog_hold_s
  double safe_t = -1.0;
  while (r.next_t() < 2.0 && safe_t < 0) {
    r.step();
    if (r.sup.watchdog_safe_action()) safe_t = r.t;
  }
  const SupervisorConfig cfg;
  EXPECT_NEAR(safe_t, lost_t + cfg.watchdog_safe_s - cfg.watchdog_hold_s, 0.01 + 1e-9);
  EXPECT_EQ(r.sup.status(), "external: stand (watchdog)");
  // outside external mode it is a no-op
  Rig r2(p0());
  r2.sup.request_mode(Mode::kStand, 0.0);
  r2.step();
  r2.sup.controller_lost(r2.next_t());
  r2.step();
  EXPECT_FALSE(r2.sup.watchdog_holding());
  EXPECT_EQ(r2.sup.status(), "stand");
}

TEST(Supervisor, HeartbeatsAndTargetsOutsideExternalModeAreNoOps) {
  Rig r(p0());
  r.sup.request_mode(Mode::kStand, 0.0);
  for (int n = 0; n < 100; ++n) {
    r.sup.external_targets(JointVector::Zero(), r.next_t() + 1.0, r.next_t());
    r.sup.heartbeat(r.next_t());
    r.step();
  }
  EXPECT_NEAR(max_abs(r.sup.targets() - p0()), 0.0, 1e-12);
  EXPECT_FALSE(r.sup.watchdog_holding());
  // and targets sent before entering external mode are not applied in it
  r.sup.request_mode(Mode::kExternal, r.next_t());
  for (int n = 0; n < 5; ++n) r.step();
  EXPECT_NEAR(max_abs(r.sup.targets() - p0()), 0.0, kUnit);
}

TEST(Supervisor, RelaxIsImmediateAndStandFromRelaxStartsAtTheMeasuredPosture) {
  Rig r(p0());
  r.sup.request_mode(Mode::kStand, 0.0);
  for (int n = 0; n < 50; ++n) r.step();
  r.sup.request_mode(Mode::kRelax, r.next_t());
  ServoCommand c = r.step();
  EXPECT_TRUE(all_torque(c, false));
  EXPECT_EQ(r.sup.status(), "relax");
  // the robot collapses; the goals follow the measured angles
  JointVector slumped = odd_posture();
  for (int n = 0; n < 100; ++n) {
    r.measured = slumped + JointVector::Constant(0.01 * n * kDeg);
    const JointVector m = r.measured;
    c = r.sup.update(r.next_t(), m);
    ++r.k;
    ASSERT_TRUE(all_torque(c, false));
    ASSERT_LE(max_abs(angles(c) - quantised(robot().clamp(m))), kUnit / 2 + 1e-9);
  }
  // relax → stand: the first command is the measured posture (plus one capped step)
  r.measured = slumped;
  r.sup.request_mode(Mode::kStand, r.next_t());
  c = r.step();
  EXPECT_TRUE(all_torque(c, true));
  EXPECT_LE(max_abs(angles(c) - slumped), 1.0 * kDt + kUnit + 1e-12);
  EXPECT_EQ(r.sup.status(), "stand: moving to p0");
}

TEST(Supervisor, StopHoldsTheMeasuredPositionsAtTheStop) {
  Rig r(JointVector::Zero());
  r.sup.request_mode(Mode::kGait, 0.0);
  for (int n = 0; n < 400; ++n) r.step();
  ASSERT_EQ(r.sup.status(), "gait");
  // the robot lags the gait by a few degrees when the stop comes
  const JointVector at_stop = quantised(r.sup.targets() - JointVector::Constant(2 * kDeg));
  r.measured = at_stop;
  r.sup.request_mode(Mode::kStop, r.next_t());
  const ServoCommand want = ServoCommand::hold(robot(), robot().clamp(at_stop));
  for (int n = 0; n < 200; ++n) {
    ServoCommand c = r.step();
    ASSERT_EQ(c.goal_position, want.goal_position) << "t = " << r.t;
    ASSERT_TRUE(all_torque(c, true));
    r.measured = at_stop + JointVector::Constant(0.02 * n * kDeg);  // pushed around
  }
  EXPECT_EQ(r.sup.status(), "stop");
}

TEST(Supervisor, ModeNamesRoundTripAndUnknownNamesAreRejected) {
  for (Mode m : {Mode::kRelax, Mode::kHome, Mode::kStand, Mode::kPosture, Mode::kGait,
                 Mode::kExternal, Mode::kStop}) {
    Mode back = Mode::kRelax;
    ASSERT_TRUE(parse_mode(mode_name(m), back)) << mode_name(m);
    EXPECT_EQ(back, m);
  }
  EXPECT_STREQ(mode_name(Mode::kExternal), "external");
  Mode out = Mode::kHome;
  for (const char* bad : {"", "walk", "Relax", "gait ", "stopp"}) {
    EXPECT_FALSE(parse_mode(bad, out)) << bad;
    EXPECT_EQ(out, Mode::kHome);
  }
  // requests: every known mode is accepted, an unknown value refused with a reason
  Supervisor sup(robot(), gait());
  EXPECT_TRUE(sup.request_mode(Mode::kGait, 0.0));
  std::string why;
  EXPECT_FALSE(sup.request_mode(static_cast<Mode>(42), 0.0, &why));
  EXPECT_FALSE(why.empty());
  EXPECT_EQ(sup.mode(), Mode::kGait);
}
