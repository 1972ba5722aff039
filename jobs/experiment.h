// experiment: the thesis's pipeline (§5.2-5.5) as one job on a ControlLink — initial gait →
// record → fit the inverse-prediction policy → check it walks → learn (actor-critic with
// experience replay, Algorithm 2 on top of Algorithm 1) → evaluate the initial and the optimized
// policy on 10 s and 60 s walks. The learner's state and reward come from the StateFrame's raw
// sensors and estimates only; the ground truth, where the link has it, only measures the walks.
#pragma once

#include <atomic>
#include <functional>
#include <nlohmann/json.hpp>
#include <string>
#include <vector>

#include "core/config.h"
#include "core/observation.h"
#include "jobs/policy_jobs.h"
#include "learn/action_space.h"
#include "learn/reward.h"
#include "learn/rl_learner.h"

namespace bipedlab {

struct ExperimentConfig {
  std::uint64_t seed = 1;
  // run the resident's IMU calibration first (a real robot may be calibrated already: false)
  bool calibrate = true;
  // the embedded robot's estimator config file (empty: resources/robot/estimator.json): the
  // top-level "estimator" (a path relative to the config file, made absolute by load), or
  // --estimator; stored with the run, so a resume walks with the same estimator
  std::string estimator;
  RecordConfig record;
  FitConfig fit;
  double check_s = 10.0;  // the fitted policy must walk this long without falling
  // the check walks check_runs times from standing (walk k from the seed seed + k·2^32), each
  // without a fall and at least check_min_speed_cm_s fast (0: any speed); a fit that fails it is
  // fitted again (fit seed + 1, + 2, ...) up to check_fits fits in all (docs/learning.md)
  int check_runs = 1;
  double check_min_speed_cm_s = 0.0;
  int check_fits = 1;
  // learning
  double learn_minutes = 3.0;  // simulated walking time of the learning stage
  double episode_s = 20.0;
  double sigma_deg = 1.0;         // exploration noise of u_θ (per output, degrees)
  double action_range_deg = 5.0;  // u_θ ∈ [−range, range] per output
  // the groups of the state the actor sees (full_state_groups(), and "heading" with
  // state_heading); the default, all of them, is the thesis's
  std::vector<std::string> actor_inputs = full_state_groups();
  // "full": every actor output sees every input it is given; "own_joints" (a linear actor only):
  // output k sees the joint features of its own joints only (expand_action's joints) and the
  // rest of its inputs — the per-output velocity feedback of docs/learning.md's yardstick
  std::string actor_structure = "full";
  // the groups the critic sees; the default, all of them, is the thesis's
  std::vector<std::string> critic_inputs = full_state_groups();
  // the learner's state gains the heading feature (learner_state: ψ, the heading turned since the
  // walk started; not in the thesis): 48 entries. A list of inputs left at its default sees it;
  // a list given sees it only if it names "heading"
  bool state_heading = false;
  int state_dim() const { return learner_state_dim(state_heading); }
  // control steps per learner step: u_θ is drawn, then held this long (its sample's reward is
  // the steps' mean); γ and λ then count learner steps (docs/learning.md)
  int action_repeat = 1;
  // every test_every episodes (0: never) and before the first, a test episode of test_s walks
  // the actor's mean; the best-scoring tested actor is the optimized policy (docs/learning.md)
  int test_every = 0;
  double test_s = 10.0;
  // the selection's re-test: the `finalists` best-scoring tested actors each walk `retest_runs`
  // more tests (the same standing starts for each) after learning, and the best mean of those
  // re-tests is the optimized policy — the best of many noisy tests is the luckiest as often as
  // the best (docs/learning.md). Their walking is reserved from the learning time. 0: off.
  int finalists = 0;
  int retest_runs = 2;
  // the length of each re-test walk (0: test_s); a longer re-test sees the falls and the turning
  // a 10 s test misses
  double retest_s = 0.0;
  double retest_walk_s() const { return retest_s > 0.0 ? retest_s : test_s; }
  // after this many tests in a row below the best test (0: never), the learning actor goes back
  // to the best tested actor's weights and learns on from there (docs/learning.md)
  int rollback_after = 0;
  // the tests walk the Polyak average of the learning actor's weights over the episode ends
  // (ParameterAverage: the mean of the first average_episodes, then an exponential average with
  // that window) instead of its latest weights; the learning goes on from its own (0: off;
  // docs/learning.md)
  int average_episodes = 0;
  double retest_reserve_s() const { return double(finalists) * retest_runs * retest_walk_s(); }
  RewardConfig reward;
  LearnerConfig learner;
  // evaluation: each policy walks eval_runs times each length, run k from its own seed (run 0's
  // is a one-walk evaluation's); the report's speeds are the means over the runs
  double eval_short_s = 10.0, eval_long_s = 60.0;
  int eval_runs = 1;

