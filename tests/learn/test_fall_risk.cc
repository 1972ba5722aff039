// the fall-risk critic and its Lagrange multiplier (learn/fall_risk.h): D_f against its closed
// form, the replay step's moves against the gradients (∇F by central differences), μ's dual
// ascent, the learner's file, and a bandit on which the constraint holds the fall rate at ε.
#include <gtest/gtest.h>

#include <cmath>
#include <random>

#include "core/config.h"
#include "learn/acer.h"
#include "learn/experience_replay.h"
#include "learn/fall_risk.h"
#include "learn/rl_learner.h"
#include "learn/rl_policy.h"
#include "learn/step_size.h"

using namespace bipedlab;

namespace {
Eigen::VectorXd randn(int n, std::mt19937_64& rng) {
  std::normal_distribution<double> n01;
  return Eigen::VectorXd::NullaryExpr(n, [&] { return n01(rng); });
}

GaussianActor actor_of(std::uint64_t seed, int S = 4, int A = 2) {
  Standardizer sc{Eigen::VectorXd::Zero(S), Eigen::VectorXd::Constant(S, 1.2)};
  GaussianActor a(S, 6, Eigen::VectorXd::Constant(A, -1.0), Eigen::VectorXd::Constant(A, 1.0),
                  Eigen::VectorXd::Constant(A, 0.3), sc);
  a.init(seed, 1.0);
  return a;
}

Critic critic_of(std::uint64_t seed, int S = 4) {
  Critic c(S, 8, Standardizer{Eigen::VectorXd::Zero(S), Eigen::VectorXd::Constant(S, 1.5)});
  c.init(seed, 1.0);
  return c;
}

// an episode of n samples that ends in a fall (the last one terminal); densities not the actor's
// (so the truncated weights are not all 1)
ReplayBuffer falling_episode(const GaussianActor& a, int n, std::mt19937_64& rng) {
  ReplayBuffer db(50, a.state_dim(), a.action_dim());
  Eigen::VectorXd x = randn(a.state_dim(), rng);
  for (int t = 0; t < n; ++t) {
    const GaussianActor::Sample s = a.sample(x, rng);
    Transition tr{x, s.u, s.log_density + 0.3 * randn(1, rng)[0], randn(1, rng)[0],
                  randn(a.state_dim(), rng)};
    tr.terminal = t + 1 == n;
    x = tr.x_next;
    db.add(tr);
  }
  return db;
}
}  // namespace

TEST(FallRisk, DfIsTheWeightedDiscountedSumOfFallTemporalDifferences) {
  std::mt19937_64 rng(3);
  const GaussianActor a = actor_of(1);
  const Critic F = critic_of(2);
  const ReplayBuffer db = falling_episode(a, 6, rng);
  const double gf = 0.95;
  ReplayBuffer::Window w;
  db.window(2, 10, w);  // 2..5, the last one the fall
  ASSERT_EQ(w.length, 4);
  ASSERT_TRUE(w.last_terminal);
  Acer acer;
  const double Df = acer.estimate_D_risk(a, F, gf, w);
  double expect = 0.0, g = 1.0, cum = 0.0;
  for (int k = 0; k < 4; ++k) {
    const Transition s = db.at(2 + k);
    cum += a.log_density(s.x, s.u) - s.log_density;
    const double weight = std::min(std::exp(cum), acer.config().b);
    // d^f_k = c_k + γ_f·F(x_{k+1})·(1 − terminal) − F(x_k): c = 1 only at the fall
    const double d = k == 3 ? 1.0 - F.value(s.x) : gf * F.value(s.x_next) - F.value(s.x);
    expect += g * d * weight;
    g *= gf;
  }
  EXPECT_NEAR(Df, expect, 1e-12);
}

