// rl_learner: Algorithm 1's two threads around the actor, the critic, the replay database and
// the two step-size estimators.
//  - control thread: act(x) draws u ~ π(·|x; θ) from a snapshot of the actor (copied under a
//    lock, never blocked by a replay step); register_sample(t) stores the sample and adds
//    v(t) = min(ramp·t, cap) pending replay steps (t = control steps registered so far).
//  - optimisation: start() runs a thread that performs pending steps (real-time mode); or the
//    caller runs them with run_pending() (lockstep mode: deterministic for the config's seed);
//    or begin_pending() / finish_pending() perform them on a worker thread while the caller
//    steps the robot (lockstep with overlap: as deterministic, both cores busy).
// A non-finite D, weight or reward stops learning with a message; the actor and critic keep the
// last parameters that passed the check. Save/load of the whole learning state as JSON.
#pragma once

#include <Eigen/Core>
#include <atomic>
#include <condition_variable>
#include <cstdint>
#include <memory>
#include <mutex>
#include <nlohmann/json.hpp>
#include <random>
#include <string>
#include <thread>
#include <vector>

#include "core/config.h"
#include "learn/acer.h"
#include "learn/experience_replay.h"
#include "learn/fall_risk.h"
#include "learn/rl_policy.h"
#include "learn/step_size.h"
#include "learn/td3.h"

namespace bipedlab {

struct LearnerConfig {
  int state_dim = 47;               // x (the robot's state, thesis §5.4)
  int action_dim = 8;               // u_θ (the optimization space)
  int actor_hidden = 240;           // N_A
  int critic_hidden = 480;          // N_C
  double actor_output_gain = 0.01;  // fresh actor: μ ≈ 0
  // φ of the actor's mean μ = c + h ⊙ φ(y) (GaussianActor): "linear" (y unbounded) or "tanh"
  // (μ ∈ [a_min, a_max], the thesis's "scaled to cover [a_min, a_max]", §5.4)
  std::string actor_output = "linear";
  // fresh critic: its output weights × this (1: uniform ±1/√fan_in; small: V ≈ 0 and flat, so
  // the actor does not climb the slopes of a random critic through V(x_{t+1}) in D)
  double critic_output_gain = 1.0;
  // the actor's output interval and noise, in the action's units (radians in the robot);
  // empty: a_min = −1, a_max = 1, σ = 0.1 per output
  Eigen::VectorXd a_min, a_max, sigma;
  // the state features the actor sees (1) or holds at their mean (0); empty: all (the thesis).
  Eigen::VectorXd actor_input_mask;
  // the same for the critic; empty: all (the thesis)
  Eigen::VectorXd critic_input_mask;
  // a linear actor's structure (action_dim × state_dim, 0/1; GaussianActor::set_weight_mask):
  // empty: every weight
  Eigen::MatrixXd actor_weight_mask;
  int replay_capacity = 10000;  // N
  AcerConfig acer;              // γ, λ, b
  // v(t) = min(ramp·t, cap) replay steps per control step, t counted in control steps
  double ramp = 0.1;
  double cap = 10.0;
  int min_replay_size = 1;  // no replay steps are added while the database is smaller
  // replay steps in which only the critic learns, before the actor's first update (a fresh
  // critic's D is mostly its own error: the actor would follow noise)
  long long actor_warmup = 0;
  // temporally correlated exploration: the standardised noise z of act() follows
  // z_t = c·z_{t−1} + √(1 − c²)·ξ_t (an Ornstein-Uhlenbeck process sampled per act, ξ ~ N(0, I)),
  // so u = μ + σ ⊙ z keeps its marginal N(μ, σ²) (eq. 2.4), whose density is the one stored;
  // 0: independent noise (the thesis). reset_noise() restarts it (an episode's start)
  double noise_correlation = 0.0;
  // state-dependent exploration (GaussianActor::set_state_dependent_noise): ε is drawn afresh
  // every sde_period acts and at reset_noise(), so each stretch explores one change of the
  // weights; 0: off (the thesis). Not with noise_correlation.
  int sde_period = 0;
  double max_backlog = 0.0;  // real-time mode: pending steps beyond are dropped (0: 100·cap)
  // lockstep: a learner step's replay steps run on a worker thread while the robot walks the
  // next learner step, whose action comes from the actor before them (one learner step behind
  // the replays); false: between the steps, in the caller's thread (Algorithm 2, line 10).
  // The caller (the experiment) reads it; the Learner offers both.
  bool overlap = false;
  int publish_every = 10;  // real-time mode: the acting snapshot is refreshed this often
  int backup_every = 100;  // last-good copies for divergence, every this many replay steps
  StepSizeConfig actor_step, critic_step;
  // the fall-risk critic and its multiplier (learn/fall_risk.h; off by default): F has the
  // critic's size, inputs and step-size config
  FallRiskConfig risk;
  // the replay step's algorithm: "acer" (the thesis's actor-critic with experience replay) or
  // "td3" (learn/td3.h: twin Q critics on minibatches of the same database, the actor's mean as
  // a deterministic policy; γ is acer's gamma, a replay step is one minibatch, the fall risk
  // becomes a cost critic Q_f; the V critic stays untrained)
  std::string algorithm = "acer";
  Td3Config td3;
  // td3: each sample of a minibatch is reflected left-right with probability ½ (learn/mirror.h:
  // the robot's symmetry as data; not in the thesis). Needs the full learner state and the 8
  // actions
  bool mirror = false;
  std::uint64_t seed = 1;  // every random stream (initial weights, noise, i, K)

