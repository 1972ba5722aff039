// the actor-critic with experience replay: policy and critic gradients, the replay database,
// the estimator D (eqs 2.10-2.12) against its closed form, and the Learner (Algorithm 1).
#include <gtest/gtest.h>

#include <chrono>
#include <cmath>
#include <cstdio>
#include <numeric>
#include <random>
#include <thread>
#include <tuple>

#include "core/config.h"
#include "core/observation.h"
#include "learn/acer.h"
#include "learn/experience_replay.h"
#include "learn/rl_learner.h"
#include "learn/rl_policy.h"
#include "learn/step_size.h"
#include "tests/learn/point_mass.h"

using namespace bipedlab;

namespace {
Eigen::VectorXd randn(int n, std::mt19937_64& rng, double s = 1.0) {
  std::normal_distribution<double> n01;
  return Eigen::VectorXd::NullaryExpr(n, [&] { return s * n01(rng); });
}

GaussianActor small_actor(std::uint64_t seed, int S = 5, int A = 3) {
  Eigen::VectorXd lo = Eigen::VectorXd::LinSpaced(A, -1.0, -0.5);
  Eigen::VectorXd hi = Eigen::VectorXd::LinSpaced(A, 0.5, 2.0);
  Eigen::VectorXd sigma = Eigen::VectorXd::LinSpaced(A, 0.2, 0.4);
  Standardizer sc{Eigen::VectorXd::LinSpaced(S, -0.5, 0.5), Eigen::VectorXd::LinSpaced(S, 0.5, 2)};
  GaussianActor a(S, 7, lo, hi, sigma, sc);
  a.init(seed, 1.0);
  return a;
}

Critic small_critic(std::uint64_t seed, int S = 5) {
  Critic c(S, 9, Standardizer{Eigen::VectorXd::Zero(S), Eigen::VectorXd::Constant(S, 1.5)});
  c.init(seed, 1.0);
  return c;
}

// a chain of n samples from the actor (x_{t+1} = next x), stored densities = the actor's
ReplayBuffer chain(const GaussianActor& actor, int n, std::mt19937_64& rng, int capacity = 100) {
  ReplayBuffer db(capacity, actor.state_dim(), actor.action_dim());
  Eigen::VectorXd x = randn(actor.state_dim(), rng);
  for (int t = 0; t < n; ++t) {
    Transition tr;
    tr.x = x;
    const GaussianActor::Sample s = actor.sample(x, rng);
    tr.u = s.u;
    tr.log_density = s.log_density;
    tr.r = randn(1, rng)[0];
    tr.x_next = randn(actor.state_dim(), rng);
    x = tr.x_next;
    db.add(tr);
  }
  return db;
}

// ∇_θ ln π(u | x; θ) of the actor against central differences of step h, parameter by parameter
void expect_log_density_gradient_matches_fd(const GaussianActor& a, const Eigen::VectorXd& x,
                                            const Eigen::VectorXd& u, double h) {
  const Eigen::VectorXd g = a.grad_log_density(x, u);
  for (Eigen::Index i = 0; i < a.num_params(); ++i) {
    GaussianActor p = a, m = a;
    p.params()[i] += h;
    m.params()[i] -= h;
    const double fd = (p.log_density(x, u) - m.log_density(x, u)) / (2 * h);
    ASSERT_NEAR(g[i], fd, 1e-6 * std::max(1.0, std::abs(fd))) << "param " << i;
  }
}

// V of every stored state and x_next of the newest
Eigen::VectorXd values_of(const Critic& c, const ReplayBuffer& db, int i, int L) {
  Eigen::VectorXd V(L + 1);
  for (int k = 0; k < L; ++k) V[k] = c.value(db.at(i + k).x);
  V[L] = c.value(db.at(i + L - 1).x_next);
  return V;
}
}  // namespace

// ---- policy and critic ----

TEST(RlPolicy, LogDensityGradientEqualsFiniteDifferences) {
  std::mt19937_64 rng(11);
  GaussianActor a = small_actor(5);
  for (int trial = 0; trial < 3; ++trial) {
    const Eigen::VectorXd x = randn(5, rng), u = a.mean(x) + randn(3, rng, 0.3);
    ASSERT_NO_FATAL_FAILURE(expect_log_density_gradient_matches_fd(a, x, u, 1e-5));
  }
}

TEST(RlPolicy, CriticGradientEqualsFiniteDifferences) {
  std::mt19937_64 rng(12);
  Critic c = small_critic(6);
  const Eigen::VectorXd x = randn(5, rng);
  const Eigen::VectorXd g = c.grad_value(x);
  const double h = 1e-5;
  for (Eigen::Index i = 0; i < c.num_params(); ++i) {
    Critic p = c, m = c;
    p.params()[i] += h;
    m.params()[i] -= h;
    const double fd = (p.value(x) - m.value(x)) / (2 * h);
    ASSERT_NEAR(g[i], fd, 1e-7 * std::max(1.0, std::abs(fd))) << "param " << i;
  }
}

TEST(RlPolicy, AMaskedCriticIgnoresItsMaskedInputsAndRoundTrips) {
  std::mt19937_64 rng(14);
  Critic c = small_critic(7);
  Eigen::VectorXd mask(5);
  mask << 1, 0, 0, 1, 1;
  c.set_input_mask(mask);
  const Eigen::VectorXd x = randn(5, rng);
  Eigen::VectorXd x2 = x;
  x2[1] += 3.0;
  x2[2] -= 2.0;
  EXPECT_EQ(c.value(x2), c.value(x));
  x2[3] += 1.0;
  EXPECT_NE(c.value(x2), c.value(x));
  // the batch agrees with the single value; the gradient still matches finite differences
  Mlp::Workspace ws;
  Eigen::MatrixXd X(5, 2);
  X << x, x2;
  const Eigen::VectorXd V = c.values(X, ws);
  EXPECT_NEAR(V[1], c.value(x2), 1e-14);
  const Eigen::VectorXd g = c.grad_value(x2);
  for (Eigen::Index i = 0; i < c.num_params(); i += 7) {
    Critic p = c, m = c;
    p.params()[i] += 1e-5;
    m.params()[i] -= 1e-5;
    EXPECT_NEAR(g[i], (p.value(x2) - m.value(x2)) / 2e-5, 1e-7) << "param " << i;
  }
  const Critic b = Critic::from_config(ConfigNode::parse(c.to_json().dump(), "c.json"), 5);
  EXPECT_EQ((b.input_mask() - mask).norm(), 0.0);
  EXPECT_EQ(b.value(x2), c.value(x2));
  nlohmann::json bad = c.to_json();
  bad["input_mask"][1] = 2;
  EXPECT_THROW(Critic::from_config(ConfigNode::parse(bad.dump(), "c.json"), 5), ConfigError);
  EXPECT_THROW(c.set_input_mask(Eigen::VectorXd::Ones(4)), std::invalid_argument);
}

TEST(RlPolicy, FreshActorAddsZeroSamplesHaveTheirDensityAndBatchMatches) {
  std::mt19937_64 rng(13);
  GaussianActor a = small_actor(1);
  a.init(2, 0.0);  // output gain 0: μ ≡ 0 whatever a_min, a_max
  for (int t = 0; t < 5; ++t) EXPECT_LT(a.mean(randn(5, rng, 3.0)).norm(), 1e-12);
  a.init(2, 0.01);
  EXPECT_LT(a.mean(randn(5, rng)).norm(), 0.05);
  // the affine map: net output ±1 ↦ a_max / a_min
  GaussianActor b = small_actor(3);
  b.net().params().setZero();
  b.net().params().tail(3).setConstant(1.0);
  EXPECT_LT((b.mean(randn(5, rng)) - b.a_max()).norm(), 1e-12);
  b.net().params().tail(3).setConstant(-1.0);
  EXPECT_LT((b.mean(randn(5, rng)) - b.a_min()).norm(), 1e-12);
  // sample's density, the batch densities, σ per output
  a.init(4, 1.0);
  Eigen::MatrixXd X(5, 20), U(3, 20);
  Eigen::VectorXd ld(20);
  Eigen::MatrixXd Z(3, 20);
  for (int c = 0; c < 20; ++c) {
    X.col(c) = randn(5, rng);
    const auto s = a.sample(X.col(c), rng);
    U.col(c) = s.u;
    ld[c] = s.log_density;
    Z.col(c) = (s.u - s.mean).cwiseQuotient(a.sigma());
    EXPECT_NEAR(s.log_density, a.log_density(X.col(c), s.u), 1e-10);
  }
  Mlp::Workspace ws;
  EXPECT_LT((a.log_density_batch(X, U, ws) - ld).norm(), 1e-9);
  EXPECT_LT(std::abs(Z.mean()), 0.5);  // standardised noise
}

