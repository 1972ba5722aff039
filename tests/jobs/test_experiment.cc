// The experiment's choices that do not need a robot: the selection of the optimized policy among
// the tested actors (jobs/experiment.h better_test), folded over scoring sequences the way the
// learning stage folds its test episodes, and when the learning actor goes back to the best one
// (should_roll_back).
#include <gtest/gtest.h>

#include <vector>

#include "jobs/experiment.h"
#include "jobs/learned_policy.h"

using namespace bipedlab;

namespace {
TestRecord test(int episode, double score, bool fell) {
  TestRecord t;
  t.episode = episode;
  t.score = score;
  t.fell = fell;
  return t;
}

// an inverse-prediction policy of the reduced state, small and seeded (a file's policy part)
InversePolicy small_policy() {
  InversePolicy p;
  p.state = StateSet::kReduced;
  p.net = Mlp({21, 4, 18});
  p.net.init(1);
  p.input = Standardizer::identity(21);
  p.output = Standardizer::identity(18);
  return p;
}

// a linear actor of n inputs whose mean is 0 everywhere
GaussianActor zero_actor(int n) {
  GaussianActor a(n, 0, Eigen::VectorXd::Constant(8, -0.1), Eigen::VectorXd::Constant(8, 0.1),
                  Eigen::VectorXd::Constant(8, 0.01), Standardizer::identity(n));
  a.init(1, 0.0);
  return a;
}

// the learning stage's fold: the first test is the best until a better one comes
int selected(const std::vector<TestRecord>& tests) {
  bool have = false;
  TestRecord best;
  for (const TestRecord& t : tests)
    if (!have || better_test(t, best)) {
      best = t;
      have = true;
    }
  return have ? best.episode : -1;
}
}  // namespace

TEST(ExperimentSelection, PicksTheBestScoringTestedActor) {
  EXPECT_EQ(selected({test(0, 0.5, false), test(2, 0.3, false), test(4, 0.7, false),
                      test(6, 0.6, false)}),
            4);
  // a later actor that only ties the fresh one does not replace it
  EXPECT_EQ(selected({test(0, 0.5, false), test(2, 0.5, false)}), 0);
  // nothing better than the fresh actor: the fresh actor
  EXPECT_EQ(selected({test(0, 0.5, false), test(2, 0.1, false), test(4, -3.0, false)}), 0);
}

TEST(ExperimentSelection, NeverPrefersAnActorThatFellOverOneThatDidNot) {
  // a dive: the highest score (fast, then the fall), still not selected
  EXPECT_EQ(selected({test(0, 0.5, false), test(2, 1e6, true), test(4, 0.4, false)}), 0);
  EXPECT_EQ(selected({test(0, 1e6, true), test(2, -1e6, false)}), 2);
  // among falls only, the best score
  EXPECT_EQ(selected({test(0, -5.0, true), test(2, -1.0, true), test(4, -2.0, true)}), 2);
  // a fall after walks that did not fall never wins, whatever its order
  for (int k = 0; k < 4; ++k) {
    std::vector<TestRecord> ts;
    for (int i = 0; i < 4; ++i) ts.push_back(test(2 * i, i == k ? 1e9 : 0.1 * i, i == k));
    const int s = selected(ts);
    EXPECT_NE(s, 2 * k) << "the fall at " << k << " was selected";
    EXPECT_EQ(s, k == 3 ? 4 : 6);
  }
}

namespace {
// the learning stage's fold with learn.rollback_after: the episodes after whose test the actor
// went back to the best
std::vector<int> rollbacks(const std::vector<double>& scores, int after) {
  std::vector<TestRecord> tests;
  std::vector<int> at;
  TestRecord best;
  for (std::size_t i = 0; i < scores.size(); ++i) {
    tests.push_back(test(int(2 * i), scores[i], false));
    if (i == 0 || better_test(tests.back(), best)) best = tests.back();
    if (should_roll_back(tests, best.episode, after)) {
      tests.back().rolled_back = true;
      at.push_back(tests.back().episode);
    }
  }
  return at;
}
}  // namespace

TEST(ExperimentSelection, TheActorGoesBackToTheBestAfterRollbackAfterWorseTestsInARow) {
  // best at episode 2; three worse tests in a row → back after the third (episode 8); three more
  // → back again (episode 14); a new best (16) restarts the count
  EXPECT_EQ(rollbacks({0.1, 0.5, 0.4, 0.3, 0.2, 0.4, 0.3, 0.2, 0.9, 0.1, 0.1}, 3),
            (std::vector<int>{8, 14}));
  EXPECT_EQ(rollbacks({0.1, 0.5, 0.4, 0.3, 0.2, 0.4, 0.3, 0.2, 0.9, 0.1, 0.1, 0.1}, 3),
            (std::vector<int>{8, 14, 22}));
  // improving all along: never
  EXPECT_TRUE(rollbacks({0.1, 0.2, 0.3, 0.4, 0.5}, 1).empty());
  // after 1: every test below the best
  EXPECT_EQ(rollbacks({0.5, 0.4, 0.6, 0.1, 0.2}, 1), (std::vector<int>{2, 6, 8}));
  // off
  EXPECT_TRUE(rollbacks({0.5, 0.1, 0.1, 0.1}, 0).empty());
  // a checkpoint's test record keeps the flag (a resumed run counts from the same place)
  TestRecord t = test(4, 0.2, false);
  t.rolled_back = true;
  EXPECT_TRUE(TestRecord::from_config(ConfigNode::parse(t.to_json().dump(), "t")).rolled_back);
  nlohmann::json old = t.to_json();
  old.erase("rolled_back");  // a record of an older version
  EXPECT_FALSE(TestRecord::from_config(ConfigNode::parse(old.dump(), "t")).rolled_back);
}

