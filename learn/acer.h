// acer: the replay step of the actor-critic with experience replay (Wawrzyński 2009 as the thesis
// states it, eqs 2.10-2.12, Algorithm 1 lines 10-14). For a start index i (uniform over the
// database) and K ~ Geom: P(K = m) = (1 − λ)λ^m, the window k = 0..K is cut after the sample that
// ends its episode and at the newest sample; then
//   d_k = r_k + γ·V(x_{k+1}; v)·(1 − terminal_k) − V(x_k; v)          (eq. 2.12; time limit:
//                                                                       bootstrap)
//   ρ_j = π(u_j | x_j; θ) / π(u_j | x_j; θ_j)  (θ_j's density stored at sampling)
//   D   = Σ_k γ^k d_{i+k} min(Π_{j≤k} ρ_{i+j}, b)                       (eqs 2.10-2.11)
//   θ ← θ + β_θ·D·∇_θ ln π(u_i | x_i; θ),  v ← v + β_v·D·∇_v V(x_i; v)
// The step sizes get g = −D·∇ (the minimisation form of eq. 2.13). The window's forward passes
// run batched (one matrix product per layer); the gradients backpropagate one column.
// With a fall-risk critic F (learn/fall_risk.h): D_f = Σ_k γ_f^k d^f_{i+k} min(Π ρ, b) with
// d^f_k = c_k + γ_f·F(x_{k+1})·(1 − terminal_k) − F(x_k), the actor's step uses D − μ·D_f and
// F's step D_f, with F's own step size.
#pragma once

#include <Eigen/Core>
#include <nlohmann/json.hpp>
#include <random>

#include "core/config.h"
#include "core/config_schema.h"
#include "learn/experience_replay.h"
#include "learn/rl_policy.h"
#include "learn/step_size.h"

namespace bipedlab {

struct AcerConfig {
  double gamma = 0.98;  // discount γ ∈ (0, 1)
  double lambda = 0.8;  // window length parameter λ ∈ [0, 1)
  double b = 3.0;       // importance weight cap b > 1
  // ours: K = k_min + the geometric draw (0: the thesis), so D sums at least k_min + 1 rewards
  // before it bootstraps from V — the actor then follows less of the critic's slope along the
  // states its action leads to (docs/learning.md)
  int k_min = 0;

  // {"gamma":..,"lambda":..,"b":..} (all optional); impossible values throw ConfigError naming
  // the key
  static AcerConfig from_config(const ConfigNode& n);
  nlohmann::json to_json() const;
  // the keys' table (core/config_schema.h)
  static const ConfigSection<AcerConfig>& schema();
};

// the fall-risk critic F of a replay step, its step size, γ_f and the multiplier μ
struct RiskTerm {
  Critic& critic;
  StepSize& step;
  double gamma = 0.0;
  double multiplier = 0.0;
};

struct ReplayStepInfo {
  int start = 0;   // i
  int K = 0;       // the drawn K
  int length = 0;  // the window's length after the cuts
  double D = 0.0;
  double D_risk = 0.0;  // D_f (0 without a fall-risk critic)
  bool finite = true;   // false: D was not finite and nothing was changed
};

class Acer {
 public:
  explicit Acer(AcerConfig cfg = {});
  const AcerConfig& config() const { return cfg_; }

  // P(K = k_min + m) = (1 − λ)λ^m, m = 0, 1, ...
  int draw_K(std::mt19937_64& rng) const;

  // D of a window at the given actor and critic (nothing changes)
  double estimate_D(const GaussianActor& actor, const Critic& critic,
                    const ReplayBuffer::Window& w);

  // one replay step on a window: D, the gradients, the actor's then the critic's step
  // (update_actor false: the critics' steps only); risk: the fall-risk critic's term and step
  ReplayStepInfo step_window(GaussianActor& actor, Critic& critic, const ReplayBuffer::Window& w,
                             StepSize& actor_step, StepSize& critic_step, bool update_actor = true,
                             const RiskTerm* risk = nullptr);
  // D_f of a window at the given actor and fall-risk critic (nothing changes)
  double estimate_D_risk(const GaussianActor& actor, const Critic& risk, double gamma_f,
                         const ReplayBuffer::Window& w);
  // deterministic entry point: the window starting at i with the given K
  ReplayStepInfo step_at(GaussianActor& actor, Critic& critic, const ReplayBuffer& db, int i, int K,
                         StepSize& actor_step, StepSize& critic_step);
  // Algorithm 1, lines 10-14: i uniform, K geometric, then step_window
  ReplayStepInfo step(GaussianActor& actor, Critic& critic, const ReplayBuffer& db,
                      std::mt19937_64& rng, StepSize& actor_step, StepSize& critic_step);

  // the last step's gradients in the minimisation form (−D·∇ln π, −D·∇V)
  const Eigen::VectorXd& actor_gradient() const { return g_actor_; }
  const Eigen::VectorXd& critic_gradient() const { return g_critic_; }
  const Eigen::VectorXd& risk_gradient() const { return g_risk_; }  // −D_f·∇F

 private:
  // truncated importance weights min(Π_{j≤k} ρ_j, b) of a window from the current ln π
  void weights(const Eigen::VectorXd& logp, const Eigen::VectorXd& stored,
               Eigen::VectorXd& w) const;
  // d_k (eq. 2.12) from V(x_0..x_L)
  void td(const Eigen::VectorXd& V, const ReplayBuffer::Window& win, Eigen::VectorXd& d) const;
  // d^f_k from F(x_0..x_L): the cost is 1 on a terminal last sample
  static void td_risk(const Eigen::VectorXd& F, const ReplayBuffer::Window& win, double gamma_f,
                      Eigen::VectorXd& d);
  static double combine(const Eigen::VectorXd& d, const Eigen::VectorXd& w, double gamma);
  // the fall-risk critic's part of a step (after estimate_D): D_f, F's gradient and step
  double risk_part(const RiskTerm& risk, const ReplayBuffer::Window& win);
  // F's step along −D_f·∇F (after risk_part and the weights of the θ before the actor's step)
  void step_risk(const RiskTerm& risk, const ReplayBuffer::Window& win);

  AcerConfig cfg_;
  Mlp::Workspace ws_actor_, ws_critic_, ws_shadow_, scratch_;
  GaussianActor shadow_actor_;
  Critic shadow_critic_, shadow_risk_;
  Mlp::Workspace ws_risk_;
  Eigen::VectorXd w_, d_, V_, logp_, w2_, d2_, F_, df_, df2_;
  Eigen::VectorXd g_actor_, g_critic_, g_risk_;
  ReplayBuffer::Window window_;
};

}  // namespace bipedlab
