// the heading a walk is steered by and the steering itself: the two heading measures against a
// body whose true heading is known (a wobble that cones, a turn), the hip yaw offsets, and the
// inverse-prediction policy's input that does not see them
#include <gtest/gtest.h>

#include <Eigen/Geometry>
#include <cmath>

#include "core/backend.h"
#include "learn/action_space.h"
#include "learn/inverse_policy.h"
#include "learn/steering.h"

using namespace bipedlab;

namespace {
constexpr double kDeg = M_PI / 180.0;

// a body turning at `turn` rad/s about the vertical while it wobbles: a roll and a pitch of
// `wobble` rad each, a quarter of a cycle apart, at 1 Hz — the head's forward axis keeps the
// azimuth turn·t exactly (the roll is about it, the pitch tilts it in its vertical plane)
Eigen::Quaterniond attitude_at(double t, double turn, double wobble) {
  const double phase = 2.0 * M_PI * t;
  return Eigen::Quaterniond(Eigen::AngleAxisd(turn * t, Eigen::Vector3d::UnitZ())) *
         Eigen::AngleAxisd(wobble * std::sin(phase), Eigen::Vector3d::UnitX()) *
         Eigen::AngleAxisd(wobble * std::cos(phase), Eigen::Vector3d::UnitY());
}

// the observation at step k: the body rates over the step (the rotation from k to k+1) and the
// gravity in the body frame
Observation observed_at(int k, double turn, double wobble) {
  const double t = k * kControlPeriod;
  const Eigen::Quaterniond a = attitude_at(t, turn, wobble);
  const Eigen::AngleAxisd step(a.conjugate() * attitude_at(t + kControlPeriod, turn, wobble));
  Observation o;
  o.ang_vel = step.axis() * step.angle() / kControlPeriod;
  o.gravity = a.conjugate() * Eigen::Vector3d(0, 0, -9.81);
  return o;
}

// the heading each method reads after `seconds`, the tracker fed from the first step on
double tracked(HeadingMethod m, double turn, double wobble, double seconds) {
  HeadingTracker h;
  h.method = m;
  const int n = int(std::lround(seconds / kControlPeriod));
  for (int k = 0; k < n; ++k) h.add(observed_at(k, turn, wobble), kControlPeriod);
  return h.heading;
}

// an upright observation with the load phase (eq. 4.24: +1 on the left foot, −1 on the right)
Observation loaded(double phase) {
  Observation o;
  o.gravity = {0, 0, -9.81};
  o.phase = phase;
  return o;
}
}  // namespace

TEST(Heading, TheAttitudeKeepsTheTrueHeadingOfAConingWobbleThatTheRateAboutTheVerticalLoses) {
  // 5° of roll and pitch a quarter cycle apart enclose π·(5°)² per cycle: the rate about the
  // vertical integrates that solid angle as a turn, 30 cycles of it, though the head's forward
  // axis never turns
  const double wobble = 5.0 * kDeg;
  const double rate = tracked(HeadingMethod::kRate, 0.0, wobble, 30.0);
  const double attitude = tracked(HeadingMethod::kAttitude, 0.0, wobble, 30.0);
  EXPECT_NEAR(std::abs(rate), 30.0 * M_PI * wobble * wobble, 0.2 * 30.0 * M_PI * wobble * wobble);
  EXPECT_GT(std::abs(rate) / kDeg, 20.0);
  EXPECT_LT(std::abs(attitude) / kDeg, 0.5);
}

TEST(Heading, BothMeasuresFollowATurnAndTheAttitudeFollowsItThroughTheWobble) {
  const double turn = 0.2;  // rad/s, counter-clockwise
  EXPECT_NEAR(tracked(HeadingMethod::kRate, turn, 0.0, 10.0), 2.0, 1e-9);
  // the attitude starts at the first step: one step's turn less
  EXPECT_NEAR(tracked(HeadingMethod::kAttitude, turn, 0.0, 10.0), 2.0 - turn * kControlPeriod,
              1e-9);
  EXPECT_NEAR(tracked(HeadingMethod::kAttitude, turn, 5.0 * kDeg, 10.0), 2.0, 0.5 * kDeg);
  // and past a half turn: the azimuth is unwrapped
  EXPECT_NEAR(tracked(HeadingMethod::kAttitude, turn, 5.0 * kDeg, 30.0), 6.0, 0.5 * kDeg);
  HeadingTracker h;
  h.method = HeadingMethod::kAttitude;
  h.add(observed_at(0, turn, 0.0), kControlPeriod);
  h.add(observed_at(1, turn, 0.0), kControlPeriod);
  h.reset();
  EXPECT_EQ(h.heading, 0.0);
  h.add(observed_at(500, turn, 0.0), kControlPeriod);  // a fresh start anywhere reads 0
  EXPECT_EQ(h.heading, 0.0);
}

TEST(Heading, MethodsHaveNames) {
  HeadingMethod m = HeadingMethod::kRate;
  ASSERT_TRUE(parse_heading_method("attitude", m));
  EXPECT_EQ(m, HeadingMethod::kAttitude);
  EXPECT_STREQ(heading_method_name(m), "attitude");
  EXPECT_FALSE(parse_heading_method("compass", m));
  EXPECT_EQ(m, HeadingMethod::kAttitude);
}