  // the scalar keys (not the dimensions or a_min/a_max/σ, which the caller sets):
  // actor_hidden, critic_hidden, actor_output_gain, actor_output, replay_capacity, gamma, lambda,
  // b, ramp, cap, min_replay_size, max_backlog, publish_every, backup_every, actor_step {..},
  // critic_step {..}, seed, actor_warmup. Unknown keys or impossible values throw ConfigError
  // naming the key.
  static LearnerConfig from_config(const ConfigNode& n);
  static LearnerConfig from_config(const ConfigNode& n, LearnerConfig defaults);
  nlohmann::json to_json() const;
  // the keys' table (core/config_schema.h)
  static const ConfigSection<LearnerConfig>& schema();
};

class Learner {
 public:
  // the scaler standardises the state for both networks (per-feature mean and std)
  Learner(LearnerConfig cfg, const Standardizer& state_scaler);
  ~Learner();
  Learner(const Learner&) = delete;
  Learner& operator=(const Learner&) = delete;

  const LearnerConfig& config() const { return cfg_; }

  struct Action {
    Eigen::VectorXd u;         // u_θ = μ + η (add it to u_ip)
    Eigen::VectorXd mean;      // μ (the deterministic policy, for evaluation)
    double log_density = 0.0;  // ln π(u | x; θ): store it with the sample
  };
  // control thread only (it owns the noise stream)
  Action act(const Eigen::VectorXd& x);
  // control thread: the correlated noise starts again from a fresh draw (LearnerConfig::
  // noise_correlation); call at an episode's start
  void reset_noise();
  // μ(x) of the latest snapshot (evaluation walks)
  Eigen::VectorXd mean_action(const Eigen::VectorXd& x);
  // control thread: Algorithm 1 lines 3-4. A non-finite sample stops learning (diverged).
  void register_sample(const Transition& t);

  // lockstep mode: perform up to max pending replay steps in the caller's thread; returns the
  // number performed. Not while the thread runs (throws std::logic_error).
  int run_pending(long long max = -1);
  // lockstep with overlap: begin_pending() hands the replay steps pending now to a worker thread
  // and returns at once; finish_pending() waits for them and returns the number performed. The
  // same steps, in the same order, as run_pending() at begin_pending(): deterministic, since
  // register_sample() in between throws std::logic_error. act() may run meanwhile (it uses the
  // snapshot published before the batch). Not while the real-time thread runs (logic_error);
  // a second begin_pending() before finish_pending() throws logic_error too.
  void begin_pending();
  int finish_pending();
  bool batch_running() const { return batch_requested_; }
  // real-time mode
  void start();
  void stop();  // finishes the step in progress; pending steps stay pending
  bool running() const { return running_; }

  struct Stats {
    long long control_steps = 0;
    long long replay_steps = 0;
    double pending = 0.0;
    double dropped = 0.0;                        // real-time backlog beyond max_backlog
    double steps_per_control_step = 0.0;         // achieved: replay_steps / control_steps
    double target_steps_per_control_step = 0.0;  // v(t) now
    double actor_rate = 0.0, critic_rate = 0.0;  // current β_θ, β_v
    double last_D = 0.0;
    double mean_abs_D = 0.0;       // over the last 1000 replay steps (exponential average)
    double risk_multiplier = 0.0;  // μ now (0 without a fall-risk critic)
    double mean_abs_D_risk = 0.0;  // |D_f| as mean_abs_D
    int database_size = 0;
    long long discontinuities = 0;
    bool diverged = false;
    std::string message;  // why learning stopped
  };
  Stats stats() const;
  bool diverged() const { return diverged_; }