TEST(FallRisk, TheActorClimbsDMinusMuDfAndTheRiskCriticFollowsDfAlongItsNumericGradient) {
  std::mt19937_64 rng(8);
  GaussianActor a = actor_of(4);
  Critic V = critic_of(5), F = critic_of(6);
  const ReplayBuffer db = falling_episode(a, 7, rng);
  ReplayBuffer::Window w;
  db.window(3, 10, w);
  const GaussianActor a0 = a;
  const Critic V0 = V, F0 = F;
  Acer acer;
  const double D = acer.estimate_D(a0, V0, w);
  const double Df = acer.estimate_D_risk(a0, F0, 0.9, w);
  ASSERT_GT(std::abs(Df), 1e-3);
  ConstantStep sa(1e-3), sv(1e-2), sf(2e-2);
  const double mu = 3.5;
  RiskTerm risk{F, sf, 0.9, mu};
  const ReplayStepInfo info = acer.step_window(a, V, w, sa, sv, true, &risk);
  EXPECT_NEAR(info.D, D, 1e-12);
  EXPECT_NEAR(info.D_risk, Df, 1e-12);
  const Transition s = db.at(3);
  EXPECT_LT(
      (a.params() - (a0.params() + 1e-3 * (D - mu * Df) * a0.grad_log_density(s.x, s.u))).norm(),
      1e-12);
  EXPECT_LT((V.params() - (V0.params() + 1e-2 * D * V0.grad_value(s.x))).norm(), 1e-12);
  // F's move is 2e-2·D_f·∇F(x_i), ∇F from central differences of F itself
  const double h = 1e-6;
  for (Eigen::Index i = 0; i < F0.num_params(); ++i) {
    Critic p = F0, m = F0;
    p.params()[i] += h;
    m.params()[i] -= h;
    const double fd = (p.value(s.x) - m.value(s.x)) / (2 * h);
    ASSERT_NEAR(F.params()[i] - F0.params()[i], 2e-2 * Df * fd, 1e-9) << "param " << i;
  }
}

TEST(FallRisk, WithoutARiskTermOrWithMuZeroTheActorsStepIsTheThesiss) {
  std::mt19937_64 rng(11);
  GaussianActor a1 = actor_of(7), a2 = actor_of(7);
  Critic V1 = critic_of(8), V2 = critic_of(8), F = critic_of(9);
  const ReplayBuffer db = falling_episode(a1, 5, rng);
  ReplayBuffer::Window w;
  db.window(1, 3, w);
  ConstantStep sa(1e-3), sv(1e-2), sf(1e-2);
  Acer acer;
  acer.step_window(a1, V1, w, sa, sv);
  RiskTerm risk{F, sf, 0.9, 0.0};
  acer.step_window(a2, V2, w, sa, sv, true, &risk);
  EXPECT_EQ((a1.params() - a2.params()).norm(), 0.0);
  EXPECT_EQ((V1.params() - V2.params()).norm(), 0.0);
}

TEST(FallRisk, TheMultiplierRisesByItsRatePerFallSinksByRateTimesTargetAndStaysInItsBounds) {
  FallRiskConfig c;
  c.gamma = 0.9;
  c.target = 0.1;
  c.multiplier_rate = 2.0;
  c.multiplier_max = 5.0;
  EXPECT_NEAR(next_multiplier(c, 1.0, true), 1.0 + 2.0 * 0.9, 1e-15);
  EXPECT_NEAR(next_multiplier(c, 1.0, false), 1.0 - 2.0 * 0.1, 1e-15);
  EXPECT_EQ(next_multiplier(c, 0.1, false), 0.0);
  EXPECT_EQ(next_multiplier(c, 4.5, true), 5.0);
  // the learner moves μ with each registered sample's terminal flag
  LearnerConfig lc;
  lc.state_dim = 1;
  lc.action_dim = 1;
  lc.actor_hidden = 0;
  lc.critic_hidden = 4;
  lc.risk = c;
  lc.risk.multiplier = 1.0;
  lc.ramp = 0.0;  // no replay steps: μ only
  Learner l(lc, Standardizer::identity(1));
  double mu = 1.0;
  for (int t = 0; t < 20; ++t) {
    const bool fell = t % 4 == 0;
    const Eigen::VectorXd x = Eigen::VectorXd::Constant(1, 0.1 * t);
    Transition tr{x, Eigen::VectorXd::Zero(1), 0.0, 0.0, x};
    tr.terminal = fell;
    l.register_sample(tr);
    mu = next_multiplier(c, mu, fell);
    EXPECT_DOUBLE_EQ(l.stats().risk_multiplier, mu) << t;
  }
}

TEST(FallRisk, ConfigRefusesImpossibleValuesNamingTheKey) {
  for (const char* bad : {R"({"gamma": 1})", R"({"gamma": -0.1})", R"({"target": 2})",
                          R"({"multiplier": 9, "multiplier_max": 5})", R"({"rate": 1})"}) {
    try {
      FallRiskConfig::from_config(ConfigNode::parse(bad, "risk.json"));
      FAIL() << bad;
    } catch (const ConfigError& e) {
      EXPECT_NE(std::string(e.what()).find("risk.json"), std::string::npos) << e.what();
    }
  }
  const FallRiskConfig c = FallRiskConfig::from_config(
      ConfigNode::parse(R"({"gamma": 0.99, "target": 0.001, "multiplier": 2})", "risk.json"));
  EXPECT_TRUE(c.enabled());
  EXPECT_EQ(FallRiskConfig::from_config(ConfigNode::parse(c.to_json().dump(), "r")).to_json(),
            c.to_json());
  EXPECT_FALSE(FallRiskConfig().enabled());
}

