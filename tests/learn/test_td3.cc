// td3, the second learner (learn/td3.h): the actor's mean gradient, the critics' and the actor's
// steps against numeric gradients of their losses, the targets' Polyak step and delay, and the
// Learner with the td3 algorithm: a toy task learned, files and checkpoints, config errors.
#include <gtest/gtest.h>

#include <algorithm>
#include <cstdio>
#include <functional>
#include <random>
#include <string>

#include "core/config.h"
#include "learn/experience_replay.h"
#include "learn/rl_learner.h"
#include "learn/rl_policy.h"
#include "learn/step_size.h"
#include "learn/td3.h"
#include "tests/learn/point_mass.h"

using namespace bipedlab;

namespace {
constexpr int S = 4, A = 2, B = 6;

Eigen::MatrixXd randn(int r, int c, std::mt19937_64& rng, double s = 1.0) {
  std::normal_distribution<double> n01;
  return Eigen::MatrixXd::NullaryExpr(r, c, [&] { return s * n01(rng); });
}

GaussianActor actor(int hidden, ActorOutput out, std::uint64_t seed) {
  Standardizer sc{Eigen::VectorXd::LinSpaced(S, -0.3, 0.3), Eigen::VectorXd::LinSpaced(S, 0.5, 2)};
  GaussianActor a(S, hidden, Eigen::Vector2d(-1.0, -0.5), Eigen::Vector2d(1.0, 2.0),
                  Eigen::Vector2d(0.2, 0.3), sc);
  a.set_output(out);
  a.init(seed, 1.0);
  return a;
}

Critic critic() {
  return Critic(S, 5, Standardizer{Eigen::VectorXd::Zero(S), Eigen::VectorXd::Constant(S, 1.5)});
}

// central differences of f at p, one coordinate at a time
Eigen::VectorXd numeric_gradient(Eigen::VectorXd& p, const std::function<double()>& f) {
  Eigen::VectorXd g(p.size());
  for (Eigen::Index i = 0; i < p.size(); ++i) {
    const double keep = p[i], h = 1e-6;
    p[i] = keep + h;
    const double up = f();
    p[i] = keep - h;
    const double down = f();
    p[i] = keep;
    g[i] = (up - down) / (2 * h);
  }
  return g;
}

ReplayBuffer::Batch batch(std::mt19937_64& rng) {
  ReplayBuffer::Batch b;
  b.X = randn(S, B, rng);
  b.Xn = randn(S, B, rng);
  b.U = randn(A, B, rng, 0.5);
  b.r = randn(B, 1, rng);
  b.terminal = Eigen::VectorXd::Zero(B);
  b.terminal[2] = 1.0;
  return b;
}

Td3Config exact_config() {
  Td3Config c;
  c.hidden = 7;
  c.target_noise = 0.0;  // ã = μ'(x') clipped: y has no random part
  c.policy_delay = 1;
  c.tau = 0.3;
  return c;
}

StepSizeConfig constant_step(double rate) {
  StepSizeConfig s;
  s.method = "constant";
  s.rate = rate;
  return s;
}
}  // namespace

TEST(Td3, TheActorsMeanGradientEqualsFiniteDifferences) {
  std::mt19937_64 rng(3);
  for (const auto& [hidden, out] : {std::pair<int, ActorOutput>{6, ActorOutput::kLinear},
                                    {6, ActorOutput::kTanh},
                                    {0, ActorOutput::kLinear}}) {
    GaussianActor a = actor(hidden, out, 11);
    if (hidden == 0)
      a.set_weight_mask((Eigen::MatrixXd(A, S) << 1, 0, 1, 1, 0, 1, 1, 0).finished());
    const Eigen::MatrixXd X = randn(S, B, rng), G = randn(A, B, rng);
    Mlp::Workspace ws;
    a.means(X, ws);
    Eigen::VectorXd g = Eigen::VectorXd::Zero(a.num_params());
    a.add_grad_mean(ws, G, g);
    Eigen::VectorXd& p = a.params();
    const Eigen::VectorXd n = numeric_gradient(p, [&] {
      double s = 0.0;
      for (int c = 0; c < B; ++c) s += G.col(c).dot(a.mean(X.col(c)));
      return s;
    });
    Eigen::VectorXd expected = n;
    if (hidden == 0)  // the held weights get no gradient
      Eigen::Map<Eigen::MatrixXd>(expected.data(), A, S).array() *= a.weight_mask().array();
    EXPECT_LT((g - expected).norm(), 1e-6 * (1 + n.norm())) << hidden << " " << int(out);
  }
}

