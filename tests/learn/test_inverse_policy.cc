#include <gtest/gtest.h>
#include <unistd.h>

#include <cmath>
#include <cstdio>
#include <fstream>

#include "learn/inverse_policy.h"

using namespace bipedlab;

namespace {
RobotDescription robot() {
  return RobotDescription::load(std::string(BIPEDLAB_SOURCE_RESOURCES) + "/robot/bioloid.json");
}
std::string tmp_path(const std::string& name) {
  return std::string(::testing::TempDir()) + "/" + std::to_string(::getpid()) + "_" + name;
}
Observation sample_observation() {
  Observation o;
  for (int i = 0; i < kNumJoints; ++i) {
    o.q[i] = 0.01 * i;
    o.qdot[i] = -0.02 * i;
  }
  o.gravity = {0.1, 0.2, -9.8};
  o.lin_vel = {0.03, 0.0, 0.01};
  o.ang_vel = {0.5, -0.5, 0.1};
  o.force = {10.0, 6.0};
  o.phase = 0.25;
  o.touch = {true, false};
  return o;
}
}  // namespace

TEST(StateVector, ReducedIsEq54AndFullIs47) {
  const RobotDescription r = robot();
  const Observation o = sample_observation();
  const Eigen::VectorXd xr = state_vector(StateSet::kReduced, o);
  ASSERT_EQ(xr.size(), 21);
  EXPECT_EQ(state_names(StateSet::kReduced, r).size(), 21u);
  EXPECT_DOUBLE_EQ(xr[5], o.q[5]);
  EXPECT_DOUBLE_EQ(xr[18], 10.0);
  EXPECT_DOUBLE_EQ(xr[19], 6.0);
  EXPECT_DOUBLE_EQ(xr[20], 0.25);
  const Eigen::VectorXd x = state_vector(StateSet::kFull, o);
  ASSERT_EQ(x.size(), 47);
  EXPECT_EQ(state_names(StateSet::kFull, r).size(), 47u);
  EXPECT_DOUBLE_EQ(x[2], -9.8);
  EXPECT_DOUBLE_EQ(x[9 + 3], o.q[3]);
  EXPECT_DOUBLE_EQ(x[27 + 3], o.qdot[3]);
  EXPECT_DOUBLE_EQ(x[45], 1.0);
  EXPECT_DOUBLE_EQ(x[46], 0.0);
}

TEST(PdAttractor, OffPassesTheActionThroughClamped) {
  const RobotDescription r = robot();
  PdAttractor pd(r, PdGains{});
  JointVector ubar = JointVector::Constant(0.1);
  ubar[0] = 100.0;  // beyond the limit
  const JointVector u = pd.step(ubar, JointVector::Zero(), JointVector::Zero(), 0.01);
  EXPECT_DOUBLE_EQ(u[1], 0.1);
  EXPECT_DOUBLE_EQ(u[0], r.joint(0).max_rad);
}

TEST(PdAttractor, DrivesALaggingServoOntoTheActionWithoutOvershootingTheBound) {
  // eq. 5.10 with a first-order servo (τ = 50 ms): stable when k_v > τ·k_p; the posture
  // reaches ū even though the servo lags
  const RobotDescription r = robot();
  PdGains g;
  g.kp = 400;
  g.kv = 40;
  PdAttractor pd(r, g);
  JointVector q = JointVector::Zero(), qdot = JointVector::Zero();
  pd.reset(q);
  const JointVector ubar = JointVector::Constant(0.2);
  double max_q = 0.0;
  for (int k = 0; k < 300; ++k) {
    const JointVector u = pd.step(ubar, q, qdot, 0.01);
    for (int i = 0; i < kNumJoints; ++i) EXPECT_LE(std::abs(u[i] - ubar[i]), g.max_offset + 1e-12);
    const JointVector qn = q + (u - q) * (0.01 / 0.05);
    qdot = (qn - q) / 0.01;
    q = qn;
    max_q = std::max(max_q, q[6]);
  }
  EXPECT_NEAR(q[6], 0.2, 1e-3);
  EXPECT_LT(max_q, 0.2 + 0.05);
}

TEST(InverseDataset, SaveLoadRoundTripAndRefusesOtherVersionsAndShapes) {
  const RobotDescription r = robot();
  InverseDataset d;
  d.state = StateSet::kReduced;
  d.x = Eigen::MatrixXd::Random(21, 7);
  d.u = Eigen::MatrixXd::Random(18, 7);
  for (int i = 0; i < 7; ++i) {
    d.time.push_back(0.01 * i);
    d.run.push_back(i / 4);
  }
  const std::string p = tmp_path("ds.json");
  d.save(p, r);
  std::ifstream tmp(p + ".tmp");
  EXPECT_FALSE(tmp.good()) << "the temporary file of the atomic write is left behind";
  const InverseDataset b = InverseDataset::load(p);
  EXPECT_EQ(b.size(), 7);
  EXPECT_LT((b.x - d.x).norm(), 1e-12);
  EXPECT_LT((b.u - d.u).norm(), 1e-12);
  EXPECT_EQ(b.run, d.run);

  std::ifstream f(p);
  nlohmann::json j = nlohmann::json::parse(f);
  auto expect_refused = [&](const nlohmann::json& bad, const std::string& field) {
    std::ofstream(p) << bad.dump();
    try {
      InverseDataset::load(p);
      ADD_FAILURE() << "accepted a dataset with a bad " << field;
    } catch (const ConfigError& e) {
      EXPECT_NE(std::string(e.what()).find(field), std::string::npos) << e.what();
    }
  };
  nlohmann::json bad = j;
  bad["version"] = 99;
  expect_refused(bad, "version");
  bad = j;
  bad["x"][3].erase(0);  // a row of 20
  expect_refused(bad, "x[3]");
  bad = j;
  bad["samples"] = 8;
  expect_refused(bad, "x");
  std::remove(p.c_str());
}

TEST(InversePolicy, SaveLoadActAndShapeErrors) {
  const RobotDescription r = robot();
  InversePolicy p;
  p.state = StateSet::kReduced;
  p.net = Mlp({21, 8, 18});
  p.net.init(5);
  p.input = Standardizer::identity(21);
  p.output = Standardizer{Eigen::VectorXd::Constant(18, 0.05), Eigen::VectorXd::Constant(18, 0.1)};
  p.pd.kp = 100;
  p.pd.kv = 20;
  p.actor = {{"anything", 1}};
  const std::string path = tmp_path("policy.json");
  p.save(path);
  const InversePolicy b = InversePolicy::load(path);
  const Observation o = sample_observation();
  EXPECT_LT((b.act(o, r) - p.act(o, r)).norm(), 1e-12);
  EXPECT_DOUBLE_EQ(b.pd.kp, 100);
  EXPECT_EQ(b.actor["anything"], 1);
  EXPECT_TRUE(r.within_limits(b.act(o, r)));

  nlohmann::json j = nlohmann::json::parse(std::ifstream(path));
  j["state"] = "full";  // a 21-input network cannot read the 47-dim state
  try {
    InversePolicy::parse(j.dump(), "policy.json");
    FAIL();
  } catch (const ConfigError& e) {
    EXPECT_NE(std::string(e.what()).find("inputs"), std::string::npos) << e.what();
  }
  j = nlohmann::json::parse(std::ifstream(path));
  j["format"] = "bipedlab-ip-dataset";
  EXPECT_THROW(InversePolicy::parse(j.dump(), "policy.json"), ConfigError);
  EXPECT_THROW(InversePolicy::load(path + ".missing"), ConfigError);
  std::remove(path.c_str());
}