namespace {
// a bandit that pays for pushing and falls past an edge: x ~ N(0, 1) (ignored), u drawn,
// r = 2u, and the sample is a fall (terminal) when u > 1; otherwise the episode ends at its
// time limit. Without a constraint the mean runs to a_max (3) and nearly every sample falls.
LearnerConfig bandit_config(bool constrained) {
  LearnerConfig c;
  c.state_dim = 1;
  c.action_dim = 1;
  c.actor_hidden = 0;
  c.critic_hidden = 8;
  c.a_min = Eigen::VectorXd::Constant(1, -3.0);
  c.a_max = Eigen::VectorXd::Constant(1, 3.0);
  c.sigma = Eigen::VectorXd::Constant(1, 0.3);
  c.actor_output_gain = 0.0;
  c.acer.gamma = 0.1;
  c.ramp = 1.0;
  c.cap = 4.0;
  c.replay_capacity = 500;
  c.actor_step.method = c.critic_step.method = "adam";
  c.actor_step.rate = 3e-3;
  c.critic_step.rate = 1e-2;
  c.seed = 5;
  if (constrained) {
    c.risk.gamma = 0.1;
    c.risk.target = 0.1;
    c.risk.multiplier_rate = 0.05;
  }
  return c;
}

// the share of falls over the last `tail` of n samples
double bandit_falls(Learner& l, int n, int tail) {
  std::mt19937_64 rng(17);
  int falls = 0;
  for (int t = 0; t < n; ++t) {
    const Eigen::VectorXd x = randn(1, rng);
    const Learner::Action a = l.act(x);
    Transition tr{x, a.u, a.log_density, 2.0 * a.u[0], randn(1, rng)};
    tr.terminal = a.u[0] > 1.0;
    tr.time_limit = !tr.terminal;
    l.register_sample(tr);
    l.run_pending();
    if (t >= n - tail) falls += tr.terminal;
  }
  return double(falls) / tail;
}
}  // namespace

TEST(FallRisk, TheConstraintHoldsABanditsFallRateNearItsTargetWhereTheThesissLearnerFalls) {
  Learner free_l(bandit_config(false), Standardizer::identity(1));
  Learner held(bandit_config(true), Standardizer::identity(1));
  const double free_falls = bandit_falls(free_l, 4000, 1000);
  const double held_falls = bandit_falls(held, 4000, 1000);
  const double mean = held.mean_action(Eigen::VectorXd::Zero(1))[0];
  std::printf(
      "bandit: falls %.3f unconstrained, %.3f with the constraint (ε 0.1), μ %.2f, mean %.3f\n",
      free_falls, held_falls, held.stats().risk_multiplier, mean);
  EXPECT_FALSE(held.stats().diverged) << held.stats().message;
  EXPECT_GT(free_falls, 0.8);
  EXPECT_GT(held_falls, 0.03);
  EXPECT_LT(held_falls, 0.25);
  EXPECT_GT(held.stats().risk_multiplier, 0.5);
  EXPECT_LT(mean, 1.0);  // the mean stays inside the edge
  EXPECT_GT(mean, 0.3);  // and pushes towards it
}

TEST(FallRisk, TheLearnersFileCarriesTheRiskCriticAndMultiplierAndRefusesAMismatch) {
  Learner a(bandit_config(true), Standardizer::identity(1));
  bandit_falls(a, 300, 10);
  const std::string text = a.to_json().dump();
  Learner b(bandit_config(true), Standardizer::identity(1));
  b.load(ConfigNode::parse(text, "learner.json"));
  EXPECT_EQ((a.risk_critic().params() - b.risk_critic().params()).norm(), 0.0);
  EXPECT_EQ(a.stats().risk_multiplier, b.stats().risk_multiplier);
  EXPECT_GT(b.stats().risk_multiplier, 0.0);
  Learner c(bandit_config(false), Standardizer::identity(1));
  try {
    c.load(ConfigNode::parse(text, "learner.json"));
    FAIL() << "a fall-risk critic loaded into a learner without one";
  } catch (const ConfigError& e) {
    EXPECT_NE(std::string(e.what()).find("fall-risk"), std::string::npos) << e.what();
  }
  EXPECT_THROW(b.load(ConfigNode::parse(c.to_json().dump(), "learner.json")), ConfigError);
}