TEST(RlPolicy, JsonRoundTripAndShapeErrorsNameTheField) {
  GaussianActor a = small_actor(7);
  GaussianActor b =
      GaussianActor::from_config(ConfigNode::parse(a.to_json().dump(), "a.json"), 5, 3);
  EXPECT_EQ((a.params() - b.params()).norm(), 0.0);
  EXPECT_EQ((a.sigma() - b.sigma()).norm(), 0.0);
  try {
    GaussianActor::from_config(ConfigNode::parse(a.to_json().dump(), "a.json"), 6, 3);
    FAIL() << "state size not checked";
  } catch (const ConfigError& e) {
    EXPECT_NE(std::string(e.what()).find("a.json"), std::string::npos) << e.what();
    EXPECT_NE(std::string(e.what()).find("sizes"), std::string::npos) << e.what();
  }
  Critic c = small_critic(8);
  Critic d = Critic::from_config(ConfigNode::parse(c.to_json().dump(), "c.json"), 5);
  EXPECT_EQ((c.params() - d.params()).norm(), 0.0);
}

TEST(RlPolicy, ALinearMaskedActorHasExactGradientsIgnoresMaskedInputsAndRoundTrips) {
  // actor_hidden 0: μ = c + h ⊙ (W x̃ + b), the inputs held at their mean where the mask is 0
  std::mt19937_64 rng(21);
  Standardizer sc{Eigen::VectorXd::LinSpaced(6, -0.5, 0.5), Eigen::VectorXd::LinSpaced(6, 0.5, 2)};
  GaussianActor a(6, 0, Eigen::VectorXd::Constant(2, -1.0), Eigen::VectorXd::Constant(2, 1.0),
                  Eigen::VectorXd::Constant(2, 0.3), sc);
  Eigen::VectorXd mask(6);
  mask << 1, 0, 1, 0, 0, 1;
  a.set_input_mask(mask);
  a.init(3, 1.0);
  ASSERT_EQ(a.num_params(), 2 * 6 + 2);
  ASSERT_EQ(a.net().layers(), 1);
  const Eigen::VectorXd x = randn(6, rng), u = a.mean(x) + randn(2, rng, 0.3);
  // a masked feature does not change μ
  Eigen::VectorXd x2 = x;
  x2[1] += 5.0;
  x2[4] -= 3.0;
  EXPECT_LT((a.mean(x2) - a.mean(x)).norm(), 1e-14);
  x2[2] += 1.0;
  EXPECT_GT((a.mean(x2) - a.mean(x)).norm(), 1e-6);
  // the gradient against central differences; the masked inputs' weights get none
  ASSERT_NO_FATAL_FAILURE(expect_log_density_gradient_matches_fd(a, x, u, 1e-6));
  const Eigen::VectorXd g = a.grad_log_density(x, u);
  const auto W = a.net().weights(0);  // 2 × 6, the gradient's first 12 entries column-major
  for (int j = 0; j < 6; ++j)
    if (mask[j] == 0) {
      EXPECT_EQ(g.segment(2 * j, 2).norm(), 0.0) << "input " << j;
    }
  EXPECT_EQ(W.rows(), 2);
  // round trip keeps the mask and the shape; a mask of another value is refused naming it
  const nlohmann::json j = a.to_json();
  GaussianActor b = GaussianActor::from_config(ConfigNode::parse(j.dump(), "a.json"), 6, 2);
  EXPECT_EQ((b.input_mask() - mask).norm(), 0.0);
  EXPECT_LT((b.mean(x2) - a.mean(x2)).norm(), 1e-15);
  nlohmann::json bad = j;
  bad["input_mask"][0] = 0.5;
  try {
    GaussianActor::from_config(ConfigNode::parse(bad.dump(), "a.json"), 6, 2);
    FAIL() << "a mask of 0.5 was taken";
  } catch (const ConfigError& e) {
    EXPECT_NE(std::string(e.what()).find("input_mask"), std::string::npos) << e.what();
  }
  EXPECT_THROW(a.set_input_mask(Eigen::VectorXd::Ones(5)), std::invalid_argument);
}

// ---- the bounded mean (learn.learner.actor_output "tanh": μ = c + h ⊙ tanh(y), §5.4) ----

namespace {
// small_actor's interval (asymmetric) with a tanh output; `hidden` 0: a linear actor
GaussianActor tanh_actor(std::uint64_t seed, int hidden, double gain = 1.0) {
  GaussianActor a(5, hidden, Eigen::VectorXd::LinSpaced(3, -1.0, -0.5),
                  Eigen::VectorXd::LinSpaced(3, 0.5, 2.0), Eigen::VectorXd::LinSpaced(3, 0.2, 0.4),
                  Standardizer{Eigen::VectorXd::LinSpaced(5, -0.5, 0.5),
                               Eigen::VectorXd::LinSpaced(5, 0.5, 2)});
  a.set_output(ActorOutput::kTanh);
  a.init(seed, gain);
  return a;
}
}  // namespace

TEST(RlPolicy, ATanhActorsMeanStaysInItsIntervalForAnyWeights) {
  // random big weights (σ 30: most outputs saturate) and far states: μ never leaves
  // [a_min, a_max]; the same weights with a linear output do (so the check can fail)
  std::mt19937_64 rng(41);
  for (int hidden : {7, 0}) {
    GaussianActor a = tanh_actor(1, hidden);
    GaussianActor lin = a;
    lin.set_output(ActorOutput::kLinear);
    int outside_linear = 0;
    for (int trial = 0; trial < 200; ++trial) {
      a.params() = randn(int(a.num_params()), rng, 30.0);
      lin.params() = a.params();
      const Eigen::VectorXd x = randn(5, rng, 10.0);
      const Eigen::VectorXd mu = a.mean(x);
      ASSERT_TRUE(((mu.array() >= a.a_min().array()) && (mu.array() <= a.a_max().array())).all())
          << "hidden " << hidden << ", trial " << trial << ": " << mu.transpose();
      const GaussianActor::Sample s = a.sample(x, rng);  // the sampled mean is the same μ
      EXPECT_EQ((s.mean - mu).norm(), 0.0);
      const Eigen::VectorXd m2 = lin.mean(x);
      outside_linear +=
          ((m2.array() < lin.a_min().array()) || (m2.array() > lin.a_max().array())).any();
    }
    EXPECT_GT(outside_linear, 100) << "hidden " << hidden;
  }
}

TEST(RlPolicy, ATanhActorsGradientOfLnPiMatchesCentralDifferences) {
  // ∂μ/∂y = h ⊙ (1 − tanh² y): weights of σ 1 put outputs on the curve's bend (|y| ~ 1-3), where
  // a linear ∂μ/∂y would be off by up to 1/(1 − tanh² 3) ≈ 100×; independent and
  // state-dependent noise, an MLP and a linear actor
  std::mt19937_64 rng(43);
  for (int hidden : {7, 0})
    for (bool sde : {false, true}) {
      GaussianActor a = tanh_actor(3, hidden);
      a.set_state_dependent_noise(sde);
      for (int trial = 0; trial < 3; ++trial) {
        a.params() = randn(int(a.num_params()), rng, 1.0);
        const Eigen::VectorXd x = randn(5, rng), u = a.mean(x) + randn(3, rng, 0.3);
        ASSERT_NO_FATAL_FAILURE(expect_log_density_gradient_matches_fd(a, x, u, 1e-6))
            << "hidden " << hidden << ", sde " << sde;
      }
      // the batch's gradient (the replay step's) is the single one, with its weight
      Mlp::Workspace ws, scratch;
      std::normal_distribution<double> n01;
      const Eigen::MatrixXd X = Eigen::MatrixXd::NullaryExpr(5, 4, [&] { return n01(rng); });
      Eigen::MatrixXd U(3, 4);
      for (int c = 0; c < 4; ++c) U.col(c) = a.mean(X.col(c)) + randn(3, rng, 0.3);
      const Eigen::VectorXd lp = a.log_density_batch(X, U, ws);
      for (int c = 0; c < 4; ++c) EXPECT_NEAR(lp[c], a.log_density(X.col(c), U.col(c)), 1e-12);
      Eigen::VectorXd g = Eigen::VectorXd::Zero(a.num_params());
      a.add_grad_log_density(ws, 2, U.col(2), -0.5, g, scratch);
      EXPECT_LT((g + 0.5 * a.grad_log_density(X.col(2), U.col(2))).norm(), 1e-12 * (1 + g.norm()));
    }
}