TEST(Td3, TheCriticsFollowTheNumericGradientOfTheirSquaredErrorToTheClippedDoubleQTarget) {
  std::mt19937_64 rng(5);
  GaussianActor a = actor(0, ActorOutput::kLinear, 2);
  Td3 td(exact_config(), a, critic(), true, constant_step(0.01), 7);
  const ReplayBuffer::Batch b = batch(rng);
  const double gamma = 0.9;
  const Td3Risk risk{0.8, 0.5};
  // the targets before the step: y = r + γ (1 − terminal) min Q'_j(x', clip μ'(x')), y_f likewise
  Mlp::Workspace ws;
  Eigen::MatrixXd An = td.target_actor().means(b.Xn, ws);
  for (int c = 0; c < B; ++c) An.col(c) = An.col(c).cwiseMax(a.a_min()).cwiseMin(a.a_max());
  const Eigen::VectorXd live = Eigen::VectorXd::Ones(B) - b.terminal;
  const Eigen::VectorXd y =
      b.r + gamma * live.cwiseProduct(td.q(0, b.Xn, An, true).cwiseMin(td.q(1, b.Xn, An, true)));
  const Eigen::VectorXd yf = b.terminal + risk.gamma * live.cwiseProduct(td.q(2, b.Xn, An, true));
  Eigen::VectorXd before[3];
  for (int j = 0; j < 3; ++j) before[j] = td.net(j).params();
  auto actor_step = make_step_size(constant_step(0.0));
  const Td3StepInfo info = td.step(a, b, gamma, rng, *actor_step, true, &risk);
  ASSERT_TRUE(info.finite);
  for (int j = 0; j < 3; ++j) {
    const Eigen::VectorXd after = td.net(j).params();
    td.net(j).params() = before[j];
    const Eigen::VectorXd& target = j == 2 ? yf : y;
    const Eigen::VectorXd n = numeric_gradient(
        td.net(j).params(), [&] { return 0.5 * (td.q(j, b.X, b.U) - target).squaredNorm() / B; });
    EXPECT_LT((td.critic_gradient(j) - n).norm(), 1e-6 * (1 + n.norm())) << j;
    EXPECT_LT((after - (before[j] - 0.01 * n)).norm(), 1e-7) << j;  // θ ← θ − β·g
    td.net(j).params() = after;
  }
}

TEST(Td3, TheActorClimbsQ1MinusTheMultiplierTimesQfAlongItsNumericGradient) {
  std::mt19937_64 rng(8);
  for (bool with_risk : {false, true}) {
    GaussianActor a = actor(6, ActorOutput::kTanh, 4);
    Td3 td(exact_config(), a, critic(), with_risk, constant_step(0.01), 9);
    const ReplayBuffer::Batch b = batch(rng);
    const Td3Risk risk{0.8, 0.7};
    const Eigen::VectorXd theta = a.params();
    auto step = make_step_size(constant_step(0.05));
    const Td3StepInfo info = td.step(a, b, 0.9, rng, *step, true, with_risk ? &risk : nullptr);
    ASSERT_TRUE(info.finite && info.actor_stepped);
    const Eigen::VectorXd moved = a.params();
    a.params() = theta;  // the actor's step uses the critics after their own step
    const Eigen::VectorXd n = numeric_gradient(a.params(), [&] {
      Mlp::Workspace ws;
      const Eigen::MatrixXd M = a.means(b.X, ws);
      Eigen::VectorXd q = td.q(0, b.X, M);
      if (with_risk) q -= risk.multiplier * td.q(2, b.X, M);
      return -q.mean();
    });
    EXPECT_LT((td.actor_gradient() - n).norm(), 1e-6 * (1 + n.norm())) << with_risk;
    EXPECT_LT((moved - (theta - 0.05 * n)).norm(), 1e-7) << with_risk;
  }
}

TEST(Td3, TheActorAndTheTargetsMoveEveryPolicyDelayStepsByPolyak) {
  std::mt19937_64 rng(12);
  GaussianActor a = actor(6, ActorOutput::kLinear, 4);
  Td3Config cfg = exact_config();
  cfg.policy_delay = 3;
  Td3 td(cfg, a, critic(), false, constant_step(0.01), 9);
  auto step = make_step_size(constant_step(0.05));
  const Eigen::VectorXd target0 = td.target(0).params(), actor0 = a.params();
  for (int k = 1; k <= 2; ++k) {
    const Td3StepInfo info = td.step(a, batch(rng), 0.9, rng, *step, true);
    EXPECT_FALSE(info.actor_stepped) << k;
  }
  EXPECT_EQ((a.params() - actor0).norm(), 0.0);
  EXPECT_EQ((td.target(0).params() - target0).norm(), 0.0);
  const Td3StepInfo info = td.step(a, batch(rng), 0.9, rng, *step, true);
  EXPECT_TRUE(info.actor_stepped);
  EXPECT_GT((a.params() - actor0).norm(), 0.0);
  const Eigen::VectorXd expected = cfg.tau * td.net(0).params() + (1 - cfg.tau) * target0;
  EXPECT_LT((td.target(0).params() - expected).norm(), 1e-15);
  const Eigen::VectorXd actor_target = cfg.tau * a.params() + (1 - cfg.tau) * actor0;
  EXPECT_LT((td.target_actor().params() - actor_target).norm(), 1e-15);
  // without update_actor (the warm-up) the targets still follow the critics, the actor stays
  const Eigen::VectorXd held = a.params();
  const Eigen::VectorXd target_held = td.target(0).params();
  for (int k = 0; k < 3; ++k) td.step(a, batch(rng), 0.9, rng, *step, false);
  EXPECT_EQ((a.params() - held).norm(), 0.0);
  EXPECT_GT((td.target(0).params() - target_held).norm(), 0.0);
}

