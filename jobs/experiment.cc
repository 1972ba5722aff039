#include "jobs/experiment.h"

#include <algorithm>
#include <chrono>
#include <cmath>
#include <filesystem>
#include <fstream>
#include <iomanip>
#include <optional>
#include <sstream>
#include <thread>

namespace bipedlab {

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

}  // namespace bipedlab
