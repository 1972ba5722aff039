#include "learn/td3.h"

#include <algorithm>
#include <cmath>
#include <stdexcept>
#include <string>

#include "learn/finite.h"

namespace bipedlab {

namespace {
constexpr const char* kNetNames[3] = {"q1", "q2", "qf"};

Eigen::MatrixXd clamp_columns(Eigen::MatrixXd U, const Eigen::VectorXd& lo,
                              const Eigen::VectorXd& hi) {
  for (Eigen::Index c = 0; c < U.cols(); ++c) U.col(c) = U.col(c).cwiseMax(lo).cwiseMin(hi);
  return U;
}
}  // namespace

const ConfigSection<Td3Config>& Td3Config::schema() {
  using T = ConfigSection<Td3Config>;
  static const T t =
      T().integer(
             "batch", [](auto& c) -> auto& { return c.batch; }, 1, 100000,
             "B, single samples per replay step")
          .integer(
              "hidden", [](auto& c) -> auto& { return c.hidden; }, 1, 100000,
              "hidden units of each Q network (one tanh layer)")
          .number(
              "tau", [](auto& c) -> auto& { return c.tau; }, 0.0, 1.0,
              "τ of the target networks, w' ← τ·w + (1 − τ)·w'")
          .refuse([](const Td3Config& c) { return c.tau <= 0.0; }, "expected τ in (0, 1]", "(0, 1]")
          .integer(
              "policy_delay", [](auto& c) -> auto& { return c.policy_delay; }, 1, 1000,
              "the actor and the targets move every this many replay steps")
          .number(
              "target_noise", [](auto& c) -> auto& { return c.target_noise; }, 0.0, 10.0,
              "the target smoothing noise's std, in units of the action's half range")
          .number(
              "noise_clip", [](auto& c) -> auto& { return c.noise_clip; }, 0.0, 10.0,
              "the target smoothing noise's bound, in units of the action's half range");
  return t;
}

Td3Config Td3Config::from_config(const ConfigNode& n) {
  Td3Config c;
  schema().read(n, c);
  return c;
}

nlohmann::json Td3Config::to_json() const {
  nlohmann::json j = nlohmann::json::object();
  schema().write(*this, j);
  return j;
}

Td3::Td3(Td3Config cfg, const GaussianActor& actor, const Critic& critic, bool with_risk,
         const StepSizeConfig& q_step, std::uint64_t seed)
    : cfg_(cfg),
      scaler_(critic.scaler()),
      mask_(critic.input_mask()),
      center_(0.5 * (actor.a_max() + actor.a_min())),
      half_(0.5 * (actor.a_max() - actor.a_min())),
      a_min_(actor.a_min()),
      a_max_(actor.a_max()),
      q_step_cfg_(q_step),
      actor_target_(actor) {
  const int in = actor.state_dim() + actor.action_dim();
  for (int j = 0; j < (with_risk ? 3 : 2); ++j) {
    q_[j] = Mlp({in, cfg_.hidden, 1}, Activation::kTanh);
    q_[j].init(seed + std::uint64_t(j), 1.0);
    q_target_[j] = q_[j];
    q_step_[j] = make_step_size(q_step);
    if (q_step_[j]->needs_gradient_at())
      throw std::invalid_argument("td3: the critic's step sizes must be adam or constant");
  }
  backup();
}

Mlp& Td3::net(int j) { return q_[j]; }
const Mlp& Td3::target(int j) const { return q_target_[j]; }

Eigen::MatrixXd Td3::inputs(const Eigen::MatrixXd& X, const Eigen::MatrixXd& U) const {
  Eigen::MatrixXd Z(X.rows() + U.rows(), X.cols());
  Z.topRows(X.rows()) = scaler_.apply(X);
  if (mask_.size() > 0) Z.topRows(X.rows()).array().colwise() *= mask_.array();
  Z.bottomRows(U.rows()) = (U.colwise() - center_).array().colwise() / half_.array();
  return Z;
}

Eigen::VectorXd Td3::q(int j, const Eigen::MatrixXd& X, const Eigen::MatrixXd& U,
                       bool target) const {
  Mlp::Workspace ws;
  return (target ? q_target_[j] : q_[j]).forward(inputs(X, U), ws).row(0).transpose();
}

Eigen::MatrixXd Td3::smoothed_target_actions(const ReplayBuffer::Batch& b, std::mt19937_64& rng) {
  Eigen::MatrixXd A = actor_target_.means(b.Xn, ws_actor_);
  std::normal_distribution<double> n01;
  for (Eigen::Index c = 0; c < A.cols(); ++c)
    for (Eigen::Index k = 0; k < A.rows(); ++k) {
      const double e = std::clamp(cfg_.target_noise * n01(rng), -cfg_.noise_clip, cfg_.noise_clip);
      A(k, c) += e * half_[k];
    }
  return clamp_columns(std::move(A), a_min_, a_max_);
}

bool Td3::step_critic(int j, const Eigen::MatrixXd& Z, const Eigen::VectorXd& y, double& td_mean,
                      double& td_abs) {
  const Eigen::RowVectorXd e = q_[j].forward(Z, ws_[j]).row(0) - y.transpose();
  const double B = double(Z.cols());
  td_mean = e.mean();
  td_abs = e.cwiseAbs().mean();
  g_q_[std::size_t(j)] = Eigen::VectorXd::Zero(q_[j].num_params());
  q_[j].backward(ws_[j], e / B, g_q_[std::size_t(j)]);  // ∇ (1/2B) Σ (Q − y)²
  if (!all_finite(g_q_[std::size_t(j)])) return false;
  q_step_[j]->step(q_[j].params(), g_q_[std::size_t(j)], {});
  return true;
}

Eigen::MatrixXd Td3::action_gradient(int j, const Eigen::MatrixXd& Z) {
  q_[j].forward(Z, ws_[j]);
  Eigen::VectorXd unused = Eigen::VectorXd::Zero(q_[j].num_params());
  Eigen::MatrixXd dZ;
  q_[j].backward(ws_[j], Eigen::MatrixXd::Ones(1, Z.cols()), unused, &dZ);
  const Eigen::Index m = half_.size();
  return dZ.bottomRows(m).array().colwise() / half_.array();  // ∂/∂u = ∂/∂z_u / h
}

bool Td3::step_actor(GaussianActor& actor, const ReplayBuffer::Batch& b, StepSize& step,
                     const Td3Risk* risk) {
  const Eigen::MatrixXd M = actor.means(b.X, ws_actor_);
  const Eigen::MatrixXd Z = inputs(b.X, M);
  Eigen::MatrixXd G = action_gradient(0, Z);  // dQ_1/du
  if (risk) G -= risk->multiplier * action_gradient(2, Z);
  G *= -1.0 / double(b.X.cols());  // minimise −(1/B) Σ (Q_1 − μ_L·Q_f)
  g_actor_ = Eigen::VectorXd::Zero(actor.num_params());
  actor.add_grad_mean(ws_actor_, G, g_actor_);
  if (!all_finite(g_actor_)) return false;
  step.step(actor.params(), g_actor_, {});
  return true;
}

void Td3::polyak(const GaussianActor& actor) {
  const double t = cfg_.tau;
  for (int j = 0; j < 3; ++j)
    if (q_[j].num_params() > 0)
      q_target_[j].params() = t * q_[j].params() + (1.0 - t) * q_target_[j].params();
  actor_target_.params() = t * actor.params() + (1.0 - t) * actor_target_.params();
}

Td3StepInfo Td3::step(GaussianActor& actor, const ReplayBuffer::Batch& b, double gamma,
                      std::mt19937_64& rng, StepSize& actor_step, bool update_actor,
                      const Td3Risk* risk) {
  if (risk && !has_risk()) throw std::logic_error("td3: a risk term without the cost critic");
  Td3StepInfo info;
  const Eigen::MatrixXd Zn = inputs(b.Xn, smoothed_target_actions(b, rng));
  const Eigen::VectorXd live = Eigen::VectorXd::Ones(b.r.size()) - b.terminal;
  const Eigen::VectorXd qmin = q_target_[0]
                                   .forward(Zn, ws_[0])
                                   .row(0)
                                   .transpose()
                                   .cwiseMin(q_target_[1].forward(Zn, ws_[1]).row(0).transpose());
  const Eigen::VectorXd y = b.r + gamma * live.cwiseProduct(qmin);  // clipped double Q
  const Eigen::MatrixXd Z = inputs(b.X, b.U);
  double m2 = 0.0, a2 = 0.0;
  info.finite = y.allFinite() && step_critic(0, Z, y, info.td_mean, info.td_abs) &&
                step_critic(1, Z, y, m2, a2);
  if (info.finite && risk) {
    const Eigen::VectorXd yf =
        b.terminal +
        risk->gamma * live.cwiseProduct(q_target_[2].forward(Zn, ws_[2]).row(0).transpose());
    info.finite = step_critic(2, Z, yf, m2, info.td_abs_risk);
  }
  ++steps_;
  if (info.finite && steps_ % cfg_.policy_delay == 0) {
    if (update_actor) {
      info.finite = step_actor(actor, b, actor_step, risk);
      info.actor_stepped = true;
    }
    polyak(actor);
  }
  return info;
}

void Td3::backup() {
  for (int j = 0; j < 3; ++j) backup_[j] = q_[j].params();
  backup_[3] = actor_target_.params();
}

void Td3::restore_backup() {
  for (int j = 0; j < 3; ++j) q_[j].params() = backup_[j];
  actor_target_.params() = backup_[3];
}

bool Td3::finite() const {
  for (int j = 0; j < 3; ++j)
    if (!all_finite(q_[j].params()) || !all_finite(q_target_[j].params())) return false;
  return all_finite(actor_target_.params());
}

nlohmann::json Td3::to_json() const {
  nlohmann::json j = {{"steps", steps_}, {"actor_target", actor_target_.to_json()}};
  for (int k = 0; k < 3; ++k)
    if (q_[k].num_params() > 0)
      j[kNetNames[k]] = {{"net", q_[k].to_json()},
                         {"target", q_target_[k].to_json()},
                         {"step", q_step_[k]->state_json()}};
  return j;
}

void Td3::load(const ConfigNode& n) {
  n.expect_keys({"steps", "actor_target", "q1", "q2", "qf"});
  if (has_risk() != n.has("qf"))
    n.fail(has_risk() ? "no cost critic ('qf'), the config has the fall risk"
                      : "a cost critic ('qf'), the config has no fall risk");
  Mlp nets[3], targets[3];
  std::unique_ptr<StepSize> steps[3];
  for (int k = 0; k < (has_risk() ? 3 : 2); ++k) {
    const ConfigNode c = n.at(kNetNames[k]);
    c.expect_keys({"net", "target", "step"});
    nets[k] = Mlp::from_config(c.at("net"));
    targets[k] = Mlp::from_config(c.at("target"));
    for (const Mlp* m : {&nets[k], &targets[k]})
      if (m->sizes() != q_[k].sizes() || m->hidden_activation() != q_[k].hidden_activation())
        c.fail("a Q network of another shape than the config's");
    steps[k] = make_step_size(q_step_cfg_);
    steps[k]->load_state(c.at("step"), q_[k].num_params());
  }
  GaussianActor at = GaussianActor::from_config(n.at("actor_target"), actor_target_.state_dim(),
                                                actor_target_.action_dim());
  if (at.num_params() != actor_target_.num_params())
    n.at("actor_target").fail("an actor of another shape than the config's");
  steps_ = n.integer("steps", 0, 1LL << 62);
  for (int k = 0; k < (has_risk() ? 3 : 2); ++k) {
    q_[k] = std::move(nets[k]);
    q_target_[k] = std::move(targets[k]);
    q_step_[k] = std::move(steps[k]);
  }
  actor_target_.params() = at.params();
  backup();
}

}  // namespace bipedlab
