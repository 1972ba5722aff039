// experiment: the thesis's pipeline (§5.2-5.5) as one job on a ControlLink — initial gait →
// record → fit the inverse-prediction policy → check it walks → learn (actor-critic with
// experience replay, Algorithm 2 on top of Algorithm 1) → evaluate the initial and the optimized
// policy on 10 s and 60 s walks. The learner's state and reward come from the StateFrame's raw
// sensors and estimates only; the ground truth, where the link has it, only measures the walks.
#pragma once

#include <atomic>
#include <functional>
#include <memory>
#include <nlohmann/json.hpp>
#include <string>
#include <vector>

#include "core/config.h"
#include "core/observation.h"
#include "jobs/experiment_config.h"
#include "jobs/policy_jobs.h"
#include "learn/action_space.h"
#include "learn/reward.h"
#include "learn/rl_learner.h"

namespace bipedlab {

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
// steers it; every member is optional. The callbacks run on the experiment's thread, except
// checkpoint: it runs on the run's checkpoint writer thread (jobs/checkpoint_writer.h), one call
// at a time in the checkpoints' order, and run_experiment returns after its last call.
struct ExperimentHooks {
  JobProgress progress;  // a line of text per stage and episode
  // the stage ("record", "fit", "check", "learn", "evaluate") and the fraction of it done (0..1)
  std::function<void(const std::string& stage, double fraction)> stage;
  std::function<void(const EpisodeRecord&)> episode;  // after each learning episode
  // polled every control step: stop ends the run with the error "stopped by the operator";
  // while pause is set the experiment holds between control steps (lockstep: the robot waits)
  const std::atomic<bool>* stop = nullptr;
  const std::atomic<bool>* pause = nullptr;
  // after the check stage (episode 0) and after a learning episode and its test (every one, or
  // at most one per checkpoint_every_s seconds, below): the run's state (a copy the hook may
  // keep); false (with the reason) or an exception ends the run, at the next checkpoint or at
  // its end, with the error "checkpoint: <reason>", and no later checkpoint is handed to the hook
  std::function<bool(const ExperimentCheckpoint&, std::string* why)> checkpoint;
  // the least wall-clock seconds from one checkpoint to the next (0: after every episode); the
  // first (episode 0) and the last learning episode's (before the selection) are always taken.
  // It changes only which episodes are checkpointed, never the run's results
  double checkpoint_every_s = 0.0;
  // continue a run from this checkpoint instead of starting one: on a fresh robot the IMU
  // calibration runs again, record, fit and check are skipped, learning goes on after
  // resume->episode, and the report counts the whole run
  const ExperimentCheckpoint* resume = nullptr;
  // learn.tests_beside: opens the twin the tests and re-tests walk on, a second simulated robot
  // like the link's (jobs/open_robot.h open_twin); throws when it cannot. Unset: a config with
  // learn.tests_beside is refused, naming the key
  std::function<std::shared_ptr<ControlLink>()> twin;
};

ExperimentResult run_experiment(ControlLink& link, const RobotDescription& robot, const Gait& gait,
                                const ExperimentConfig& cfg, const ExperimentHooks& hooks);
ExperimentResult run_experiment(ControlLink& link, const RobotDescription& robot, const Gait& gait,
                                const ExperimentConfig& cfg, const JobProgress& progress = {});

}  // namespace bipedlab
