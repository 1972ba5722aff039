#include "app/experiment.h"

#include <algorithm>
#include <chrono>
#include <cmath>
#include <filesystem>
#include <fstream>
#include <iomanip>
#include <optional>
#include <sstream>
#include <thread>

#include "app/learned_policy.h"

namespace bipedlab {

namespace {
constexpr double kDeg = M_PI / 180.0;
// the 8 outputs: l/r hip pitch, l/r knee, l/r ankle pitch, hip roll (8, 9), ankle roll (16, 17)
constexpr int kPitchJoints[6] = {10, 11, 12, 13, 14, 15};
// the re-tests' standing starts: test_actor's episode numbers from here on (a run's episodes
// stay far below)
constexpr int kRetestStart = 1 << 24;

// the forward speed of the reward, low-passed with time constant tau (0: the raw estimate);
// along the start heading when along_start (RewardConfig::heading "start")
struct SpeedFilter {
  double tau = 0.0;
  bool along_start = false;
  double cm_s = 0.0;
  bool started = false;
  HeadingTracker heading{};
  void add(const Observation& o) {
    const double along = heading.add(o, kControlPeriod);  // the heading is tracked either way
    const double v = 100.0 * (along_start ? along : forward_speed(o));
    const double a = tau > 0 ? kControlPeriod / (tau + kControlPeriod) : 1.0;
    cm_s = started ? cm_s + a * (v - cm_s) : v;
    started = true;
  }
};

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
}  // namespace

double RewardConfig::reward(const Observation& o) const {
  return reward(o, 100.0 * forward_speed(o));
}

double RewardConfig::reward(const Observation& o, double v_forward_cm_s, double heading_rad) const {
  const double gxy = std::hypot(o.gravity.x(), o.gravity.y());
  const bool single = o.touch[0] != o.touch[1];
  const double vx = std::clamp(v_forward_cm_s, -v_clip_cm_s, v_clip_cm_s);
  return a0 * vx                               // eq. 5.5 (v_x in cm/s, clipped)
         - a1 * std::abs(o.ang_vel.y())        // eq. 5.5
         - a2 * std::max(gxy - g_max, 0.0)     // eq. 5.6
         - a3 * gxy                            // eq. 5.7
         - a4 * std::abs(o.ang_vel.z())        // eq. 5.8
         + a5 * (single ? 1.0 : 0.0)           // eq. 5.9
         - a_heading * std::abs(heading_rad);  // ours: the heading kept
}

std::string resolve_estimator_path(const std::string& path, const std::string& dir) {
  std::filesystem::path p(path);
  if (p.is_relative() && !dir.empty()) p = std::filesystem::path(dir) / p;
  const std::string out = std::filesystem::absolute(p).lexically_normal().string();
  EstimatorConfig::load(out);
  return out;
}

std::string estimator_config_of(const std::string& path) {
  return path.empty() ? EstimatorConfig::default_path() : path;
}

bool should_roll_back(const std::vector<TestRecord>& tests, int best_episode, int after) {
  if (after <= 0 || tests.empty() || tests.back().episode == best_episode) return false;
  int since = 0;
  for (auto t = tests.rbegin(); t != tests.rend(); ++t) {
    if (t->episode == best_episode || (t != tests.rbegin() && t->rolled_back)) break;
    ++since;
  }
  return since >= after;
}

bool better_test(const TestRecord& candidate, const TestRecord& best) {
  if (candidate.fell != best.fell) return !candidate.fell;
  return candidate.score > best.score;
}

nlohmann::json EpisodeRecord::to_json() const {
  return {{"episode", episode},
          {"sim_s", sim_s},
          {"steps", steps},
          {"reward_mean", reward_mean},
          {"reward_std", reward_std},
          {"reward_sum", reward_sum},
          {"fell", fell},
          {"speed_cm_s", speed_cm_s},
          {"actor_rate", actor_rate},
          {"critic_rate", critic_rate},
          {"mean_abs_D", mean_abs_D},
          {"critic_corr", critic_corr},
          {"critic_bias", critic_bias},
          {"critic_ev", critic_ev},
          {"actor_mean_deg", actor_mean_deg},
          {"actor_offset_deg", actor_offset_deg}};
}

EpisodeRecord EpisodeRecord::from_config(const ConfigNode& n) {
  n.expect_keys({"episode", "sim_s", "steps", "reward_mean", "reward_std", "reward_sum", "fell",
                 "speed_cm_s", "actor_rate", "critic_rate", "mean_abs_D", "critic_corr",
                 "critic_bias", "critic_ev", "actor_mean_deg", "actor_offset_deg"});
  constexpr double kAny = 1e300;
  EpisodeRecord e;
  e.episode = int(n.integer("episode", 0, 1 << 30));
  e.sim_s = n.number("sim_s", 0, 1e12);
  e.steps = int(n.integer("steps", 0, 1 << 30));
  e.reward_mean = n.number("reward_mean", -kAny, kAny);
  e.reward_std = n.number("reward_std", 0, kAny);
  e.reward_sum = n.number("reward_sum", -kAny, kAny);
  e.fell = n.boolean("fell");
  e.speed_cm_s = n.number("speed_cm_s", -kAny, kAny);
  e.actor_rate = n.number("actor_rate", -kAny, kAny);
  e.critic_rate = n.number("critic_rate", -kAny, kAny);
  e.mean_abs_D = n.number("mean_abs_D", 0, kAny);
  e.critic_corr = n.number("critic_corr", -kAny, kAny);
  e.critic_bias = n.number("critic_bias", -kAny, kAny);
  e.critic_ev = n.number("critic_ev", -kAny, kAny);
  e.actor_mean_deg = n.number("actor_mean_deg", 0, kAny);
  const ConfigNode off = n.at("actor_offset_deg");
  e.actor_offset_deg = off.as_numbers(off.size(), -kAny, kAny);
  return e;
}

nlohmann::json TestRecord::to_json() const {
  return {{"episode", episode},
          {"sim_s", sim_s},
          {"steps", steps},
          {"fell", fell},
          {"reward_mean", reward_mean},
          {"score", score},
          {"speed_est_cm_s", speed_est_cm_s},
          {"speed_cm_s", speed_cm_s},
          {"rolled_back", rolled_back}};
}

TestRecord TestRecord::from_config(const ConfigNode& n) {
  n.expect_keys({"episode", "sim_s", "steps", "fell", "reward_mean", "score", "speed_est_cm_s",
                 "speed_cm_s", "rolled_back"});
  TestRecord t;
  t.episode = int(n.integer("episode", 0, 1 << 30));
  t.sim_s = n.number("sim_s", 0, 1e12);
  t.steps = int(n.integer("steps", 0, 1 << 30));
  t.fell = n.boolean("fell");
  t.reward_mean = n.number("reward_mean", -1e300, 1e300);
  t.score = n.number("score", -1e300, 1e300);
  t.speed_est_cm_s = n.number("speed_est_cm_s", -1e300, 1e300);
  t.speed_cm_s = n.number("speed_cm_s", -1e300, 1e300);
  t.rolled_back = n.boolean_or("rolled_back", false);  // a checkpoint of an older version
  return t;
}

const std::vector<std::vector<int>>& output_joints() {
  static const std::vector<std::vector<int>> j = {{kPitchJoints[0]},
                                                  {kPitchJoints[1]},
                                                  {kPitchJoints[2]},
                                                  {kPitchJoints[3]},
                                                  {kPitchJoints[4]},
                                                  {kPitchJoints[5]},
                                                  {8, 9},
                                                  {16, 17}};
  return j;
}

JointVector expand_action(const Eigen::VectorXd& u8) {
  JointVector d = JointVector::Zero();
  for (int k = 0; k < 6; ++k) d[kPitchJoints[k]] = u8[k];
  d[8] = d[9] = u8[6];    // coupled hip roll: the same roll angle on both hips
  d[16] = d[17] = u8[7];  // coupled ankle roll
  return d;
}

ExperimentConfig ExperimentConfig::parse(const std::string& text, const std::string& origin) {
  const ConfigNode n = ConfigNode::parse(text, origin);
  n.expect_keys({"description", "seed", "calibrate", "estimator", "record", "fit", "check_s",
                 "check_runs", "check_min_speed_cm_s", "check_fits", "learn", "eval"});
  ExperimentConfig c;
  c.calibrate = n.boolean_or("calibrate", c.calibrate);
  if (n.has("estimator")) c.estimator = n.string("estimator");
  c.seed = std::uint64_t(n.integer_or("seed", 0, 1LL << 62, 1));
  c.record.seed = c.seed;
  c.fit.train.seed = c.seed;
  c.learner.seed = c.seed;
  if (n.has("record")) {
    const ConfigNode r = n.at("record");
    r.expect_keys({"cycles", "runs"});
    c.record.cycles = r.number_or("cycles", 1, 50, c.record.cycles);
    c.record.runs = int(r.integer_or("runs", 1, 100, c.record.runs));
  }
  if (n.has("fit")) {
    const ConfigNode f = n.at("fit");
    f.expect_keys({"hidden", "horizon", "augment", "noise", "mse", "max_epochs", "method"});
    c.fit.hidden = int(f.integer_or("hidden", 1, 10000, c.fit.hidden));
    c.fit.horizon = int(f.integer_or("horizon", 1, 100, c.fit.horizon));
    c.fit.augment = int(f.integer_or("augment", 0, 100, c.fit.augment));
    c.fit.noise = f.number_or("noise", 0, 10, c.fit.noise);
    c.fit.train.mse_target = f.number_or("mse", 0, 1e6, 1.0);
    c.fit.train.max_epochs = int(f.integer_or("max_epochs", 1, 100000000, c.fit.train.max_epochs));
    if (f.has("method")) c.fit.train.method = f.choice("method", {"rprop", "adam"});
  } else {
    c.fit.train.mse_target = 1.0;
  }
  c.fit.train.max_seconds = 1e9;  // reproducible: no wall-clock limit
  c.check_s = n.number_or("check_s", 0, 3600, c.check_s);
  c.check_runs = int(n.integer_or("check_runs", 1, 20, c.check_runs));
  c.check_min_speed_cm_s = n.number_or("check_min_speed_cm_s", 0, 100, c.check_min_speed_cm_s);
  c.check_fits = int(n.integer_or("check_fits", 1, 20, c.check_fits));
  if (n.has("learn")) {
    const ConfigNode l = n.at("learn");
    l.expect_keys({"minutes", "episode_s", "sigma_deg", "action_range_deg", "action_repeat",
                   "test_every", "test_s", "reward", "learner", "actor_inputs", "actor_structure",
                   "rollback_after", "retest", "critic_inputs", "state_heading",
                   "average_episodes"});
    c.state_heading = l.boolean_or("state_heading", c.state_heading);
    // a list of the full state's groups (actor_inputs, critic_inputs)
    auto groups = [&l, &c](const char* key, std::vector<std::string>& out) {
      if (!l.has(key)) return;
      const ConfigNode a = l.at(key);
      a.expect_array();
      if (a.size() == 0) a.fail("expected at least one state group");
      out.clear();
      for (std::size_t i = 0; i < a.size(); ++i) {
        const std::string g = a.at(i).as_string();
        const auto& all = full_state_groups();
        if (g == kHeadingGroup && !c.state_heading)
          a.at(i).fail("'heading' is not in the state (learn.state_heading true adds it)");
        if (g != kHeadingGroup && std::find(all.begin(), all.end(), g) == all.end()) {
          std::string list = full_state_group_list();
          if (c.state_heading) list.replace(list.rfind(" or "), 4, ", ").append(" or heading");
          a.at(i).fail("unknown state group '" + g + "' (expected " + list + ")");
        }
        if (std::find(out.begin(), out.end(), g) != out.end())
          a.at(i).fail("'" + g + "' is given twice");
        out.push_back(g);
      }
    };
    // a list left at its default sees the heading feature too
    if (c.state_heading) {
      if (!l.has("actor_inputs")) c.actor_inputs.push_back(kHeadingGroup);
      if (!l.has("critic_inputs")) c.critic_inputs.push_back(kHeadingGroup);
    }
    groups("actor_inputs", c.actor_inputs);
    groups("critic_inputs", c.critic_inputs);
    c.test_every = int(l.integer_or("test_every", 0, 100000, c.test_every));
    c.test_s = l.number_or("test_s", 0.5, 3600, c.test_s);
    if (l.has("retest")) {
      const ConfigNode r = l.at("retest");
      r.expect_keys({"finalists", "runs", "s"});
      c.finalists = int(r.integer_or("finalists", 0, 100, c.finalists));
      c.retest_runs = int(r.integer_or("runs", 1, 100, c.retest_runs));
      c.retest_s = r.number_or("s", 0, 3600, c.retest_s);
      if (c.retest_s > 0.0 && c.retest_s < 0.5)
        r.at("s").fail("expected 0 (the tests' test_s) or at least 0.5 s");
      if (c.retest_s > 0.0 && c.finalists == 0)
        r.at("s").fail("a re-test length needs finalists (learn.retest.finalists > 0)");
    }
    c.rollback_after = int(l.integer_or("rollback_after", 0, 100000, c.rollback_after));
    if (c.rollback_after > 0 && c.test_every == 0)
      l.at("rollback_after").fail("a rollback needs tests (learn.test_every > 0)");
    c.average_episodes = int(l.integer_or("average_episodes", 0, 100000, c.average_episodes));
    if (c.average_episodes > 0 && c.test_every == 0)
      l.at("average_episodes").fail("an averaged actor needs tests (learn.test_every > 0)");
    c.action_repeat = int(l.integer_or("action_repeat", 1, 1000, c.action_repeat));
    c.learn_minutes = l.number_or("minutes", 0, 1e4, c.learn_minutes);
    c.episode_s = l.number_or("episode_s", 0.5, 3600, c.episode_s);
    c.sigma_deg = l.number_or("sigma_deg", 1e-3, 90, c.sigma_deg);
    c.action_range_deg = l.number_or("action_range_deg", 0.1, 90, c.action_range_deg);
    if (l.has("reward")) {
      const ConfigNode r = l.at("reward");
      r.expect_keys({"a0", "a1", "a2", "a3", "a4", "a5", "g_max", "fall_penalty", "v_clip_cm_s",
                     "speed_filter_s", "heading", "a_heading"});
      RewardConfig& w = c.reward;
      w.speed_filter_s = r.number_or("speed_filter_s", 0, 60, w.speed_filter_s);
      if (r.has("heading")) w.heading = r.choice("heading", {"body", "start"});
      w.a_heading = r.number_or("a_heading", 0, 1e6, w.a_heading);
      w.a0 = r.number_or("a0", -1e6, 1e6, w.a0);
      w.a1 = r.number_or("a1", -1e6, 1e6, w.a1);
      w.a2 = r.number_or("a2", -1e6, 1e6, w.a2);
      w.a3 = r.number_or("a3", -1e6, 1e6, w.a3);
      w.a4 = r.number_or("a4", -1e6, 1e6, w.a4);
      w.a5 = r.number_or("a5", -1e6, 1e6, w.a5);
      w.g_max = r.number_or("g_max", 0, 9.81, w.g_max);
      w.fall_penalty = r.number_or("fall_penalty", 0, 1e6, w.fall_penalty);
      w.v_clip_cm_s = r.number_or("v_clip_cm_s", 0, 1e4, w.v_clip_cm_s);
    }
    if (l.has("learner")) {
      LearnerConfig d = c.learner;
      c.learner = LearnerConfig::from_config(l.at("learner"), d);
      c.learner.seed = c.seed;
    }
    c.learner.state_dim = c.state_dim();  // as the run builds its learner (stored with it)
    if (l.has("actor_structure")) {
      c.actor_structure = l.choice("actor_structure", {"full", "own_joints"});
      if (c.actor_structure != "full" && c.learner.actor_hidden != 0)
        l.at("actor_structure")
            .fail("'" + c.actor_structure +
                  "' needs a linear actor (learn.learner.actor_hidden 0), not " +
                  std::to_string(c.learner.actor_hidden) + " hidden units");
    }
    if (c.finalists > 0) {
      const ConfigNode r = l.at("retest");
      if (c.test_every == 0)
        r.at("finalists").fail("a re-test needs tests to choose from (learn.test_every > 0)");
      if (c.retest_reserve_s() >= 60.0 * c.learn_minutes)
        r.fail("the re-tests' " + std::to_string(c.retest_reserve_s()) +
               " s of walking (finalists × runs × their length) leave no time of the learning's " +
               std::to_string(60.0 * c.learn_minutes) + " s");
    }
  }
  if (n.has("eval")) {
    const ConfigNode e = n.at("eval");
    e.expect_keys({"short_s", "long_s", "runs"});
    c.eval_short_s = e.number_or("short_s", 0.1, 3600, c.eval_short_s);
    c.eval_long_s = e.number_or("long_s", 0.1, 3600, c.eval_long_s);
    c.eval_runs = int(e.integer_or("runs", 1, 100, c.eval_runs));
  }
  return c;
}

MeanSd mean_sd(const std::vector<double>& v) {
  MeanSd m;
  if (v.empty()) return m;
  for (double x : v) m.mean += x;
  m.mean /= double(v.size());
  double ss = 0.0;
  for (double x : v) ss += (x - m.mean) * (x - m.mean);
  m.sd = v.size() > 1 ? std::sqrt(ss / double(v.size() - 1)) : 0.0;
  return m;
}

ExperimentConfig ExperimentConfig::load(const std::string& path) {
  std::ifstream f(path, std::ios::binary);
  if (!f) throw ConfigError(path + ": cannot open the experiment file");
  std::string text((std::istreambuf_iterator<char>(f)), std::istreambuf_iterator<char>());
  ExperimentConfig c = parse(text, path);
  if (!c.estimator.empty()) {
    // relative to the config file; checked here, before anything runs
    try {
      c.estimator =
          resolve_estimator_path(c.estimator, std::filesystem::path(path).parent_path().string());
    } catch (const ConfigError& e) {
      throw ConfigError(path + ": estimator: " + e.what());
    }
  }
  return c;
}

nlohmann::json ExperimentConfig::to_json() const {
  return {{"seed", seed},
          {"calibrate", calibrate},
          {"estimator", estimator},
          {"record", {{"cycles", record.cycles}, {"runs", record.runs}}},
          {"fit",
           {{"hidden", fit.hidden},
            {"horizon", fit.horizon},
            {"augment", fit.augment},
            {"noise", fit.noise},
            {"mse", fit.train.mse_target},
            {"max_epochs", fit.train.max_epochs},
            {"method", fit.train.method}}},
          {"check_s", check_s},
          {"check_runs", check_runs},
          {"check_min_speed_cm_s", check_min_speed_cm_s},
          {"check_fits", check_fits},
          {"learn",
           {{"minutes", learn_minutes},
            {"episode_s", episode_s},
            {"sigma_deg", sigma_deg},
            {"action_range_deg", action_range_deg},
            {"actor_inputs", actor_inputs},
            {"actor_structure", actor_structure},
            {"critic_inputs", critic_inputs},
            {"state_heading", state_heading},
            {"action_repeat", action_repeat},
            {"test_every", test_every},
            {"test_s", test_s},
            {"retest", {{"finalists", finalists}, {"runs", retest_runs}, {"s", retest_s}}},
            {"rollback_after", rollback_after},
            {"average_episodes", average_episodes},
            {"reward",
             {{"a0", reward.a0},
              {"a1", reward.a1},
              {"a2", reward.a2},
              {"a3", reward.a3},
              {"a4", reward.a4},
              {"a5", reward.a5},
              {"g_max", reward.g_max},
              {"fall_penalty", reward.fall_penalty},
              {"v_clip_cm_s", reward.v_clip_cm_s},
              {"speed_filter_s", reward.speed_filter_s},
              {"heading", reward.heading},
              {"a_heading", reward.a_heading}}},
            {"learner", learner.to_json()}}},
          {"eval", {{"short_s", eval_short_s}, {"long_s", eval_long_s}, {"runs", eval_runs}}}};
}

ExperimentResult run_experiment(ControlLink& link, const RobotDescription& robot, const Gait& gait,
                                const ExperimentConfig& cfg, const JobProgress& progress) {
  ExperimentHooks hooks;
  hooks.progress = progress;
  return run_experiment(link, robot, gait, cfg, hooks);
}

ExperimentResult run_experiment(ControlLink& link, const RobotDescription& robot, const Gait& gait,
                                const ExperimentConfig& cfg, const ExperimentHooks& hooks) {
  using WallClock = std::chrono::steady_clock;
  const auto t0 = WallClock::now();
  ExperimentResult res;
  auto say = [&](const std::string& s) {
    if (hooks.progress) hooks.progress(s);
  };
  auto stage = [&](const char* name, double fraction) {
    if (hooks.stage) hooks.stage(name, fraction);
  };
  auto fail = [&](const std::string& e) {
    res.error = e;
    return res;
  };
  // the operator's stop and pause, polled between control steps
  auto stopped = [&] {
    while (hooks.pause && hooks.pause->load() && !(hooks.stop && hooks.stop->load()))
      std::this_thread::sleep_for(std::chrono::milliseconds(20));
    return hooks.stop && hooks.stop->load();
  };
  const std::string kStopped = "stopped by the operator";
  // stage 0: the IMU calibration (the resident's procedure, docs/estimator.md): the fused
  // velocity in the reward is only as good as the gyro and accelerometer biases it removes
  if (cfg.calibrate) {
    stage("calibrate", 0.0);
    say("stage calibrate: the IMU's biases (gyro still, five static postures)");
    std::string why, text;
    if (!calibrate_imu(link, cfg.seed, &text, &why, [&](double fr) {
          stage("calibrate", fr);
          return !stopped();
        }))
      return fail(stopped() ? kStopped : "calibrate: " + why);
    say("calibrate: " + text);
  }
  // a resumed run takes the recorded dataset, the fit and the check's figures from its checkpoint
  const ExperimentCheckpoint* resume = hooks.resume;
  if (resume)
    say("resume: after episode " + std::to_string(resume->episode) + ", " +
        std::to_string(resume->learned_s / 60.0) + " min of learning");
  // stages 1-2: the initial gait, recorded
  stage("record", 0.0);
  say("stage record: initial gait, " + std::to_string(cfg.record.runs) + " run(s)");
  RecordResult rr = resume ? RecordResult{true, "", resume->dataset}
                           : record_gait(link, robot, gait, cfg.record, hooks.progress);
  if (!rr.ok) return fail(rr.error);
  res.dataset = rr.data;
  if (stopped()) return fail(kStopped);
  // stages 3-4: fit; the fit walks check_runs times from standing (walk k from the seed
  // cfg.seed + k·2^32), each without a fall and at least check_min_speed_cm_s fast, or it is
  // fitted again with the next fit seed, up to check_fits fits: the first that passes is kept,
  // else the one whose slowest walk is the fastest among those that did not fall. The chosen
  // fit's first check walk's full states give the learner's state scaler
  FitResult fr;
  std::vector<Eigen::VectorXd> states;
  if (resume) {
    say("stage fit, check: the checkpoint's fit and check");
    stage("fit", 1.0);
    stage("check", 1.0);
    fr = resumed_fit(*resume);
    res.report = resume->report;
  } else {
    struct Attempt {
      int index = 0;
      FitResult fit;
      std::vector<Eigen::VectorXd> states;
      std::vector<double> speeds;
      int falls = 0;
      double slowest = 0.0;
    };
    std::optional<Attempt> best;
    bool passed = false;
    int fits = 0;
    nlohmann::json attempts = nlohmann::json::array();
    const int max_epochs = std::max(1, cfg.fit.train.max_epochs);
    for (int a = 0; a < cfg.check_fits && !passed; ++a) {
      FitConfig fc = cfg.fit;
      fc.train.seed = cfg.fit.train.seed + std::uint64_t(a);
      stage("fit", 0.0);
      say("stage fit: inverse-prediction policy on " + std::to_string(rr.data.size()) + " samples" +
          (a > 0 ? " (fit " + std::to_string(a + 1) + " of at most " +
                       std::to_string(cfg.check_fits) + ", fit seed " +
                       std::to_string(fc.train.seed) + ")"
                 : std::string()));
      Attempt at;
      at.index = a;
      at.fit = fit_inverse_policy(rr.data, robot, fc, [&](int epoch, double) {
        stage("fit", std::min(1.0, double(epoch) / max_epochs));
        return !stopped();
      });
      if (stopped()) return fail(kStopped);
      if (!at.fit.ok) return fail(at.fit.error);
      ++fits;
      stage("check", 0.0);
      say("stage check: the inverse-prediction policy walks " + std::to_string(cfg.check_s) + " s" +
          (cfg.check_runs > 1 ? ", " + std::to_string(cfg.check_runs) + " times" : ""));
      Residual record_state = [&at](const Observation& o) {
        at.states.push_back(state_vector(StateSet::kFull, o));
        return JointVector(JointVector::Zero());
      };
      for (int k = 0; k < cfg.check_runs; ++k) {
        WalkConfig wc;
        wc.duration_s = cfg.check_s;
        wc.seed = run_seed(cfg.seed, k);
        ResidualFactory record;
        if (k == 0) record = [&] { return record_state; };
        const WalkResult w = walk_policy(link, robot, gait, at.fit.policy, wc, {}, record);
        if (!w.ok) return fail(w.error);
        if (stopped()) return fail(kStopped);
        at.falls += w.falls;
        at.speeds.push_back(w.speed_cm_s);
        stage("check", double(k + 1) / cfg.check_runs);
      }
      at.slowest = *std::min_element(at.speeds.begin(), at.speeds.end());
      passed = at.falls == 0 &&
               (cfg.check_min_speed_cm_s <= 0.0 || at.slowest >= cfg.check_min_speed_cm_s);
      attempts.push_back({{"fit", a + 1},
                          {"fit_seed", fc.train.seed},
                          {"fit_mse", at.fit.train.mse},
                          {"speeds_cm_s", at.speeds},
                          {"falls", at.falls},
                          {"passed", passed}});
      if (cfg.check_runs > 1 || cfg.check_fits > 1 || cfg.check_min_speed_cm_s > 0) {
        std::ostringstream line;
        line << "check: fit " << a + 1 << " walked" << std::fixed << std::setprecision(2);
        for (double v : at.speeds) line << " " << v;
        line << " cm/s, " << at.falls << " falls: " << (passed ? "passed" : "failed");
        say(line.str());
      }
      if (at.falls == 0 && (!best || passed || at.slowest > best->slowest)) best = std::move(at);
    }
    if (!best)
      return fail("check: the inverse-prediction policy fell in " +
                  (cfg.check_runs > 1 ? "its " + std::to_string(cfg.check_runs) + " walks of "
                                      : std::string()) +
                  std::to_string(cfg.check_s) + " s" +
                  (fits > 1 ? " (each of " + std::to_string(fits) + " fits)" : " of walking") +
                  "; nothing to learn on");
    if (!passed) {
      std::ostringstream line;
      line << "check: no fit walked every check at " << cfg.check_min_speed_cm_s
           << " cm/s or more; going on with fit " << best->index + 1
           << " (its slowest walk: " << std::fixed << std::setprecision(2) << best->slowest
           << " cm/s)";
      say(line.str());
    }
    fr = std::move(best->fit);
    states = std::move(best->states);
    res.report["speed_check_cm_s"] = mean_sd(best->speeds).mean;
    res.report["check_speeds_cm_s"] = best->speeds;
    res.report["check_fits_made"] = fits;
    res.report["check_fit"] = best->index + 1;
    res.report["check_passed"] = passed;
    res.report["check_attempts"] = attempts;
  }
  res.policy = fr.policy;
  const InversePolicy& ip = fr.policy;
  const int full = state_dim(StateSet::kFull), dim = cfg.state_dim();
  Eigen::MatrixXd S(full, Eigen::Index(states.size()));
  for (std::size_t i = 0; i < states.size(); ++i) S.col(Eigen::Index(i)) = states[i];
  // the full state's scaler from the check's states; the heading feature's is fixed (its
  // spread in a 10 s check says little of the turning learning will see)
  Standardizer scaler = Standardizer::identity(dim);
  if (!resume) {
    const Standardizer fitted = Standardizer::fit(S, 1e-3);
    scaler.mean.head(full) = fitted.mean;
    scaler.scale.head(full) = fitted.scale;
    if (cfg.state_heading) scaler.scale[full] = kHeadingScale;
  }
  // the heading feature of a walk whose heading `h` tracks (null: the state without it)
  const auto heading_of = [&cfg](const HeadingTracker& h) {
    return cfg.state_heading ? &h : nullptr;
  };
  LearnerConfig lc = cfg.learner;
  lc.state_dim = dim;
  lc.action_dim = 8;
  lc.a_min = Eigen::VectorXd::Constant(8, -cfg.action_range_deg * kDeg);
  lc.a_max = Eigen::VectorXd::Constant(8, cfg.action_range_deg * kDeg);
  lc.sigma = Eigen::VectorXd::Constant(8, cfg.sigma_deg * kDeg);
  lc.actor_input_mask = full_state_mask(cfg.actor_inputs, cfg.state_heading);
  lc.critic_input_mask = full_state_mask(cfg.critic_inputs, cfg.state_heading);
  if (cfg.actor_structure == "own_joints")
    lc.actor_weight_mask = own_joint_weight_mask(output_joints(), cfg.state_heading);
  // resumed: the checkpoint's networks (with their scalers), step sizes and replay database
  Learner learner(lc, scaler);
  // the best tests so far with their actors, best first: the selection's candidates — the best
  // one, or the cfg.finalists best for the re-test
  struct Ranked {
    TestRecord test;
    GaussianActor actor;
  };
  std::vector<Ranked> ranked;
  const std::size_t keep = std::size_t(std::max(1, cfg.finalists));
  // learn.average_episodes: the tests walk the average of the actor's weights at the episode ends
  const bool averaging = cfg.average_episodes > 0;
  ParameterAverage average(std::max(1, cfg.average_episodes));
  if (resume) {
    try {
      if (averaging && !resume->average.is_null())
        average = ParameterAverage::from_config(
            ConfigNode::parse(resume->average.dump(), "checkpoint: average"), cfg.average_episodes,
            learner.actor().num_params());
      learner.load(ConfigNode::parse(resume->learner.dump(), "checkpoint: learner"));
      learner.restore(resume->replay,
                      ConfigNode::parse(resume->learner_run.dump(), "checkpoint: learner_run"));
      for (const auto& [t, a] : resume->finalists)
        ranked.push_back({t, GaussianActor::from_config(
                                 ConfigNode::parse(a.dump(), "checkpoint: finalist"), dim, 8)});
      if (ranked.empty() && resume->have_best)  // a run without a re-test keeps its best only
        ranked.push_back(
            {resume->best,
             GaussianActor::from_config(
                 ConfigNode::parse(resume->best_actor.dump(), "checkpoint: best_actor"), dim, 8)});
    } catch (const std::exception& e) {
      return fail(std::string("resume: ") + e.what());
    }
  }

  // a test episode: the actor's mean (no noise, nothing registered) walks `seconds` (test_s;
  // the re-test: retest_walk_s()) from standing;
  // scored by the same reward (estimator only) — the checkpoint with the best score is the
  // optimized policy. Its walking time counts as learning time.
  auto test_actor = [&](const GaussianActor& actor, int episode_no, double seconds,
                        double& walked_s, TestRecord& tr, std::string* why) {
    wire::StateFrame f;
    if (!stand_up(link, cfg.seed + 104729ULL * std::uint64_t(episode_no + 1), 1.0, f, why) ||
        !link.send_mode(wire::MODE_EXTERNAL, why))
      return false;
    PdAttractor pd(robot, ip.pd);
    Observation o = observation_from(f, robot);
    pd.reset(o.q);
    const double start_x = link.has_truth() ? f.truth().base_pos().x() : 0.0;
    const long long steps = std::max(1LL, std::llround(seconds / kControlPeriod));
    // the actor's mean as the evaluation and `walk` apply it (held, with its own heading)
    const Residual residual = actor_residual(std::make_shared<const GaussianActor>(actor),
                                             cfg.action_repeat, cfg.state_heading);
    double sum = 0.0, v_sum = 0.0;
    SpeedFilter v_f{cfg.reward.speed_filter_s, cfg.reward.heading == "start"};
    long long k = 0;
    for (; k < steps; ++k) {
      if (stopped()) {
        *why = kStopped;
        return false;
      }
      const JointVector ubar = robot.clamp(ip.act(o, robot) + residual(o));
      const JointVector cmd = pd.step(ubar, o.q, o.qdot, kControlPeriod);  // eq. 5.10
      if (!link.step(&cmd, f, why)) return false;
      o = observation_from(f, robot);
      walked_s += kControlPeriod;
      v_f.add(o);
      sum += cfg.reward.reward(o, v_f.cm_s, v_f.heading.heading);  // eq. 5.5
      v_sum += forward_speed(o);
      if (o.fallen) {
        tr.fell = true;
        ++k;
        break;
      }
    }
    tr.episode = episode_no;
    tr.sim_s = walked_s;
    tr.steps = int(k);
    tr.reward_mean = sum / double(k);
    tr.speed_est_cm_s = 100.0 * v_sum / double(k);
    // a fall scores below any walk: the penalty spread over the test's length
    tr.score = tr.reward_mean - (tr.fell ? cfg.reward.fall_penalty / double(steps) + 1e3 : 0.0);
    if (link.has_truth())
      tr.speed_cm_s = 100.0 * (f.truth().base_pos().x() - start_x) / (double(k) * kControlPeriod);
    return true;
  };
  if (resume) {
    res.episodes = resume->episodes;
    res.tests = resume->tests;
  }
  auto run_test = [&](int episode_no, double& walked_s) {
    TestRecord tr;
    std::string why;
    GaussianActor a = learner.actor();
    if (averaging && !average.empty()) a.params() = average.mean();
    if (!test_actor(a, episode_no, cfg.test_s, walked_s, tr, &why)) return why;
    res.tests.push_back(tr);
    // ranked after the tests it beats, so a tie keeps the earlier
    auto at = std::find_if(ranked.begin(), ranked.end(),
                           [&](const Ranked& c) { return better_test(tr, c.test); });
    ranked.insert(at, {tr, a});
    if (ranked.size() > keep) ranked.pop_back();
    std::ostringstream s;
    s.precision(3);
    s << "test after episode " << episode_no << ": reward " << tr.reward_mean << ", speed (est.) "
      << tr.speed_est_cm_s << " cm/s" << (tr.fell ? " (fell)" : "")
      << (ranked.front().test.episode == episode_no ? " — best so far" : "");
    if (should_roll_back(res.tests, ranked.front().test.episode, cfg.rollback_after)) {
      // the learning actor goes back to the best tested one and learns on from there
      learner.set_actor_params(ranked.front().actor.params());
      if (averaging) average.reset(ranked.front().actor.params());
      res.tests.back().rolled_back = true;
      s << "; " << cfg.rollback_after << " tests below the best: back to the actor of episode "
        << ranked.front().test.episode;
    }
    say(s.str());
    return std::string();
  };

  // stage 5: learn (Algorithm 2). Lockstep: the pending replay steps run between control steps;
  // real time (a link that does not step the robot): Algorithm 1's optimisation thread performs
  // them beside the control loop, which only registers samples
  const bool realtime = !link.lockstep();
  // lockstep with overlap (learn.learner.overlap): the replay steps of the last registered
  // sample run on the learner's worker while the robot walks the next learner step; an
  // episode's last steps run before its end, so tests and checkpoints see none pending
  const bool overlap = !realtime && lc.overlap;
  const long long episode_steps = std::max(1LL, std::llround(cfg.episode_s / kControlPeriod));
  const double learn_s = cfg.learn_minutes * 60.0;
  double learned_s = resume ? resume->learned_s : 0.0;
  // the end, half a step early: a sum of 0.01 s steps misses learn_s by rounding, and a
  // comparison with learn_s itself would add a one-step episode
  // the re-tests' walking is reserved from it
  const double learn_end = learn_s - cfg.retest_reserve_s() - 0.5 * kControlPeriod;
  int episode = resume ? resume->episode : 0;
  // the run's state after each episode for hooks.checkpoint (docs/experiment-db.md)
  const double wall_before = resume ? resume->wall_s : 0.0;
  ExperimentCheckpoint ck;
  auto checkpoint = [&](int episode_no) {
    if (!hooks.checkpoint) return std::string();
    if (ck.dataset.size() == 0) {  // unchanged from here on: copied once
      ck.policy = ip;
      ck.dataset = res.dataset;
      ck.fit_mse = fr.train.mse;
    }
    ck.episode = episode_no;
    ck.learned_s = learned_s;
    ck.wall_s = wall_before + std::chrono::duration<double>(WallClock::now() - t0).count();
    ck.learner = learner.to_json();
    ck.learner_run = learner.run_state();
    ck.replay = learner.database_bytes();
    ck.episodes = res.episodes;
    ck.tests = res.tests;
    ck.have_best = !ranked.empty();
    ck.best = ck.have_best ? ranked.front().test : TestRecord();
    ck.best_actor = ck.have_best ? ranked.front().actor.to_json() : nlohmann::json();
    ck.finalists.clear();
    if (cfg.finalists > 0)
      for (const Ranked& c : ranked) ck.finalists.emplace_back(c.test, c.actor.to_json());
    ck.average = averaging ? average.to_json() : nlohmann::json();
    ck.report = res.report;
    std::string why;
    return hooks.checkpoint(ck, &why) ? std::string() : "checkpoint: " + why;
  };
  stage("learn", 0.0);
  say("stage learn: " + std::to_string(cfg.learn_minutes) +
      (realtime ? " minutes in real time, the optimisation thread beside the control loop"
                : " simulated minutes"));
  res.report["learner_mode"] = realtime ? "real_time" : overlap ? "lockstep_overlap" : "lockstep";
  if (realtime) learner.start();
  if (averaging && !resume) average.add(learner.actor().params());  // the fresh actor's
  if (cfg.test_every > 0 && !resume) {
    const std::string e = run_test(0, learned_s);  // the fresh actor: u_θ ≈ 0
    if (!e.empty()) return fail("learn: " + e);
  }
  if (!resume) {
    const std::string e = checkpoint(0);
    if (!e.empty()) return fail(e);
  }
  while (learned_s < learn_end) {
    if (stopped()) return fail(kStopped);
    ++episode;
    wire::StateFrame f;
    std::string why;
    if (!stand_up(link, cfg.seed + 7919ULL * std::uint64_t(episode), 1.0, f, &why) ||
        !link.send_mode(wire::MODE_EXTERNAL, &why))
      return fail("learn: " + why);
    PdAttractor pd(robot, ip.pd);
    Observation o = observation_from(f, robot);
    pd.reset(o.q);
    const double start_x = link.has_truth() ? f.truth().base_pos().x() : 0.0;
    EpisodeRecord er;
    er.episode = episode;
    double sum = 0, sum2 = 0;
    const int repeat = std::max(1, cfg.action_repeat);
    SpeedFilter v_f{cfg.reward.speed_filter_s, cfg.reward.heading == "start"};
    Eigen::VectorXd x = learner_state(o, heading_of(v_f.heading));
    learner.reset_noise();              // correlated exploration starts afresh
    std::vector<Eigen::VectorXd> ep_x;  // the episode's learner steps, for critic_check
    std::vector<double> ep_r;
    Eigen::VectorXd mu_sum = Eigen::VectorXd::Zero(8);
    for (long long k = 0; k < episode_steps && learned_s < learn_end && !er.fell;) {
      if (stopped()) return fail(kStopped);
      const Learner::Action a = learner.act(x);  // Alg. 2 line 7
      if (overlap) learner.begin_pending();      // line 10 beside the next steps
      const JointVector du = expand_action(a.u);
      // the learner's step: u_θ held for `repeat` control steps, its reward their mean
      double r_step = 0.0;
      int n = 0;
      for (; n < repeat && k < episode_steps && learned_s < learn_end; ++n, ++k) {
        const JointVector ubar = robot.clamp(ip.act(o, robot) + du);         // line 9
        const JointVector cmd = pd.step(ubar, o.q, o.qdot, kControlPeriod);  // eq. 5.10
        if (!link.step(&cmd, f, &why)) {
          learner.finish_pending();
          return fail("learn: " + why);
        }
        o = observation_from(f, robot);
        learned_s += kControlPeriod;
        v_f.add(o);
        double r = cfg.reward.reward(o, v_f.cm_s, v_f.heading.heading);  // eq. 5.5
        r_step += r;
        // the estimator's fall flag, never the ground truth
        if (o.fallen) r -= cfg.reward.fall_penalty;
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
      if (er.fell) r_step -= cfg.reward.fall_penalty;
      const Eigen::VectorXd xn = learner_state(o, heading_of(v_f.heading));
      const bool last = k >= episode_steps || learned_s >= learn_end;
      learner.register_sample({x, a.u, a.log_density, r_step, xn, er.fell, last && !er.fell});
      ep_x.push_back(x);
      ep_r.push_back(r_step);
      er.actor_mean_deg += a.mean.squaredNorm() / double(a.mean.size());
      mu_sum += a.mean;
      // line 10 (real time: the thread's; overlap: beside the next learner step, here at the end)
      if (!realtime && (!overlap || last || er.fell)) learner.run_pending();
      if (learner.diverged())
        return fail("learn: learning diverged: " + learner.stats().message +
                    " (the last good policy is kept)");
      x = xn;
    }
    er.sim_s = learned_s;
    er.reward_sum = sum;
    er.reward_mean = sum / er.steps;
    er.reward_std = std::sqrt(std::max(sum2 / er.steps - er.reward_mean * er.reward_mean, 0.0));
    if (link.has_truth())
      er.speed_cm_s = 100.0 * (f.truth().base_pos().x() - start_x) / (er.steps * kControlPeriod);
    const Learner::Stats ls = learner.stats();
    er.actor_rate = ls.actor_rate;
    er.critic_rate = ls.critic_rate;
    er.mean_abs_D = ls.mean_abs_D;
    critic_check(learner.critic(), lc.acer.gamma, ep_x, ep_r, x, er.fell, er);
    for (Eigen::Index j = 0; j < mu_sum.size(); ++j)
      er.actor_offset_deg.push_back(mu_sum[j] / double(std::max<std::size_t>(ep_x.size(), 1)) /
                                    kDeg);
    er.actor_mean_deg =
        std::sqrt(er.actor_mean_deg / double(std::max<std::size_t>(ep_x.size(), 1))) / kDeg;
    res.episodes.push_back(er);
    if (averaging) average.add(learner.actor().params());
    if (hooks.episode) hooks.episode(er);
    stage("learn", std::min(1.0, learned_s / learn_s));
    const double wall = std::chrono::duration<double>(WallClock::now() - t0).count();
    const double left = learned_s > 0 ? wall / learned_s * (learn_s - learned_s) : 0.0;
    std::ostringstream s;
    s.precision(3);
    s << "learn: episode " << episode << ", " << learned_s / 60.0 << " / " << cfg.learn_minutes
      << " min, reward " << er.reward_mean << (er.fell ? " (fell)" : "") << ", speed "
      << er.speed_cm_s << " cm/s, replay steps " << learner.stats().replay_steps << ", ~" << left
      << " s left";
    say(s.str());
    if (cfg.test_every > 0 && episode % cfg.test_every == 0 && learned_s < learn_end) {
      const std::string e = run_test(episode, learned_s);
      if (!e.empty()) return fail("learn: " + e);
    }
    const std::string ce = checkpoint(episode);
    if (!ce.empty()) return fail(ce);
  }

  learner.stop();  // real time: the thread's last step is done (lockstep: nothing runs)
  // the re-test of the finalists: each walks the same retest_runs standing starts (other than
  // the learning's and the tests'); the best mean score is selected, a finalist that fell in a
  // re-test only if every one did (better_test)
  res.report["selected_by"] = ranked.empty() ? "last" : "test";
  std::size_t chosen = 0;  // in ranked
  if (cfg.finalists > 0 && !ranked.empty()) {
    // part of the learning stage: its walking is reserved from the learning time
    std::ostringstream h;
    h << "learn: re-testing " << ranked.size() << " finalists, " << cfg.retest_runs << " tests of "
      << cfg.retest_walk_s() << " s each";
    say(h.str());
    nlohmann::json rj = nlohmann::json::array();
    TestRecord chosen_mean;
    for (std::size_t i = 0; i < ranked.size(); ++i) {
      TestRecord mean = ranked[i].test;
      mean.fell = false;
      mean.score = 0.0;
      nlohmann::json scores = nlohmann::json::array(), est = scores, truth = scores;
      for (int r = 0; r < cfg.retest_runs; ++r) {
        TestRecord tr;
        std::string why;
        if (stopped()) return fail(kStopped);
        if (!test_actor(ranked[i].actor, kRetestStart + r, cfg.retest_walk_s(), learned_s, tr,
                        &why))
          return fail("retest: " + why);
        mean.fell = mean.fell || tr.fell;
        mean.score += tr.score / cfg.retest_runs;
        scores.push_back(tr.score);
        est.push_back(tr.speed_est_cm_s);
        if (link.has_truth()) truth.push_back(tr.speed_cm_s);
      }
      rj.push_back({{"episode", ranked[i].test.episode},
                    {"test_score", ranked[i].test.score},
                    {"scores", scores},
                    {"mean_score", mean.score},
                    {"fell", mean.fell},
                    {"speeds_estimate_cm_s", est},
                    {"speeds_cm_s", truth},
                    {"sim_s", learned_s}});
      std::ostringstream m;
      m.precision(3);
      m << "retest: the actor tested after episode " << mean.episode << ": score "
        << ranked[i].test.score << " in its test, " << mean.score << " re-tested"
        << (mean.fell ? " (fell)" : "");
      say(m.str());
      if (i == 0 || better_test(mean, chosen_mean)) chosen = i, chosen_mean = mean;
      stage("learn", std::min(1.0, learned_s / learn_s));
    }
    res.report["retest"] = rj;
    res.report["selected_by"] = "retest";
  }
  // stage 6: evaluate the initial and the optimized policy (the actor's mean, no noise)
  stage("evaluate", 0.0);
  say("stage evaluate");
  const GaussianActor actor = ranked.empty() ? learner.actor() : ranked[chosen].actor;
  if (!ranked.empty()) {
    const int episode_no = ranked[chosen].test.episode;
    res.report["selected_test_episode"] = episode_no;
    say("stage evaluate: the optimized policy is the actor tested after episode " +
        std::to_string(episode_no));
  }
  // the actor's mean, held for action_repeat control steps as in learning (a residual per
  // standing start: its heading starts where the robot does)
  const auto selected = std::make_shared<const GaussianActor>(actor);
  auto optimized = [&] { return actor_residual(selected, cfg.action_repeat, cfg.state_heading); };
  // eval.runs walks of each kind; run k starts from the seed cfg.seed + 100 + k·2^32 (the stride
  // keeps clear of walk_policy's +1000 per fall). Run 0's four walks come first, in the order of
  // a one-walk evaluation, so they are its walks: a walk also depends on the estimator's state
  // that the walks before it leave (a reset moves the robot, not the estimator)
  struct Kind {
    Kind(const char* n, bool l, ResidualFactory r, WalkResult* f)
        : name(n), long_walk(l), residual(std::move(r)), first(f) {}
    const char* name;
    bool long_walk;
    ResidualFactory residual;
    WalkResult* first;
    nlohmann::json walks = nlohmann::json::array();
    std::vector<double> speeds;
    int falls = 0;
  };
  std::vector<Kind> kinds = {{"initial_short", false, {}, &res.initial_short},
                             {"optimized_short", false, optimized, &res.optimized_short},
                             {"initial_long", true, {}, &res.initial_long},
                             {"optimized_long", true, optimized, &res.optimized_long}};
  const double eval_total_s = cfg.eval_runs * 2.0 * (cfg.eval_short_s + cfg.eval_long_s);
  double eval_done_s = 0.0;
  for (int k = 0; k < cfg.eval_runs; ++k) {
    for (Kind& kind : kinds) {
      WalkConfig ws;
      ws.seed = run_seed(cfg.seed + 100, k);
      ws.duration_s = kind.long_walk ? cfg.eval_long_s : cfg.eval_short_s;
      WalkResult w = walk_policy(link, robot, gait, ip, ws, {}, kind.residual);
      if (stopped()) return fail(kStopped);
      if (!w.ok) return fail(std::string("evaluate: ") + kind.name + ": " + w.error);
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
  for (const Kind& kind : kinds) {
    if (cfg.eval_runs > 1) {
      const MeanSd m = mean_sd(kind.speeds);
      std::ostringstream line;
      line << "stage evaluate: " << kind.name << " " << std::fixed << std::setprecision(2) << m.mean
           << " ± " << m.sd << " cm/s over " << cfg.eval_runs << " walks, " << kind.falls
           << " falls";
      say(line.str());
    }
  }
  res.policy.actor = learner.to_json();
  res.policy.actor["actor"] = actor.to_json();  // the selected checkpoint
  res.policy.actor["action_repeat"] = cfg.action_repeat;
  if (cfg.state_heading) res.policy.actor["state_heading"] = true;
  auto pct = [](double a, double b) { return a != 0 ? 100.0 * (b - a) / std::abs(a) : 0.0; };
  nlohmann::json& j = res.report;
  // the speeds: means over the eval.runs walks of each kind (sd: their sample standard deviation,
  // 0 for one walk); the falls: summed over every walk
  const MeanSd v0 = mean_sd(kinds[0].speeds), v1 = mean_sd(kinds[1].speeds);
  const MeanSd v0l = mean_sd(kinds[2].speeds), v1l = mean_sd(kinds[3].speeds);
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
  j["eval_runs"] = cfg.eval_runs;
  j["falls_eval"] = kinds[0].falls + kinds[1].falls + kinds[2].falls + kinds[3].falls;
  j["falls_eval_optimized"] = kinds[1].falls + kinds[3].falls;
  j["falls_eval_initial"] = kinds[0].falls + kinds[2].falls;
  // each kind's first walk (the one plotted), and every walk with its seed
  j["eval"] = nlohmann::json::object();
  j["eval_walks"] = nlohmann::json::object();
  for (Kind& kind : kinds) {
    j["eval"][kind.name] = kind.first->to_json();
    j["eval_walks"][kind.name] = std::move(kind.walks);
  }
  int falls = 0;
  long long explored_steps = 0;
  for (const auto& e : res.episodes) {
    falls += e.fell ? 1 : 0;
    explored_steps += e.steps;
  }
  j["episodes"] = res.episodes.size();
  j["falls_learning"] = falls;
  nlohmann::json tests = nlohmann::json::array();
  int rollbacks = 0;
  for (const TestRecord& t : res.tests) {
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
  j["learning_sim_minutes"] = learned_s / 60.0;
  // where those minutes went: the learning episodes (the exploring actor, whose samples the
  // learner registers) and the rest, the tests and re-tests of the actor's mean
  const double explored_s = double(explored_steps) * kControlPeriod;
  j["learning_episodes_sim_minutes"] = explored_s / 60.0;
  j["tests_sim_minutes"] = std::max(0.0, learned_s - explored_s) / 60.0;
  const Learner::Stats st = learner.stats();
  j["replay_steps"] = st.replay_steps;
  // per learner step (a sample registered: action_repeat control steps); real time: what the
  // optimisation thread achieved beside the control loop, against v(t)'s target
  j["replay_steps_per_control_step"] = st.steps_per_control_step;
  j["replay_steps_target_per_control_step"] = st.target_steps_per_control_step;
  j["replay_steps_dropped"] = st.dropped;
  j["fit_mse"] = fr.train.mse;
  j["speed_source"] = res.initial_short.speed_source;
  j["seed"] = cfg.seed;
  j["wall_seconds"] = wall_before + std::chrono::duration<double>(WallClock::now() - t0).count();
  stage("evaluate", 1.0);
  res.ok = true;
  return res;
}

}  // namespace bipedlab