TEST(RlPolicy, ATanhActorStartsAtItsInitialMeanAndRoundTripsItsOutput) {
  std::mt19937_64 rng(47);
  // output gain 0: μ ≡ 0 inside the asymmetric interval (the biases are atanh of it)
  GaussianActor a = tanh_actor(5, 7, 0.0);
  for (int t = 0; t < 5; ++t) EXPECT_LT(a.mean(randn(5, rng, 3.0)).norm(), 1e-12);
  Eigen::VectorXd m0(3);
  m0 << 0.4, -0.2, 1.9;
  a.init(6, 0.0, m0);
  EXPECT_LT((a.mean(randn(5, rng)) - m0).norm(), 1e-12);
  Eigen::VectorXd out = m0;
  out[2] = 2.0;  // a_max: tanh never reaches it
  EXPECT_THROW(a.init(6, 0.0, out), std::invalid_argument);
  // the file says "output": "tanh"; loaded, the same μ and gradient bit for bit
  a = tanh_actor(7, 7);
  a.params() = randn(int(a.num_params()), rng, 2.0);
  const nlohmann::json j = a.to_json();
  EXPECT_EQ(j.at("output"), "tanh");
  const GaussianActor b = GaussianActor::from_config(ConfigNode::parse(j.dump(), "a.json"), 5, 3);
  EXPECT_EQ(b.output(), ActorOutput::kTanh);
  const Eigen::VectorXd x = randn(5, rng), u = a.mean(x) + randn(3, rng, 0.3);
  EXPECT_EQ((b.mean(x) - a.mean(x)).norm(), 0.0);
  EXPECT_EQ((b.grad_log_density(x, u) - a.grad_log_density(x, u)).norm(), 0.0);
  // a linear actor's file has no "output" (the files of before read as they did)
  EXPECT_FALSE(small_actor(7).to_json().contains("output"));
  EXPECT_EQ(
      GaussianActor::from_config(ConfigNode::parse(small_actor(7).to_json().dump(), "a.json"), 5, 3)
          .output(),
      ActorOutput::kLinear);
  nlohmann::json bad = j;
  bad["output"] = "sigmoid";
  try {
    GaussianActor::from_config(ConfigNode::parse(bad.dump(), "a.json"), 5, 3);
    FAIL() << "output 'sigmoid' taken";
  } catch (const ConfigError& e) {
    EXPECT_NE(std::string(e.what()).find("output"), std::string::npos) << e.what();
  }
  EXPECT_THROW(parse_actor_output("relu"), std::invalid_argument);
}

TEST(RlPolicy, AWeightMaskedLinearActorHoldsItsMaskedWeightsAtZeroAndRoundTrips) {
  std::mt19937_64 rng(23);
  Standardizer sc{Eigen::VectorXd::LinSpaced(4, -0.5, 0.5), Eigen::VectorXd::LinSpaced(4, 0.5, 2)};
  GaussianActor a(4, 0, Eigen::VectorXd::Constant(2, -1.0), Eigen::VectorXd::Constant(2, 1.0),
                  Eigen::VectorXd::Constant(2, 0.3), sc);
  Eigen::MatrixXd m(2, 4);
  m << 1, 0, 1, 0,  //
      0, 1, 1, 0;
  a.init(4, 1.0);
  a.set_weight_mask(m);
  const auto W = a.net().weights(0);
  for (int k = 0; k < 2; ++k)
    for (int j = 0; j < 4; ++j) {
      if (m(k, j) == 0) {
        EXPECT_EQ(W(k, j), 0.0) << k << "," << j;
      } else {
        EXPECT_NE(W(k, j), 0.0) << k << "," << j;
      }
    }
  a.init(5, 1.0);  // a fresh init keeps the structure
  EXPECT_EQ((W.array() * (1.0 - m.array())).abs().sum(), 0.0);
  // input 3 reaches no output; input 0 reaches output 0 only
  const Eigen::VectorXd x = randn(4, rng), u = a.mean(x) + randn(2, rng, 0.3);
  Eigen::VectorXd x2 = x;
  x2[3] += 4.0;
  EXPECT_LT((a.mean(x2) - a.mean(x)).norm(), 1e-14);
  x2[0] += 1.0;
  EXPECT_NE(a.mean(x2)[0], a.mean(x)[0]);
  EXPECT_EQ(a.mean(x2)[1], a.mean(x)[1]);
  // the held weights get no gradient; the free ones get the finite differences'
  const Eigen::VectorXd g = a.grad_log_density(x, u);
  for (int k = 0; k < 2; ++k)
    for (int j = 0; j < 4; ++j)
      if (m(k, j) == 0) {
        EXPECT_EQ(g[j * 2 + k], 0.0) << k << "," << j;
      }
  const double h = 1e-6;
  for (Eigen::Index p = 0; p < a.num_params(); ++p) {
    if (g[p] == 0.0) continue;
    GaussianActor ap = a, am = a;
    ap.params()[p] += h;
    am.params()[p] -= h;
    EXPECT_NEAR(g[p], (ap.log_density(x, u) - am.log_density(x, u)) / (2 * h),
                1e-6 * (1 + std::abs(g[p])))
        << "parameter " << p;
  }
  // round trip; a non-zero held weight, a mask value other than 0/1 or an MLP is refused
  const nlohmann::json j = a.to_json();
  GaussianActor b = GaussianActor::from_config(ConfigNode::parse(j.dump(), "a.json"), 4, 2);
  EXPECT_EQ((b.weight_mask() - m).norm(), 0.0);
  EXPECT_EQ((b.mean(x2) - a.mean(x2)).norm(), 0.0);
  auto refused = [](const nlohmann::json& bad, const std::string& what) {
    try {
      GaussianActor::from_config(ConfigNode::parse(bad.dump(), "a.json"), 4, 2);
      ADD_FAILURE() << "taken: " << what;
    } catch (const ConfigError& e) {
      EXPECT_NE(std::string(e.what()).find("weight_mask"), std::string::npos) << e.what();
    }
  };
  nlohmann::json bad = j;
  bad["weight_mask"][0][1] = 0.5;
  refused(bad, "a mask of 0.5");
  bad = j;
  bad["weight_mask"][0][2] = 0;  // W(0, 2) is not 0
  refused(bad, "a non-zero held weight");
  bad = j;
  bad["weight_mask"].erase(1);
  refused(bad, "one row");
  EXPECT_THROW(a.set_weight_mask(Eigen::MatrixXd::Ones(4, 2)), std::invalid_argument);
  GaussianActor mlp(4, 3, Eigen::VectorXd::Constant(2, -1.0), Eigen::VectorXd::Constant(2, 1.0),
                    Eigen::VectorXd::Constant(2, 0.3), sc);
  EXPECT_THROW(mlp.set_weight_mask(m), std::invalid_argument);
}