TEST(Steering, TheHipYawsMoveWhileAFootIsPlantedAndTurnTheHeadingBackWithinTheirBound) {
  SteerConfig c;
  c.gain = 1.0;
  c.max_deg = 2.0;
  c.ramp_s = 0.3;
  HeadingHold off{SteerConfig{}};
  EXPECT_EQ(off.step(loaded(1.0), 0.3, kControlPeriod), JointVector::Zero());
  // turned 1° counter-clockwise: δ = +1° (clockwise). On the left foot the clock ramps up by
  // dt/ramp_s per step, the left hip yaw δ·c with it (the body turns over the planted left
  // foot), the right −δ·c; nothing else moves
  HeadingHold h(c);
  JointVector d;
  for (int k = 1; k <= 15; ++k) {
    d = h.step(loaded(1.0), 1.0 * kDeg, kControlPeriod);
    ASSERT_NEAR(h.clock(), k * kControlPeriod / 0.3, 1e-12) << k;
  }
  EXPECT_NEAR(d[6] / kDeg, 0.5, 1e-9);
  EXPECT_NEAR(d[7] / kDeg, -0.5, 1e-9);
  d[6] = d[7] = 0.0;
  EXPECT_EQ(d, JointVector::Zero());
  // it stops at +1 however long the stance; on the right foot it ramps back down through 0
  for (int k = 0; k < 100; ++k) h.step(loaded(1.0), 1.0 * kDeg, kControlPeriod);
  EXPECT_EQ(h.clock(), 1.0);
  for (int k = 0; k < 45; ++k) d = h.step(loaded(-1.0), 1.0 * kDeg, kControlPeriod);
  EXPECT_NEAR(h.clock(), -0.5, 1e-9);
  EXPECT_NEAR(d[6] / kDeg, -0.5, 1e-9);
  // both feet loaded alike: the clock holds
  h.step(loaded(0.0), 1.0 * kDeg, kControlPeriod);
  EXPECT_NEAR(h.clock(), -0.5, 1e-9);
  // far off the heading: the bound, the other way round for a clockwise turn
  d = h.step(loaded(0.0), -40.0 * kDeg, kControlPeriod);
  EXPECT_NEAR(d[6] / kDeg, 2.0 * 0.5, 1e-9);
  EXPECT_NEAR(d[7] / kDeg, -2.0 * 0.5, 1e-9);
}

TEST(Steering, ConfigRefusesImpossibleValuesNamingTheKey) {
  const SteerConfig c =
      SteerConfig::from_config(ConfigNode::parse(R"({"gain": 2, "max_deg": 3})", "steer.json"));
  EXPECT_EQ(c.gain, 2.0);
  EXPECT_EQ(SteerConfig::from_config(ConfigNode::parse(c.to_json().dump(), "j")).max_deg, 3.0);
  for (const char* bad :
       {R"({"gain": -1})", R"({"max_deg": 40})", R"({"ramp_s": 0})", R"({"gian": 1})"}) {
    try {
      SteerConfig::from_config(ConfigNode::parse(bad, "steer.json"));
      ADD_FAILURE() << bad << " was taken";
    } catch (const ConfigError& e) {
      EXPECT_NE(std::string(e.what()).find("steer.json"), std::string::npos) << e.what();
    }
  }
}

TEST(PolicyController, ThePolicysInputDoesNotSeeTheHipYawsAResidualAdded) {
  const RobotDescription r =
      RobotDescription::load(std::string(BIPEDLAB_SOURCE_RESOURCES) + "/robot/bioloid.json");
  InversePolicy p;
  p.state = StateSet::kReduced;
  p.net = Mlp({21, 8, 18});
  p.net.init(5);
  p.input = Standardizer::identity(21);
  p.output = Standardizer{Eigen::VectorXd::Constant(18, 0.0), Eigen::VectorXd::Constant(18, 0.4)};
  p.pd.kp = 80;
  p.pd.kv = 15;
  PolicyController steered(r, p), plain(r, p);
  PdAttractor pd(r, p.pd);
  Observation o = loaded(0.5);
  steered.reset(o.q);
  pd.reset(o.q);
  JointVector du = JointVector::Zero();
  du[6] = 2.0 * kDeg;
  du[7] = -2.0 * kDeg;
  du[10] = 1.0 * kDeg;  // a pitch the policy does see
  Observation seen = o;
  for (int k = 0; k < 20; ++k) {
    const JointVector got = steered.command(o, &du);
    // the policy reads the hip yaws less the previous step's added ones; the attractor the
    // present joints
    const JointVector want = pd.step(r.clamp(p.act(seen, r) + du), o.q, o.qdot, kControlPeriod);
    ASSERT_EQ(got, want) << k;
    o.q += 0.5 * (got - o.q);
    seen.q = o.q;
    seen.q[6] -= du[6];
    seen.q[7] -= du[7];
  }
  // without yaws added nothing is hidden: the policy alone, bit for bit
  PolicyController alone(r, p);
  alone.reset(o.q);
  plain.reset(o.q);
  EXPECT_EQ(alone.command(o), plain.command(o));
}
