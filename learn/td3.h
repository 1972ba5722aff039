// td3: a second learner behind the Learner's interface (ours, not in the thesis; the issue's
// "second learner ... with the same replay buffer"): twin delayed deep deterministic policy
// gradient (Fujimoto, van Hoof & Meger 2018) on the same replay database, the same actor
// (GaussianActor's mean μ is the deterministic policy; act() still explores with its noise) and
// the same step-size rules (Adam or constant) as the actor-critic with experience replay.
// A replay step draws a minibatch of B single samples and
//   ã   = clip(μ'(x') + clip(ε, ±c·h), a_min, a_max),  ε ~ N(0, (s·h)²)   (target smoothing)
//   y   = r + γ·(1 − terminal)·min(Q'_1(x', ã), Q'_2(x', ã))               (clipped double Q)
//   Q_j ← Q_j − β_Q·∇ (1/2B) Σ (Q_j(x, u) − y)²,  j = 1, 2
// and every `policy_delay`-th step (delayed policy update)
//   θ   ← θ − β_θ·∇_θ (−1/B) Σ Q_1(x, μ(x; θ))                              (deterministic PG)
//   w'  ← τ·w + (1 − τ)·w'  for Q_1, Q_2 and the actor                     (target networks)
// With the fall-risk constraint (learn/fall_risk.h) a cost critic Q_f(x, u) learns the
// discounted falls, y_f = c + γ_f·(1 − terminal)·Q'_f(x', ã) with c = terminal, and the actor
// climbs Q_1 − μ_L·Q_f (μ_L the Lagrange multiplier the Learner moves).
// h is the actor's half range (a_max − a_min)/2; the Q networks (one tanh hidden layer, linear
// output) see the critic's standardised, masked state and the action scaled to [−1, 1].
#pragma once

#include <Eigen/Core>
#include <cstdint>
#include <memory>
#include <nlohmann/json.hpp>
#include <random>
#include <vector>

#include "core/config.h"
#include "core/config_schema.h"
#include "learn/experience_replay.h"
#include "learn/mlp.h"
#include "learn/rl_policy.h"
#include "learn/step_size.h"

namespace bipedlab {

struct Td3Config {
  int batch = 64;             // B, samples per replay step
  int hidden = 256;           // hidden units of each Q network
  double tau = 0.005;         // τ of the target networks
  int policy_delay = 2;       // the actor and the targets move every this many replay steps
  double target_noise = 0.2;  // s, the smoothing noise's std in units of h
  double noise_clip = 0.5;    // c, its bound in units of h

  // {"batch":..,"hidden":..,"tau":..,"policy_delay":..,"target_noise":..,"noise_clip":..}, all
  // optional; impossible values throw ConfigError naming the key
  static Td3Config from_config(const ConfigNode& n);
  nlohmann::json to_json() const;
  static const ConfigSection<Td3Config>& schema();
};

struct Td3StepInfo {
  double td_mean = 0.0;      // mean of Q_1(x, u) − y over the batch
  double td_abs = 0.0;       // mean |Q_1(x, u) − y|
  double td_abs_risk = 0.0;  // the same for Q_f (0 without it)
  bool actor_stepped = false;
  bool finite = true;  // false: a loss or a gradient was not finite and nothing was changed
};

// the cost critic's part of a step: γ_f and the multiplier μ_L
struct Td3Risk {
  double gamma = 0.0;
  double multiplier = 0.0;
};

class Td3 {
 public:
  Td3() = default;
  // Q networks for `actor`'s action interval, on `critic`'s scaler and input mask; with_risk adds
  // Q_f; the targets start as copies. Throws std::invalid_argument on a step-size rule that needs
  // gradients at other parameters (fixed_point)
  Td3(Td3Config cfg, const GaussianActor& actor, const Critic& critic, bool with_risk,
      const StepSizeConfig& q_step, std::uint64_t seed);

  const Td3Config& config() const { return cfg_; }
  bool has_risk() const { return q_[2].num_params() > 0; }
  long long steps() const { return steps_; }

  // one replay step on batch b (the header); risk: Q_f's term (nullptr: none)
  Td3StepInfo step(GaussianActor& actor, const ReplayBuffer::Batch& b, double gamma,
                   std::mt19937_64& rng, StepSize& actor_step, bool update_actor,
                   const Td3Risk* risk = nullptr);

  // Q_j(x, u) per column, j = 0, 1 (Q_1, Q_2), 2 (Q_f); target: of the target network
  Eigen::VectorXd q(int j, const Eigen::MatrixXd& X, const Eigen::MatrixXd& U,
                    bool target = false) const;
  Mlp& net(int j);
  const Mlp& target(int j) const;
  const GaussianActor& target_actor() const { return actor_target_; }
  // the last step's gradients in the minimisation form (actor: −∇_θ of the batch's mean Q)
  const Eigen::VectorXd& actor_gradient() const { return g_actor_; }
  const Eigen::VectorXd& critic_gradient(int j) const { return g_q_[std::size_t(j)]; }
  double q_rate() const { return q_step_[0]->rate(); }

  // backups for divergence (the Learner's last-good copies)
  void backup();
  void restore_backup();
  bool finite() const;

  // {"steps":.., "q1":{net, target, step}, "q2":.., "qf":.., "actor_target":..}
  nlohmann::json to_json() const;
  // throws ConfigError naming the field on a shape that does not fit this learner
  void load(const ConfigNode& n);

 private:
  Eigen::MatrixXd inputs(const Eigen::MatrixXd& X, const Eigen::MatrixXd& U) const;
  Eigen::MatrixXd smoothed_target_actions(const ReplayBuffer::Batch& b, std::mt19937_64& rng);
  // one Q network's step toward y; returns mean (Q − y) and fills |Q − y|'s mean
  bool step_critic(int j, const Eigen::MatrixXd& Z, const Eigen::VectorXd& y, double& td_mean,
                   double& td_abs);
  bool step_actor(GaussianActor& actor, const ReplayBuffer::Batch& b, StepSize& step,
                  const Td3Risk* risk);
  // dQ_j/du per column at the inputs Z (the action rows of dQ/dZ over h)
  Eigen::MatrixXd action_gradient(int j, const Eigen::MatrixXd& Z);
  void polyak(const GaussianActor& actor);

  Td3Config cfg_;
  Standardizer scaler_;
  Eigen::VectorXd mask_;           // the critic's input mask (empty: every input)
  Eigen::VectorXd center_, half_;  // the action's interval: (u − c)/h ∈ [−1, 1]
  Eigen::VectorXd a_min_, a_max_;
  Mlp q_[3], q_target_[3];  // Q_1, Q_2, Q_f (empty without the risk)
  StepSizeConfig q_step_cfg_;
  std::unique_ptr<StepSize> q_step_[3];
  GaussianActor actor_target_;
  Eigen::VectorXd backup_[4];
  long long steps_ = 0;
  Mlp::Workspace ws_[3], ws_actor_;
  Eigen::VectorXd g_actor_;
  std::vector<Eigen::VectorXd> g_q_ = std::vector<Eigen::VectorXd>(3);
};

}  // namespace bipedlab
