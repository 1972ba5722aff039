#include "learn/acer.h"

#include <cmath>

namespace bipedlab {

const ConfigSection<AcerConfig>& AcerConfig::schema() {
  static const ConfigSection<AcerConfig> t =
      ConfigSection<AcerConfig>()
          .number(
              "gamma", [](auto& c) -> auto& { return c.gamma; }, 0.0, 1.0, "discount γ (eq. 2.12)")
          .refuse([](const AcerConfig& c) { return c.gamma <= 0.0 || c.gamma >= 1.0; },
                  "expected γ in (0, 1)", "(0, 1)")
          .number(
              "lambda", [](auto& c) -> auto& { return c.lambda; }, 0.0, 1.0,
              "window length parameter λ of the replay step (eq. 2.11)")
          .refuse([](const AcerConfig& c) { return c.lambda >= 1.0; }, "expected λ in [0, 1)",
                  "[0, 1)")
          .number(
              "b", [](auto& c) -> auto& { return c.b; }, 1.0, 1e12,
              "cap of the truncated importance weights (eq. 2.10)")
          .refuse([](const AcerConfig& c) { return c.b <= 1.0; }, "expected b > 1", "(1, 1e+12]")
          .integer(
              "k_min", [](auto& c) -> auto& { return c.k_min; }, 0, 100000,
              "ours: D sums at least k_min + 1 rewards before it bootstraps (0: the thesis)");
  return t;
}

AcerConfig AcerConfig::from_config(const ConfigNode& n) {
  AcerConfig c;
  schema().read(n, c);
  return c;
}

nlohmann::json AcerConfig::to_json() const {
  nlohmann::json j = nlohmann::json::object();
  schema().write(*this, j);
  return j;
}

Acer::Acer(AcerConfig cfg) : cfg_(cfg) {}

int Acer::draw_K(std::mt19937_64& rng) const {
  // std::geometric_distribution(p): P(m) = p(1 − p)^m; p = 1 − λ gives (1 − λ)λ^m
  return cfg_.k_min + std::geometric_distribution<int>(1.0 - cfg_.lambda)(rng);
}

void Acer::weights(const Eigen::VectorXd& logp, const Eigen::VectorXd& stored,
                   Eigen::VectorXd& w) const {
  w.resize(logp.size());
  const double log_b = std::log(cfg_.b);
  double cum = 0.0;  // ln Π_{j≤k} ρ_j
  for (Eigen::Index k = 0; k < logp.size(); ++k) {
    cum += logp[k] - stored[k];                    // ln ρ_j = ln π(·; θ) − ln π(·; θ_j)
    w[k] = cum >= log_b ? cfg_.b : std::exp(cum);  // min(Π ρ_j, b)
  }
}

void Acer::td(const Eigen::VectorXd& V, const ReplayBuffer::Window& win, Eigen::VectorXd& d) const {
  const int L = win.length;
  d.resize(L);
  for (int k = 0; k < L; ++k) {
    // only the window's last sample can be terminal (the window stops at episode ends)
    const double next = (k == L - 1 && win.last_terminal) ? 0.0 : V[k + 1];
    d[k] = win.r[k] + cfg_.gamma * next - V[k];  // eq. 2.12
  }
}

void Acer::td_risk(const Eigen::VectorXd& F, const ReplayBuffer::Window& win, double gamma_f,
                   Eigen::VectorXd& d) {
  const int L = win.length;
  d.resize(L);
  for (int k = 0; k < L; ++k) {
    const bool fell = k == L - 1 && win.last_terminal;  // a terminal sample is a fall
    // eq. 2.12 with the cost c for r and γ_f for γ
    d[k] = (fell ? 1.0 : 0.0) + (fell ? 0.0 : gamma_f * F[k + 1]) - F[k];
  }
}

double Acer::combine(const Eigen::VectorXd& d, const Eigen::VectorXd& w, double gamma) {
  double D = 0.0, g = 1.0;
  for (Eigen::Index k = 0; k < d.size(); ++k) {
    D += g * d[k] * w[k];  // eqs 2.10-2.11: Σ γ^k d_{i+k} min(Π ρ, b)
    g *= gamma;
  }
  return D;
}

double Acer::estimate_D(const GaussianActor& actor, const Critic& critic,
                        const ReplayBuffer::Window& win) {
  const int L = win.length;
  logp_ = actor.log_density_batch(win.X.leftCols(L), win.U, ws_actor_);
  weights(logp_, win.log_density, w_);
  V_ = critic.values(win.X, ws_critic_);
  td(V_, win, d_);
  return combine(d_, w_, cfg_.gamma);
}

double Acer::estimate_D_risk(const GaussianActor& actor, const Critic& risk, double gamma_f,
                             const ReplayBuffer::Window& win) {
  const int L = win.length;
  logp_ = actor.log_density_batch(win.X.leftCols(L), win.U, ws_actor_);
  weights(logp_, win.log_density, w_);
  F_ = risk.values(win.X, ws_risk_);
  td_risk(F_, win, gamma_f, df_);
  return combine(df_, w_, gamma_f);
}

double Acer::risk_part(const RiskTerm& risk, const ReplayBuffer::Window& win) {
  F_ = risk.critic.values(win.X, ws_risk_);  // w_ is estimate_D's, at the current θ
  td_risk(F_, win, risk.gamma, df_);
  const double Df = combine(df_, w_, risk.gamma);
  g_risk_.setZero(risk.critic.num_params());
  if (!std::isfinite(Df)) return Df;
  risk.critic.add_grad_value(ws_risk_, 0, -Df, g_risk_, scratch_);  // −D_f·∇F(x_i)
  return Df;
}

ReplayStepInfo Acer::step_window(GaussianActor& actor, Critic& critic,
                                 const ReplayBuffer::Window& win, StepSize& actor_step,
                                 StepSize& critic_step, bool update_actor, const RiskTerm* risk) {
  ReplayStepInfo info;
  info.start = win.start;
  info.K = win.K;
  info.length = win.length;
  const double D = estimate_D(actor, critic, win);  // leaves w_, d_ and both forward passes
  info.D = D;
  const double Df = risk ? risk_part(*risk, win) : 0.0;  // leaves df_ and g_risk_
  info.D_risk = Df;
  if (!std::isfinite(D) || !std::isfinite(Df)) {
    info.finite = false;
    return info;
  }
  const double mu = risk ? risk->multiplier : 0.0;
  const double gf = risk ? risk->gamma : 0.0;
  const Eigen::VectorXd u0 = win.U.col(0);
  g_actor_.setZero(actor.num_params());
  // −(D − μ·D_f)·∇ln π(u_i|x_i): the Lagrangian's actor step (learn/fall_risk.h)
  actor.add_grad_log_density(ws_actor_, 0, u0, -(D - mu * Df), g_actor_, scratch_);
  g_critic_.setZero(critic.num_params());
  critic.add_grad_value(ws_critic_, 0, -D, g_critic_, scratch_);  // −D·∇V(x_i)

  const int L = win.length;
  // g(θ', ξ) of this window for the actor: the weights and ∇ln π at θ', d at the current v
  GradientAt actor_at = [&](const Eigen::VectorXd& theta, Eigen::VectorXd& out) {
    if (shadow_actor_.num_params() != actor.num_params() || shadow_actor_.sigma() != actor.sigma())
      shadow_actor_ = actor;  // the structure once; then only the parameters
    shadow_actor_.params() = theta;
    const Eigen::VectorXd lp =
        shadow_actor_.log_density_batch(win.X.leftCols(L), win.U, ws_shadow_);
    weights(lp, win.log_density, w2_);
    const double D2 = combine(d_, w2_, cfg_.gamma) - (mu != 0.0 ? mu * combine(df_, w2_, gf) : 0.0);
    out.setZero(theta.size());
    shadow_actor_.add_grad_log_density(ws_shadow_, 0, u0, -D2, out, scratch_);
  };
  // for the critic: d and ∇V at v', the weights of the current θ (before the actor's step)
  GradientAt critic_at = [&](const Eigen::VectorXd& v, Eigen::VectorXd& out) {
    if (shadow_critic_.num_params() != critic.num_params()) shadow_critic_ = critic;
    shadow_critic_.params() = v;
    const Eigen::VectorXd V = shadow_critic_.values(win.X, ws_shadow_);
    td(V, win, d2_);
    const double D2 = combine(d2_, w_, cfg_.gamma);
    out.setZero(v.size());
    shadow_critic_.add_grad_value(ws_shadow_, 0, -D2, out, scratch_);
  };
  // θ ← θ + β_θ·D·∇ln π (eq. 2.10), v ← v + β_v·D·∇V (eq. 2.11), via eq. 2.13's form
  if (update_actor) actor_step.step(actor.params(), g_actor_, actor_at);
  critic_step.step(critic.params(), g_critic_, critic_at);
  if (risk) step_risk(*risk, win);
  return info;
}

void Acer::step_risk(const RiskTerm& risk, const ReplayBuffer::Window& win) {
  // F's step (after risk_part): d^f and ∇F at w', the weights of the θ before the actor's step
  GradientAt risk_at = [&](const Eigen::VectorXd& v, Eigen::VectorXd& out) {
    if (shadow_risk_.num_params() != risk.critic.num_params()) shadow_risk_ = risk.critic;
    shadow_risk_.params() = v;
    const Eigen::VectorXd F = shadow_risk_.values(win.X, ws_shadow_);
    td_risk(F, win, risk.gamma, df2_);
    out.setZero(v.size());
    shadow_risk_.add_grad_value(ws_shadow_, 0, -combine(df2_, w_, risk.gamma), out, scratch_);
  };
  risk.step.step(risk.critic.params(), g_risk_, risk_at);
}

ReplayStepInfo Acer::step_at(GaussianActor& actor, Critic& critic, const ReplayBuffer& db, int i,
                             int K, StepSize& actor_step, StepSize& critic_step) {
  db.window(i, K, window_);
  return step_window(actor, critic, window_, actor_step, critic_step);
}

ReplayStepInfo Acer::step(GaussianActor& actor, Critic& critic, const ReplayBuffer& db,
                          std::mt19937_64& rng, StepSize& actor_step, StepSize& critic_step) {
  const int i = db.draw_start(rng);  // Algorithm 1, line 10
  const int K = draw_K(rng);
  return step_at(actor, critic, db, i, K, actor_step, critic_step);
}

}  // namespace bipedlab
