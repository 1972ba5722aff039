// rl_policy: the actor and the critic of the real-time actor-critic (thesis §2.4, §5.4).
//  - GaussianActor: u = μ(x; θ) + η, η ~ N(0, diag σ²) (eq. 2.4). μ is an MLP (N_A sigmoid hidden
//    units, linear outputs y) of the standardised state, mapped per output to
//    μ = c + h ⊙ φ(y) with c = (a_max + a_min)/2, h = (a_max − a_min)/2 (§5.4: the actor's output
//    "is scaled to cover [a_min, a_max]"). φ is the identity (ActorOutput::kLinear: y ∈ [−1, 1]
//    covers the interval, μ unbounded beyond it) or tanh (kTanh: μ ∈ [a_min, a_max] for any
//    weights; c ± h's rounding is clamped to the bounds, nothing more). Neither clamps y (a clamp
//    would zero the gradient); σ is in the action's units (radians in the robot).
//  - Critic: V(x; v), an MLP (N_C sigmoid hidden units, one linear output) of the standardised
//    state (§5.4).
// Both offer batched forward passes (one column per sample) and the gradient of one column from
// a batch's workspace, which is what the replay step needs.
#pragma once

#include <Eigen/Core>
#include <cstdint>
#include <nlohmann/json.hpp>
#include <random>
#include <string>

#include "core/config.h"
#include "learn/mlp.h"

namespace bipedlab {

// gradient of a loss with dL/dY = dy (one column) for column `col` of a batch forward pass held
// in `ws`, added to grad; `scratch` is reused between calls
void backward_column(const Mlp& net, const Mlp::Workspace& ws, Eigen::Index col,
                     const Eigen::VectorXd& dy, Eigen::Ref<Eigen::VectorXd> grad,
                     Mlp::Workspace& scratch);

// φ of the actor's mean μ = c + h ⊙ φ(y)
enum class ActorOutput { kLinear, kTanh };
const char* actor_output_name(ActorOutput o);  // "linear", "tanh"
// throws std::invalid_argument on another name
ActorOutput parse_actor_output(const std::string& name);

class GaussianActor {
 public:
  GaussianActor() = default;
  // throws std::invalid_argument on mismatched sizes, a_max ≤ a_min or σ ≤ 0
  GaussianActor(int state_dim, int hidden, Eigen::VectorXd a_min, Eigen::VectorXd a_max,
                Eigen::VectorXd sigma, Standardizer scaler);

  // hidden weights uniform ±1/√fan_in, output weights scaled by `output_gain`, output biases set
  // so that μ = `initial_mean` (default 0) for every x when output_gain = 0: a fresh actor adds
  // ≈ 0 to the inverse-prediction policy. With tanh the initial mean must lie inside
  // (a_min, a_max) (std::invalid_argument otherwise); set the output before init.
  void init(std::uint64_t seed, double output_gain = 0.01);
  void init(std::uint64_t seed, double output_gain, const Eigen::VectorXd& initial_mean);

  int state_dim() const { return net_.inputs(); }
  int action_dim() const { return net_.outputs(); }
  const Eigen::VectorXd& sigma() const { return sigma_; }
  void set_sigma(const Eigen::VectorXd& sigma);
  const Eigen::VectorXd& a_min() const { return a_min_; }
  const Eigen::VectorXd& a_max() const { return a_max_; }
  const Standardizer& scaler() const { return scaler_; }
  // φ of μ = c + h ⊙ φ(y); changing it keeps the weights (their μ changes)
  void set_output(ActorOutput o) { output_ = o; }
  ActorOutput output() const { return output_; }
  // inputs the actor sees: 1 keeps a standardised feature, 0 holds it at 0 (its mean); empty:
  // every input. Throws std::invalid_argument on a wrong size or a value other than 0 or 1.
  void set_input_mask(const Eigen::VectorXd& mask);
  const Eigen::VectorXd& input_mask() const { return mask_; }
  // a linear actor's structure: M (action_dim × state_dim, 0/1) keeps weight W(k, j) where
  // M(k, j) = 1 and holds it at 0 where M(k, j) = 0 (no gradient reaches it); empty: every
  // weight. Setting it zeroes the held weights. Throws std::invalid_argument on a wrong size, a
  // value other than 0 or 1, or an actor with a hidden layer.
  void set_weight_mask(const Eigen::MatrixXd& mask);
  const Eigen::MatrixXd& weight_mask() const { return weight_mask_; }
  // state-dependent exploration (gSDE, Raffin et al. 2021): η_k = σ_k (Σ_j ε_kj x̃_j / √n_k +
  // f ξ_k), the sum over the n_k inputs output k sees, ε ~ N(0, I) drawn by the caller and held
  // (sample(x, eps, rng)), ξ ~ N(0, 1) per draw, f = kSdeFloor. Given x, η is Gaussian with
  // s_k(x)² = σ_k² (Σ_j x̃_j² / n_k + f²): that marginal is the density of every method below.
  // A held ε explores a change of the weights, not of the action alone. The noise's x̃ is clipped to
  // ±kSdeClip (a feature that hardly moved when the scaler was fitted would otherwise blow the
  // noise up); μ sees x̃ unclipped
  static constexpr double kSdeFloor = 0.2;
  static constexpr double kSdeClip = 3.0;
  void set_state_dependent_noise(bool on);
  bool state_dependent_noise() const { return sde_; }
  // s(x): σ, or the state-dependent one
  Eigen::VectorXd noise_std(const Eigen::VectorXd& x) const;
  Mlp& net() { return net_; }
  const Mlp& net() const { return net_; }
  Eigen::VectorXd& params() { return net_.params(); }
  const Eigen::VectorXd& params() const { return net_.params(); }
  Eigen::Index num_params() const { return net_.num_params(); }