TEST(RlPolicy, StateDependentNoiseHasTheMarginalItsDensityStatesAndExactGradients) {
  // gSDE: η_k = σ_k (Σ_j ε_kj x̃_j / √n_k + f ξ_k); given x, N(0, s_k(x)²) with
  // s_k² = σ_k² (Σ_j x̃_j² / n_k + f²) over the inputs output k sees
  std::mt19937_64 rng(31);
  GaussianActor a = small_actor(8);
  Eigen::VectorXd mask(5);
  mask << 1, 1, 0, 1, 1;
  a.set_input_mask(mask);
  a.set_state_dependent_noise(true);
  const Eigen::VectorXd x = randn(5, rng);
  const Eigen::VectorXd xs = a.scaler().apply(x).cwiseProduct(mask).cwiseMax(-3.0).cwiseMin(3.0);
  const Eigen::VectorXd s = a.noise_std(x);
  for (int k = 0; k < 3; ++k)
    EXPECT_NEAR(s[k],
                a.sigma()[k] * std::sqrt(xs.squaredNorm() / 4 +
                                         GaussianActor::kSdeFloor * GaussianActor::kSdeFloor),
                1e-12);
  // fresh ε per draw: the empirical spread is s(x), each draw's density the marginal's
  const Eigen::VectorXd mu = a.mean(x);
  Eigen::VectorXd m2 = Eigen::VectorXd::Zero(3);
  const int n = 20000;
  for (int i = 0; i < n; ++i) {
    const GaussianActor::Sample d = a.sample(x, rng);
    m2 += (d.u - mu).cwiseAbs2() / n;
    if (i < 5) {
      EXPECT_NEAR(d.log_density, a.log_density(x, d.u), 1e-10);
    }
  }
  for (int k = 0; k < 3; ++k) EXPECT_NEAR(std::sqrt(m2[k]) / s[k], 1.0, 0.03) << k;
  // a held ε: two draws at the same x differ by the floor's fresh ξ only, E|Δ/σ|² = 2f² per
  // output (a fresh ε: 2 (s/σ)², here ≥ 2 · 0.5)
  Eigen::MatrixXd eps(3, 5);
  for (Eigen::Index i = 0; i < eps.size(); ++i) eps.data()[i] = std::normal_distribution<>()(rng);
  const GaussianActor::Sample d1 = a.sample(x, eps, rng);
  double held = 0.0;
  for (int i = 0; i < 2000; ++i) {
    const GaussianActor::Sample p = a.sample(x, eps, rng), q = a.sample(x, eps, rng);
    held += (p.u - q.u).cwiseQuotient(a.sigma()).squaredNorm() / (3 * 2000);
  }
  const double f2 = GaussianActor::kSdeFloor * GaussianActor::kSdeFloor;
  EXPECT_NEAR(held, 2 * f2, 0.1 * 2 * f2);
  ASSERT_GT((s.cwiseQuotient(a.sigma())).minCoeff(), 0.5);
  EXPECT_NEAR(d1.log_density, a.log_density(x, d1.u), 1e-10);
  // ∇ ln π against finite differences (s does not depend on θ); the round trip keeps the noise
  const Eigen::VectorXd u = mu + randn(3, rng, 0.3);
  ASSERT_NO_FATAL_FAILURE(expect_log_density_gradient_matches_fd(a, x, u, 1e-5));
  Mlp::Workspace ws;
  Eigen::MatrixXd X(5, 2), U(3, 2);
  X << x, randn(5, rng);
  U << u, d1.u;
  const Eigen::VectorXd lp = a.log_density_batch(X, U, ws);
  EXPECT_NEAR(lp[0], a.log_density(x, u), 1e-10);
  EXPECT_NEAR(lp[1], a.log_density(X.col(1), d1.u), 1e-10);
  const nlohmann::json j = a.to_json();
  EXPECT_EQ(j["noise"], "state_dependent");
  const GaussianActor b = GaussianActor::from_config(ConfigNode::parse(j.dump(), "a.json"), 5, 3);
  EXPECT_TRUE(b.state_dependent_noise());
  EXPECT_EQ(b.log_density(x, u), a.log_density(x, u));
  nlohmann::json bad = j;
  bad["noise"] = "pink";
  EXPECT_THROW(GaussianActor::from_config(ConfigNode::parse(bad.dump(), "a.json"), 5, 3),
               ConfigError);
  // a feature far outside what the scaler saw: the noise's x̃ is clipped at ±3
  Eigen::VectorXd far = x;
  far[0] = a.scaler().mean[0] + 1e4 * a.scaler().scale[0];
  const Eigen::VectorXd zf = a.scaler().apply(far).cwiseProduct(mask).cwiseMax(-3.0).cwiseMin(3.0);
  EXPECT_NEAR(a.noise_std(far)[0], a.sigma()[0] * std::sqrt(zf.squaredNorm() / 4 + f2), 1e-12);
  GaussianActor plain = small_actor(8);
  EXPECT_THROW(plain.sample(x, eps, rng), std::logic_error);
  EXPECT_THROW(a.sample(x, Eigen::MatrixXd::Zero(3, 4), rng), std::invalid_argument);
}

TEST(Observation, TheHeadingTrackerTurnsTheVelocityIntoTheStartHeadingsFrame) {
  // a head pitched forward 20° (gravity in the IMU frame), turning left at 0.1 rad/s for 10 s
  // while walking 5 cm/s forward and 1 cm/s to its left
  const double p = 20 * M_PI / 180;
  const Eigen::Vector3d down(std::sin(p), 0, -std::cos(p));  // the head's x tilted down
  Observation o;
  o.gravity = 9.81 * down;
  o.ang_vel = -0.1 * down;  // about "up"
  const Eigen::Vector3d fwd = (Eigen::Vector3d::UnitX() - down * down.x()).normalized();
  o.lin_vel = 0.05 * fwd + 0.01 * Eigen::Vector3d::UnitY();
  EXPECT_NEAR(forward_speed(o), 0.05, 1e-12);
  EXPECT_NEAR(lateral_speed(o), 0.01, 1e-12);
  EXPECT_NEAR(yaw_rate(o), 0.1, 1e-12);
  HeadingTracker h;
  double v = 0.0;
  for (int k = 0; k < 1000; ++k) v = h.add(o, 0.01);
  EXPECT_NEAR(h.heading, 1.0, 1e-9);
  // after turning 1 rad left: forward now points 1 rad left of the start, left points behind
  EXPECT_NEAR(v, 0.05 * std::cos(1.0) - 0.01 * std::sin(1.0), 1e-9);
  h.reset();
  EXPECT_NEAR(h.add(o, 0.01), 0.05 * std::cos(0.001) - 0.01 * std::sin(0.001), 1e-12);
}

TEST(RlPolicy, TheOwnJointStructureConnectsEachOutputToItsJointsAndTheBodyFeatures) {
  const Eigen::MatrixXd m = own_joint_weight_mask({{10}, {8, 9}});
  ASSERT_EQ(m.rows(), 2);
  ASSERT_EQ(m.cols(), 47);
  // gravity, lin_vel, ang_vel (0..8) and touch (45, 46) reach every output
  for (int j : {0, 4, 8, 45, 46}) EXPECT_EQ(m.col(j).sum(), 2.0) << j;
  // q (9..26) and qdot (27..44): own joints only
  EXPECT_EQ(m.row(0).segment(9, 36).sum(), 2.0);
  EXPECT_EQ(m(0, 9 + 10), 1.0);
  EXPECT_EQ(m(0, 27 + 10), 1.0);
  EXPECT_EQ(m.row(1).segment(9, 36).sum(), 4.0);
  EXPECT_EQ(m(1, 27 + 8) + m(1, 27 + 9) + m(1, 9 + 8) + m(1, 9 + 9), 4.0);
  EXPECT_THROW(own_joint_weight_mask({{18}}), std::invalid_argument);
  // with the heading feature: a 48th column that reaches every output
  const Eigen::MatrixXd mh = own_joint_weight_mask({{10}, {8, 9}}, true);
  ASSERT_EQ(mh.cols(), 48);
  EXPECT_EQ((mh.leftCols(47) - m).norm(), 0.0);
  EXPECT_EQ(mh.col(47).sum(), 2.0);
}

TEST(Observation, TheLearnersStateAppendsTheTrackedHeadingAndItsGroupIsNamedOnlyWithIt) {
  Observation o;
  o.gravity = Eigen::Vector3d(0, 0, -9.81);
  o.ang_vel = Eigen::Vector3d(0, 0, 0.2);  // turning left at 0.2 rad/s
  o.qdot.setConstant(0.5);
  HeadingTracker h;
  for (int k = 0; k < 250; ++k) h.add(o, 0.01);
  ASSERT_EQ(learner_state_dim(false), 47);
  ASSERT_EQ(learner_state_dim(true), 48);
  const Eigen::VectorXd x = learner_state(o, nullptr), xh = learner_state(o, &h);
  ASSERT_EQ(x.size(), 47);
  ASSERT_EQ(xh.size(), 48);
  EXPECT_EQ((xh.head(47) - x).norm(), 0.0);
  EXPECT_EQ((x - state_vector(StateSet::kFull, o)).norm(), 0.0);
  EXPECT_NEAR(xh[47], 0.5, 1e-12);  // 2.5 s at 0.2 rad/s
  // the masks: "heading" is the 48th entry, and refused in a state without it
  const Eigen::VectorXd m = full_state_mask({"qdot", kHeadingGroup}, true);
  ASSERT_EQ(m.size(), 48);
  EXPECT_EQ(m.sum(), 19.0);
  EXPECT_EQ(m[47], 1.0);
  EXPECT_EQ(full_state_mask({"qdot"}, true)[47], 0.0);
  EXPECT_EQ(full_state_mask({"qdot"}).size(), 47);
  EXPECT_THROW(full_state_mask({"qdot", kHeadingGroup}), std::invalid_argument);
}

