#include "learn/rl_learner.h"

#include <algorithm>
#include <cmath>
#include <fstream>
#include <optional>
#include <sstream>
#include <stdexcept>
#include <utility>

#include "core/observation.h"
#include "learn/action_space.h"
#include "learn/finite.h"
#include "learn/mirror.h"

namespace bipedlab {

namespace {
// a stream of the config's seed: one seed sets every random stream
std::uint64_t stream_seed(std::uint64_t seed, std::uint64_t stream) {
  std::uint64_t z = seed + 0x9E3779B97F4A7C15ULL * (stream + 1);  // splitmix64
  z = (z ^ (z >> 30)) * 0xBF58476D1CE4E5B9ULL;
  z = (z ^ (z >> 27)) * 0x94D049BB133111EBULL;
  return z ^ (z >> 31);
}
enum Stream : std::uint64_t {
  kActorInit = 1,
  kCriticInit = 2,
  kNoise = 3,
  kReplay = 4,
  kRiskInit = 5,
  kTd3Init = 6
};

Eigen::VectorXd or_constant(const Eigen::VectorXd& v, int n, double c) {
  return v.size() == 0 ? Eigen::VectorXd::Constant(n, c) : v;
}

// v(t) = min(ramp·t, cap)
double intensity(const LearnerConfig& c, long long t) {
  return std::min(c.ramp * double(t), c.cap);
}
}  // namespace

const ConfigSection<LearnerConfig>& LearnerConfig::schema() {
  using T = ConfigSection<LearnerConfig>;
  static const T t =
      T().integer(
             "actor_hidden", [](auto& c) -> auto& { return c.actor_hidden; }, 0, 100000,
             "N_A, the actor's hidden units (0: a linear actor)")
          .integer(
              "critic_hidden", [](auto& c) -> auto& { return c.critic_hidden; }, 1, 100000,
              "N_C, the critic's hidden units")
          .number(
              "actor_output_gain", [](auto& c) -> auto& { return c.actor_output_gain; }, 0.0, 10.0,
              "a fresh actor's output weights × this (μ ≈ 0)")
          .choice(
              "actor_output", [](auto& c) -> auto& { return c.actor_output; }, {"linear", "tanh"},
              "the actor's mean μ = c + h ⊙ y (unbounded) or c + h ⊙ tanh(y) (in [a_min, a_max])")
          .number(
              "critic_output_gain", [](auto& c) -> auto& { return c.critic_output_gain; }, 0.0,
              10.0, "a fresh critic's output weights × this (small: V ≈ 0 and flat)")
          .integer(
              "replay_capacity", [](auto& c) -> auto& { return c.replay_capacity; }, 1, 100000000,
              "N, the replay database's samples")
          .merge(
              AcerConfig::schema(), [](auto& c) -> auto& { return c.acer; })
          .number(
              "ramp", [](auto& c) -> auto& { return c.ramp; }, 0.0, 1e9,
              "v(t) = min(ramp·t, cap) replay steps per control step")
          .number(
              "cap", [](auto& c) -> auto& { return c.cap; }, 0.0, 1e9, "v(t)'s cap")
          .integer(
              "min_replay_size", [](auto& c) -> auto& { return c.min_replay_size; }, 1, 100000000,
              "no replay steps while the database is smaller")
          .integer(
              "actor_warmup", [](auto& c) -> auto& { return c.actor_warmup; }, 0, 1LL << 50,
              "replay steps in which only the critic learns")
          .number(
              "noise_correlation", [](auto& c) -> auto& { return c.noise_correlation; }, 0.0, 1.0,
              "c of the exploration noise z_t = c·z_{t−1} + √(1 − c²)·ξ_t (0: off)")
          .refuse([](const LearnerConfig& c) { return c.noise_correlation >= 1.0; },
                  "expected c in [0, 1)", "[0, 1)")
          .integer(
              "sde_period", [](auto& c) -> auto& { return c.sde_period; }, 0, 1000000,
              "state-dependent exploration: ε drawn afresh every this many acts (0: off)")
          .number(
              "max_backlog", [](auto& c) -> auto& { return c.max_backlog; }, 0.0, 1e12,
              "real time: pending replay steps beyond are dropped (0: 100·cap)")
          .boolean(
              "overlap", [](auto& c) -> auto& { return c.overlap; },
              "lockstep: the replay steps run beside the robot's next learner step")
          .integer(
              "publish_every", [](auto& c) -> auto& { return c.publish_every; }, 1, 1000000,
              "real time: the acting actor is refreshed every this many replay steps")
          .integer(
              "backup_every", [](auto& c) -> auto& { return c.backup_every; }, 1, 1000000,
              "last-good copies (divergence) every this many replay steps")
          .other("actor_step", "object",
                 "the actor's step sizes (method, rate, fixed-point keys; docs/learning.md)")
          .other("critic_step", "object", "the critic's step sizes, as actor_step")
          .other("risk", "object",
                 "the fall-risk critic and its Lagrange multiplier (learn.learner.risk.*)")
          .choice(
              "algorithm", [](auto& c) -> auto& { return c.algorithm; }, {"acer", "td3"},
              "the replay step: the thesis's ACER or TD3 on the same database (learn/td3.h)")
          .other("td3", "object", "TD3's batch, Q networks and targets (learn.learner.td3.*)")
          .boolean(
              "mirror", [](auto& c) -> auto& { return c.mirror; },
              "td3: each minibatch sample reflected left-right with probability ½ "
              "(learn/mirror.h)")
          .integer(
              "seed", [](auto& c) -> auto& { return c.seed; }, 0, 1LL << 53,
              "every random stream (an experiment sets it to its own seed)");
  return t;
}

LearnerConfig LearnerConfig::from_config(const ConfigNode& n) {
  return from_config(n, LearnerConfig());
}

LearnerConfig LearnerConfig::from_config(const ConfigNode& n, LearnerConfig d) {
  schema().read(n, d);
  if (d.sde_period > 0 && d.noise_correlation > 0.0)
    n.at(n.has("sde_period") ? "sde_period" : "noise_correlation")
        .fail("state-dependent noise (sde_period) does not combine with noise_correlation");
  if (n.has("actor_step")) d.actor_step = StepSizeConfig::from_config(n.at("actor_step"));
  if (n.has("critic_step")) d.critic_step = StepSizeConfig::from_config(n.at("critic_step"));
  if (n.has("risk")) d.risk = FallRiskConfig::from_config(n.at("risk"));
  if (n.has("td3")) d.td3 = Td3Config::from_config(n.at("td3"));
  if (d.mirror && d.algorithm != "td3")
    n.at("mirror").fail("the reflected samples are TD3's (algorithm \"td3\"), not ACER's");
  if (d.algorithm == "td3")
    for (const auto& [key, step] :
         {std::pair<const char*, const StepSizeConfig*>{"actor_step", &d.actor_step},
          {"critic_step", &d.critic_step}})
      if (make_step_size(*step)->needs_gradient_at())
        n.at(n.has(key) ? key : "algorithm")
            .fail(std::string("td3 takes adam or constant step sizes (") + key + ")");
  return d;
}

nlohmann::json LearnerConfig::to_json() const {
  auto vec = [](const Eigen::VectorXd& v) {
    return std::vector<double>(v.data(), v.data() + v.size());
  };
  auto rows = [&](const Eigen::MatrixXd& m) {
    std::vector<std::vector<double>> r;
    for (Eigen::Index k = 0; k < m.rows(); ++k) r.push_back(vec(m.row(k).transpose()));
    return r;
  };
  // the keys of the table, and what the caller sets (dimensions, intervals, masks)
  nlohmann::json j = {{"state_dim", state_dim},
                      {"action_dim", action_dim},
                      {"a_min", vec(a_min)},
                      {"a_max", vec(a_max)},
                      {"sigma", vec(sigma)},
                      {"actor_input_mask", vec(actor_input_mask)},
                      {"actor_weight_mask", rows(actor_weight_mask)},
                      {"critic_input_mask", vec(critic_input_mask)},
                      {"actor_step", actor_step.to_json()},
                      {"critic_step", critic_step.to_json()},
                      {"risk", risk.to_json()},
                      {"td3", td3.to_json()}};
  schema().write(*this, j);
  return j;
}

Learner::Learner(LearnerConfig cfg, const Standardizer& state_scaler)
    : cfg_(std::move(cfg)),
      actor_(cfg_.state_dim, cfg_.actor_hidden, or_constant(cfg_.a_min, cfg_.action_dim, -1.0),
             or_constant(cfg_.a_max, cfg_.action_dim, 1.0),
             or_constant(cfg_.sigma, cfg_.action_dim, 0.1), state_scaler),
      critic_(cfg_.state_dim, cfg_.critic_hidden, state_scaler),
      actor_step_(make_step_size(cfg_.actor_step)),
      critic_step_(make_step_size(cfg_.critic_step)),
      acer_(cfg_.acer),
      opt_rng_(stream_seed(cfg_.seed, kReplay)),
      db_(cfg_.replay_capacity, cfg_.state_dim, cfg_.action_dim),
      control_rng_(stream_seed(cfg_.seed, kNoise)) {
  if (actor_.action_dim() != cfg_.action_dim)
    throw std::invalid_argument("learner: a_min/a_max/sigma must have action_dim entries");
  if (!(cfg_.acer.gamma > 0.0 && cfg_.acer.gamma < 1.0) ||
      !(cfg_.acer.lambda >= 0.0 && cfg_.acer.lambda < 1.0) || !(cfg_.acer.b > 1.0))
    throw std::invalid_argument("learner: expected γ ∈ (0,1), λ ∈ [0,1), b > 1");
  actor_.set_input_mask(cfg_.actor_input_mask);
  actor_.set_weight_mask(cfg_.actor_weight_mask);
  critic_.set_input_mask(cfg_.critic_input_mask);
  if (cfg_.sde_period > 0 && cfg_.noise_correlation > 0.0)
    throw std::invalid_argument(
        "learner: state-dependent noise does not combine with noise_correlation");
  actor_.set_state_dependent_noise(cfg_.sde_period > 0);
  actor_.set_output(parse_actor_output(cfg_.actor_output));
  actor_.init(stream_seed(cfg_.seed, kActorInit), cfg_.actor_output_gain);
  critic_.init(stream_seed(cfg_.seed, kCriticInit), cfg_.critic_output_gain);
  if (cfg_.risk.enabled()) {
    risk_ = Critic(cfg_.state_dim, cfg_.critic_hidden, state_scaler);
    risk_.set_input_mask(cfg_.critic_input_mask);
    risk_.init(stream_seed(cfg_.seed, kRiskInit), cfg_.critic_output_gain);
    risk_step_ = make_step_size(cfg_.critic_step);
    multiplier_ = cfg_.risk.multiplier;
  }
  if (cfg_.algorithm == "td3") {
    if (make_step_size(cfg_.actor_step)->needs_gradient_at())
      throw std::invalid_argument("learner: td3 takes adam or constant step sizes");
    td3_ = std::make_unique<Td3>(cfg_.td3, actor_, critic_, cfg_.risk.enabled(), cfg_.critic_step,
                                 stream_seed(cfg_.seed, kTd3Init));
  } else if (cfg_.algorithm != "acer") {
    throw std::invalid_argument("learner: unknown algorithm '" + cfg_.algorithm + "'");
  }
  if (cfg_.mirror &&
      (!td3_ || cfg_.action_dim != kActionDim ||
       (cfg_.state_dim != learner_state_dim(false) && cfg_.state_dim != learner_state_dim(true))))
    throw std::invalid_argument(
        "learner: mirror needs td3, the full learner state and the 8 actions");
  good_actor_ = actor_.params();
  good_critic_ = critic_.params();
  good_risk_ = risk_.params();
  if (cfg_.max_backlog <= 0.0) cfg_.max_backlog = 100.0 * std::max(cfg_.cap, 1.0);
  snapshot_ = actor_;
  snapshot_version_ = 0;
}

Learner::~Learner() {
  stop();
  if (batch_thread_.joinable()) {
    {
      std::lock_guard<std::mutex> lk(batch_mu_);
      batch_quit_ = true;
    }
    batch_cv_.notify_all();
    batch_thread_.join();
  }
}

Learner::Action Learner::act(const Eigen::VectorXd& x) {
  {
    std::lock_guard<std::mutex> lk(snap_mu_);
    if (control_version_ != snapshot_version_) {
      control_actor_ = snapshot_;
      control_version_ = snapshot_version_;
    }
  }
  if (cfg_.sde_period > 0) {  // Algorithm 1, line 2, with state-dependent noise
    if (sde_eps_.size() == 0 || sde_acts_ >= cfg_.sde_period) {
      std::normal_distribution<double> n01;
      sde_eps_.resize(control_actor_.action_dim(), control_actor_.state_dim());
      for (Eigen::Index i = 0; i < sde_eps_.size(); ++i) sde_eps_.data()[i] = n01(control_rng_);
      sde_acts_ = 0;
    }
    ++sde_acts_;
    GaussianActor::Sample s = control_actor_.sample(x, sde_eps_, control_rng_);
    return {std::move(s.u), std::move(s.mean), s.log_density};
  }
  GaussianActor::Sample s = control_actor_.sample(x, control_rng_);  // Algorithm 1, line 2
  const double c = cfg_.noise_correlation;
  if (c > 0.0) {
    const Eigen::VectorXd& sigma = control_actor_.sigma();
    const Eigen::VectorXd xi = (s.u - s.mean).cwiseQuotient(sigma);  // the fresh N(0, I) draw
    const Eigen::VectorXd z = noise_z_.size() == xi.size()
                                  ? Eigen::VectorXd(c * noise_z_ + std::sqrt(1 - c * c) * xi)
                                  : xi;
    s.log_density += 0.5 * xi.squaredNorm() - 0.5 * z.squaredNorm();  // ln N(u; μ, diag σ²)
    s.u = s.mean + sigma.cwiseProduct(z);                             // eq. 2.4, η = σ ⊙ z
    noise_z_ = z;
  }
  return {std::move(s.u), std::move(s.mean), s.log_density};
}

void Learner::reset_noise() {
  noise_z_.resize(0);
  sde_eps_.resize(0, 0);
}

Eigen::VectorXd Learner::mean_action(const Eigen::VectorXd& x) {
  std::lock_guard<std::mutex> lk(snap_mu_);
  return snapshot_.mean(x);
}

void Learner::register_sample(const Transition& t) {
  if (batch_requested_)
    throw std::logic_error("learner: register_sample while a batch of replay steps runs");
  if (!std::isfinite(t.r)) {
    diverge("the reward is not finite at control step " + std::to_string(control_steps_ + 1));
    return;
  }
  if (!t.x.allFinite() || !t.x_next.allFinite() || !t.u.allFinite() ||
      !std::isfinite(t.log_density)) {
    diverge("a sample (state, action or density) is not finite at control step " +
            std::to_string(control_steps_ + 1));
    return;
  }
  {
    std::lock_guard<std::mutex> lk(db_mu_);
    db_.add(t);  // Algorithm 1, line 3 (sizes checked; throws std::invalid_argument)
    ++control_steps_;
    if (cfg_.risk.enabled()) multiplier_ = next_multiplier(cfg_.risk, multiplier_, t.terminal);
    if (db_.size() >= cfg_.min_replay_size && !diverged_) {
      pending_ += intensity(cfg_, control_steps_);  // Algorithm 1, line 4: K += v(t)
      if (running_ && pending_ > cfg_.max_backlog) {
        dropped_ += pending_ - cfg_.max_backlog;
        pending_ = cfg_.max_backlog;
      }
    }
  }
  cv_.notify_one();
}

void Learner::diverge(const std::string& why) {
  {
    std::lock_guard<std::mutex> lk(db_mu_);
    if (diverged_) return;
    message_ = why;
    diverged_ = true;
    pending_ = 0.0;
  }
  cv_.notify_all();
}

bool Learner::replay_one() {
  if (td3_) return replay_td3();
  std::lock_guard<std::mutex> learn(learn_mu_);
  double mu = 0.0;
  {
    std::lock_guard<std::mutex> lk(db_mu_);
    if (db_.size() == 0 || diverged_) return false;
    const int i = db_.draw_start(opt_rng_);  // Algorithm 1, line 10
    const int K = acer_.draw_K(opt_rng_);
    db_.window(i, K, window_);  // copied: the control thread may add meanwhile
    mu = multiplier_;
  }
  // Algorithm 1, lines 11-14
  const bool actor_learns = replay_steps_ >= cfg_.actor_warmup;
  std::optional<RiskTerm> risk;
  if (cfg_.risk.enabled()) risk.emplace(RiskTerm{risk_, *risk_step_, cfg_.risk.gamma, mu});
  const ReplayStepInfo info = acer_.step_window(
      actor_, critic_, window_, *actor_step_, *critic_step_, actor_learns, risk ? &*risk : nullptr);
  const long long n = ++replay_steps_;
  last_D_ = info.D;
  if (!info.finite || !all_finite(actor_.params()) || !all_finite(critic_.params()) ||
      !all_finite(risk_.params())) {
    actor_.params() = good_actor_;
    critic_.params() = good_critic_;
    risk_.params() = good_risk_;
    diverge(std::string(!info.finite ? "D is not finite" : "the weights are not finite") +
            " at replay step " + std::to_string(n) + "; the last good parameters are kept");
    publish();
    return false;
  }
  note_step(n, std::abs(info.D), std::abs(info.D_risk));
  return true;
}

void Learner::note_step(long long n, double abs_D, double abs_D_risk) {
  const double avg = double(std::min<long long>(n, 1000));
  mean_abs_D_ += (abs_D - mean_abs_D_) / avg;
  mean_abs_D_risk_ += (abs_D_risk - mean_abs_D_risk_) / avg;
  if (n % cfg_.backup_every == 0) {
    good_actor_ = actor_.params();
    good_critic_ = critic_.params();
    good_risk_ = risk_.params();
    if (td3_) td3_->backup();
  }
}

namespace {
// learn.learner.mirror: each sample of the minibatch reflected with probability ½ (one bit of
// the replay stream per sample, the same on every platform)
void reflect_half(ReplayBuffer::Batch& b, std::mt19937_64& rng) {
  for (Eigen::Index c = 0; c < b.X.cols(); ++c) {
    if ((rng() & 1u) == 0) continue;
    b.X.col(c) = mirror_state(b.X.col(c));
    b.Xn.col(c) = mirror_state(b.Xn.col(c));
    b.U.col(c) = mirror_action(b.U.col(c));
  }
}
}  // namespace

// the td3 algorithm's replay step (learn/td3.h): a minibatch drawn uniformly, with replacement;
// the Stats' D is the mean TD error Q_1 − y, |D| its mean absolute value
bool Learner::replay_td3() {
  std::lock_guard<std::mutex> learn(learn_mu_);
  double mu = 0.0;
  {
    std::lock_guard<std::mutex> lk(db_mu_);
    if (db_.size() == 0 || diverged_) return false;
    batch_idx_.resize(std::size_t(cfg_.td3.batch));
    for (int& i : batch_idx_) i = db_.draw_start(opt_rng_);
    db_.batch(batch_idx_, batch_);  // copied: the control thread may add meanwhile
    mu = multiplier_;
  }
  if (cfg_.mirror) reflect_half(batch_, opt_rng_);
  const bool actor_learns = replay_steps_ >= cfg_.actor_warmup;
  const Td3Risk risk{cfg_.risk.gamma, mu};
  const Td3StepInfo info = td3_->step(actor_, batch_, cfg_.acer.gamma, opt_rng_, *actor_step_,
                                      actor_learns, cfg_.risk.enabled() ? &risk : nullptr);
  const long long n = ++replay_steps_;
  last_D_ = info.td_mean;
  if (!info.finite || !all_finite(actor_.params()) || !td3_->finite()) {
    actor_.params() = good_actor_;
    td3_->restore_backup();
    diverge(std::string("td3: a loss or the weights are not finite at replay step ") +
            std::to_string(n) + "; the last good parameters are kept");
    publish();
    return false;
  }
  note_step(n, info.td_abs, info.td_abs_risk);
  return true;
}

void Learner::publish() {
  std::lock_guard<std::mutex> lk(snap_mu_);
  snapshot_.params() = actor_.params();
  ++snapshot_version_;
}

int Learner::run_pending(long long max) {
  if (running_) throw std::logic_error("learner: run_pending while the optimisation thread runs");
  int done = 0;
  while (max < 0 || done < max) {
    {
      std::lock_guard<std::mutex> lk(db_mu_);
      if (pending_ < 1.0 || diverged_) break;
      pending_ -= 1.0;
    }
    if (!replay_one()) break;
    ++done;
  }
  if (done > 0) {
    std::lock_guard<std::mutex> learn(learn_mu_);
    publish();
  }
  return done;
}

void Learner::begin_pending() {
  if (running_) throw std::logic_error("learner: begin_pending while the optimisation thread runs");
  if (batch_requested_) throw std::logic_error("learner: begin_pending twice without finish");
  long long n = 0;
  {
    std::lock_guard<std::mutex> lk(db_mu_);
    n = (pending_ >= 1.0 && !diverged_) ? (long long)(pending_) : 0;  // run_pending's whole steps
  }
  batch_requested_ = true;
  if (!batch_thread_.joinable()) batch_thread_ = std::thread([this] { batch_main(); });
  {
    std::lock_guard<std::mutex> lk(batch_mu_);
    batch_steps_ = n;
    batch_busy_ = true;
  }
  batch_cv_.notify_all();
}

int Learner::finish_pending() {
  if (!batch_requested_) return 0;
  std::unique_lock<std::mutex> lk(batch_mu_);
  batch_cv_.wait(lk, [this] { return !batch_busy_; });
  batch_requested_ = false;
  return batch_done_;
}

void Learner::batch_main() {
  std::unique_lock<std::mutex> lk(batch_mu_);
  for (;;) {
    batch_cv_.wait(lk, [this] { return batch_quit_ || batch_busy_; });
    if (batch_quit_) return;
    const long long n = batch_steps_;
    lk.unlock();
    int done = 0;
    try {
      done = run_pending(n);
    } catch (const std::exception& e) {  // sizes were checked at registration: not expected
      diverge(std::string("replay step failed: ") + e.what());
    }
    lk.lock();
    batch_done_ = done;
    batch_busy_ = false;
    batch_cv_.notify_all();
  }
}

void Learner::start() {
  if (running_) return;
  stop_ = false;
  running_ = true;
  thread_ = std::thread([this] { thread_main(); });
}

void Learner::stop() {
  if (!running_) return;
  {
    std::lock_guard<std::mutex> lk(db_mu_);
    stop_ = true;
  }
  cv_.notify_all();
  if (thread_.joinable()) thread_.join();
  running_ = false;
}

void Learner::thread_main() {
  long long since_publish = 0;
  for (;;) {
    {
      std::unique_lock<std::mutex> lk(db_mu_);
      if (pending_ < 1.0 && since_publish > 0) {
        lk.unlock();
        std::lock_guard<std::mutex> learn(learn_mu_);
        publish();
        since_publish = 0;
        lk.lock();
      }
      cv_.wait(lk, [this] { return stop_ || (pending_ >= 1.0 && !diverged_); });
      if (stop_) break;
      pending_ -= 1.0;
    }
    if (!replay_one()) continue;
    if (++since_publish >= cfg_.publish_every) {
      std::lock_guard<std::mutex> learn(learn_mu_);
      publish();
      since_publish = 0;
    }
  }
  if (since_publish > 0) {
    std::lock_guard<std::mutex> learn(learn_mu_);
    publish();
  }
}

Learner::Stats Learner::stats() const {
  Stats s;
  {
    std::lock_guard<std::mutex> lk(db_mu_);
    s.control_steps = control_steps_;
    s.pending = pending_;
    s.dropped = dropped_;
    s.database_size = db_.size();
    s.discontinuities = db_.discontinuities();
    s.diverged = diverged_;
    s.message = message_;
    s.target_steps_per_control_step = intensity(cfg_, control_steps_);
    s.risk_multiplier = multiplier_;
  }
  s.replay_steps = replay_steps_;
  s.steps_per_control_step =
      s.control_steps > 0 ? double(s.replay_steps) / double(s.control_steps) : 0.0;
  std::lock_guard<std::mutex> learn(learn_mu_);
  s.actor_rate = actor_step_->rate();
  s.critic_rate = td3_ ? td3_->q_rate() : critic_step_->rate();
  s.last_D = last_D_;
  s.mean_abs_D = mean_abs_D_;
  s.mean_abs_D_risk = mean_abs_D_risk_;
  return s;
}

GaussianActor Learner::actor() const {
  std::lock_guard<std::mutex> learn(learn_mu_);
  return actor_;
}

void Learner::set_actor_params(const Eigen::VectorXd& params) {
  if (params.size() != actor_.num_params())
    throw std::invalid_argument("learner: an actor of " + std::to_string(params.size()) +
                                " weights for one of " + std::to_string(actor_.num_params()));
  if (!params.allFinite()) throw std::invalid_argument("learner: a non-finite actor weight");
  std::lock_guard<std::mutex> learn(learn_mu_);
  actor_.params() = params;
  good_actor_ = params;
  publish();
}

Critic Learner::critic() const {
  std::lock_guard<std::mutex> learn(learn_mu_);
  return critic_;
}

Critic Learner::risk_critic() const {
  std::lock_guard<std::mutex> learn(learn_mu_);
  return risk_;
}

nlohmann::json Learner::to_json() const {
  std::lock_guard<std::mutex> learn(learn_mu_);
  long long cs;
  double mu;
  {
    std::lock_guard<std::mutex> lk(db_mu_);
    cs = control_steps_;
    mu = multiplier_;
  }
  nlohmann::json j = {
      {"format", "bipedlab-learner"},
      {"version", 1},
      {"config", cfg_.to_json()},
      {"actor", actor_.to_json()},
      {"critic", critic_.to_json()},
      {"actor_step", actor_step_->state_json()},
      {"critic_step", critic_step_->state_json()},
      {"counters", {{"control_steps", cs}, {"replay_steps", replay_steps_.load()}}}};
  if (cfg_.risk.enabled())
    j["risk"] = {
        {"critic", risk_.to_json()}, {"step", risk_step_->state_json()}, {"multiplier", mu}};
  if (td3_) j["td3"] = td3_->to_json();
  return j;
}

void Learner::save(const std::string& path) const {
  const std::string text = to_json().dump();
  std::ofstream f(path);
  if (!f) throw std::runtime_error(path + ": cannot write");
  f << text << '\n';
  if (!f) throw std::runtime_error(path + ": write failed");
}

void Learner::load(const ConfigNode& n) {
  n.expect_keys({"format", "version", "config", "actor", "critic", "actor_step", "critic_step",
                 "counters", "risk", "td3"});
  if (n.string("format") != "bipedlab-learner")
    n.at("format").fail("expected \"bipedlab-learner\"");
  n.integer("version", 1, 1);
  // everything is parsed before anything changes
  GaussianActor a = GaussianActor::from_config(n.at("actor"), cfg_.state_dim, cfg_.action_dim);
  Critic c = Critic::from_config(n.at("critic"), cfg_.state_dim);
  a.set_state_dependent_noise(cfg_.sde_period > 0);  // the config's exploration
  // the weights mean another μ under another output: a file of the other one is refused
  if (actor_output_name(a.output()) != cfg_.actor_output)
    n.at("actor").fail(std::string("an actor with output '") + actor_output_name(a.output()) +
                       "', the config's actor_output is '" + cfg_.actor_output + "'");
  std::unique_ptr<StepSize> as = make_step_size(cfg_.actor_step);
  std::unique_ptr<StepSize> cst = make_step_size(cfg_.critic_step);
  as->load_state(n.at("actor_step"), a.num_params());
  cst->load_state(n.at("critic_step"), c.num_params());
  Critic risk;
  std::unique_ptr<StepSize> rs;
  double mu = 0.0;
  if (cfg_.risk.enabled() != n.has("risk"))
    n.fail(cfg_.risk.enabled() ? "no fall-risk critic ('risk'), the config has one"
                               : "a fall-risk critic ('risk'), the config has none");
  if (n.has("risk")) {
    const ConfigNode r = n.at("risk");
    r.expect_keys({"critic", "step", "multiplier"});
    risk = Critic::from_config(r.at("critic"), cfg_.state_dim);
    rs = make_step_size(cfg_.critic_step);
    rs->load_state(r.at("step"), risk.num_params());
    mu = r.number("multiplier", 0.0, cfg_.risk.multiplier_max);
  }
  const ConfigNode cn = n.at("counters");
  cn.expect_keys({"control_steps", "replay_steps"});
  const long long control = cn.integer("control_steps", 0, 1LL << 62);
  const long long replay = cn.integer("replay_steps", 0, 1LL << 62);
  if (bool(td3_) != n.has("td3"))
    n.fail(td3_ ? "no td3 critics ('td3'), the config's algorithm is td3"
                : "td3 critics ('td3'), the config's algorithm is acer");
  if (running_) throw std::logic_error("learner: load while the optimisation thread runs");
  std::lock_guard<std::mutex> learn(learn_mu_);
  if (td3_) td3_->load(n.at("td3"));  // its last: nothing changes when it throws
  actor_ = std::move(a);
  critic_ = std::move(c);
  actor_step_ = std::move(as);
  critic_step_ = std::move(cst);
  risk_ = std::move(risk);
  risk_step_ = std::move(rs);
  good_risk_ = risk_.params();
  acer_ = Acer(cfg_.acer);  // drops scratch copies of the old networks (scalers may differ)
  good_actor_ = actor_.params();
  good_critic_ = critic_.params();
  {
    std::lock_guard<std::mutex> lk(db_mu_);
    control_steps_ = control;
    multiplier_ = mu;
  }
  replay_steps_ = replay;
  std::lock_guard<std::mutex> lk(snap_mu_);
  snapshot_ = actor_;
  ++snapshot_version_;
}

void Learner::load_file(const std::string& path) { load(ConfigNode::load_file(path)); }

std::string Learner::database_bytes() const {
  std::lock_guard<std::mutex> lk(db_mu_);
  return db_.serialize();
}

ReplayBuffer Learner::database() const {
  std::lock_guard<std::mutex> lk(db_mu_);
  return db_;
}

nlohmann::json Learner::run_state() const {
  std::lock_guard<std::mutex> learn(learn_mu_);
  std::ostringstream opt, control;
  opt << opt_rng_;
  control << control_rng_;  // the control thread's: call between control steps
  std::lock_guard<std::mutex> lk(db_mu_);
  return {{"pending", pending_},  {"dropped", dropped_},
          {"last_D", last_D_},    {"mean_abs_D", mean_abs_D_},
          {"opt_rng", opt.str()}, {"control_rng", control.str()},
          {"message", message_},  {"diverged", diverged_.load()}};
}

void Learner::restore(const std::string& database, const ConfigNode& n) {
  n.expect_keys({"pending", "dropped", "last_D", "mean_abs_D", "opt_rng", "control_rng", "message",
                 "diverged"});
  const double pending = n.number("pending", 0.0, 1e15);
  const double dropped = n.number("dropped", 0.0, 1e18);
  const double last_D = n.number("last_D", -1e300, 1e300);
  const double mean_abs_D = n.number("mean_abs_D", 0.0, 1e300);
  std::mt19937_64 opt, control;
  for (const auto& [key, rng] :
       {std::pair<const char*, std::mt19937_64*>{"opt_rng", &opt}, {"control_rng", &control}}) {
    std::istringstream in(n.string(key));
    in >> *rng;
    if (!in) n.at(key).fail("expected a random engine's state");
  }
  ReplayBuffer db(cfg_.replay_capacity, cfg_.state_dim, cfg_.action_dim);
  db.deserialize(database);
  if (running_) throw std::logic_error("learner: restore while the optimisation thread runs");
  std::lock_guard<std::mutex> learn(learn_mu_);
  opt_rng_ = opt;
  last_D_ = last_D;
  mean_abs_D_ = mean_abs_D;
  std::lock_guard<std::mutex> lk(db_mu_);
  db_ = std::move(db);
  pending_ = pending;
  dropped_ = dropped;
  control_rng_ = control;
  message_ = n.string("message");
  diverged_ = n.boolean("diverged");
}

}  // namespace bipedlab