TEST(ActorResidual, ReadsTheHeadingItTracksFromTheWalksFirstStepAndHoldsItForRepeatSteps) {
  // a linear actor on the learner's state with the heading feature whose only weight is the
  // heading's to output 0: μ_0 = half · w · ψ / kHeadingScale
  const int n = learner_state_dim(true);
  Standardizer sc = Standardizer::identity(n);
  sc.scale[n - 1] = kHeadingScale;
  GaussianActor a(n, 0, Eigen::VectorXd::Constant(8, -0.1), Eigen::VectorXd::Constant(8, 0.1),
                  Eigen::VectorXd::Constant(8, 0.01), sc);
  a.init(1, 0.0);
  a.params().setZero();
  a.params()[(n - 1) * 8 + 0] = 0.5;  // W(0, heading), column-major
  const auto actor = std::make_shared<const GaussianActor>(a);
  Observation o;
  o.gravity = Eigen::Vector3d(0, 0, -9.81);
  o.ang_vel = Eigen::Vector3d(0, 0, 0.2);  // turning left at 0.2 rad/s
  const int repeat = 10;
  const Residual r = make_residual({actor, repeat, true, HeadingMethod::kRate, {}, {}});
  for (int k = 0; k < 100; ++k) {
    const JointVector got = r(o);
    // the mean was last taken at call j, after j steps of turning (ψ = 0 at the first call's
    // frame, as the learning's episodes and tests start)
    const int j = k - k % repeat;
    HeadingTracker h;
    h.heading = 0.2 * 0.01 * j;
    const JointVector want = expand_action(a.mean(learner_state(o, &h)));
    ASSERT_LT((got - want).norm(), 1e-12) << "call " << k;
    if (k == 99) {
      EXPECT_NEAR(want.cwiseAbs().maxCoeff(), 0.1 * 0.2 * 0.90, 1e-9);
    }
  }
  // a fresh residual (the next walk) starts from its own first step
  const Residual next = make_residual({actor, repeat, true, HeadingMethod::kRate, {}, {}});
  const HeadingTracker h0;
  EXPECT_LT((next(o) - expand_action(a.mean(learner_state(o, &h0)))).norm(), 1e-12);
  EXPECT_EQ(next(o), expand_action(a.mean(learner_state(o, &h0))));  // held
}

TEST(LearnedPolicyFile, CarriesItsHeadingMeasureAndItsSteeringAndRefusesAnUnknownMeasure) {
  // a policy file as the experiment writes it: the actor's state says how its heading is
  // measured, meta.steer how the walk steers (the initial policy's file has meta.steer alone)
  InversePolicy p = small_policy();
  const int n = learner_state_dim(true);
  const GaussianActor a = zero_actor(n);
  const std::string dir = ::testing::TempDir();
  p.meta = {{"steer", {{"gain", 1.5}}}};
  p.save(dir + "/steer-initial.json");
  const LearnedPolicy initial = LearnedPolicy::load(dir + "/steer-initial.json");
  EXPECT_FALSE(initial.actor);
  EXPECT_EQ(initial.steer.gain, 1.5);
  EXPECT_TRUE(initial.residuals());  // the steering alone
  EXPECT_STREQ(initial.controller_name(), "inverse_prediction+steer");
  p.actor = {{"actor", a.to_json()},
             {"state_heading", true},
             {"state", {{"heading", true}, {"dim", n}, {"heading_estimate", "attitude"}}}};
  p.save(dir + "/steer-optimized.json");
  const LearnedPolicy optimized = LearnedPolicy::load(dir + "/steer-optimized.json");
  EXPECT_TRUE(optimized.actor);
  EXPECT_EQ(optimized.heading_method, HeadingMethod::kAttitude);
  EXPECT_EQ(optimized.steer.gain, 1.5);
  EXPECT_STREQ(optimized.controller_name(), "inverse_prediction+actor+steer");
  // without the keys: the rate's heading, no steering (the files of the rounds before)
  p.meta = nlohmann::json::object();
  p.actor["state"].erase("heading_estimate");
  p.save(dir + "/plain.json");
  const LearnedPolicy plain = LearnedPolicy::load(dir + "/plain.json");
  EXPECT_EQ(plain.heading_method, HeadingMethod::kRate);
  EXPECT_FALSE(plain.steer.enabled());
  for (const auto& [where, bad] :
       {std::pair<std::string, nlohmann::json>{"heading_estimate", "compass"},
        std::pair<std::string, nlohmann::json>{"gain", -1}}) {
    if (where == "gain") {
      p.actor["state"]["heading_estimate"] = "attitude";
      p.meta = {{"steer", {{"gain", bad}}}};
    } else {
      p.actor["state"]["heading_estimate"] = bad;
    }
    p.save(dir + "/bad.json");
    try {
      LearnedPolicy::load(dir + "/bad.json");
      ADD_FAILURE() << where << " " << bad << " was taken";
    } catch (const ConfigError& e) {
      EXPECT_NE(std::string(e.what()).find(where), std::string::npos) << e.what();
    }
  }
}