// ---- replay database ----

TEST(Replay, RingWrapsKeepingTheMostRecentSamples) {
  ReplayBuffer db(5, 2, 1);
  for (int t = 0; t < 12; ++t) {
    Transition tr;
    tr.x = Eigen::Vector2d(t, 0);
    tr.x_next = Eigen::Vector2d(t + 1, 0);
    tr.u = Eigen::VectorXd::Constant(1, t);
    tr.r = t;
    db.add(tr);
  }
  EXPECT_EQ(db.size(), 5);
  EXPECT_EQ(db.total_added(), 12);
  for (int i = 0; i < 5; ++i) EXPECT_EQ(db.at(i).r, 7 + i);
  EXPECT_EQ(db.discontinuities(), 0);
  // windows stop at the newest sample
  EXPECT_EQ(db.window_length(2, 10), 3);
  ReplayBuffer::Window w;
  db.window(3, 10, w);
  EXPECT_EQ(w.length, 2);
  EXPECT_EQ(w.X(0, 0), 10);
  EXPECT_EQ(w.X(0, 2), 12);  // x_next of the newest
  // uniform start over the stored samples
  std::mt19937_64 rng(1);
  std::vector<int> hist(5, 0);
  for (int k = 0; k < 5000; ++k) ++hist[std::size_t(db.draw_start(rng))];
  for (int h : hist) EXPECT_NEAR(h, 1000, 150);
  // a sample whose x is not its predecessor's x_next breaks the chain
  Transition tr = db.at(4);
  tr.x = Eigen::Vector2d(100, 0);
  db.add(tr);
  EXPECT_EQ(db.discontinuities(), 1);
  EXPECT_TRUE(db.ends_episode(3));
  EXPECT_THROW(db.add(Transition{}), std::invalid_argument);
}

// ---- D ----

TEST(Acer, MonteCarloMeanOfDMatchesClosedFormWithPiEqualMu) {
  std::mt19937_64 rng(21);
  const GaussianActor a = small_actor(3);
  const Critic c = small_critic(4);
  const ReplayBuffer db = chain(a, 12, rng);  // the stored densities are the actor's: ρ ≡ 1
  AcerConfig cfg;
  cfg.gamma = 0.9;
  cfg.lambda = 0.8;
  Acer acer(cfg);
  for (int i : {0, 6}) {
    const int Lmax = db.size() - i;  // cut at the newest sample
    const Eigen::VectorXd V = values_of(c, db, i, Lmax);
    double closed = 0.0;
    for (int k = 0; k < Lmax; ++k) {
      const double d = db.at(i + k).r + cfg.gamma * V[k + 1] - V[k];  // eq. 2.12
      closed += std::pow(cfg.gamma * cfg.lambda, k) * d;
    }
    const int n = 40000;
    double sum = 0.0, sum2 = 0.0;
    ReplayBuffer::Window w;
    for (int t = 0; t < n; ++t) {
      db.window(i, acer.draw_K(rng), w);
      const double D = acer.estimate_D(a, c, w);
      sum += D;
      sum2 += D * D;
    }
    const double mean = sum / n, se = std::sqrt((sum2 / n - mean * mean) / n);
    EXPECT_NEAR(mean, closed, 4 * se + 1e-9) << "start " << i << " (se " << se << ")";
    // K = 0 is plain TD(0)
    db.window(i, 0, w);
    EXPECT_NEAR(acer.estimate_D(a, c, w), db.at(i).r + cfg.gamma * V[1] - V[0], 1e-12);
  }
}

TEST(Acer, ImportanceWeightsAreTruncatedAtB) {
  std::mt19937_64 rng(22);
  const GaussianActor a = small_actor(3);
  const Critic c = small_critic(4);
  ReplayBuffer base = chain(a, 6, rng);
  AcerConfig cfg;
  cfg.gamma = 0.95;
  cfg.b = 3.0;
  Acer acer(cfg);
  for (double shift : {+0.5, -0.5, +5.0}) {  // ln ρ_j = −shift for every j (stored shifted)
    ReplayBuffer db(100, 5, 3);
    for (int t = 0; t < base.size(); ++t) {
      Transition tr = base.at(t);
      tr.log_density = a.log_density(tr.x, tr.u) + shift;
      db.add(tr);
    }
    ReplayBuffer::Window w;
    db.window(0, 5, w);
    ASSERT_EQ(w.length, 6);
    const Eigen::VectorXd V = values_of(c, db, 0, 6);
    double expect = 0.0;
    for (int k = 0; k < 6; ++k) {
      const double d = db.at(k).r + cfg.gamma * V[k + 1] - V[k];
      const double w_k = std::min(std::exp(-shift * (k + 1)), cfg.b);  // min(Π ρ, b)
      expect += std::pow(cfg.gamma, k) * d * w_k;
    }
    EXPECT_NEAR(acer.estimate_D(a, c, w), expect, 1e-9) << "shift " << shift;
  }
}

TEST(Acer, WindowsStopAtEpisodeEnds) {
  std::mt19937_64 rng(23);
  const GaussianActor a = small_actor(3);
  const Critic c = small_critic(4);
  AcerConfig cfg;
  cfg.gamma = 0.9;
  Acer acer(cfg);
  for (bool terminal : {true, false}) {
    ReplayBuffer base = chain(a, 10, rng);
    ReplayBuffer db(100, 5, 3);
    for (int t = 0; t < 10; ++t) {
      Transition tr = base.at(t);
      if (t == 4) (terminal ? tr.terminal : tr.time_limit) = true;  // episode 0..4, then 5..9
      db.add(tr);
    }
    EXPECT_EQ(db.window_length(1, 100), 4);
    EXPECT_EQ(db.window_length(4, 100), 1);
    EXPECT_EQ(db.window_length(5, 100), 5);
    EXPECT_EQ(db.window_length(1, 2), 3);
    ReplayBuffer::Window w;
    db.window(2, 100, w);
    ASSERT_EQ(w.length, 3);
    EXPECT_EQ(w.last_terminal, terminal);
    const Eigen::VectorXd V = values_of(c, db, 2, 3);  // V[3] = V(x_next of sample 4)
    double expect = 0.0;
    for (int k = 0; k < 3; ++k) {
      const double next = (k == 2 && terminal) ? 0.0 : V[k + 1];  // terminal: V = 0
      expect += std::pow(cfg.gamma, k) * (db.at(2 + k).r + cfg.gamma * next - V[k]);
    }
    EXPECT_NEAR(acer.estimate_D(a, c, w), expect, 1e-10) << (terminal ? "terminal" : "limit");
  }
}

TEST(Acer, StepMovesAlongDTimesTheGradients) {
  std::mt19937_64 rng(24);
  GaussianActor a = small_actor(3);
  Critic c = small_critic(4);
  const ReplayBuffer db = chain(a, 8, rng);
  Acer acer;
  ConstantStep sa(1e-3), sc(1e-2);
  const GaussianActor a0 = a;
  const Critic c0 = c;
  const ReplayStepInfo info = acer.step_at(a, c, db, 2, 3, sa, sc);
  EXPECT_EQ(info.length, 4);
  const Transition s = db.at(2);
  EXPECT_LT((a.params() - (a0.params() + 1e-3 * info.D * a0.grad_log_density(s.x, s.u))).norm(),
            1e-12);
  EXPECT_LT((c.params() - (c0.params() + 1e-2 * info.D * c0.grad_value(s.x))).norm(), 1e-12);
  // the fixed-point estimator recomputes the gradient at the window's start: at the start
  // parameters themselves it equals the step's gradient
  GaussianActor a1 = a0;
  Critic c1 = c0;
  acer.step_at(a1, c1, db, 2, 3, sa, sc);
  const Eigen::VectorXd g = acer.actor_gradient();
  struct Probe : StepSize {
    Eigen::VectorXd at;
    void step(Eigen::Ref<Eigen::VectorXd>, const Eigen::VectorXd&, const GradientAt& f) override {
      f(start, at);
    }
    Eigen::VectorXd start;
    double rate() const override { return 0; }
    const char* method() const override { return "probe"; }
    nlohmann::json state_json() const override { return {}; }
    void load_state(const ConfigNode&, Eigen::Index) override {}
  } probe;
  probe.start = a0.params();
  GaussianActor a2 = a0;
  Critic c2 = c0;
  acer.step_at(a2, c2, db, 2, 3, probe, sc);
  const Eigen::VectorXd g0 = acer.actor_gradient();
  EXPECT_LT((probe.at - g0).norm(), 1e-12 * (1 + g0.norm()));
  (void)g;
}

