// experiment_run: run_experiment as a sequence of stages over one run's state (ExperimentRun):
// calibrate → record → fit & check → the learner (fresh, or from a checkpoint) → learn → select
// → evaluate → report. A resumed run takes its state after the check from the checkpoint and
// goes through the same stages from there (docs/experiment-db.md).
#include <algorithm>
#include <chrono>
#include <cmath>
#include <future>
#include <iomanip>
#include <memory>
#include <optional>
#include <sstream>
#include <thread>

#include "jobs/checkpoint_writer.h"
#include "jobs/experiment.h"
#include "jobs/learned_policy.h"
#include "jobs/stoppable_link.h"
#include "learn/action_space.h"
#include "learn/reward.h"

namespace bipedlab {

namespace {
using WallClock = std::chrono::steady_clock;
constexpr double kDeg = M_PI / 180.0;
// the re-tests' standing starts: test_actor's episode numbers from here on (a run's episodes
// stay far below)
constexpr int kRetestStart = 1 << 24;
const char* const kStopped = kStoppedByOperator;

// the critic against an episode's Monte-Carlo discounted returns (EpisodeRecord::critic_*):
// G_t = r_t + γ G_{t+1} (eq. 2.12's discounting), G_T = V(x_T) after a time limit, 0 after a fall
void critic_check(const Critic& critic, double gamma, const std::vector<Eigen::VectorXd>& xs,
                  const std::vector<double>& rs, const Eigen::VectorXd& x_last, bool terminal,
                  EpisodeRecord& er) {
  const std::size_t n = rs.size();
  if (n < 2) return;
  std::vector<double> G(n), V(n);
  double g = terminal ? 0.0 : critic.value(x_last);
  for (std::size_t t = n; t-- > 0;) {
    g = rs[t] + gamma * g;
    G[t] = g;
    V[t] = critic.value(xs[t]);
  }
  double mg = 0, mv = 0;
  for (std::size_t t = 0; t < n; ++t) mg += G[t] / double(n), mv += V[t] / double(n);
  double sgg = 0, svv = 0, sgv = 0, see = 0, me = 0;
  for (std::size_t t = 0; t < n; ++t) {
    sgg += (G[t] - mg) * (G[t] - mg);
    svv += (V[t] - mv) * (V[t] - mv);
    sgv += (G[t] - mg) * (V[t] - mv);
    me += (V[t] - G[t]) / double(n);
  }
  for (std::size_t t = 0; t < n; ++t) see += (V[t] - G[t] - me) * (V[t] - G[t] - me);
  er.critic_corr = sgg > 0 && svv > 0 ? sgv / std::sqrt(sgg * svv) : 0.0;
  er.critic_bias = me;
  er.critic_ev = sgg > 0 ? 1.0 - see / sgg : 0.0;
}

// a resumed run's fit: the checkpoint's policy (docs/experiment-db.md)
FitResult resumed_fit(const ExperimentCheckpoint& c) {
  FitResult f;
  f.ok = true;
  f.policy = c.policy;
  f.train.mse = c.fit_mse;
  return f;
}

// a tested actor: a candidate of the selection (scale: its residual's factor in the re-test,
// learn.retest.scales; 0 the initial policy)
struct Ranked {
  TestRecord test;
  GaussianActor actor;
  double scale = 1.0;
};

// a test walking the twin beside the learning (learn.tests_beside): its actor and its record,
// or why it failed
struct TwinTest {
  Ranked tested;
  double twin_s = 0.0;  // the walk's own clock (the report counts the tests from their records)
  bool ok = false;
  std::string why;
};

// one fit of the fit & check stage and its check walks
struct Attempt {
  int index = 0;
  FitResult fit;
  std::vector<Eigen::VectorXd> states;  // the first check walk's full states
  std::vector<double> speeds;
  int falls = 0;
  double slowest = 0.0;
};

// what the evaluation walks of one kind (initial or optimized, short or long)
struct EvalKind {
  EvalKind(const char* n, bool l, ResidualFactory r, WalkResult* f)
      : name(n), long_walk(l), residual(std::move(r)), first(f) {}
  const char* name;
  bool long_walk;
  ResidualFactory residual;
  WalkResult* first;  // the kind's first walk, in the result
  nlohmann::json walks = nlohmann::json::array();
  std::vector<double> speeds;
  int falls = 0;
};

double pct(double a, double b) { return a != 0 ? 100.0 * (b - a) / std::abs(a) : 0.0; }

double seconds_since(WallClock::time_point t) {
  return std::chrono::duration<double>(WallClock::now() - t).count();
}

// a checkpoint as the control thread hands it to the writer: copies of the run's state, the
// replay database still a copy of the ring (the writer serializes it into c.replay)
struct CheckpointSnapshot {
  ExperimentCheckpoint c;
  ReplayBuffer replay;
};

class ExperimentRun {
 public:
  ExperimentRun(ControlLink& link, const RobotDescription& robot, const Gait& gait,
                const ExperimentConfig& cfg, const ExperimentHooks& hooks)
      : link_(link),
        robot_(robot),
        gait_(gait),
        cfg_(cfg),
        hooks_(hooks),
        resume_(hooks.resume),
        average_(std::max(1, cfg.average_episodes)) {}

  ExperimentResult run();

 private:
  // the stages, in order; each returns the error that ends the run, or ""
  std::string calibrate();
  std::string record();
  std::string fit_and_check();
  std::string prepare_learner();
  std::string learn();
  std::string select();
  std::vector<Ranked> retest_candidates() const;
  std::string retest(const Ranked& c, TestRecord& mean, nlohmann::json& entry);
  std::string evaluate();
  void report();
  // the pieces of the stages
  std::string fit_attempt(int a, Attempt& at);
  void report_check(const Attempt& best, bool passed, int fits);
  std::string restore_learner();
  std::string run_episode(EpisodeRecord& er);
  void finish_episode(EpisodeRecord& er);
  bool test_actor(ControlLink& link, double& clock_s, const GaussianActor& actor, int episode_no,
                  double seconds, TestRecord& tr, std::string* why) const;
  std::string run_test(int episode_no);
  void rank_test(const TestRecord& tr, const GaussianActor& a);
  std::string open_twin();
  void launch_twin_test(int episode_no, GaussianActor a);
  std::string settle_twin_test();
  std::string checkpoint(int episode_no);
  bool checkpoint_due() const;
  std::shared_ptr<CheckpointSnapshot> snapshot(int episode_no) const;
  std::string finish_checkpoints();
  ExperimentResult finish(std::string error);
  // the operator's stop and pause, polled between control steps
  bool stopped() const;
  // the physics of the standing start `seed` (learn.randomize): drawn into buf when `drawn` and
  // the config randomises, else null (the sim config's robot)
  const PhysicsVariation* robot_of(std::uint64_t seed, bool drawn, PhysicsVariation& buf) const {
    if (!drawn || !cfg_.randomize.any()) return nullptr;
    buf = draw_physics(cfg_.randomize, seed);
    return &buf;
  }
  // the pushes of a walk of walk_s from the standing start `seed` (learn.randomize.push_ns) when
  // `drawn`, else none
  std::vector<TorsoPush> pushes_of(std::uint64_t seed, bool drawn, double walk_s) const {
    if (!drawn || !cfg_.randomize.pushes()) return {};
    return draw_pushes(cfg_.randomize, walk_s, seed);
  }
  void say(const std::string& s) const {
    if (hooks_.progress) hooks_.progress(s);
  }
  void stage(const char* name, double fraction) const {
    if (hooks_.stage) hooks_.stage(name, fraction);
  }
  double wall_s() const { return std::chrono::duration<double>(WallClock::now() - t0_).count(); }
  // the heading feature of a walk whose heading `h` tracks (null: the state without it)
  const HeadingTracker* heading_of(const HeadingTracker& h) const {
    return cfg_.state_heading ? &h : nullptr;
  }
  // an actor's residual as the run's walks apply it (null: the steering alone)
  ResidualSpec spec_of(std::shared_ptr<const GaussianActor> actor) const {
    return {std::move(actor),    cfg_.action_repeat, cfg_.state_heading,
            cfg_.heading_method, cfg_.steer,         cfg_.gate};
  }