  // μ(x; θ)
  Eigen::VectorXd mean(const Eigen::VectorXd& x) const;
  struct Sample {
    Eigen::VectorXd u;         // the action μ + η
    Eigen::VectorXd mean;      // μ
    double log_density = 0.0;  // ln π(u | x; θ)
  };
  // (state-dependent noise: ε drawn afresh)
  Sample sample(const Eigen::VectorXd& x, std::mt19937_64& rng) const;
  // state-dependent noise with a held ε (action_dim × state_dim); throws std::logic_error
  // without state-dependent noise, std::invalid_argument on a wrong size
  Sample sample(const Eigen::VectorXd& x, const Eigen::MatrixXd& eps, std::mt19937_64& rng) const;
  // ln π(u | x; θ) = −½ Σ ((u − μ)/s)² − Σ ln s − (m/2) ln 2π, s = noise_std(x)
  double log_density(const Eigen::VectorXd& x, const Eigen::VectorXd& u) const;
  // ∇_θ ln π(u | x; θ) by backpropagation
  Eigen::VectorXd grad_log_density(const Eigen::VectorXd& x, const Eigen::VectorXd& u) const;

  // batched: X state_dim × B, U action_dim × B → ln π per column; leaves the forward pass in ws
  Eigen::VectorXd log_density_batch(const Eigen::MatrixXd& X, const Eigen::MatrixXd& U,
                                    Mlp::Workspace& ws) const;
  // after log_density_batch(X, U, ws): grad += weight · ∇_θ ln π(u | x_col; θ)
  void add_grad_log_density(const Mlp::Workspace& ws, Eigen::Index col, const Eigen::VectorXd& u,
                            double weight, Eigen::Ref<Eigen::VectorXd> grad,
                            Mlp::Workspace& scratch) const;

  // batched μ of the columns of X (action_dim × B); leaves the forward pass in ws
  Eigen::MatrixXd means(const Eigen::MatrixXd& X, Mlp::Workspace& ws) const;
  // after means(X, ws): grad += Σ_c J_μ(x_c)ᵀ G.col(c) with J_μ = ∂μ/∂θ, one backward pass of the
  // batch (the deterministic policy gradient's chain rule, learn/td3.h)
  void add_grad_mean(Mlp::Workspace& ws, const Eigen::MatrixXd& G,
                     Eigen::Ref<Eigen::VectorXd> grad) const;

  // {"net":..., "scaler":..., "a_min":[..], "a_max":[..], "sigma":[..]} (+ "input_mask": [..],
  // "weight_mask": [[..] per output], "noise": "state_dependent", "output": "tanh" when set)
  nlohmann::json to_json() const;
  // throws ConfigError naming the field on a wrong shape (state_dim, action_dim as expected)
  static GaussianActor from_config(const ConfigNode& n, int state_dim, int action_dim);