// ---- learning a toy task ----

namespace {
using test::evaluate;
using test::PointMass;
using test::toy_scaler;
using test::train;

LearnerConfig toy_config(std::uint64_t seed) {
  LearnerConfig cfg;
  cfg.state_dim = 1;
  cfg.action_dim = 1;
  cfg.actor_hidden = 16;
  cfg.critic_hidden = 32;
  cfg.a_min = Eigen::VectorXd::Constant(1, -3.0);
  cfg.a_max = Eigen::VectorXd::Constant(1, 3.0);
  cfg.sigma = Eigen::VectorXd::Constant(1, 0.4);
  cfg.replay_capacity = 2000;
  cfg.acer.gamma = 0.9;
  cfg.ramp = 1.0;
  cfg.cap = 10.0;
  cfg.actor_step.rate = 1e-3;
  cfg.critic_step.rate = 1e-2;
  cfg.seed = seed;
  return cfg;
}
}  // namespace

TEST(Learner, ActorCriticWithReplayImprovesAToyControlTask) {
  for (const char* method : {"fixed_point", "adam"}) {
    LearnerConfig cfg = toy_config(5);
    cfg.actor_step.method = cfg.critic_step.method = method;
    Learner l(cfg, toy_scaler());
    const double before = evaluate(l);
    const double after = train(l, 300, 9);
    const Learner::Stats s = l.stats();
    std::printf("toy task (%s): return %.3f -> %.3f, %lld replay steps, rates %.3g %.3g\n", method,
                before, after, s.replay_steps, s.actor_rate, s.critic_rate);
    EXPECT_FALSE(s.diverged) << s.message;
    // the initial policy (u ≈ 0) scores ≈ −8; the optimum ≈ −0.4 (clip at ±3 per step)
    EXPECT_LT(before, -6.0);
    EXPECT_GT(after, before + 0.6 * (0.0 - before)) << method;
  }
}

TEST(Learner, SetActorParamsPutsAnEarlierActorBackForActingAndLearning) {
  // the experiment's rollback: a trained learner given back its fresh actor's weights acts and
  // scores as the fresh one did, and learns on from there
  LearnerConfig cfg = toy_config(5);
  Learner l(cfg, toy_scaler());
  const Eigen::VectorXd fresh = l.actor().params();
  const double before = evaluate(l);
  const double trained = train(l, 300, 9);
  ASSERT_GT(trained, before + 1.0);
  l.set_actor_params(fresh);
  EXPECT_EQ(l.actor().params(), fresh);
  EXPECT_DOUBLE_EQ(evaluate(l), before);  // the acting snapshot follows
  EXPECT_GT(train(l, 300, 11), before + 1.0);
  // a wrong size or a non-finite weight is refused and changes nothing
  const Eigen::VectorXd now = l.actor().params();
  EXPECT_THROW(l.set_actor_params(Eigen::VectorXd::Zero(now.size() + 1)), std::invalid_argument);
  Eigen::VectorXd bad = now;
  bad[0] = std::nan("");
  EXPECT_THROW(l.set_actor_params(bad), std::invalid_argument);
  EXPECT_EQ(l.actor().params(), now);
}

TEST(Learner, AStructuredLinearActorLearnsWithItsHeldWeightsAtZero) {
  // two independent point masses; output k sees only mass k (a diagonal weight mask); with
  // independent and with state-dependent noise (held 5 acts)
  for (const int sde : {0, 5}) {
    LearnerConfig cfg = toy_config(5);
    cfg.sde_period = sde;
    cfg.state_dim = cfg.action_dim = 2;
    cfg.actor_hidden = 0;
    cfg.a_min = Eigen::VectorXd::Constant(2, -3.0);
    cfg.a_max = Eigen::VectorXd::Constant(2, 3.0);
    cfg.sigma = Eigen::VectorXd::Constant(2, 0.4);
    cfg.actor_weight_mask = Eigen::MatrixXd::Identity(2, 2);
    cfg.actor_step.method = cfg.critic_step.method = "adam";
    const Standardizer sc{Eigen::VectorXd::Zero(2), Eigen::VectorXd::Constant(2, 0.9)};
    Learner l(cfg, sc);
    auto evaluate2 = [&] {
      double total = 0.0;
      for (int s = 0; s < 11; ++s) {
        PointMass a, b;
        a.p = -1.5 + 0.3 * s;
        b.p = 1.5 - 0.3 * s;
        for (int t = 0; t < PointMass::kSteps; ++t) {
          const Eigen::VectorXd mu = l.mean_action(Eigen::Vector2d(a.p, b.p));
          total += a.step(mu[0]) + b.step(mu[1]);
        }
      }
      return total / 11;
    };
    const double before = evaluate2();
    std::mt19937_64 rng(9);
    std::uniform_real_distribution<double> start(-1.5, 1.5);
    for (int e = 0; e < 300; ++e) {
      PointMass a, b;
      a.p = start(rng);
      b.p = start(rng);
      for (int t = 0; t < PointMass::kSteps; ++t) {
        const Eigen::VectorXd x = Eigen::Vector2d(a.p, b.p);
        const Learner::Action act = l.act(x);
        Transition tr;
        tr.x = x;
        tr.u = act.u;
        tr.log_density = act.log_density;
        tr.r = a.step(act.u[0]) + b.step(act.u[1]);
        tr.x_next = Eigen::Vector2d(a.p, b.p);
        tr.time_limit = t + 1 == PointMass::kSteps;
        l.register_sample(tr);
        l.run_pending();
      }
    }
    const double after = evaluate2();
    std::printf("structured toy task (sde_period %d): return %.3f -> %.3f\n", sde, before, after);
    EXPECT_FALSE(l.stats().diverged) << l.stats().message;
    const GaussianActor actor = l.actor();
    const Eigen::MatrixXd W = actor.net().weights(0);
    EXPECT_EQ(W(0, 1), 0.0);  // held through every replay step
    EXPECT_EQ(W(1, 0), 0.0);
    EXPECT_LT(W(0, 0), 0.0);  // each output drives its own mass to the origin
    EXPECT_LT(W(1, 1), 0.0);
    EXPECT_GT(after, before + 0.6 * (0.0 - before)) << "sde_period " << sde;
    cfg.actor_hidden = 4;  // a weight mask on an MLP actor is refused
    EXPECT_THROW(Learner(cfg, sc), std::invalid_argument);
  }
}

TEST(Learner, StateDependentNoiseHoldsItsDrawForSdePeriodActs) {
  // at a fixed state, two acts within one held ε differ by the floor's fresh ξ only; across a
  // new draw by the whole noise
  LearnerConfig cfg = toy_config(4);
  cfg.sde_period = 4;
  Learner l(cfg, toy_scaler());
  const Eigen::VectorXd x = Eigen::VectorXd::Constant(1, 1.8);  // x̃ = 2: s ≈ 2σ
  double within = 0, across = 0;
  int nw = 0, na = 0;
  Eigen::VectorXd prev;
  for (int t = 0; t < 4000; ++t) {
    const Learner::Action a = l.act(x);
    if (t > 0) {
      const double d2 = (a.u - prev).squaredNorm();
      if (t % 4 == 0) {
        across += d2, ++na;
      } else {
        within += d2, ++nw;
      }
    }
    prev = a.u;
  }
  const double f = GaussianActor::kSdeFloor, sigma = 0.4;
  EXPECT_NEAR(within / nw, 2 * sigma * sigma * f * f, 0.1 * 2 * sigma * sigma * f * f);
  EXPECT_NEAR(across / na, 2 * sigma * sigma * (4 + f * f), 0.1 * 2 * sigma * sigma * (4 + f * f));
  cfg.noise_correlation = 0.5;  // the two do not combine
  EXPECT_THROW(Learner(cfg, toy_scaler()), std::invalid_argument);
}