  // unknown keys, wrong types and impossible values throw ConfigError naming the key
  static ExperimentConfig load(const std::string& path);
  static ExperimentConfig parse(const std::string& text, const std::string& origin);
  nlohmann::json to_json() const;
};

struct EpisodeRecord {
  int episode = 0;
  double sim_s = 0.0;  // learning time at its end
  int steps = 0;
  double reward_mean = 0.0;  // per step
  double reward_std = 0.0;
  double reward_sum = 0.0;
  bool fell = false;
  double speed_cm_s = 0.0;  // evaluation only (ground truth in the sim)
  double actor_rate = 0.0, critic_rate = 0.0, mean_abs_D = 0.0;  // the learner at its end
  // the critic against the episode's Monte-Carlo returns G_t = Σ_k γ^k r_{t+k} (+ γ^n V(x_T)
  // at a time limit), per learner step, with the critic at the episode's end: the correlation of
  // V(x_t) with G_t, the mean of V − G, and the explained variance 1 − var(G − V)/var(G)
  double critic_corr = 0.0, critic_bias = 0.0, critic_ev = 0.0;
  double actor_mean_deg = 0.0;  // RMS of the actor's mean μ over the episode's steps (degrees)
  // the episode's average of μ per output (degrees): the state-independent part of u_θ
  std::vector<double> actor_offset_deg;
  // every field as JSON (checkpoints, a sweep's messages) and back; from_config refuses a
  // missing or unknown key and a wrong type, naming it
  nlohmann::json to_json() const;
  static EpisodeRecord from_config(const ConfigNode& n);
};

// a test episode of the learning stage (the actor's mean from standing, no noise)
struct TestRecord {
  int episode = 0;     // tested after this learning episode (0: before the first)
  double sim_s = 0.0;  // learning time at its end
  int steps = 0;
  bool fell = false;
  double reward_mean = 0.0, score = 0.0;
  double speed_est_cm_s = 0.0;     // fused estimate (what the selection may use)
  double speed_cm_s = 0.0;         // ground truth in the sim: reported, never used
  bool rolled_back = false;        // after it the actor went back to the best tested one
  nlohmann::json to_json() const;  // and back, as EpisodeRecord's
  static TestRecord from_config(const ConfigNode& n);
};

// the selection of the optimized policy among the tested actors: a test that did not fall beats
// one that fell; between two that both fell or both did not, the higher score wins (a tie keeps
// the earlier, so the fresh actor stays unless a later one scores better)
bool better_test(const TestRecord& candidate, const TestRecord& best);

// an estimator config's path, relative to `dir` (empty: the working directory), made absolute
// and checked by loading it (ConfigError names the file and the field)
std::string resolve_estimator_path(const std::string& path, const std::string& dir);
// a report's estimator_config: the file the embedded robot's estimator read (empty: the default)
std::string estimator_config_of(const std::string& path);

// learn.rollback_after: whether the last test ends a run of `after` tests since the best test
// (of episode best_episode) or the last rollback, none of them the best
bool should_roll_back(const std::vector<TestRecord>& tests, int best_episode, int after);

// the mean and the sample standard deviation (0 for fewer than two values; both 0 for none)
struct MeanSd {
  double mean = 0.0, sd = 0.0;
};
MeanSd mean_sd(const std::vector<double>& v);

struct ExperimentResult {
  bool ok = false;
  std::string error;
  nlohmann::json report;
  std::vector<EpisodeRecord> episodes;
  std::vector<TestRecord> tests;
  WalkResult initial_short, optimized_short, initial_long, optimized_long;
  InversePolicy policy;    // with the actor
  InverseDataset dataset;  // the recorded initial gait (its PCA: thesis Fig 5.3)
};

// a run's state after `episode` learning episodes and the test that follows (0: after the check
// stage, the fresh actor's test included): what run_experiment needs to continue the run
// (ExperimentHooks::resume; stored by jobs/experiment_store, docs/experiment-db.md)
struct ExperimentCheckpoint {
  int episode = 0;
  double learned_s = 0.0;      // learning time so far, test episodes included
  double wall_s = 0.0;         // wall time of the run so far, over all its processes
  nlohmann::json learner;      // Learner::to_json(): networks, scalers, step sizes, counters
  nlohmann::json learner_run;  // Learner::run_state(): pending steps, random streams
  std::string replay;          // Learner::database_bytes(): the replay database
  std::vector<EpisodeRecord> episodes;  // every episode so far
  std::vector<TestRecord> tests;
  bool have_best = false;  // the best tested actor so far (the optimized policy's candidate)
  TestRecord best;
  nlohmann::json best_actor;  // GaussianActor::to_json()
  // the best tests so far with their actors, best first (ExperimentConfig::finalists)
  std::vector<std::pair<TestRecord, nlohmann::json>> finalists;
  nlohmann::json average;  // ParameterAverage::to_json() (learn.average_episodes; null: off)
  nlohmann::json report;   // the report's keys set before learning (speed_check_cm_s ...)
  double fit_mse = 0.0;
  InversePolicy policy;    // the fitted inverse-prediction policy (no actor)
  InverseDataset dataset;  // the recorded initial gait
};

// what a host (the app's experiment panel, a recorder) sees of a running experiment and how it
// steers it; every member is optional. The callbacks run on the experiment's thread.
struct ExperimentHooks {
  JobProgress progress;  // a line of text per stage and episode
  // the stage ("record", "fit", "check", "learn", "evaluate") and the fraction of it done (0..1)
  std::function<void(const std::string& stage, double fraction)> stage;
  std::function<void(const EpisodeRecord&)> episode;  // after each learning episode
  // polled every control step: stop ends the run with the error "stopped by the operator";
  // while pause is set the experiment holds between control steps (lockstep: the robot waits)
  const std::atomic<bool>* stop = nullptr;
  const std::atomic<bool>* pause = nullptr;
  // after the check stage (episode 0) and after every learning episode and its test: the run's
  // state; false (with the reason) ends the run with the error "checkpoint: <reason>"
  std::function<bool(const ExperimentCheckpoint&, std::string* why)> checkpoint;
  // continue a run from this checkpoint instead of starting one: on a fresh robot the IMU
  // calibration runs again, record, fit and check are skipped, learning goes on after
  // resume->episode, and the report counts the whole run
  const ExperimentCheckpoint* resume = nullptr;
};

ExperimentResult run_experiment(ControlLink& link, const RobotDescription& robot, const Gait& gait,
                                const ExperimentConfig& cfg, const ExperimentHooks& hooks);
ExperimentResult run_experiment(ControlLink& link, const RobotDescription& robot, const Gait& gait,
                                const ExperimentConfig& cfg, const JobProgress& progress = {});

}  // namespace bipedlab