// ---- the Learner with the td3 algorithm ----

namespace {
using test::evaluate;
using test::toy_scaler;
using test::train;

LearnerConfig td3_config(std::uint64_t seed) {
  LearnerConfig cfg;
  cfg.algorithm = "td3";
  cfg.state_dim = 1;
  cfg.action_dim = 1;
  cfg.actor_hidden = 16;
  cfg.critic_hidden = 8;
  cfg.a_min = Eigen::VectorXd::Constant(1, -3.0);
  cfg.a_max = Eigen::VectorXd::Constant(1, 3.0);
  cfg.sigma = Eigen::VectorXd::Constant(1, 0.4);
  cfg.replay_capacity = 2000;
  cfg.acer.gamma = 0.9;
  cfg.ramp = 1.0;
  cfg.cap = 1.0;
  cfg.min_replay_size = 64;
  cfg.td3.batch = 32;
  cfg.td3.hidden = 32;
  cfg.td3.tau = 0.02;
  cfg.actor_step.method = cfg.critic_step.method = "adam";
  cfg.actor_step.rate = 1e-3;
  cfg.critic_step.rate = 3e-3;
  cfg.seed = seed;
  return cfg;
}

}  // namespace

TEST(Td3Learner, LearnsTheToyControlTaskTheActorCriticLearns) {
  Learner l(td3_config(5), toy_scaler());
  const double before = evaluate(l);
  train(l, 300, 9);
  const double after = evaluate(l);
  const Learner::Stats s = l.stats();
  std::printf("toy task (td3): return %.3f -> %.3f, %lld replay steps, |TD| %.3g\n", before, after,
              s.replay_steps, s.mean_abs_D);
  EXPECT_FALSE(s.diverged) << s.message;
  EXPECT_LT(before, -6.0);  // u ≈ 0 scores ≈ −8; the optimum ≈ −0.4
  EXPECT_GT(after, before + 0.8 * (0.0 - before));
  EXPECT_EQ(s.replay_steps, 3000 - 63);  // one minibatch per sample once 64 are stored
}

TEST(Td3Learner, AFileAndACheckpointCarryTheCriticsAndTheRunGoesOnWithTheSameBits) {
  Learner a(td3_config(4), toy_scaler());
  train(a, 20, 2);
  const std::string text = a.to_json().dump();
  Learner b(td3_config(99), toy_scaler());
  b.load(ConfigNode::parse(text, "learner.json"));
  b.restore(a.database_bytes(), ConfigNode::parse(a.run_state().dump(), "run.json"));
  train(a, 10, 3);
  train(b, 10, 3);
  EXPECT_EQ((a.actor().params() - b.actor().params()).norm(), 0.0);
  EXPECT_EQ(a.to_json()["td3"].dump(), b.to_json()["td3"].dump());
  // a td3 file does not load into an acer learner, nor the other way round
  LearnerConfig acer = td3_config(4);
  acer.algorithm = "acer";
  acer.cap = 10;
  Learner c(acer, toy_scaler());
  EXPECT_THROW(c.load(ConfigNode::parse(text, "learner.json")), ConfigError);
  EXPECT_THROW(b.load(ConfigNode::parse(c.to_json().dump(), "learner.json")), ConfigError);
}

TEST(Td3Learner, ConfigRefusesImpossibleValuesNamingTheKey) {
  const std::pair<const char*, const char*> cases[] = {
      {R"({"algorithm": "sac"})", "algorithm"},
      {R"({"algorithm": "td3", "td3": {"tau": 0}})", "tau"},
      {R"({"algorithm": "td3", "td3": {"batch": 0}})", "batch"},
      {R"({"algorithm": "td3", "td3": {"bogus": 1}})", "bogus"},
      {R"({"algorithm": "td3"})", "algorithm"},  // the default step sizes are fixed_point
      {R"({"algorithm": "acer", "mirror": true})", "mirror"},
      {R"({"algorithm": "td3", "actor_step": {"method": "adam"},
           "critic_step": {"method": "fixed_point"}})",
       "critic_step"}};
  for (const auto& [text, key] : cases) {
    try {
      LearnerConfig::from_config(ConfigNode::parse(text, "learner.json"));
      FAIL() << text;
    } catch (const ConfigError& e) {
      EXPECT_NE(std::string(e.what()).find(key), std::string::npos) << e.what();
    }
  }
  const LearnerConfig ok = LearnerConfig::from_config(ConfigNode::parse(
      R"({"algorithm": "td3", "actor_step": {"method": "adam"},
          "critic_step": {"method": "constant"}, "td3": {"batch": 128, "policy_delay": 3}})",
      "learner.json"));
  EXPECT_EQ(ok.td3.batch, 128);
  EXPECT_EQ(ok.td3.policy_delay, 3);
}