TEST(Learner, LockstepIsDeterministicForASeed) {
  auto run = [](std::uint64_t seed) {
    Learner l(toy_config(seed), toy_scaler());
    train(l, 20, 3);
    return std::make_pair(l.actor().params(), l.critic().params());
  };
  const auto a = run(1), b = run(1), c = run(2);
  EXPECT_EQ((a.first - b.first).norm(), 0.0);
  EXPECT_EQ((a.second - b.second).norm(), 0.0);
  EXPECT_GT((a.first - c.first).norm(), 0.0);
}

TEST(Learner, OverlapPerformsTheSameReplayStepsOnItsWorkerAsRunPendingAtTheSamePoint) {
  // the experiment's learn.learner.overlap: a learner step's replay steps run on the worker
  // while the robot walks the next step. Against run_pending() called at the same point of the
  // loop (after act, before the step), the weights must be equal bit for bit; the worker must
  // have done them all, and the loop misused must be refused
  auto run = [](bool overlap, std::vector<int>* batches) {
    LearnerConfig cfg = toy_config(4);
    cfg.actor_step.method = cfg.critic_step.method = "adam";
    Learner l(cfg, toy_scaler());
    std::mt19937_64 rng(11);
    std::uniform_real_distribution<double> start(-1.5, 1.5);
    for (int e = 0; e < 40; ++e) {
      PointMass m;
      m.p = start(rng);
      for (int t = 0; t < PointMass::kSteps; ++t) {
        const Eigen::VectorXd x = m.state();
        const Learner::Action a = l.act(x);
        if (overlap)
          l.begin_pending();
        else
          l.run_pending();
        Transition tr{x, a.u, a.log_density, m.step(a.u[0]), m.state(), false, false};
        tr.time_limit = t + 1 == PointMass::kSteps;
        if (overlap) batches->push_back(l.finish_pending());
        l.register_sample(tr);
        if (tr.time_limit) l.run_pending();  // nothing pending across an episode's end
      }
    }
    return std::make_tuple(l.actor().params(), l.critic().params(), l.stats());
  };
  std::vector<int> batches;
  const auto [serial_actor, serial_critic, serial] = run(false, nullptr);
  const auto [ov_actor, ov_critic, ov] = run(true, &batches);
  EXPECT_EQ((serial_actor - ov_actor).norm(), 0.0);
  EXPECT_EQ((serial_critic - ov_critic).norm(), 0.0);
  EXPECT_GT(serial.replay_steps, 3000);
  EXPECT_EQ(ov.replay_steps, serial.replay_steps);
  EXPECT_EQ(ov.pending, serial.pending);
  // the worker's batches plus the episodes' last steps are all the replay steps
  const long long on_worker = std::accumulate(batches.begin(), batches.end(), 0LL);
  EXPECT_GT(on_worker, ov.replay_steps / 2);
  EXPECT_LT(on_worker, ov.replay_steps);

  Learner l(toy_config(4), toy_scaler());
  PointMass m;
  const Learner::Action a = l.act(m.state());
  Transition tr{m.state(), a.u, a.log_density, m.step(a.u[0]), m.state(), false, false};
  l.register_sample(tr);
  l.begin_pending();
  EXPECT_TRUE(l.batch_running());
  EXPECT_THROW(l.begin_pending(), std::logic_error);
  EXPECT_THROW(l.register_sample(tr), std::logic_error);  // the batch's database is fixed
  EXPECT_EQ(l.finish_pending(), 1);                       // v(1) = min(1·1, 10) = 1
  EXPECT_FALSE(l.batch_running());
  EXPECT_EQ(l.finish_pending(), 0);  // no batch: nothing to wait for
  EXPECT_EQ(l.stats().control_steps, 1);
  l.start();
  EXPECT_THROW(l.begin_pending(), std::logic_error);
  l.stop();
}

TEST(Learner, ThreadedModePerformsPendingStepsAndStopsCleanly) {
  LearnerConfig cfg = toy_config(3);
  cfg.ramp = 5.0;
  cfg.cap = 5.0;
  cfg.max_backlog = 1e6;  // nothing dropped: every pending step must get done
  Learner l(cfg, toy_scaler());
  l.start();
  EXPECT_TRUE(l.running());
  EXPECT_THROW(l.run_pending(), std::logic_error);
  PointMass m;
  m.p = 1.0;
  for (int t = 0; t < 200; ++t) {
    const Eigen::VectorXd x = m.state();
    const Learner::Action a = l.act(x);
    Transition tr{x, a.u, a.log_density, m.step(a.u[0]), m.state(), false, false};
    if (t % 10 == 9) {
      tr.time_limit = true;
      l.register_sample(tr);
      m.p = 1.0;
    } else {
      l.register_sample(tr);
    }
  }
  // all 1000 pending steps get done
  for (int k = 0; k < 500 && l.stats().pending >= 1.0; ++k)
    std::this_thread::sleep_for(std::chrono::milliseconds(2));
  l.stop();
  EXPECT_FALSE(l.running());
  const Learner::Stats s = l.stats();
  EXPECT_EQ(s.control_steps, 200);
  EXPECT_EQ(s.replay_steps, 1000);
  EXPECT_EQ(s.dropped, 0.0);
  EXPECT_NEAR(s.steps_per_control_step, 5.0, 0.01);
  EXPECT_FALSE(s.diverged);
  // restart and stop again; stop twice is harmless
  l.start();
  l.stop();
  l.stop();
}

TEST(Learner, DivergenceStopsWithAMessageAndKeepsTheLastGoodParameters) {
  // a NaN reward
  {
    Learner l(toy_config(1), toy_scaler());
    train(l, 2, 1);
    const Eigen::VectorXd good = l.actor().params();
    Transition tr{Eigen::VectorXd::Zero(1),
                  Eigen::VectorXd::Zero(1),
                  0.0,
                  NAN,
                  Eigen::VectorXd::Zero(1),
                  false,
                  false};
    l.register_sample(tr);
    EXPECT_TRUE(l.diverged());
    EXPECT_NE(l.stats().message.find("reward"), std::string::npos) << l.stats().message;
    EXPECT_EQ(l.run_pending(), 0);
    EXPECT_EQ((l.actor().params() - good).norm(), 0.0);
  }
  // an absurd constant rate blows the weights up
  {
    LearnerConfig cfg = toy_config(1);
    cfg.actor_step.method = cfg.critic_step.method = "constant";
    cfg.critic_step.rate = 1e150;
    cfg.backup_every = 1;
    Learner l(cfg, toy_scaler());
    train(l, 5, 1);
    const Learner::Stats s = l.stats();
    EXPECT_TRUE(s.diverged);
    EXPECT_FALSE(s.message.empty());
    EXPECT_TRUE(l.actor().params().allFinite());
    EXPECT_TRUE(l.critic().params().allFinite());
    EXPECT_TRUE(l.act(Eigen::VectorXd::Zero(1)).u.allFinite());
  }
}

TEST(ParameterAverage, TheRunningMeanThenAnExponentialAverageAndBadInputRefused) {
  // learn.average_episodes' average (the experiment's test of it walks the averaged actor)
  ParameterAverage p(2);
  p.add(Eigen::Vector2d(1, 0));
  p.add(Eigen::Vector2d(3, 0));
  EXPECT_EQ(p.mean(), Eigen::Vector2d(2, 0));  // (1 + 3) / 2
  p.add(Eigen::Vector2d(4, 2));
  EXPECT_EQ(p.mean(), Eigen::Vector2d(3, 1));  // 2 + (4 − 2)/2
  p.reset(Eigen::Vector2d(7, 7));
  EXPECT_EQ(p.count(), 1);
  EXPECT_EQ(p.mean(), Eigen::Vector2d(7, 7));
  EXPECT_THROW(p.add(Eigen::Vector3d(1, 2, 3)), std::invalid_argument);
  EXPECT_THROW(p.add(Eigen::Vector2d(1, std::nan(""))), std::invalid_argument);
  EXPECT_THROW(ParameterAverage(0), std::invalid_argument);
  const nlohmann::json stored = p.to_json();
  EXPECT_EQ(ParameterAverage::from_config(ConfigNode::parse(stored.dump(), "a.json"), 2, 2).mean(),
            p.mean());
  EXPECT_THROW(ParameterAverage::from_config(ConfigNode::parse(stored.dump(), "a.json"), 3, 2),
               ConfigError);  // another window
  EXPECT_THROW(ParameterAverage::from_config(ConfigNode::parse(stored.dump(), "a.json"), 2, 5),
               ConfigError);  // another size
}

