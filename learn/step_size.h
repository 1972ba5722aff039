// step_size: the step-size rules of the actor-critic's stochastic gradient steps, behind one
// interface, all in the minimisation form of eq. 2.13 (θ ← θ − β·g; the actor passes −D·∇ln π).
//  - ConstantStep: β fixed.
//  - AdamStep: Adam (Kingma & Ba 2015).
//  - FixedPointStep: the fixed-point step-size estimation of Wawrzyński & Papis 2011 as the thesis
//    states it (eqs 2.13-2.17): windows of n steps with β fixed, the path's gradient sum G against
//    G', the same samples' gradients at the window's start θ_t; β increased, decreased, or θ
//    returned to θ_t and β decreased; n from E‖g‖²/‖∇J‖² (eqs 2.16-2.17). The factors and
//    thresholds the thesis omits are FixedPointConfig's fields (see docs/learning.md).
//
// G' needs the gradient of the *current* sample at other parameters (the window's start): the
// caller passes a GradientAt functor with each step; only FixedPointStep calls it.
#pragma once

#include <Eigen/Core>
#include <functional>
#include <memory>
#include <nlohmann/json.hpp>
#include <string>

#include "core/config.h"

namespace bipedlab {

// g(params, ξ) of the sample of the current step, at the given parameters
using GradientAt = std::function<void(const Eigen::VectorXd& params, Eigen::VectorXd& grad)>;

struct FixedPointConfig {
  int n_initial = 10;  // length of the first window
  int n_min = 4;       // window length bounds (eq. 2.16's n is clamped to them)
  int n_max = 1000;
  double n_growth = 2.0;  // the next window is at most this many times longer than the last
  // eq. 2.15 as the ratio q = ‖G − G'‖² / ‖G'‖²
  double q_increase = 0.02;   // q below: curvature played no role → β ·= increase
  double q_decrease = 0.1;    // q above: curvature as large as the noise → β ·= decrease
  double q_return = 4.0;      // q above: the path turned back → θ = θ_t, β ·= return_factor
  double increase = 1.5;      // the least factor of an increase
  double increase_max = 4.0;  // the largest (when q ≪ q_increase)
  double decrease = 0.7;
  double return_factor = 0.25;
  // a window whose E‖g(θ_t, ξ)‖² (eq. 2.16's numerator) is below vanish × the largest one met
  // since the start is a vanishing-gradient window: its q (∝ β²‖g‖², eq. 2.15) speaks for steps
  // of its own tiny gradients only, so it never increases β (decrease and return still apply);
  // 0: off (every small q increases, as before this key)
  double vanish = 1e-6;
  double rate_min = 1e-12, rate_max = 1e6;
};

struct StepSizeConfig {
  std::string method = "fixed_point";  // "constant", "adam", "fixed_point"
  double rate = 1e-4;                  // constant: β; adam: learning rate; fixed_point: first β
  double adam_beta1 = 0.9, adam_beta2 = 0.999, adam_eps = 1e-8;
  FixedPointConfig fp;

  // {"method":..., "rate":..., optional adam_* and fixed-point keys}; unknown keys and impossible
  // values throw ConfigError naming the field
  static StepSizeConfig from_config(const ConfigNode& n);
  nlohmann::json to_json() const;
};

class StepSize {
 public:
  virtual ~StepSize() = default;
  // one step θ ← θ − β·g (eq. 2.13) for g = g(θ, ξ); `grad_at` gives g(θ', ξ) of the same sample
  virtual void step(Eigen::Ref<Eigen::VectorXd> params, const Eigen::VectorXd& g,
                    const GradientAt& grad_at) = 0;
  // does step() call grad_at (the caller may skip preparing it otherwise)
  virtual bool needs_gradient_at() const { return false; }
  // the current β (Adam: its learning rate)
  virtual double rate() const = 0;
  virtual const char* method() const = 0;
  // the state (rates, moments, counters), restored by load_state
  virtual nlohmann::json state_json() const = 0;
  // throws ConfigError naming the field on a wrong shape; `num_params` is the vector size
  virtual void load_state(const ConfigNode& n, Eigen::Index num_params) = 0;
};

class ConstantStep : public StepSize {
 public:
  explicit ConstantStep(double rate) : rate_(rate) {}
  void step(Eigen::Ref<Eigen::VectorXd> params, const Eigen::VectorXd& g,
            const GradientAt& grad_at) override;
  double rate() const override { return rate_; }
  const char* method() const override { return "constant"; }
  nlohmann::json state_json() const override;
  void load_state(const ConfigNode& n, Eigen::Index num_params) override;

 private:
  double rate_;
};

class AdamStep : public StepSize {
 public:
  AdamStep(double rate, double beta1, double beta2, double eps)
      : rate_(rate), b1_(beta1), b2_(beta2), eps_(eps) {}
  void step(Eigen::Ref<Eigen::VectorXd> params, const Eigen::VectorXd& g,
            const GradientAt& grad_at) override;
  double rate() const override { return rate_; }
  const char* method() const override { return "adam"; }
  nlohmann::json state_json() const override;
  void load_state(const ConfigNode& n, Eigen::Index num_params) override;

 private:
  double rate_, b1_, b2_, eps_;
  long long t_ = 0;
  Eigen::VectorXd m_, v_;
};

class FixedPointStep : public StepSize {
 public:
  FixedPointStep(double initial_rate, FixedPointConfig cfg);
  void step(Eigen::Ref<Eigen::VectorXd> params, const Eigen::VectorXd& g,
            const GradientAt& grad_at) override;
  bool needs_gradient_at() const override { return true; }
  double rate() const override { return rate_; }
  const char* method() const override { return "fixed_point"; }
  nlohmann::json state_json() const override;
  // restores β, n, the gradient scale and the counters; a window in progress restarts
  void load_state(const ConfigNode& n, Eigen::Index num_params) override;

  int window_length() const { return n_; }
  int window_position() const { return i_; }
  long long windows() const { return windows_; }
  long long increases() const { return increases_; }
  long long decreases() const { return decreases_; }
  long long returns() const { return returns_; }
  // windows whose q called for an increase that `vanish` refused
  long long vanishing() const { return vanishing_; }
  double last_q() const { return last_q_; }
  // the largest E‖g(θ_t, ξ)‖² of a window so far (the scale `vanish` compares with)
  double gradient_scale() const { return scale_; }

 private:
  void end_window(Eigen::Ref<Eigen::VectorXd> params);

  FixedPointConfig cfg_;
  double rate_;
  int n_;
  int i_ = 0;  // steps done in the current window
  Eigen::VectorXd theta_t_, G_, Gp_, S_, gp_;
  double pair_sum_ = 0.0, sq_sum_ = 0.0;
  long long windows_ = 0, increases_ = 0, decreases_ = 0, returns_ = 0, vanishing_ = 0;
  double last_q_ = 0.0;
  double scale_ = 0.0;
};

std::unique_ptr<StepSize> make_step_size(const StepSizeConfig& cfg);

}  // namespace bipedlab
