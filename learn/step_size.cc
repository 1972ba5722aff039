#include "learn/step_size.h"

#include <algorithm>
#include <cmath>
#include <stdexcept>
#include <string>
#include <vector>

#include "learn/adam_kernel.h"
#include "learn/finite.h"

namespace bipedlab {

namespace {
std::vector<double> to_vec(const Eigen::VectorXd& v) {
  return std::vector<double>(v.data(), v.data() + v.size());
}
Eigen::VectorXd read_vec(const ConfigNode& n, Eigen::Index size) {
  const std::vector<double> v = n.as_numbers(std::size_t(size), -1e300, 1e300);
  return Eigen::Map<const Eigen::VectorXd>(v.data(), size);
}
}  // namespace

StepSizeConfig StepSizeConfig::from_config(const ConfigNode& n) {
  n.expect_keys({"method", "rate", "adam_beta1", "adam_beta2", "adam_eps", "n_initial", "n_min",
                 "n_max", "n_growth", "q_increase", "q_decrease", "q_return", "increase",
                 "increase_max", "decrease", "return_factor", "vanish", "rate_min", "rate_max"});
  StepSizeConfig c;
  if (n.has("method")) c.method = n.choice("method", {"constant", "adam", "fixed_point"});
  c.rate = n.number_or("rate", 1e-300, 1e6, c.rate);
  c.adam_beta1 = n.number_or("adam_beta1", 0.0, 0.999999, c.adam_beta1);
  c.adam_beta2 = n.number_or("adam_beta2", 0.0, 0.999999999, c.adam_beta2);
  c.adam_eps = n.number_or("adam_eps", 1e-300, 1.0, c.adam_eps);
  FixedPointConfig& f = c.fp;
  f.n_min = int(n.integer_or("n_min", 2, 1000000, f.n_min));
  f.n_max = int(n.integer_or("n_max", f.n_min, 1000000, f.n_max));
  f.n_initial =
      int(n.integer_or("n_initial", f.n_min, f.n_max, std::clamp(f.n_initial, f.n_min, f.n_max)));
  f.n_growth = n.number_or("n_growth", 1.0, 1e6, f.n_growth);
  f.q_increase = n.number_or("q_increase", 0.0, 1e6, f.q_increase);
  f.q_decrease = n.number_or("q_decrease", f.q_increase, 1e6, std::max(f.q_decrease, f.q_increase));
  f.q_return = n.number_or("q_return", f.q_decrease, 1e12, std::max(f.q_return, f.q_decrease));
  f.increase = n.number_or("increase", 1.0, 100.0, f.increase);
  f.increase_max =
      n.number_or("increase_max", f.increase, 1000.0, std::max(f.increase_max, f.increase));
  f.decrease = n.number_or("decrease", 1e-6, 1.0, f.decrease);
  f.return_factor = n.number_or("return_factor", 1e-6, 1.0, f.return_factor);
  f.vanish = n.number_or("vanish", 0.0, 1.0, f.vanish);
  f.rate_min = n.number_or("rate_min", 0.0, 1e6, f.rate_min);
  f.rate_max = n.number_or("rate_max", f.rate_min, 1e12, std::max(f.rate_max, f.rate_min));
  return c;
}

nlohmann::json StepSizeConfig::to_json() const {
  return {{"method", method},
          {"rate", rate},
          {"adam_beta1", adam_beta1},
          {"adam_beta2", adam_beta2},
          {"adam_eps", adam_eps},
          {"n_initial", fp.n_initial},
          {"n_min", fp.n_min},
          {"n_max", fp.n_max},
          {"n_growth", fp.n_growth},
          {"q_increase", fp.q_increase},
          {"q_decrease", fp.q_decrease},
          {"q_return", fp.q_return},
          {"increase", fp.increase},
          {"increase_max", fp.increase_max},
          {"decrease", fp.decrease},
          {"return_factor", fp.return_factor},
          {"vanish", fp.vanish},
          {"rate_min", fp.rate_min},
          {"rate_max", fp.rate_max}};
}

std::unique_ptr<StepSize> make_step_size(const StepSizeConfig& cfg) {
  if (cfg.method == "constant") return std::make_unique<ConstantStep>(cfg.rate);
  if (cfg.method == "adam")
    return std::make_unique<AdamStep>(cfg.rate, cfg.adam_beta1, cfg.adam_beta2, cfg.adam_eps);
  if (cfg.method == "fixed_point") return std::make_unique<FixedPointStep>(cfg.rate, cfg.fp);
  throw std::invalid_argument("unknown step-size method '" + cfg.method + "'");
}

// ---- constant ----

void ConstantStep::step(Eigen::Ref<Eigen::VectorXd> params, const Eigen::VectorXd& g,
                        const GradientAt&) {
  params.noalias() -= rate_ * g;  // eq. 2.13
}

nlohmann::json ConstantStep::state_json() const { return {{"method", method()}, {"rate", rate_}}; }

void ConstantStep::load_state(const ConfigNode& n, Eigen::Index) {
  n.expect_keys({"method", "rate"});
  if (n.string("method") != method()) n.at("method").fail("expected \"constant\"");
  rate_ = n.number("rate", 0.0, 1e12);
}

// ---- Adam ----

void AdamStep::step(Eigen::Ref<Eigen::VectorXd> params, const Eigen::VectorXd& g,
                    const GradientAt&) {
  if (m_.size() != g.size()) {
    m_ = Eigen::VectorXd::Zero(g.size());
    v_ = Eigen::VectorXd::Zero(g.size());
    t_ = 0;
  }
  if (params.size() != g.size())
    throw std::invalid_argument("adam: " + std::to_string(params.size()) + " parameters, " +
                                std::to_string(g.size()) + " gradient entries");
  ++t_;
  const double c1 = 1.0 - std::pow(b1_, double(t_)), c2 = 1.0 - std::pow(b2_, double(t_));
  // m, v and θ in one pass (learn/adam_kernel.h: the same bits on every vector unit)
  adam_update(params.data(), m_.data(), v_.data(), g.data(), std::size_t(g.size()),
              {b1_, b2_, rate_, c1, c2, eps_});
}

nlohmann::json AdamStep::state_json() const {
  return {{"method", method()}, {"rate", rate_}, {"t", t_}, {"m", to_vec(m_)}, {"v", to_vec(v_)}};
}

void AdamStep::load_state(const ConfigNode& n, Eigen::Index num_params) {
  n.expect_keys({"method", "rate", "t", "m", "v"});
  if (n.string("method") != method()) n.at("method").fail("expected \"adam\"");
  rate_ = n.number("rate", 0.0, 1e12);
  t_ = n.integer("t", 0, (1LL << 62));
  if (t_ == 0) {
    m_.resize(0);
    v_.resize(0);
    return;
  }
  m_ = read_vec(n.at("m"), num_params);
  v_ = read_vec(n.at("v"), num_params);
}

// ---- fixed point (eqs 2.13-2.17) ----

FixedPointStep::FixedPointStep(double initial_rate, FixedPointConfig cfg)
    : cfg_(cfg),
      rate_(std::clamp(initial_rate, cfg.rate_min, cfg.rate_max)),
      n_(std::clamp(cfg.n_initial, cfg.n_min, cfg.n_max)) {}

void FixedPointStep::step(Eigen::Ref<Eigen::VectorXd> params, const Eigen::VectorXd& g,
                          const GradientAt& grad_at) {
  if (i_ == 0) {  // a window starts at θ_t with β fixed over it
    theta_t_ = params;
    G_.setZero(g.size());
    Gp_.setZero(g.size());
    S_.setZero(g.size());
    pair_sum_ = sq_sum_ = 0.0;
  }
  // g(θ_t, ξ_{t+i}); at i = 0 the parameters are θ_t
  if (i_ == 0 || !grad_at) {
    gp_ = g;
  } else {
    grad_at(theta_t_, gp_);
  }
  // one fused pass over the parameters:
  //   G += g (eq. 2.14: G_{t,n} = Σ g(θ_{t+i}, ξ_{t+i})), G' += g' (eq. 2.14: G'_{t,n} =
  //   Σ g(θ_t, ξ_{t+i})), Σ_i g_i^T Σ_{i'<i} g_{i'} (eq. 2.17), ‖g'‖² (eq. 2.16's E‖g‖²),
  //   θ −= β g (eq. 2.13), and ‖G − G'‖², ‖G'‖² for the early return
  const Eigen::Index P = g.size();
  double* G = G_.data();
  double* Gp = Gp_.data();
  double* S = S_.data();
  double* th = params.data();
  const double* gv = g.data();
  const double* gpv = gp_.data();
  const double beta = rate_;
  double pair = 0.0, sq = 0.0, diff2 = 0.0, gp2 = 0.0, tsum = 0.0;
  for (Eigen::Index j = 0; j < P; ++j) {
    G[j] += gv[j];
    Gp[j] += gpv[j];
    pair += gpv[j] * S[j];
    S[j] += gpv[j];
    sq += gpv[j] * gpv[j];
    th[j] -= beta * gv[j];
    tsum += th[j];
    const double dd = G[j] - Gp[j];
    diff2 += dd * dd;
    gp2 += Gp[j] * Gp[j];
  }
  const bool finite = std::isfinite(diff2) && std::isfinite(gp2) && std::isfinite(sq) &&
                      std::isfinite(pair) && std::isfinite(tsum);
  pair_sum_ += pair;
  sq_sum_ += sq;
  ++i_;
  // q beyond q_return part-way: the path already turned back, stop the window now
  const bool early = i_ >= 2 && i_ < n_ && (!finite || diff2 > cfg_.q_return * gp2);
  if (i_ >= n_ || early || !finite) end_window(params);
}

void FixedPointStep::end_window(Eigen::Ref<Eigen::VectorXd> params) {
  const double gp2 = Gp_.squaredNorm();
  const double diff2 = (G_ - Gp_).squaredNorm();
  const double q = gp2 > 0.0 ? diff2 / gp2 : (diff2 > 0.0 ? INFINITY : 0.0);  // eq. 2.15
  last_q_ = q;
  ++windows_;
  // the scale of the gradients met: eq. 2.16's E‖g(θ_t, ξ)‖² of this window against the largest.
  // While β is small, G − G' ≈ −β Σ_i ∇g (θ_{t+i} − θ_t) (eqs 2.13-2.14), so q (eq. 2.15) grows
  // like β² times the size of the window's own gradients: a window whose gradients vanish (a
  // saturated tanh or sigmoid, a flat stretch, D ≈ 0) shows q ≈ 0 at any β — curvature "played no
  // role" because nothing moved. Such a q cannot say that β suits the gradients that will come
  // back, and increasing on it (×4 per window) sets up the next real gradient for a step orders of
  // magnitude too long. A small q from a small β (the thesis's case for an increase) is not
  // refused: at the first windows of the noisy-quadratic test q is 2e-11 with gradients at their
  // usual scale, so no floor on q itself can tell the two apart.
  const double g2_mean = i_ > 0 ? sq_sum_ / double(i_) : 0.0;  // eq. 2.16's E‖g‖²
  if (std::isfinite(g2_mean)) scale_ = std::max(scale_, g2_mean);
  const bool vanishing = !(g2_mean >= cfg_.vanish * scale_) || (gp2 == 0.0 && diff2 == 0.0);
  if (!std::isfinite(q) || q > cfg_.q_return || !all_finite(params)) {
    params = theta_t_;  // the path turned back: return to θ_t and decrease β
    rate_ *= cfg_.return_factor;
    ++returns_;
  } else if (q < cfg_.q_increase && vanishing) {
    // no gradient, or gradients vanishing against the scale met: nothing to learn about β
    ++vanishing_;
  } else if (q < cfg_.q_increase) {
    // q grows like β² while β is small: a factor √(q_increase / q) would land on the threshold;
    // it is bounded by [increase, increase_max]
    const double f = q > 0.0 ? std::sqrt(cfg_.q_increase / q) : cfg_.increase_max;
    rate_ *= std::clamp(f, cfg_.increase, cfg_.increase_max);
    ++increases_;
  } else if (q > cfg_.q_decrease) {
    rate_ *= cfg_.decrease;
    ++decreases_;
  }
  rate_ = std::clamp(rate_, cfg_.rate_min, cfg_.rate_max);

  // eq. 2.16: n = E‖g(θ_t, ξ)‖² / ‖∇J(θ_t)‖², ‖∇J‖² by eq. 2.17 (mean of products of distinct
  // gradients, unbiased); a non-positive estimate (gradient lost in the noise) → n_max
  const double m = double(i_);
  int next = cfg_.n_max;
  if (i_ >= 2) {
    const double grad_j2 = pair_sum_ / (m * (m - 1.0) / 2.0);  // eq. 2.17
    const double eg2 = sq_sum_ / m;
    if (grad_j2 > 0.0 && std::isfinite(grad_j2) && std::isfinite(eg2)) {
      const double est = std::ceil(eg2 / grad_j2);  // eq. 2.16
      next = est < double(cfg_.n_max) ? int(est) : cfg_.n_max;
    }
  }
  const double grow_cap = std::max(double(cfg_.n_min), std::floor(cfg_.n_growth * double(n_)));
  if (double(next) > grow_cap) next = int(grow_cap);
  n_ = std::clamp(next, cfg_.n_min, cfg_.n_max);
  i_ = 0;
}

nlohmann::json FixedPointStep::state_json() const {
  return {{"method", method()},  {"rate", rate_},           {"n", n_},
          {"windows", windows_}, {"increases", increases_}, {"decreases", decreases_},
          {"returns", returns_}, {"vanishing", vanishing_}, {"gradient_scale", scale_}};
}

void FixedPointStep::load_state(const ConfigNode& n, Eigen::Index) {
  n.expect_keys({"method", "rate", "n", "windows", "increases", "decreases", "returns", "vanishing",
                 "gradient_scale"});
  if (n.string("method") != method()) n.at("method").fail("expected \"fixed_point\"");
  rate_ = n.number("rate", 0.0, 1e12);
  n_ = int(n.integer("n", cfg_.n_min, cfg_.n_max));
  windows_ = n.integer("windows", 0, 1LL << 62);
  increases_ = n.integer("increases", 0, 1LL << 62);
  decreases_ = n.integer("decreases", 0, 1LL << 62);
  returns_ = n.integer("returns", 0, 1LL << 62);
  // absent in a state saved before `vanish`: no scale met yet
  vanishing_ = n.has("vanishing") ? n.integer("vanishing", 0, 1LL << 62) : 0;
  scale_ = n.has("gradient_scale") ? n.number("gradient_scale", 0.0, 1e300) : 0.0;
  i_ = 0;
}

}  // namespace bipedlab