 private:
  Mlp net_;
  Standardizer scaler_;
  Eigen::VectorXd a_min_, a_max_, sigma_;
  Eigen::VectorXd mask_;         // empty: every input
  Eigen::MatrixXd weight_mask_;  // empty: every weight
  bool sde_ = false;
  Eigen::MatrixXd connect_;  // which inputs each output sees (the masks), for the noise
  Eigen::VectorXd connect_n_;
  void derive_connections();
  Eigen::VectorXd noise_std_of_inputs(const Eigen::Ref<const Eigen::VectorXd>& z) const;
  double log_density_of(const Eigen::VectorXd& u, const Eigen::VectorXd& mu,
                        const Eigen::VectorXd& s) const;
  void apply_weight_mask(Eigen::Ref<Eigen::VectorXd> params) const;
  ActorOutput output_ = ActorOutput::kLinear;
  Eigen::VectorXd center_, half_;  // μ = center + half ⊙ φ(y)
  // μ = c + h ⊙ φ(y) of the net's output y
  Eigen::VectorXd mean_of(const Eigen::Ref<const Eigen::VectorXd>& y) const;
  Eigen::VectorXd inputs(const Eigen::VectorXd& x) const;  // standardised, masked
  Eigen::MatrixXd inputs(const Eigen::MatrixXd& X) const;
  double log_norm_ = 0.0;  // Σ ln σ + (m/2) ln 2π
  void derive();
};

// Polyak-Ruppert averaging of a parameter vector (learn.average_episodes; not in the thesis):
// the plain mean of the first `window` vectors added, then an exponential average that weights
// each new vector 1/window. A constant-rate optimiser's iterates wander about the optimum; their
// average is nearer it (for the walk45 learning, still climbing, it walked slower:
// docs/learning.md, the twelfth round). For an actor with linear outputs (ActorOutput::kLinear)
// and no hidden layer, μ is affine in the weights, so the averaged actor's mean action is the
// average of the iterates' mean actions.
class ParameterAverage {
 public:
  // throws std::invalid_argument on a window < 1
  explicit ParameterAverage(int window = 1);
  // throws std::invalid_argument on a size other than the earlier vectors' or a non-finite entry
  void add(const Eigen::VectorXd& p);
  // the average becomes `p` alone, as if it had been the only vector added (a rollback)
  void reset(const Eigen::VectorXd& p);
  bool empty() const { return count_ == 0; }
  long long count() const { return count_; }
  int window() const { return window_; }
  const Eigen::VectorXd& mean() const { return mean_; }
  // {"window": K, "count": n, "mean": [..]}; from_config throws ConfigError naming the field on
  // a wrong shape (a window other than `window`, a count < 0, a mean not of `size` finite
  // entries, or none while the count is > 0)
  nlohmann::json to_json() const;
  static ParameterAverage from_config(const ConfigNode& n, int window, Eigen::Index size);

 private:
  int window_ = 1;
  long long count_ = 0;
  Eigen::VectorXd mean_;
};

class Critic {
 public:
  Critic() = default;
  Critic(int state_dim, int hidden, Standardizer scaler);
  // weights uniform ±1/√fan_in (output layer × output_gain), biases 0: V ≈ 0
  void init(std::uint64_t seed, double output_gain = 1.0);

  int state_dim() const { return net_.inputs(); }
  const Standardizer& scaler() const { return scaler_; }
  // as the actor's: 1 keeps a standardised feature, 0 holds it at its mean; empty: every input
  void set_input_mask(const Eigen::VectorXd& mask);
  const Eigen::VectorXd& input_mask() const { return mask_; }
  Mlp& net() { return net_; }
  const Mlp& net() const { return net_; }
  Eigen::VectorXd& params() { return net_.params(); }
  const Eigen::VectorXd& params() const { return net_.params(); }
  Eigen::Index num_params() const { return net_.num_params(); }

  double value(const Eigen::VectorXd& x) const;
  // ∇_v V(x; v)
  Eigen::VectorXd grad_value(const Eigen::VectorXd& x) const;
  // batched V of the columns of X; leaves the forward pass in ws
  Eigen::VectorXd values(const Eigen::MatrixXd& X, Mlp::Workspace& ws) const;
  // after values(X, ws): grad += weight · ∇_v V(x_col; v)
  void add_grad_value(const Mlp::Workspace& ws, Eigen::Index col, double weight,
                      Eigen::Ref<Eigen::VectorXd> grad, Mlp::Workspace& scratch) const;

  nlohmann::json to_json() const;
  static Critic from_config(const ConfigNode& n, int state_dim);

 private:
  Mlp net_;
  Standardizer scaler_;
  Eigen::VectorXd mask_;  // empty: every input
};

}  // namespace bipedlab