  // consistent copies (taken between replay steps)
  GaussianActor actor() const;
  // the actor's weights replaced (e.g. by an earlier actor's: the experiment's learn.rollback_
  // after), between replay steps; the step sizes' state goes on. Throws std::invalid_argument on
  // a different size or a non-finite weight
  void set_actor_params(const Eigen::VectorXd& params);
  Critic critic() const;
  // the fall-risk critic F (an empty Critic without one)
  Critic risk_critic() const;

  // {"format":"bipedlab-learner","version":1, "config":..., "actor":..., "critic":...,
  //  "actor_step":..., "critic_step":..., "counters":...}; the database is not saved
  nlohmann::json to_json() const;
  void save(const std::string& path) const;  // throws std::runtime_error naming the file
  // restores actor, critic (with their scalers), step-size state and counters; throws
  // ConfigError naming the field when a shape or the format does not match this learner
  void load(const ConfigNode& n);
  void load_file(const std::string& path);
  // checkpoints (docs/experiment-db.md): what to_json leaves out — the replay database
  // (ReplayBuffer::serialize) and the run state (pending and dropped replay steps, the random
  // streams, D's averages); restore() after load() continues the run as it would have gone on.
  // restore throws std::invalid_argument / ConfigError naming what does not fit; not while the
  // thread runs
  std::string database_bytes() const;
  ReplayBuffer database() const;  // a copy (its serialize() may then run on another thread)
  nlohmann::json run_state() const;
  void restore(const std::string& database, const ConfigNode& run_state);

 private:
  bool replay_one();  // one replay step; false if none could be done
  bool replay_td3();  // replay_one with the td3 algorithm
  void note_step(long long n, double abs_D, double abs_D_risk);  // D's averages, backups
  void publish();                                                // refresh the acting snapshot
  void diverge(const std::string& why);
  void thread_main();
  void batch_main();  // the overlap worker

  LearnerConfig cfg_;
  // learning state (the optimising party holds learn_mu_ during a step)
  mutable std::mutex learn_mu_;
  GaussianActor actor_;
  Critic critic_;
  Critic risk_;  // F, when cfg_.risk.enabled()
  Eigen::VectorXd good_actor_, good_critic_, good_risk_;
  std::unique_ptr<StepSize> actor_step_, critic_step_, risk_step_;
  Acer acer_;
  std::unique_ptr<Td3> td3_;  // the td3 algorithm's critics (null: acer)
  std::vector<int> batch_idx_;
  ReplayBuffer::Batch batch_;
  std::mt19937_64 opt_rng_;
  ReplayBuffer::Window window_;
  double last_D_ = 0.0, mean_abs_D_ = 0.0, mean_abs_D_risk_ = 0.0;

  // database, pending steps, counters
  mutable std::mutex db_mu_;
  std::condition_variable cv_;
  ReplayBuffer db_;
  double pending_ = 0.0, dropped_ = 0.0;
  double multiplier_ = 0.0;  // μ (learn/fall_risk.h), moved by register_sample
  long long control_steps_ = 0;
  std::atomic<long long> replay_steps_{0};
  std::string message_;

  // acting snapshot
  mutable std::mutex snap_mu_;
  GaussianActor snapshot_;
  long long snapshot_version_ = 0;
  GaussianActor control_actor_;  // the control thread's copy
  long long control_version_ = -1;
  std::mt19937_64 control_rng_;
  Eigen::VectorXd noise_z_;  // the correlated noise's state (empty: a fresh draw next)
  // the held ε of state-dependent noise (empty: a fresh draw next); not in run_state(): the
  // experiment checkpoints between episodes and each episode starts with reset_noise()
  Eigen::MatrixXd sde_eps_;
  long long sde_acts_ = 0;  // acts since sde_eps_ was drawn

  std::atomic<bool> diverged_{false};
  std::atomic<bool> running_{false};
  std::atomic<bool> stop_{false};
  std::thread thread_;

  // the overlap worker (begin_pending / finish_pending), started on first use
  std::mutex batch_mu_;
  std::condition_variable batch_cv_;
  std::thread batch_thread_;
  long long batch_steps_ = 0;  // the steps handed over
  int batch_done_ = 0;         // performed, valid once !batch_busy_
  bool batch_busy_ = false, batch_quit_ = false;
  std::atomic<bool> batch_requested_{false};  // between begin_pending and finish_pending
};

}  // namespace bipedlab