TEST(Learner, SaveLoadRoundTripAndShapeChecks) {
  Learner a(toy_config(4), toy_scaler());
  train(a, 10, 2);
  const std::string text = a.to_json().dump();
  Learner b(toy_config(99), toy_scaler());
  b.load(ConfigNode::parse(text, "learner.json"));
  EXPECT_EQ((a.actor().params() - b.actor().params()).norm(), 0.0);
  EXPECT_EQ((a.critic().params() - b.critic().params()).norm(), 0.0);
  EXPECT_EQ(a.stats().actor_rate, b.stats().actor_rate);
  EXPECT_EQ(a.stats().replay_steps, b.stats().replay_steps);
  const Eigen::VectorXd x = Eigen::VectorXd::Constant(1, 0.7);
  EXPECT_EQ((a.mean_action(x) - b.mean_action(x)).norm(), 0.0);
  // another network size: the error names the file and the field
  LearnerConfig other = toy_config(4);
  other.actor_hidden = 17;
  other.state_dim = 2;
  Learner c(other, Standardizer::identity(2));
  try {
    c.load(ConfigNode::parse(text, "learner.json"));
    FAIL() << "shape not checked";
  } catch (const ConfigError& e) {
    const std::string w = e.what();
    EXPECT_NE(w.find("learner.json"), std::string::npos) << w;
    EXPECT_NE(w.find("actor"), std::string::npos) << w;
  }
  nlohmann::json bad = nlohmann::json::parse(text);
  bad["version"] = 2;
  EXPECT_THROW(b.load(ConfigNode::parse(bad.dump(), "learner.json")), ConfigError);
}

TEST(Learner, ATanhActorLearnsTheToyTaskAndItsFileNeedsTheSameOutput) {
  // learn.learner.actor_output "tanh": μ ∈ [−3, 3] however the weights go; the toy task is still
  // learned with both step-size methods, and a saved learner loads only into a tanh config
  for (const char* method : {"fixed_point", "adam"}) {
    LearnerConfig cfg = LearnerConfig::from_config(
        ConfigNode::parse(R"({"actor_output": "tanh"})", "e.json"), toy_config(5));
    ASSERT_EQ(cfg.actor_output, "tanh");
    cfg.actor_step.method = cfg.critic_step.method = method;
    Learner l(cfg, toy_scaler());
    EXPECT_EQ(l.actor().output(), ActorOutput::kTanh);
    const double before = evaluate(l);
    const double after = train(l, 300, 9);
    const Learner::Stats s = l.stats();
    std::printf("toy task, tanh actor (%s): return %.3f -> %.3f, rates %.3g %.3g\n", method, before,
                after, s.actor_rate, s.critic_rate);
    EXPECT_FALSE(s.diverged) << s.message;
    EXPECT_LT(before, -6.0);
    EXPECT_GT(after, before + 0.6 * (0.0 - before)) << method;
    const std::string text = l.to_json().dump();
    Learner b(cfg, toy_scaler());
    b.load(ConfigNode::parse(text, "learner.json"));
    const Eigen::VectorXd x = Eigen::VectorXd::Constant(1, 1.3);
    EXPECT_EQ((b.mean_action(x) - l.mean_action(x)).norm(), 0.0);
    EXPECT_EQ(b.config().to_json().at("actor_output"), "tanh");
    Learner lin(toy_config(5), toy_scaler());
    try {
      lin.load(ConfigNode::parse(text, "learner.json"));
      FAIL() << "a tanh actor loaded into a linear config";
    } catch (const ConfigError& e) {
      const std::string w = e.what();
      EXPECT_NE(w.find("learner.json"), std::string::npos) << w;
      EXPECT_NE(w.find("actor_output"), std::string::npos) << w;
    }
  }
}

TEST(Learner, ConfigRefusesImpossibleValuesNamingTheKey) {
  for (const char* text :
       {R"({"gamma": 1.0})", R"({"lambda": 1})", R"({"b": 1.0})", R"({"replay_capacity": 0})",
        R"({"gama": 0.9})", R"({"noise_correlation": 1.0})", R"({"noise_correlation": "x"})",
        R"({"critic_output_gain": -1})", R"({"k_min": -1})", R"({"actor_output": "relu"})"}) {
    try {
      LearnerConfig::from_config(ConfigNode::parse(text, "exp.json"));
      FAIL() << text;
    } catch (const ConfigError& e) {
      const std::string key = nlohmann::json::parse(text).begin().key();
      EXPECT_NE(std::string(e.what()).find(key), std::string::npos) << e.what();
    }
  }
  const LearnerConfig c = LearnerConfig::from_config(
      ConfigNode::parse(R"({"ramp": 0.5, "cap": 4, "actor_step": {"method": "adam"}})", "e.json"));
  EXPECT_EQ(c.ramp, 0.5);
  EXPECT_EQ(c.cap, 4.0);
  EXPECT_EQ(c.actor_step.method, "adam");
}

TEST(Learner, CorrelatedNoiseKeepsItsMarginalAndTheStoredDensity) {
  LearnerConfig cfg = toy_config(7);
  cfg.noise_correlation = 0.8;
  Learner l(cfg, toy_scaler());
  const GaussianActor actor = l.actor();
  const Eigen::VectorXd x = Eigen::VectorXd::Constant(1, 0.3);
  const double mu = actor.mean(x)[0], sigma = cfg.sigma[0];
  // chains of 50 acts, restarted by reset_noise: lag-1 correlation ≈ c inside a chain, none
  // across a restart; the marginal stays N(μ, σ²); the density returned is ln π(u|x) (eq. 2.4)
  double s1 = 0, s2 = 0, lag = 0, across = 0;
  int n = 0, nl = 0, na = 0;
  double prev = 0, last_of_chain = 0;
  for (int chain = 0; chain < 400; ++chain) {
    l.reset_noise();
    for (int t = 0; t < 50; ++t) {
      const Learner::Action a = l.act(x);
      const double z = (a.u[0] - mu) / sigma;
      ASSERT_NEAR(a.log_density, actor.log_density(x, a.u), 1e-9);
      s1 += z;
      s2 += z * z;
      ++n;
      if (t > 0) lag += z * prev, ++nl;
      if (t == 0 && chain > 0) across += z * last_of_chain, ++na;
      prev = z;
    }
    last_of_chain = prev;
  }
  EXPECT_NEAR(s1 / n, 0.0, 0.1);
  EXPECT_NEAR(s2 / n, 1.0, 0.08);
  EXPECT_NEAR(lag / nl, 0.8, 0.05);
  EXPECT_NEAR(across / na, 0.0, 0.15);
}

TEST(Learner, AFlatFreshCriticHasNoValueAndNoSlope) {
  LearnerConfig cfg = toy_config(2);
  cfg.critic_output_gain = 0.0;
  Learner flat(cfg, toy_scaler());
  cfg.critic_output_gain = 1.0;
  Learner random(cfg, toy_scaler());
  double spread = 0.0;
  for (double x : {-1.0, 0.0, 0.5, 2.0}) {
    const Eigen::VectorXd v = Eigen::VectorXd::Constant(1, x);
    EXPECT_EQ(flat.critic().value(v), 0.0);
    spread += std::abs(random.critic().value(v) - random.critic().value(-v));
  }
  EXPECT_GT(spread, 1e-3);  // the default critic starts with a slope
}

TEST(Acer, KMinShiftsTheWindowLength) {
  AcerConfig c;
  c.lambda = 0.8;
  c.k_min = 7;
  const Acer acer(c);
  std::mt19937_64 rng(3);
  double sum = 0.0;
  int least = 1 << 30;
  for (int i = 0; i < 20000; ++i) {
    const int K = acer.draw_K(rng);
    least = std::min(least, K);
    sum += K;
  }
  EXPECT_EQ(least, 7);
  EXPECT_NEAR(sum / 20000, 7 + 0.8 / 0.2, 0.1);  // k_min + E[geometric] = k_min + λ/(1 − λ)
  EXPECT_EQ(AcerConfig::from_config(ConfigNode::parse(R"({"k_min": 3})", "a.json")).k_min, 3);
}