  ControlLink& link_;
  const RobotDescription& robot_;
  const Gait& gait_;
  const ExperimentConfig& cfg_;
  const ExperimentHooks& hooks_;
  const ExperimentCheckpoint* resume_;
  const WallClock::time_point t0_ = WallClock::now();
  ExperimentResult res_;
  // the run's state: the fit, the learner, the tested actors and the time learned; after the
  // check stage it is what a checkpoint stores, and a resumed run starts from there
  FitResult fit_;
  std::vector<Eigen::VectorXd> check_states_;
  LearnerConfig lc_;
  std::unique_ptr<Learner> learner_;
  std::vector<Ranked> ranked_;  // the best tests with their actors, best first
  ParameterAverage average_;    // learn.average_episodes
  double learned_s_ = 0.0;
  int episode_ = 0;
  double wall_before_ = 0.0;  // the run's wall time before this process (resumed)
  // the learning's budget and mode (prepare_learner)
  bool realtime_ = false, overlap_ = false;
  long long episode_steps_ = 1;
  double learn_s_ = 0.0, learn_end_ = 0.0;
  // the selection (select) and the evaluation's walks (evaluate)
  std::size_t chosen_ = 0;  // in ranked_
  std::vector<EvalKind> kinds_;
  // the twin's walking: the tests' (from their records, a resumed run's earlier ones too) and
  // the re-tests'
  double twin_tests_s() const {
    long long steps = 0;
    for (const TestRecord& t : res_.tests) steps += t.steps;
    return double(steps) * kControlPeriod + twin_s_;
  }
  // learn.tests_beside: the twin the tests walk, the re-tests' walking time on it, and the test
  // walking it now
  // (declared after the twin, so that a run's end waits for the test before closing the twin)
  std::shared_ptr<ControlLink> twin_;
  double twin_s_ = 0.0;
  std::future<TwinTest> twin_test_;
  // the checkpoints' writer thread (from the first checkpoint to the run's end) and the time
  // the control path spent on checkpoints: the snapshots and the waits for the writer
  std::unique_ptr<CheckpointWriter> writer_;
  double checkpoint_wait_s_ = 0.0;
  // when the newest checkpoint was taken (hooks.checkpoint_every_s; a resumed run: its start)
  WallClock::time_point last_checkpoint_ = t0_;
};

ExperimentResult ExperimentRun::run() {
  using Stage = std::string (ExperimentRun::*)();
  for (Stage s : {&ExperimentRun::calibrate, &ExperimentRun::record, &ExperimentRun::fit_and_check,
                  &ExperimentRun::prepare_learner, &ExperimentRun::learn, &ExperimentRun::select,
                  &ExperimentRun::evaluate}) {
    const std::string e = (this->*s)();
    if (!e.empty()) return finish(e);
  }
  report();
  return finish("");
}

// the run's end, a failed or stopped one included: the outstanding checkpoint written; a
// writer's failure is the run's error (beside the error that ended the run, if another)
ExperimentResult ExperimentRun::finish(std::string error) {
  const std::string ce = finish_checkpoints();
  if (error.empty())
    error = ce;
  else if (!ce.empty() && ce != error)
    error += "; " + ce;
  res_.ok = error.empty();
  res_.error = error;
  return std::move(res_);
}

// waits for the writer and joins it; the report's checkpoint figures (docs/experiment-db.md)
std::string ExperimentRun::finish_checkpoints() {
  if (!writer_) return "";
  const WallClock::time_point t = WallClock::now();
  std::string why;
  const bool ok = writer_->flush(&why);
  checkpoint_wait_s_ += seconds_since(t);
  res_.report["checkpoint_wall_seconds"] = checkpoint_wait_s_;
  res_.report["checkpoint_writer_seconds"] = writer_->busy_seconds();
  writer_.reset();
  return ok ? "" : "checkpoint: " + why;
}

bool ExperimentRun::stopped() const { return OperatorSignals{hooks_.stop, hooks_.pause}.stopped(); }

// stage 0: the IMU calibration (the resident's procedure, docs/estimator.md): the fused velocity
// in the reward is only as good as the gyro and accelerometer biases it removes
std::string ExperimentRun::calibrate() {
  if (!cfg_.calibrate) return "";
  stage("calibrate", 0.0);
  say("stage calibrate: the IMU's biases (gyro still, five static postures)");
  std::string why, text;
  if (!calibrate_imu(link_, cfg_.seed, &text, &why, [&](double fr) {
        stage("calibrate", fr);
        return !stopped();
      }))
    return stopped() ? kStopped : "calibrate: " + why;
  say("calibrate: " + text);
  return "";
}

// stages 1-2: the initial gait, recorded (a resumed run: the checkpoint's dataset)
std::string ExperimentRun::record() {
  if (resume_)
    say("resume: after episode " + std::to_string(resume_->episode) + ", " +
        std::to_string(resume_->learned_s / 60.0) + " min of learning");
  stage("record", 0.0);
  say("stage record: initial gait, " + std::to_string(cfg_.record.runs) + " run(s)");
  RecordResult rr = resume_ ? RecordResult{true, "", resume_->dataset}
                            : record_gait(link_, robot_, gait_, cfg_.record, hooks_.progress);
  if (!rr.ok) return rr.error;
  res_.dataset = std::move(rr.data);
  if (stopped()) return kStopped;
  return "";
}

// one fit (fit seed + a) and its check_runs walks from standing (walk k from the seed
// cfg.seed + k·2^32), the first walk's full states kept for the learner's state scaler
std::string ExperimentRun::fit_attempt(int a, Attempt& at) {
  FitConfig fc = cfg_.fit;
  fc.train.seed = cfg_.fit.train.seed + std::uint64_t(a);
  const int max_epochs = std::max(1, cfg_.fit.train.max_epochs);
  stage("fit", 0.0);
  say("stage fit: inverse-prediction policy on " + std::to_string(res_.dataset.size()) +
      " samples" +
      (a > 0 ? " (fit " + std::to_string(a + 1) + " of at most " + std::to_string(cfg_.check_fits) +
                   ", fit seed " + std::to_string(fc.train.seed) + ")"
             : std::string()));
  at.index = a;
  at.fit = fit_inverse_policy(res_.dataset, robot_, fc, [&](int epoch, double) {
    stage("fit", std::min(1.0, double(epoch) / max_epochs));
    return !stopped();
  });
  if (stopped()) return kStopped;
  if (!at.fit.ok) return at.fit.error;
  stage("check", 0.0);
  say("stage check: the inverse-prediction policy walks " + std::to_string(cfg_.check_s) + " s" +
      (cfg_.check_runs > 1 ? ", " + std::to_string(cfg_.check_runs) + " times" : ""));
  Residual record_state = [&at](const Observation& o) {
    at.states.push_back(state_vector(StateSet::kFull, o));
    return JointVector(JointVector::Zero());
  };
  for (int k = 0; k < cfg_.check_runs; ++k) {
    WalkConfig wc;
    wc.duration_s = cfg_.check_s;
    wc.seed = run_seed(cfg_.seed, k);
    ResidualFactory recorder;
    if (k == 0) recorder = [&] { return record_state; };
    const WalkResult w = walk_policy(link_, robot_, gait_, at.fit.policy, wc, {}, recorder);
    if (!w.ok) return w.error;
    if (stopped()) return kStopped;
    at.falls += w.falls;
    at.speeds.push_back(w.speed_cm_s);
    stage("check", double(k + 1) / cfg_.check_runs);
  }
  at.slowest = *std::min_element(at.speeds.begin(), at.speeds.end());
  return "";
}

// stages 3-4: fit, and check that the fit walks: each check walk without a fall and at least
// check_min_speed_cm_s fast, or fitted again with the next fit seed, up to check_fits fits. The
// first that passes is kept, else the one whose slowest walk is the fastest among those that did
// not fall. A resumed run: the checkpoint's fit and check
std::string ExperimentRun::fit_and_check() {
  if (resume_) {
    say("stage fit, check: the checkpoint's fit and check");
    stage("fit", 1.0);
    stage("check", 1.0);
    fit_ = resumed_fit(*resume_);
    res_.report = resume_->report;
    return "";
  }
  std::optional<Attempt> best;
  bool passed = false;
  int fits = 0;
  nlohmann::json attempts = nlohmann::json::array();
  for (int a = 0; a < cfg_.check_fits && !passed; ++a) {
    Attempt at;
    const std::string e = fit_attempt(a, at);
    if (!e.empty()) return e;
    ++fits;
    passed = at.falls == 0 &&
             (cfg_.check_min_speed_cm_s <= 0.0 || at.slowest >= cfg_.check_min_speed_cm_s);
    attempts.push_back({{"fit", a + 1},
                        {"fit_seed", cfg_.fit.train.seed + std::uint64_t(a)},
                        {"fit_mse", at.fit.train.mse},
                        {"speeds_cm_s", at.speeds},
                        {"falls", at.falls},
                        {"passed", passed}});
    if (cfg_.check_runs > 1 || cfg_.check_fits > 1 || cfg_.check_min_speed_cm_s > 0) {
      std::ostringstream line;
      line << "check: fit " << a + 1 << " walked" << std::fixed << std::setprecision(2);
      for (double v : at.speeds) line << " " << v;
      line << " cm/s, " << at.falls << " falls: " << (passed ? "passed" : "failed");
      say(line.str());
    }
    if (at.falls == 0 && (!best || passed || at.slowest > best->slowest)) best = std::move(at);
  }
  if (!best)
    return "check: the inverse-prediction policy fell in " +
           (cfg_.check_runs > 1 ? "its " + std::to_string(cfg_.check_runs) + " walks of "
                                : std::string()) +
           std::to_string(cfg_.check_s) + " s" +
           (fits > 1 ? " (each of " + std::to_string(fits) + " fits)" : " of walking") +
           "; nothing to learn on";
  report_check(*best, passed, fits);
  res_.report["check_attempts"] = attempts;
  fit_ = std::move(best->fit);
  check_states_ = std::move(best->states);
  return "";
}

// the check's figures in the report (and a line when no fit passed)
void ExperimentRun::report_check(const Attempt& best, bool passed, int fits) {
  if (!passed) {
    std::ostringstream line;
    line << "check: no fit walked every check at " << cfg_.check_min_speed_cm_s
         << " cm/s or more; going on with fit " << best.index + 1
         << " (its slowest walk: " << std::fixed << std::setprecision(2) << best.slowest
         << " cm/s)";
    say(line.str());
  }
  res_.report["speed_check_cm_s"] = mean_sd(best.speeds).mean;
  res_.report["check_speeds_cm_s"] = best.speeds;
  res_.report["check_fits_made"] = fits;
  res_.report["check_fit"] = best.index + 1;
  res_.report["check_passed"] = passed;
}

// the learner on the fitted policy: the state scaler from the check's states (the heading
// feature's is fixed: its spread in a 10 s check says little of the turning learning will see),
// the action space and its noise; resumed: the checkpoint's networks, step sizes, replay database
// and tested actors
std::string ExperimentRun::prepare_learner() {
  res_.policy = fit_.policy;
  const int full = state_dim(StateSet::kFull), dim = cfg_.state_dim();
  Standardizer scaler = Standardizer::identity(dim);
  if (!resume_) {
    Eigen::MatrixXd S(full, Eigen::Index(check_states_.size()));
    for (std::size_t i = 0; i < check_states_.size(); ++i)
      S.col(Eigen::Index(i)) = check_states_[i];
    const Standardizer fitted = Standardizer::fit(S, 1e-3);
    scaler.mean.head(full) = fitted.mean;
    scaler.scale.head(full) = fitted.scale;
    if (cfg_.state_heading) scaler.scale[full] = kHeadingScale;
  }
  lc_ = cfg_.learner;
  lc_.state_dim = dim;
  lc_.action_dim = kActionDim;
  lc_.a_min = Eigen::VectorXd::Constant(kActionDim, -cfg_.action_range_deg * kDeg);
  lc_.a_max = Eigen::VectorXd::Constant(kActionDim, cfg_.action_range_deg * kDeg);
  lc_.sigma = Eigen::VectorXd::Constant(kActionDim, cfg_.sigma_deg * kDeg);
  lc_.actor_input_mask = full_state_mask(cfg_.actor_inputs, cfg_.state_heading);
  lc_.critic_input_mask = full_state_mask(cfg_.critic_inputs, cfg_.state_heading);
  if (cfg_.actor_structure == "own_joints")
    lc_.actor_weight_mask = own_joint_weight_mask(output_joints(), cfg_.state_heading);
  learner_ = std::make_unique<Learner>(lc_, scaler);
  if (resume_) {
    const std::string e = restore_learner();
    if (!e.empty()) return e;
    res_.episodes = resume_->episodes;
    res_.tests = resume_->tests;
    learned_s_ = resume_->learned_s;
    episode_ = resume_->episode;
    wall_before_ = resume_->wall_s;
  }
  // real time (a link that does not step the robot): Algorithm 1's optimisation thread performs
  // the replay steps beside the control loop, which only registers samples. Lockstep with
  // overlap (learn.learner.overlap): the replay steps of the last registered sample run on the
  // learner's worker while the robot walks the next learner step; an episode's last steps run
  // before its end, so tests and checkpoints see none pending
  realtime_ = !link_.lockstep();
  overlap_ = !realtime_ && lc_.overlap;
  episode_steps_ = std::max(1LL, std::llround(cfg_.episode_s / kControlPeriod));
  learn_s_ = cfg_.learn_minutes * 60.0;
  // the end, half a step early: a sum of 0.01 s steps misses learn_s by rounding, and a
  // comparison with learn_s itself would add a one-step episode; the re-tests' walking is
  // reserved from it
  learn_end_ = learn_s_ - cfg_.retest_reserve_s() - 0.5 * kControlPeriod;
  return open_twin();
}

// a resumed run's learner, average and tested actors from its checkpoint
std::string ExperimentRun::restore_learner() {
  const int dim = cfg_.state_dim();
  try {
    if (cfg_.average_episodes > 0 && !resume_->average.is_null())
      average_ = ParameterAverage::from_config(
          ConfigNode::parse(resume_->average.dump(), "checkpoint: average"), cfg_.average_episodes,
          learner_->actor().num_params());
    learner_->load(ConfigNode::parse(resume_->learner.dump(), "checkpoint: learner"));
    learner_->restore(resume_->replay,
                      ConfigNode::parse(resume_->learner_run.dump(), "checkpoint: learner_run"));
    for (const auto& [t, a] : resume_->finalists)
      ranked_.push_back(
          {t, GaussianActor::from_config(ConfigNode::parse(a.dump(), "checkpoint: finalist"), dim,
                                         kActionDim)});
    if (ranked_.empty() && resume_->have_best)  // a run without a re-test keeps its best only
      ranked_.push_back(
          {resume_->best, GaussianActor::from_config(ConfigNode::parse(resume_->best_actor.dump(),
                                                                       "checkpoint: best_actor"),
                                                     dim, kActionDim)});
  } catch (const std::exception& e) {
    return std::string("resume: ") + e.what();
  }
  return "";
}

// a test episode: the actor's mean (no noise, nothing registered) walks `seconds` (test_s; the
// re-test: retest_walk_s()) from standing on `link`, scored by the same reward (estimator only).
// Its walking time is added to clock_s, step by step: the learning time (learned_s_), or the
// twin's (learn.tests_beside); tr.sim_s is the clock at its end
bool ExperimentRun::test_actor(ControlLink& link, double& clock_s, const GaussianActor& actor,
                               int episode_no, double seconds, TestRecord& tr,
                               std::string* why) const {
  wire::StateFrame f;
  const std::uint64_t seed = cfg_.seed + 104729ULL * std::uint64_t(episode_no + 1);
  const bool retest = episode_no >= kRetestStart;
  PhysicsVariation pv;
  const bool drawn = retest ? cfg_.randomize.retests : cfg_.randomize.tests;
  const PhysicsVariation* physics = robot_of(seed, drawn, pv);
  const std::vector<TorsoPush> pushes = pushes_of(seed, drawn, seconds);
  std::size_t next_push = 0;
  if (!stand_up(link, seed, 1.0, f, why, physics) || !link.send_mode(wire::MODE_EXTERNAL, why))
    return false;
  PolicyController control(robot_, fit_.policy);
  Observation o = observation_from(f, robot_);
  control.reset(o.q);
  const double start_x = link.has_truth() ? f.truth().base_pos().x() : 0.0;
  const long long steps = std::max(1LL, std::llround(seconds / kControlPeriod));
  // the actor's mean as the evaluation and `walk` apply it (held, with its own heading)
  const Residual residual = make_residual(spec_of(std::make_shared<const GaussianActor>(actor)));
  double sum = 0.0, v_sum = 0.0;
  SpeedFilter v_f = SpeedFilter::of(cfg_.reward, cfg_.heading_method);
  long long k = 0;
  for (; k < steps; ++k) {
    if (stopped()) {
      *why = kStopped;
      return false;
    }
    const JointVector du = residual(o);
    const JointVector cmd = control.command(o, &du);
    if (!apply_pushes(link, pushes, &next_push, double(k) * kControlPeriod, why) ||
        !link.step(&cmd, f, why))
      return false;
    o = observation_from(f, robot_);
    clock_s += kControlPeriod;
    sum += step_reward(cfg_.reward, v_f, o);  // eq. 5.5
    v_sum += forward_speed(o);
    if (o.fallen) {
      tr.fell = true;
      ++k;
      break;
    }
  }
  tr.episode = episode_no;
  tr.sim_s = clock_s;
  tr.steps = int(k);
  tr.reward_mean = sum / double(k);
  tr.speed_est_cm_s = 100.0 * v_sum / double(k);
  // a fall scores below any walk: the penalty spread over the test's length
  tr.score = tr.reward_mean - (tr.fell ? cfg_.reward.fall_penalty / double(steps) + 1e3 : 0.0);
  if (link.has_truth())
    tr.speed_cm_s = 100.0 * (f.truth().base_pos().x() - start_x) / (double(k) * kControlPeriod);
  return true;
}

// the test after an episode, of the learning actor (or its average): on the learning robot, or
// launched on the twin (learn.tests_beside), ranked when it has walked
std::string ExperimentRun::run_test(int episode_no) {
  GaussianActor a = learner_->actor();
  if (cfg_.average_episodes > 0 && !average_.empty()) a.params() = average_.mean();
  if (twin_) {
    const std::string e = settle_twin_test();
    if (!e.empty()) return e;
    launch_twin_test(episode_no, std::move(a));
    return "";
  }
  TestRecord tr;
  std::string why;
  if (!test_actor(link_, learned_s_, a, episode_no, cfg_.test_s, tr, &why)) return why;
  rank_test(tr, a);
  return "";
}

// a test walked: ranked after the tests it beats (a tie keeps the earlier); after
// rollback_after tests below the best, the learning actor goes back to the best tested one
void ExperimentRun::rank_test(const TestRecord& tr, const GaussianActor& a) {
  const int episode_no = tr.episode;
  res_.tests.push_back(tr);
  auto at = std::find_if(ranked_.begin(), ranked_.end(),
                         [&](const Ranked& c) { return better_test(tr, c.test); });
  ranked_.insert(at, {tr, a});
  if (ranked_.size() > std::size_t(std::max(1, cfg_.finalists))) ranked_.pop_back();
  std::ostringstream s;
  s.precision(3);
  s << "test after episode " << episode_no << ": reward " << tr.reward_mean << ", speed (est.) "
    << tr.speed_est_cm_s << " cm/s" << (tr.fell ? " (fell)" : "")
    << (ranked_.front().test.episode == episode_no ? " — best so far" : "");
  if (should_roll_back(res_.tests, ranked_.front().test.episode, cfg_.rollback_after)) {
    learner_->set_actor_params(ranked_.front().actor.params());
    if (cfg_.average_episodes > 0) average_.reset(ranked_.front().actor.params());
    res_.tests.back().rolled_back = true;
    s << "; " << cfg_.rollback_after << " tests below the best: back to the actor of episode "
      << ranked_.front().test.episode;
  }
  say(s.str());
}

// learn.tests_beside: the twin, from the host (a simulated learning robot only)
std::string ExperimentRun::open_twin() {
  if (!cfg_.tests_beside) return "";
  const char* key = "learn.tests_beside: ";
  if (!link_.sim_resets())
    return std::string(key) + "the tests walk a simulated twin, and this robot is not simulated";
  if (!hooks_.twin) return std::string(key) + "this host has no twin robot for the tests";
  try {
    twin_ = hooks_.twin();
  } catch (const std::exception& e) {
    return key + std::string(e.what());
  }
  return twin_ ? "" : std::string(key) + "the twin robot did not open";
}

// the test of the actor `a` after episode episode_no, walking the twin on a thread of its own
// while the learning goes on (its sim_s: the learning time at its launch; it is ranked, and a
// rollback it calls for applied, when the next test is launched or a checkpoint is taken, at
// the same episode whatever the threads' timing)
void ExperimentRun::launch_twin_test(int episode_no, GaussianActor a) {
  const double launched_s = learned_s_;
  twin_test_ = std::async(std::launch::async, [this, episode_no, launched_s, a = std::move(a)] {
    TwinTest t;
    t.tested.actor = a;
    try {
      t.ok = test_actor(*twin_, t.twin_s, a, episode_no, cfg_.test_s, t.tested.test, &t.why);
    } catch (const std::exception& e) {
      t.why = e.what();
    }
    t.tested.test.sim_s = launched_s;
    return t;
  });
}

// the twin's test in flight, if any: waited for and ranked
std::string ExperimentRun::settle_twin_test() {
  if (!twin_test_.valid()) return "";
  TwinTest t = twin_test_.get();
  if (!t.ok) return t.why;
  rank_test(t.tested.test, t.tested.actor);
  return "";
}

// the run's state after an episode and its test (every one, or as hooks.checkpoint_every_s
// says), for hooks.checkpoint (docs/experiment-db.md):
// the control thread takes the snapshot; the writer thread serializes the replay database and
// runs the hook, in order, while the next episode runs (this waits while the previous one is
// still being written; a failure of the previous one ends the run here)
std::string ExperimentRun::checkpoint(int episode_no) {
  if (!hooks_.checkpoint) return "";
  // a checkpoint holds every test launched before it (a resumed run launches none twice)
  const std::string te = settle_twin_test();
  if (!te.empty()) return "learn: " + te;
  const WallClock::time_point t = WallClock::now();
  last_checkpoint_ = t;
  if (!writer_) writer_ = std::make_unique<CheckpointWriter>();
  std::shared_ptr<CheckpointSnapshot> s = snapshot(episode_no);
  const auto& hook = hooks_.checkpoint;
  auto write = [s, &hook](std::string* why) {
    s->c.replay = s->replay.serialize();
    return hook(s->c, why);
  };
  std::string why;
  const bool ok = writer_->submit(write, &why);
  checkpoint_wait_s_ += seconds_since(t);
  return ok ? std::string() : "checkpoint: " + why;
}

// hooks.checkpoint_every_s: whether the time since the newest checkpoint calls for another
// (learn takes the first and the learning's last whatever the time)
bool ExperimentRun::checkpoint_due() const {
  return hooks_.checkpoint_every_s <= 0.0 ||
         seconds_since(last_checkpoint_) >= hooks_.checkpoint_every_s;
}

// the checkpoint's state, copied (the writer reads it while the run goes on)
std::shared_ptr<CheckpointSnapshot> ExperimentRun::snapshot(int episode_no) const {
  auto s = std::make_shared<CheckpointSnapshot>();
  ExperimentCheckpoint& c = s->c;
  c.policy = fit_.policy;
  c.dataset = res_.dataset;
  c.fit_mse = fit_.train.mse;
  c.episode = episode_no;
  c.learned_s = learned_s_;
  c.wall_s = wall_before_ + wall_s();
  c.learner = learner_->to_json();
  c.learner_run = learner_->run_state();
  s->replay = learner_->database();
  c.episodes = res_.episodes;
  c.tests = res_.tests;
  c.have_best = !ranked_.empty();
  c.best = c.have_best ? ranked_.front().test : TestRecord();
  c.best_actor = c.have_best ? ranked_.front().actor.to_json() : nlohmann::json();
  if (cfg_.finalists > 0)
    for (const Ranked& r : ranked_) c.finalists.emplace_back(r.test, r.actor.to_json());
  c.average = cfg_.average_episodes > 0 ? average_.to_json() : nlohmann::json();
  c.report = res_.report;
  return s;
}

// stage 5: learn (Algorithm 2). Lockstep: the pending replay steps run between control steps;
// real time: the optimisation thread runs them beside the control loop
std::string ExperimentRun::learn() {
  stage("learn", 0.0);
  say("stage learn: " + std::to_string(cfg_.learn_minutes) +
      (realtime_ ? " minutes in real time, the optimisation thread beside the control loop"
                 : " simulated minutes"));
  res_.report["learner_mode"] = realtime_  ? "real_time"
                                : overlap_ ? "lockstep_overlap"
                                           : "lockstep";
  res_.report["learner_algorithm"] = cfg_.learner.algorithm;
  if (realtime_) learner_->start();
  if (cfg_.average_episodes > 0 && !resume_) average_.add(learner_->actor().params());
  if (cfg_.test_every > 0 && !resume_) {
    const std::string e = run_test(0);  // the fresh actor: u_θ ≈ 0
    if (!e.empty()) return "learn: " + e;
  }
  if (!resume_) {
    const std::string e = checkpoint(0);
    if (!e.empty()) return e;
  }
  while (learned_s_ < learn_end_) {
    if (stopped()) return kStopped;
    ++episode_;
    EpisodeRecord er;
    const std::string e = run_episode(er);
    if (!e.empty()) return e;
    finish_episode(er);
    if (cfg_.test_every > 0 && episode_ % cfg_.test_every == 0 && learned_s_ < learn_end_) {
      const std::string te = run_test(episode_);
      if (!te.empty()) return "learn: " + te;
    }
    // the learning's last episode always (the selection and a resume after it start there)
    if (learned_s_ >= learn_end_ || checkpoint_due()) {
      const std::string ce = checkpoint(episode_);
      if (!ce.empty()) return ce;
    }
  }
  learner_->stop();  // real time: the thread's last step is done (lockstep: nothing runs)
  const std::string te = settle_twin_test();
  return te.empty() ? "" : "learn: " + te;
}

// one learning episode from standing: u_θ drawn (Alg. 2 line 7), held for action_repeat control
// steps (its sample's reward is their mean), registered, and the replay steps run (line 10)
std::string ExperimentRun::run_episode(EpisodeRecord& er) {
  Learner& learner = *learner_;
  wire::StateFrame f;
  std::string why;
  const std::uint64_t seed = cfg_.seed + 7919ULL * std::uint64_t(episode_);
  PhysicsVariation pv;
  const std::vector<TorsoPush> pushes =
      pushes_of(seed, true, double(episode_steps_) * kControlPeriod);
  if (!pushes.empty() && !link_.sim_resets())
    return "learn: learn.randomize.push_ns: pushes need a simulated robot (this one has none)";
  std::size_t next_push = 0;
  if (!stand_up(link_, seed, 1.0, f, &why, robot_of(seed, true, pv)) ||
      !link_.send_mode(wire::MODE_EXTERNAL, &why))
    return "learn: " + why;
  PolicyController control(robot_, fit_.policy);
  Observation o = observation_from(f, robot_);
  control.reset(o.q);
  const double start_x = link_.has_truth() ? f.truth().base_pos().x() : 0.0;
  er.episode = episode_;
  double sum = 0, sum2 = 0;
  const int repeat = std::max(1, cfg_.action_repeat);
  SpeedFilter v_f = SpeedFilter::of(cfg_.reward, cfg_.heading_method);
  Eigen::VectorXd x = learner_state(o, heading_of(v_f.heading));
  learner.reset_noise();              // correlated exploration starts afresh
  std::vector<Eigen::VectorXd> ep_x;  // the episode's learner steps, for critic_check
  std::vector<double> ep_r;
  Eigen::VectorXd mu_sum = Eigen::VectorXd::Zero(kActionDim);
  // the steering's hip yaws, on the heading the reward's filter tracks (as make_residual does
  // for the tests' and the evaluation's walks: ψ = 0 at the standing start, each frame added)
  HeadingHold steer(cfg_.steer);
  // the gate's envelope: the state scaler, fitted on the check walk (a resumed run's, restored)
  const Standardizer scaler = cfg_.gate.enabled() ? learner.actor().scaler() : Standardizer{};
  GateTracker gate(cfg_.gate);
  for (long long k = 0; k < episode_steps_ && learned_s_ < learn_end_ && !er.fell;) {
    if (stopped()) return kStopped;
    const Learner::Action a = learner.act(x);  // Alg. 2 line 7
    if (overlap_) learner.begin_pending();     // line 10 beside the next steps
    const JointVector du = expand_action(a.u);
    double r_step = 0.0;
    int n = 0;
    for (; n < repeat && k < episode_steps_ && learned_s_ < learn_end_; ++n, ++k) {
      const JointVector du_g =
          cfg_.gate.enabled()
              ? JointVector(gate.step(ResidualGate::deviation(o, scaler), kControlPeriod) * du)
              : du;
      const JointVector du_k =
          cfg_.steer.enabled()
              ? JointVector(du_g + steer.step(o, v_f.heading.heading, kControlPeriod))
              : du_g;
      const JointVector cmd = control.command(o, &du_k);  // line 9, eq. 5.10
      if (!apply_pushes(link_, pushes, &next_push, double(k) * kControlPeriod, &why) ||
          !link_.step(&cmd, f, &why)) {
        learner.finish_pending();
        return "learn: " + why;
      }
      o = observation_from(f, robot_);
      learned_s_ += kControlPeriod;
      double r = step_reward(cfg_.reward, v_f, o);  // eq. 5.5
      r_step += r;
      // the estimator's fall flag, never the ground truth
      if (o.fallen) r -= cfg_.reward.fall_penalty;
      sum += r;
      sum2 += r * r;
      ++er.steps;
      if (o.fallen) {
        er.fell = true;
        ++n;
        break;
      }
    }
    learner.finish_pending();
    r_step /= n;
    if (er.fell) r_step -= cfg_.reward.fall_penalty;
    const Eigen::VectorXd xn = learner_state(o, heading_of(v_f.heading));
    const bool last = k >= episode_steps_ || learned_s_ >= learn_end_;
    learner.register_sample({x, a.u, a.log_density, r_step, xn, er.fell, last && !er.fell});
    ep_x.push_back(x);
    ep_r.push_back(r_step);
    er.actor_mean_deg += a.mean.squaredNorm() / double(a.mean.size());
    mu_sum += a.mean;
    // line 10 (real time: the thread's; overlap: beside the next learner step, here at the end)
    if (!realtime_ && (!overlap_ || last || er.fell)) learner.run_pending();
    if (learner.diverged())
      return "learn: learning diverged: " + learner.stats().message +
             " (the last good policy is kept)";
    x = xn;
  }
  er.sim_s = learned_s_;
  er.reward_sum = sum;
  er.reward_mean = sum / er.steps;
  er.reward_std = std::sqrt(std::max(sum2 / er.steps - er.reward_mean * er.reward_mean, 0.0));
  if (link_.has_truth())
    er.speed_cm_s = 100.0 * (f.truth().base_pos().x() - start_x) / (er.steps * kControlPeriod);
  const Learner::Stats ls = learner.stats();
  er.actor_rate = ls.actor_rate;
  er.critic_rate = ls.critic_rate;
  er.mean_abs_D = ls.mean_abs_D;
  critic_check(learner.critic(), lc_.acer.gamma, ep_x, ep_r, x, er.fell, er);
  const double n_steps = double(std::max<std::size_t>(ep_x.size(), 1));
  for (Eigen::Index j = 0; j < mu_sum.size(); ++j)
    er.actor_offset_deg.push_back(mu_sum[j] / n_steps / kDeg);
  er.actor_mean_deg = std::sqrt(er.actor_mean_deg / n_steps) / kDeg;
  return "";
}

// an episode done: recorded, averaged, told to the host and the operator
void ExperimentRun::finish_episode(EpisodeRecord& er) {
  res_.episodes.push_back(er);
  if (cfg_.average_episodes > 0) average_.add(learner_->actor().params());
  if (hooks_.episode) hooks_.episode(er);
  stage("learn", std::min(1.0, learned_s_ / learn_s_));
  const double wall = wall_s();
  const double left = learned_s_ > 0 ? wall / learned_s_ * (learn_s_ - learned_s_) : 0.0;
  std::ostringstream s;
  s.precision(3);
  s << "learn: episode " << episode_ << ", " << learned_s_ / 60.0 << " / " << cfg_.learn_minutes
    << " min, reward " << er.reward_mean << (er.fell ? " (fell)" : "") << ", speed "
    << er.speed_cm_s << " cm/s, replay steps " << learner_->stats().replay_steps;
  if (cfg_.learner.risk.enabled()) s << ", fall-risk μ " << learner_->stats().risk_multiplier;
  s << ", ~" << left << " s left";
  say(s.str());
}

// the selection: the best tested actor, or with finalists the re-test — each finalist walks the
// same retest_runs standing starts (other than the learning's and the tests'), the best mean
// score is selected, a finalist that fell in a re-test only if every one did (better_test)
std::string ExperimentRun::select() {
  res_.report["selected_by"] = ranked_.empty() ? "last" : "test";
  chosen_ = 0;
  if (cfg_.finalists == 0 || ranked_.empty()) return "";
  const std::vector<Ranked> candidates = retest_candidates();
  // part of the learning stage: its walking is reserved from the learning time
  std::ostringstream h;
  h << "learn: re-testing " << candidates.size() << " candidates, " << cfg_.retest_runs
    << " tests of " << cfg_.retest_walk_s() << " s each";
  say(h.str());
  nlohmann::json rj = nlohmann::json::array();
  TestRecord chosen_mean;
  for (std::size_t i = 0; i < candidates.size(); ++i) {
    TestRecord mean;
    nlohmann::json entry;
    const std::string e = retest(candidates[i], mean, entry);
    if (!e.empty()) return e;
    rj.push_back(std::move(entry));
    if (i == 0 || better_test(mean, chosen_mean)) chosen_ = i, chosen_mean = mean;
    stage("learn", std::min(1.0, learned_s_ / learn_s_));
  }
  res_.report["retest"] = rj;
  res_.report["selected_by"] = "retest";
  const Ranked& c = candidates[chosen_];
  res_.report["selected_initial"] = c.scale == 0.0;
  res_.report["selected_scale"] = c.scale;
  if (chosen_ >= ranked_.size()) {  // a scaled actor or the initial policy: evaluate's optimized
    ranked_.push_back(c);
    chosen_ = ranked_.size() - 1;
    say(c.scale == 0.0 ? std::string("retest: the initial policy beat every finalist: it is the "
                                     "optimized one")
                       : "retest: the best tested actor's residual × " + format_number(c.scale) +
                             " beat every finalist: it is the optimized one");
  }
  return "";
}

// the re-test's candidates: the finalists, best first; the best tested actor's residual scaled
// by each of learn.retest.scales (a linear actor: u_θ × s, every weight × s); last, with
// learn.retest.initial, the initial policy (every actor weight 0: u_θ ≡ 0 at every state)
std::vector<Ranked> ExperimentRun::retest_candidates() const {
  std::vector<Ranked> out = ranked_;
  std::vector<double> scales = cfg_.retest_scales;
  if (cfg_.retest_initial) scales.push_back(0.0);
  for (double k : scales) {
    Ranked c = ranked_.front();
    c.actor.params() *= k;
    c.scale = k;
    if (k == 0.0) c.test = TestRecord(), c.test.episode = -1;
    out.push_back(c);
  }
  return out;
}

// one candidate's re-tests: retest_runs walks from the same standing starts as every other
// candidate's; `mean` their mean score (fell: any fell), `entry` the report's record of them
std::string ExperimentRun::retest(const Ranked& c, TestRecord& mean, nlohmann::json& entry) {
  mean = c.test;
  mean.fell = false;
  mean.score = 0.0;
  nlohmann::json scores = nlohmann::json::array(), est = scores, truth = scores;
  ControlLink& link = twin_ ? *twin_ : link_;  // learn.tests_beside: the twin
  double& clock_s = twin_ ? twin_s_ : learned_s_;
  for (int r = 0; r < cfg_.retest_runs; ++r) {
    TestRecord tr;
    std::string why;
    if (stopped()) return kStopped;
    if (!test_actor(link, clock_s, c.actor, kRetestStart + r, cfg_.retest_walk_s(), tr, &why))
      return "retest: " + why;
    mean.fell = mean.fell || tr.fell;
    mean.score += tr.score / cfg_.retest_runs;
    scores.push_back(tr.score);
    est.push_back(tr.speed_est_cm_s);
    if (link.has_truth()) truth.push_back(tr.speed_cm_s);
  }
  entry = {{"episode", c.test.episode}, {"initial", c.scale == 0.0},
           {"scale", c.scale},          {"test_score", c.test.score},
           {"scores", scores},          {"mean_score", mean.score},
           {"fell", mean.fell},         {"speeds_estimate_cm_s", est},
           {"speeds_cm_s", truth},      {"sim_s", clock_s}};
  std::ostringstream m;
  m.precision(3);
  if (c.scale == 0.0)
    m << "retest: the initial policy: " << mean.score << " re-tested";
  else
    m << "retest: the actor tested after episode " << mean.episode
      << (c.scale != 1.0 ? ", its residual × " + format_number(c.scale) : std::string())
      << ": score " << c.test.score << " in its test, " << mean.score << " re-tested";
  m << (mean.fell ? " (fell)" : "");
  say(m.str());
  return "";
}

// stage 6: evaluate the initial and the optimized policy (the actor's mean, no noise). eval.runs
// walks of each kind; run k starts from the seed cfg.seed + 100 + k·2^32 (the stride keeps clear
// of walk_policy's +1000 per fall). Run 0's four walks come first, in the order of a one-walk
// evaluation, so they are its walks: a walk also depends on the estimator's state that the walks
// before it leave (a reset moves the robot, not the estimator)
std::string ExperimentRun::evaluate() {
  stage("evaluate", 0.0);
  say("stage evaluate");
  const GaussianActor actor = ranked_.empty() ? learner_->actor() : ranked_[chosen_].actor;
  if (!ranked_.empty()) {
    const int episode_no = ranked_[chosen_].test.episode;
    res_.report["selected_test_episode"] = episode_no;
    say(episode_no < 0 ? std::string("stage evaluate: the optimized policy is the initial one")
                       : "stage evaluate: the optimized policy is the actor tested after episode " +
                             std::to_string(episode_no));
  }
  // the actor's mean, held for action_repeat control steps as in learning (a residual per
  // standing start: its heading starts where the robot does)
  const ResidualSpec selected = spec_of(std::make_shared<const GaussianActor>(actor));
  auto optimized = [selected] { return make_residual(selected); };
  // the initial policy walks with the run's steering too (it is in policy_initial.json)
  const ResidualSpec steer_only = spec_of(nullptr);
  ResidualFactory initial;
  if (steer_only.any()) initial = [steer_only] { return make_residual(steer_only); };
  kinds_ = {{"initial_short", false, initial, &res_.initial_short},
            {"optimized_short", false, optimized, &res_.optimized_short},
            {"initial_long", true, initial, &res_.initial_long},
            {"optimized_long", true, optimized, &res_.optimized_long}};
  const double eval_total_s = cfg_.eval_runs * 2.0 * (cfg_.eval_short_s + cfg_.eval_long_s);
  double eval_done_s = 0.0;
  for (int k = 0; k < cfg_.eval_runs; ++k) {
    for (EvalKind& kind : kinds_) {
      WalkConfig ws;
      ws.seed = run_seed(cfg_.seed + 100, k);
      ws.duration_s = kind.long_walk ? cfg_.eval_long_s : cfg_.eval_short_s;
      WalkResult w = walk_policy(link_, robot_, gait_, fit_.policy, ws, {}, kind.residual);
      if (stopped()) return kStopped;
      if (!w.ok) return std::string("evaluate: ") + kind.name + ": " + w.error;
      nlohmann::json wj = w.to_json();
      wj["seed"] = ws.seed;
      kind.walks.push_back(wj);
      kind.speeds.push_back(w.speed_cm_s);
      kind.falls += w.falls;
      if (k == 0) *kind.first = std::move(w);
      eval_done_s += ws.duration_s;
      stage("evaluate", 0.95 * eval_done_s / eval_total_s);
    }
  }
  for (const EvalKind& kind : kinds_) {
    if (cfg_.eval_runs > 1) {
      const MeanSd m = mean_sd(kind.speeds);
      std::ostringstream line;
      line << "stage evaluate: " << kind.name << " " << std::fixed << std::setprecision(2) << m.mean
           << " ± " << m.sd << " cm/s over " << cfg_.eval_runs << " walks, " << kind.falls
           << " falls";
      say(line.str());
    }
  }
  res_.policy.actor = learner_->to_json();
  res_.policy.actor["actor"] = actor.to_json();  // the selected checkpoint
  res_.policy.actor["action_repeat"] = cfg_.action_repeat;
  if (cfg_.state_heading) res_.policy.actor["state_heading"] = true;
  // what the policy needs to walk as it learned: its state and action definitions, and the
  // estimator whose estimates it read (walk and evaluate use it by default)
  res_.policy.actor["state"] = {{"actor_inputs", cfg_.actor_inputs},
                                {"heading", cfg_.state_heading},
                                {"dim", cfg_.state_dim()}};
  if (cfg_.heading_method != HeadingMethod::kRate)
    res_.policy.actor["state"]["heading_estimate"] = heading_method_name(cfg_.heading_method);
  res_.policy.actor["action"] = {{"output_joints", output_joints()},
                                 {"range_deg", cfg_.action_range_deg},
                                 {"repeat", cfg_.action_repeat}};
  res_.policy.meta["estimator"] = estimator_record(cfg_.estimator);
  if (cfg_.steer.enabled()) res_.policy.meta["steer"] = cfg_.steer.to_json();
  if (cfg_.gate.enabled()) res_.policy.meta["gate"] = cfg_.gate.to_json();
  return "";
}

// the report: the evaluation's speeds (means over the eval.runs walks of each kind; sd: their
// sample standard deviation, 0 for one walk) and falls (summed over every walk), the learning's
// episodes, tests and minutes, the learner's figures
void ExperimentRun::report() {
  nlohmann::json& j = res_.report;
  const MeanSd v0 = mean_sd(kinds_[0].speeds), v1 = mean_sd(kinds_[1].speeds);
  const MeanSd v0l = mean_sd(kinds_[2].speeds), v1l = mean_sd(kinds_[3].speeds);
  j["speed_initial_cm_s"] = v0.mean;
  j["speed_optimized_cm_s"] = v1.mean;
  j["improvement_pct"] = pct(v0.mean, v1.mean);
  j["speed_initial_60s_cm_s"] = v0l.mean;
  j["speed_optimized_60s_cm_s"] = v1l.mean;
  j["improvement_60s_pct"] = pct(v0l.mean, v1l.mean);
  j["speed_initial_sd_cm_s"] = v0.sd;
  j["speed_optimized_sd_cm_s"] = v1.sd;
  j["speed_initial_60s_sd_cm_s"] = v0l.sd;
  j["speed_optimized_60s_sd_cm_s"] = v1l.sd;
  j["eval_runs"] = cfg_.eval_runs;
  j["falls_eval"] = kinds_[0].falls + kinds_[1].falls + kinds_[2].falls + kinds_[3].falls;
  j["falls_eval_optimized"] = kinds_[1].falls + kinds_[3].falls;
  j["falls_eval_initial"] = kinds_[0].falls + kinds_[2].falls;
  // each kind's first walk (the one plotted), and every walk with its seed
  j["eval"] = nlohmann::json::object();
  j["eval_walks"] = nlohmann::json::object();
  for (EvalKind& kind : kinds_) {
    j["eval"][kind.name] = kind.first->to_json();
    j["eval_walks"][kind.name] = std::move(kind.walks);
  }
  int falls = 0;
  long long explored_steps = 0;
  for (const auto& e : res_.episodes) {
    falls += e.fell ? 1 : 0;
    explored_steps += e.steps;
  }
  j["episodes"] = res_.episodes.size();
  j["falls_learning"] = falls;
  nlohmann::json tests = nlohmann::json::array();
  int rollbacks = 0;
  for (const TestRecord& t : res_.tests) {
    tests.push_back({{"episode", t.episode},
                     {"sim_s", t.sim_s},
                     {"fell", t.fell},
                     {"reward_mean", t.reward_mean},
                     {"speed_estimate_cm_s", t.speed_est_cm_s},
                     {"speed_cm_s", t.speed_cm_s}});
    if (t.rolled_back) {
      tests.back()["rolled_back"] = true;
      ++rollbacks;
    }
  }
  j["tests"] = tests;
  j["rollbacks"] = rollbacks;  // learn.rollback_after's returns to the best tested actor
  j["learning_sim_minutes"] = learned_s_ / 60.0;
  // where those minutes went: the learning episodes (the exploring actor, whose samples the
  // learner registers) and the rest, the tests and re-tests of the actor's mean
  const double explored_s = double(explored_steps) * kControlPeriod;
  j["learning_episodes_sim_minutes"] = explored_s / 60.0;
  j["tests_sim_minutes"] = (twin_ ? twin_tests_s() : std::max(0.0, learned_s_ - explored_s)) / 60.0;
  // where the tests and re-tests walked: the learning robot, or its twin beside the learning
  j["tests_walked"] = twin_ ? "twin" : "learning robot";
  const Learner::Stats st = learner_->stats();
  j["replay_steps"] = st.replay_steps;
  // per learner step (a sample registered: action_repeat control steps); real time: what the
  // optimisation thread achieved beside the control loop, against v(t)'s target
  j["replay_steps_per_control_step"] = st.steps_per_control_step;
  j["replay_steps_target_per_control_step"] = st.target_steps_per_control_step;
  j["replay_steps_dropped"] = st.dropped;
  // μ of the fall-risk constraint at the end (learn.learner.risk; 0 without one)
  j["risk_multiplier"] = st.risk_multiplier;
  j["fit_mse"] = fit_.train.mse;
  j["speed_source"] = res_.initial_short.speed_source;
  j["seed"] = cfg_.seed;
  j["wall_seconds"] = wall_before_ + wall_s();
  stage("evaluate", 1.0);
}
}  // namespace

ExperimentResult run_experiment(ControlLink& link, const RobotDescription& robot, const Gait& gait,
                                const ExperimentConfig& cfg, const ExperimentHooks& hooks) {
  return ExperimentRun(link, robot, gait, cfg, hooks).run();
}

ExperimentResult run_experiment(ControlLink& link, const RobotDescription& robot, const Gait& gait,
                                const ExperimentConfig& cfg, const JobProgress& progress) {
  ExperimentHooks hooks;
  hooks.progress = progress;
  return run_experiment(link, robot, gait, cfg, hooks);
}

}  // namespace bipedlab