TEST(ActorResidual, TheGateFadesTheActorsShareAsTheTiltLeavesTheCheckWalksRange) {
  // a linear actor whose mean is its bias alone, on a scaler whose gravity spread is 1 m/s²:
  // gravity's x off the mean by s gives the deviation s/√6 (learn/residual_gate.h)
  const int n = learner_state_dim(false);
  Standardizer sc = Standardizer::identity(n);
  sc.mean[2] = -9.81;
  GaussianActor a(n, 0, Eigen::VectorXd::Constant(8, -0.1), Eigen::VectorXd::Constant(8, 0.1),
                  Eigen::VectorXd::Constant(8, 0.01), sc);
  a.init(1, 0.0, Eigen::VectorXd::Constant(8, 0.05));
  const auto actor = std::make_shared<const GaussianActor>(a);
  ResidualGate gate;
  gate.from = 1.0;
  gate.to = 2.0;
  const JointVector full = expand_action(Eigen::VectorXd::Constant(8, 0.05));
  ASSERT_GT(full.cwiseAbs().maxCoeff(), 0.04);
  Observation o;
  for (const auto& [x, share] : {std::pair<double, double>{0.0, 1.0},
                                 {std::sqrt(6.0) * 1.5, 0.5},
                                 {std::sqrt(6.0) * 1.8, 0.2},
                                 {std::sqrt(6.0) * 2.5, 0.0}}) {
    o.gravity = Eigen::Vector3d(x, 0, -9.81);
    const Residual r = make_residual({actor, 1, false, HeadingMethod::kRate, {}, gate});
    EXPECT_LT((r(o) - share * full).norm(), 1e-9) << "gravity x " << x;
    // without the gate: the actor's mean, whatever the tilt
    const Residual open = make_residual({actor, 1, false, HeadingMethod::kRate, {}, {}});
    EXPECT_LT((open(o) - full).norm(), 1e-12);
  }
  // the factor is read at every control step, the actor's mean held for `repeat` of them
  const Residual held = make_residual({actor, 10, false, HeadingMethod::kRate, {}, gate});
  o.gravity = Eigen::Vector3d(0, 0, -9.81);
  EXPECT_LT((held(o) - full).norm(), 1e-12);
  o.gravity = Eigen::Vector3d(std::sqrt(6.0) * 3, 0, -9.81);
  EXPECT_EQ(held(o), JointVector::Zero());
  // with a hold, a push trips it: the residual stays off after the robot is upright again, and
  // the next walk's residual starts untripped
  gate.hold_s = 0.5;
  const Residual tripped = make_residual({actor, 1, false, HeadingMethod::kRate, {}, gate});
  EXPECT_EQ(tripped(o), JointVector::Zero());
  o.gravity = Eigen::Vector3d(0, 0, -9.81);
  EXPECT_EQ(tripped(o), JointVector::Zero());
  EXPECT_LT((make_residual({actor, 1, false, HeadingMethod::kRate, {}, gate})(o) - full).norm(),
            1e-12);
}

TEST(LearnedPolicyFile, CarriesTheGateItsActorLearnedBehindAndRefusesAnImpossibleOne) {
  InversePolicy p = small_policy();
  const int n = learner_state_dim(false);
  const GaussianActor a = zero_actor(n);
  p.actor = {{"actor", a.to_json()}, {"state", {{"dim", n}}}};
  const std::string dir = ::testing::TempDir();
  p.meta = {{"gate", {{"from", 1.5}, {"to", 3}}}};
  p.save(dir + "/gated.json");
  const LearnedPolicy gated = LearnedPolicy::load(dir + "/gated.json");
  EXPECT_EQ(gated.gate.from, 1.5);
  EXPECT_EQ(gated.gate.to, 3.0);
  p.meta = nlohmann::json::object();  // the files of the rounds before: no gate
  p.save(dir + "/open.json");
  EXPECT_FALSE(LearnedPolicy::load(dir + "/open.json").gate.enabled());
  p.meta = {{"gate", {{"from", 3}, {"to", 1.5}}}};
  p.save(dir + "/bad-gate.json");
  try {
    LearnedPolicy::load(dir + "/bad-gate.json");
    ADD_FAILURE() << "a gate closing before it opens was taken";
  } catch (const ConfigError& e) {
    EXPECT_NE(std::string(e.what()).find("gate.to"), std::string::npos) << e.what();
    EXPECT_NE(std::string(e.what()).find("bad-gate.json"), std::string::npos) << e.what();
  }
}
