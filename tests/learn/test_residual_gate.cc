// the residual's gate (learn/residual_gate.h): the deviation reads the estimated tilt and body
// rates of the full state and nothing else, the factor falls from 1 to 0 between its bounds, and
// impossible bounds are refused naming the key
#include <gtest/gtest.h>

#include <Eigen/Geometry>
#include <cmath>

#include "core/observation.h"
#include "learn/residual_gate.h"

using namespace bipedlab;

namespace {
// a scaler as the check walk's: walking upright with a spread of 0.5 m/s² in the gravity's
// components and 0.2 rad/s in the rates
Standardizer check_walk_scaler() {
  Standardizer s = Standardizer::identity(state_dim(StateSet::kFull));
  s.mean.head(3) = Eigen::Vector3d(0, 0, -9.81);
  s.scale.head(3).setConstant(0.5);
  s.scale.segment(6, 3).setConstant(0.2);
  return s;
}

Observation upright() {
  Observation o;
  o.gravity = Eigen::Vector3d(0, 0, -9.81);
  return o;
}
}  // namespace

TEST(ResidualGate, TheDeviationReadsTheTiltAndTheRatesAndNothingElse) {
  const Standardizer sc = check_walk_scaler();
  Observation o = upright();
  EXPECT_EQ(ResidualGate::deviation(state_vector(StateSet::kFull, o), sc), 0.0);
  // the velocity, the joints and the feet are not what a push shows first
  o.lin_vel = Eigen::Vector3d(0.3, 0.1, 0);
  o.q.setConstant(0.4);
  o.qdot.setConstant(2.0);
  o.touch = {true, false};
  EXPECT_EQ(ResidualGate::deviation(state_vector(StateSet::kFull, o), sc), 0.0);
  // a pitch of θ moves the gravity's x by 9.81·sin θ and its z by 9.81·(1 − cos θ)
  const double th = 10.0 * M_PI / 180.0;
  o.gravity = Eigen::AngleAxisd(th, Eigen::Vector3d::UnitY()) * Eigen::Vector3d(0, 0, -9.81);
  const double zx = 9.81 * std::sin(th) / 0.5, zz = 9.81 * (1 - std::cos(th)) / 0.5;
  EXPECT_NEAR(ResidualGate::deviation(state_vector(StateSet::kFull, o), sc),
              std::sqrt((zx * zx + zz * zz) / 6.0), 1e-12);
  // a roll rate of 0.6 rad/s on top: three of its spreads
  o.ang_vel = Eigen::Vector3d(0.6, 0, 0);
  EXPECT_NEAR(ResidualGate::deviation(state_vector(StateSet::kFull, o), sc),
              std::sqrt((zx * zx + zz * zz + 9.0) / 6.0), 1e-12);
}

TEST(ResidualGate, TheFactorFallsFromOneToZeroBetweenItsBoundsAndIsOneWhenOff) {
  ResidualGate g;
  EXPECT_FALSE(g.enabled());
  EXPECT_EQ(g.factor(50.0), 1.0);
  g.from = 1.0;
  g.to = 2.0;
  EXPECT_EQ(g.factor(0.0), 1.0);
  EXPECT_EQ(g.factor(1.0), 1.0);
  EXPECT_DOUBLE_EQ(g.factor(1.25), 0.75);
  EXPECT_DOUBLE_EQ(g.factor(1.5), 0.5);
  EXPECT_EQ(g.factor(2.0), 0.0);
  EXPECT_EQ(g.factor(7.0), 0.0);
}

TEST(ResidualGate, ConfigRoundTripsAndRefusesImpossibleBoundsNamingTheKey) {
  const ResidualGate g =
      ResidualGate::from_config(ConfigNode::parse(R"({"from": 1.5, "to": 3})", "gate"));
  EXPECT_EQ(g.from, 1.5);
  EXPECT_EQ(g.to, 3.0);
  const ResidualGate back = ResidualGate::from_config(ConfigNode::parse(g.to_json().dump(), "g"));
  EXPECT_EQ(back.from, g.from);
  EXPECT_EQ(back.to, g.to);
  for (const auto& [text, key] :
       {std::pair<const char*, const char*>{R"({"from": 2, "to": 1})", "to"},
        {R"({"from": 1, "to": 1})", "to"},
        {R"({"from": -1, "to": 2})", "from"},
        {R"({"to": "wide"})", "to"},
        {R"({"form": 1, "to": 2})", "form"}}) {
    try {
      ResidualGate::from_config(ConfigNode::parse(text, "learn.gate"));
      ADD_FAILURE() << text << " was taken";
    } catch (const ConfigError& e) {
      EXPECT_NE(std::string(e.what()).find(key), std::string::npos) << e.what();
    }
  }
}

TEST(ResidualGate, ATripKeepsTheResidualOffForItsHoldThenBringsItBackOverItsRamp) {
  ResidualGate g;
  g.from = 2.9;
  g.to = 3.0;
  g.hold_s = 1.0;
  g.ramp_s = 0.5;
  GateTracker t(g);
  const double dt = 0.01;
  EXPECT_EQ(t.step(1.0, dt), 1.0);  // within the range: in full
  EXPECT_EQ(t.step(3.5, dt), 0.0);  // a push: tripped
  // back within the range at once, the residual stays off for the hold...
  for (int k = 1; k < 100; ++k) ASSERT_EQ(t.step(1.0, dt), 0.0) << "step " << k;
  // ...then comes back over the ramp: half way after a quarter second, in full after half a second
  for (int k = 0; k < 25; ++k) t.step(1.0, dt);
  EXPECT_NEAR(t.step(1.0, dt), 0.5, 1e-9);
  for (int k = 0; k < 25; ++k) t.step(1.0, dt);
  EXPECT_EQ(t.step(1.0, dt), 1.0);
  // a second trip during the ramp starts the hold again; the fade still holds where it bites
  for (int k = 0; k < 110; ++k) t.step(k == 0 ? 3.0 : 1.0, dt);
  EXPECT_NEAR(t.step(1.0, dt), 0.2, 1e-9);
  for (int k = 0; k < 100; ++k) t.step(1.0, dt);
  EXPECT_NEAR(t.step(2.95, dt), 0.5, 1e-9);
  // without a hold the tracker is the fade alone, step after step
  ResidualGate fade;
  fade.from = 1.0;
  fade.to = 2.0;
  GateTracker f(fade);
  for (double d : {0.5, 3.0, 1.5, 1.0, 2.5, 1.25}) EXPECT_EQ(f.step(d, dt), fade.factor(d)) << d;
}
