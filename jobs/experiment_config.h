// experiment_config: the experiment's config file (docs/learning.md, "Experiment config keys"):
// one table per section (core/config_schema.h) drives its parsing and validation, to_json and
// the docs' key table, so the three cannot disagree
#pragma once

#include <cstdint>
#include <nlohmann/json.hpp>
#include <string>
#include <vector>

#include "core/config.h"
#include "core/config_schema.h"
#include "core/observation.h"
#include "jobs/policy_jobs.h"
#include "jobs/robot_variation.h"
#include "learn/residual_gate.h"
#include "learn/reward.h"
#include "learn/rl_learner.h"
#include "learn/steering.h"

namespace bipedlab {

struct ExperimentConfig {
  std::uint64_t seed = 1;
  // run the resident's IMU calibration first (a real robot may be calibrated already: false)
  bool calibrate = true;
  // on a robot without simulator resets (docs/operator.md): a fall is answered by the robot's
  // getup mode first, and the operator is asked only when it fails (false: always the operator)
  bool getup = false;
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
  // learn.heading_estimate: how the heading of the state, the reward and the steering is measured
  // (core/observation.h HeadingMethod; default "rate", the rounds before the fifteenth)
  HeadingMethod heading_method = HeadingMethod::kRate;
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
  // the initial policy (u_θ ≡ 0) is re-tested beside the finalists and ranked by the same rule
  // (better_test): when every learned finalist falls in its re-tests and it does not, or none
  // falls and it scores best, the optimized policy is the initial one — a run never ships a gait
  // that falls where the one it started from did not
  bool retest_initial = false;
  // the best tested actor is re-tested again with its residual scaled by each of these (in
  // (0, 1); a linear actor only: u_θ × s): a gait between the learned one and the initial one,
  // chosen when it beats every finalist (a slower gait that does not fall beats a faster one
  // that does)
  std::vector<double> retest_scales;
  double retest_walk_s() const { return retest_s > 0.0 ? retest_s : test_s; }
  // learn.randomize: the robots the learning walks (domain randomisation; default: none)
  RobotVariation randomize;
  // learn.steer: the heading held through the hip yaws, in learning and in every walk of the
  // run's policies, the initial policy's too (default: none)
  SteerConfig steer;
  // the residual faded out where tilt and rate leave the initial gait's range (off: none)
  ResidualGate gate;
  // after this many tests in a row below the best test (0: never), the learning actor goes back
  // to the best tested actor's weights and learns on from there (docs/learning.md)
  int rollback_after = 0;
  // the tests walk the Polyak average of the learning actor's weights over the episode ends
  // (ParameterAverage: the mean of the first average_episodes, then an exponential average with
  // that window) instead of its latest weights; the learning goes on from its own (0: off;
  // docs/learning.md)
  int average_episodes = 0;
  // the tests and re-tests walk a twin of the learning robot (a second simulated robot of the
  // same seed, estimator and physics, ExperimentHooks::twin) in a thread beside the learning:
  // every minute of learn.minutes is a learning episode's, and the tests' minutes are the
  // twin's (docs/learning.md, "Tests beside the learning"). Simulated robots only
  bool tests_beside = false;
  // the re-tests' walking reserved from the learning time (none when they walk the twin)
  double retest_reserve_s() const {
    if (tests_beside) return 0.0;
    const std::size_t extra = retest_scales.size() + (retest_initial ? 1 : 0);
    return double(std::size_t(finalists) + extra) * retest_runs * retest_walk_s();
  }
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
  // every key of the file with its type, range, default and meaning (the docs' table)
  static std::vector<ConfigKeyDoc> keys();
};

// an estimator config's path, relative to `dir` (empty: the working directory), made absolute
// and checked by loading it (ConfigError names the file and the field)
std::string resolve_estimator_path(const std::string& path, const std::string& dir);
// a report's estimator_config: the file the embedded robot's estimator read (empty: the default)
std::string estimator_config_of(const std::string& path);
// what a saved policy carries of the estimator it learned with: {"file": its path, "config": the
// file's JSON} (empty path: the default file)
nlohmann::json estimator_record(const std::string& path);

}  // namespace bipedlab
