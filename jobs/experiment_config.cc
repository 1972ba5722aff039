#include "jobs/experiment_config.h"

#include <algorithm>
#include <filesystem>
#include <fstream>

namespace bipedlab {

namespace {
using Section = ConfigSection<ExperimentConfig>;

// the top level: the run's seed and its stages before learning
const Section& top_keys() {
  static const Section t =
      Section()
          .other("description", "string", "free text: what the config is for")
          .integer(
              "seed", [](auto& c) -> auto& { return c.seed; }, 0, 1LL << 62,
              "one seed for every random stream of the run (the robot's too)")
          .boolean(
              "calibrate", [](auto& c) -> auto& { return c.calibrate; },
              "run the resident's IMU calibration first")
          .boolean(
              "getup", [](auto& c) -> auto& { return c.getup; },
              "a robot without simulator resets gets up by itself after a fall (getup mode); "
              "the operator only when that fails")
          .text(
              "estimator", [](auto& c) -> auto& { return c.estimator; },
              "the embedded robot's estimator config, relative to this file ('': the default)")
          .other("record", "object", "the recording of the initial gait")
          .other("fit", "object", "the inverse-prediction policy's fit")
          .number(
              "check_s", [](auto& c) -> auto& { return c.check_s; }, 0, 3600,
              "the fitted policy must walk this long without falling")
          .integer(
              "check_runs", [](auto& c) -> auto& { return c.check_runs; }, 1, 20,
              "the check's walks from standing, each without a fall")
          .number(
              "check_min_speed_cm_s", [](auto& c) -> auto& { return c.check_min_speed_cm_s; }, 0,
              100, "and each at least this fast (0: any speed)")
          .integer(
              "check_fits", [](auto& c) -> auto& { return c.check_fits; }, 1, 20,
              "fits made (next fit seed each) until one passes the check")
          .other("learn", "object", "the actor-critic's learning stage")
          .other("eval", "object", "the evaluation walks of both policies");
  return t;
}

const Section& record_keys() {
  static const Section t = Section()
                               .number(
                                   "cycles", [](auto& c) -> auto& { return c.record.cycles; }, 1,
                                   50, "walking cycles recorded per run")
                               .integer(
                                   "runs", [](auto& c) -> auto& { return c.record.runs; }, 1, 100,
                                   "recording runs, each from standing");
  return t;
}

const Section& fit_keys() {
  static const Section t =
      Section()
          .integer(
              "hidden", [](auto& c) -> auto& { return c.fit.hidden; }, 1, 10000,
              "N_w, the network's hidden units")
          .integer(
              "horizon", [](auto& c) -> auto& { return c.fit.horizon; }, 1, 100,
              "τ: the command u_{t+τ} the state x_t predicts, in control steps")
          .integer(
              "augment", [](auto& c) -> auto& { return c.fit.augment; }, 0, 100,
              "noisy copies of each sample (0: off)")
          .number(
              "noise", [](auto& c) -> auto& { return c.fit.noise; }, 0, 10,
              "their noise, in stds of each standardised state feature")
          .number(
              "mse", [](auto& c) -> auto& { return c.fit.train.mse_target; }, 0, 1e6,
              "the training stops at this MSE (servo units²)")
          .integer(
              "max_epochs", [](auto& c) -> auto& { return c.fit.train.max_epochs; }, 1, 100000000,
              "or after this many epochs")
          .choice(
              "method", [](auto& c) -> auto& { return c.fit.train.method; }, {"rprop", "adam"},
              "the trainer");
  return t;
}

const Section& learn_keys() {
  static const Section t =
      Section()
          .number(
              "minutes", [](auto& c) -> auto& { return c.learn_minutes; }, 0, 1e4,
              "walking time of the learning stage, tests and re-tests included (unless "
              "tests_beside)")
          .number(
              "episode_s", [](auto& c) -> auto& { return c.episode_s; }, 0.5, 3600,
              "an episode's length (it ends sooner at a fall)")
          .number(
              "sigma_deg", [](auto& c) -> auto& { return c.sigma_deg; }, 1e-3, 90,
              "exploration noise σ of u_θ per output (degrees)")
          .number(
              "action_range_deg", [](auto& c) -> auto& { return c.action_range_deg; }, 0.1, 90,
              "u_θ ∈ [−range, range] per output (degrees)")
          .integer(
              "action_repeat", [](auto& c) -> auto& { return c.action_repeat; }, 1, 1000,
              "control steps a drawn u_θ is held (its reward: their mean)")
          .integer(
              "test_every", [](auto& c) -> auto& { return c.test_every; }, 0, 100000,
              "a test of the actor's mean every this many episodes (0: never)")
          .number(
              "test_s", [](auto& c) -> auto& { return c.test_s; }, 0.5, 3600, "a test's walk")
          .other("reward", "object", "the reward's weights (eqs 5.5-5.9)")
          .other("learner", "object", "the actor-critic's learner")
          .other("actor_inputs", "list of state groups",
                 "the state groups the actor sees (default: all)")
          .choice(
              "actor_structure", [](auto& c) -> auto& { return c.actor_structure; },
              {"full", "own_joints"},
              "own_joints (a linear actor): output k sees its own joints' features only")
          .integer(
              "rollback_after", [](auto& c) -> auto& { return c.rollback_after; }, 0, 100000,
              "after this many tests below the best, back to the best actor (0: off)")
          .other("retest", "object", "the re-test of the best tested actors")
          .other("randomize", "object", "the robots the learning walks (domain randomisation)")
          .other("steer", "object", "the heading held through the hip yaws (learn/steering.h)")
          .other("gate", "object",
                 "the residual faded out where tilt and rate leave the initial gait's range "
                 "(learn/residual_gate.h)")
          .other("heading_estimate", "one of 'rate', 'attitude'",
                 "the heading of the state, reward and steering: the yaw rate about the vertical "
                 "integrated (rate, default) or the integrated attitude's (attitude)")
          .other("critic_inputs", "list of state groups",
                 "the state groups the critic sees (default: all)")
          .boolean(
              "state_heading", [](auto& c) -> auto& { return c.state_heading; },
              "the heading turned since the walk started joins the learner's state")
          .integer(
              "average_episodes", [](auto& c) -> auto& { return c.average_episodes; }, 0, 100000,
              "the tests walk the Polyak average of this many episode ends (0: off)")
          .boolean(
              "tests_beside", [](auto& c) -> auto& { return c.tests_beside; },
              "the tests and re-tests walk a twin robot beside the learning (sim only)");
  return t;
}

const Section& retest_keys() {
  static const Section t =
      Section()
          .integer(
              "finalists", [](auto& c) -> auto& { return c.finalists; }, 0, 100,
              "the best tested actors re-tested after learning (0: off)")
          .integer(
              "runs", [](auto& c) -> auto& { return c.retest_runs; }, 1, 100,
              "re-tests of each finalist")
          .number(
              "s", [](auto& c) -> auto& { return c.retest_s; }, 0, 3600,
              "a re-test's walk (0: test_s)")
          .refuse([](const ExperimentConfig& c) { return c.retest_s > 0.0 && c.retest_s < 0.5; },
                  "expected 0 (the tests' test_s) or at least 0.5 s", "0 or [0.5, 3600]")
          .other("scales", "list of numbers in (0, 1)",
                 "the best tested actor re-tested with its residual × each (a linear actor)")
          .boolean(
              "initial", [](auto& c) -> auto& { return c.retest_initial; },
              "the initial policy is re-tested too, and chosen when it beats every finalist");
  return t;
}

const Section& randomize_keys() {
  static const Section t =
      Section()
          .number(
              "friction", [](auto& c) -> auto& { return c.randomize.friction; }, 0, 0.8,
              "friction × U[1 − x, 1 + x] per episode (0: fixed)")
          .number(
              "mass", [](auto& c) -> auto& { return c.randomize.mass; }, 0, 0.5,
              "masses × U[1 − x, 1 + x] per episode (0: fixed)")
          .number(
              "strength", [](auto& c) -> auto& { return c.randomize.strength; }, 0, 0.5,
              "servo strength × U[1 − x, 1 + x] per episode (0: fixed)")
          .number(
              "voltage_min", [](auto& c) -> auto& { return c.randomize.voltage_min; }, 0, 14,
              "the battery's lowest voltage (0 with voltage_max 0: the sim config's)")
          .number(
              "voltage_max", [](auto& c) -> auto& { return c.randomize.voltage_max; }, 0, 14,
              "the battery's highest voltage, uniform between them")
          .number(
              "push_ns", [](auto& c) -> auto& { return c.randomize.push_ns; }, 0, 2,
              "the largest push of the torso: U[0, x] N·s over 0.1 s, in a random horizontal "
              "direction, once in each push_every_s of an episode (0: none)")
          .number(
              "push_every_s", [](auto& c) -> auto& { return c.randomize.push_every_s; }, 1, 3600,
              "the pushes' interval: one at a uniform time in each, after the first second")
          .boolean(
              "tests", [](auto& c) -> auto& { return c.randomize.tests; },
              "the tests after episodes walk drawn robots (and pushes) too")
          .boolean(
              "retests", [](auto& c) -> auto& { return c.randomize.retests; },
              "the finalists' re-tests walk drawn robots (and pushes)");
  return t;
}

// learn.randomize's voltages: both 0, or 6 <= min <= max <= 14
void check_randomize(const ConfigNode& r, const RobotVariation& v) {
  if (v.voltage_min == 0.0 && v.voltage_max == 0.0) return;
  if (v.voltage_min < 6.0) r.at("voltage_min").fail("expected a battery of 6 to 14 V");
  if (v.voltage_max < v.voltage_min)
    r.at("voltage_max")
        .fail("expected at least voltage_min (" + format_number(v.voltage_min) + " V)");
}

const Section& reward_keys() {
  static const Section t =
      Section()
          .number(
              "a0", [](auto& c) -> auto& { return c.reward.a0; }, -1e6, 1e6,
              "α0: forward speed v_x in cm/s (eq. 5.5)")
          .number(
              "a1", [](auto& c) -> auto& { return c.reward.a1; }, -1e6, 1e6,
              "α1: |ω_y|, pitching (eq. 5.5)")
          .number(
              "a2", [](auto& c) -> auto& { return c.reward.a2; }, -1e6, 1e6,
              "α2: tilt beyond g_max (eq. 5.6)")
          .number(
              "a3", [](auto& c) -> auto& { return c.reward.a3; }, -1e6, 1e6,
              "α3: any tilt ‖g_xy‖ (eq. 5.7)")
          .number(
              "a4", [](auto& c) -> auto& { return c.reward.a4; }, -1e6, 1e6,
              "α4: |ω_z|, turning (eq. 5.8)")
          .number(
              "a5", [](auto& c) -> auto& { return c.reward.a5; }, -1e6, 1e6,
              "α5: single support (eq. 5.9)")
          .number(
              "g_max", [](auto& c) -> auto& { return c.reward.g_max; }, 0, 9.81,
              "the tilt α2 starts at (m/s²)")
          .number(
              "fall_penalty", [](auto& c) -> auto& { return c.reward.fall_penalty; }, 0, 1e6,
              "subtracted once at a detected fall")
          .number(
              "v_clip_cm_s", [](auto& c) -> auto& { return c.reward.v_clip_cm_s; }, 0, 1e4,
              "v_x clipped to ± this before eq. 5.5")
          .number(
              "speed_filter_s", [](auto& c) -> auto& { return c.reward.speed_filter_s; }, 0, 60,
              "v_x low-passed with this time constant (0: off)")
          .choice(
              "heading", [](auto& c) -> auto& { return c.reward.heading; }, {"body", "start"},
              "v_x along the head (body) or the episode's start heading")
          .number(
              "a_heading", [](auto& c) -> auto& { return c.reward.a_heading; }, 0, 1e6,
              "ours: −a_heading·|ψ|, ψ the heading turned since the start");
  return t;
}

const Section& eval_keys() {
  static const Section t = Section()
                               .number(
                                   "short_s", [](auto& c) -> auto& { return c.eval_short_s; }, 0.1,
                                   3600, "the short evaluation walk")
                               .number(
                                   "long_s", [](auto& c) -> auto& { return c.eval_long_s; }, 0.1,
                                   3600, "the long evaluation walk")
                               .integer(
                                   "runs", [](auto& c) -> auto& { return c.eval_runs; }, 1, 100,
                                   "walks of each kind; the report's speeds are their means");
  return t;
}

// learn.actor_inputs / critic_inputs: a list of the full state's groups (and "heading" with
// learn.state_heading)
void read_groups(const ConfigNode& l, const char* key, bool heading,
                 std::vector<std::string>& out) {
  if (!l.has(key)) return;
  const ConfigNode a = l.at(key);
  a.expect_array();
  if (a.size() == 0) a.fail("expected at least one state group");
  out.clear();
  const auto& all = full_state_groups();
  for (std::size_t i = 0; i < a.size(); ++i) {
    const std::string g = a.at(i).as_string();
    if (g == kHeadingGroup && !heading)
      a.at(i).fail("'heading' is not in the state (learn.state_heading true adds it)");
    if (g != kHeadingGroup && std::find(all.begin(), all.end(), g) == all.end()) {
      std::string list = full_state_group_list();
      if (heading) list.replace(list.rfind(" or "), 4, ", ").append(" or heading");
      a.at(i).fail("unknown state group '" + g + "' (expected " + list + ")");
    }
    if (std::find(out.begin(), out.end(), g) != out.end())
      a.at(i).fail("'" + g + "' is given twice");
    out.push_back(g);
  }
}

// learn.retest.scales: factors in (0, 1), for a linear actor with a linear output (whose μ is
// then exactly scaled)
void read_scales(const ConfigNode& r, ExperimentConfig& c) {
  if (!r.has("scales")) return;
  const ConfigNode a = r.at("scales");
  a.expect_array();
  c.retest_scales.clear();
  for (std::size_t i = 0; i < a.size(); ++i) {
    const double k = a.at(i).as_number(0.0, 1.0);
    if (k == 0.0 || k == 1.0) a.at(i).fail("expected a factor in (0, 1)");
    c.retest_scales.push_back(k);
  }
  if (!c.retest_scales.empty() &&
      (c.learner.actor_hidden != 0 || c.learner.actor_output != "linear"))
    a.fail(
        "a scaled residual needs a linear actor (learn.learner.actor_hidden 0, actor_output "
        "linear)");
}

// what one key alone cannot say: the keys that need another
void check_learn(const ConfigNode& l, const ExperimentConfig& c) {
  if (c.retest_s > 0.0 && c.finalists == 0)
    l.at("retest").at("s").fail("a re-test length needs finalists (learn.retest.finalists > 0)");
  if (c.rollback_after > 0 && c.test_every == 0)
    l.at("rollback_after").fail("a rollback needs tests (learn.test_every > 0)");
  if (c.tests_beside && c.test_every == 0)
    l.at("tests_beside").fail("tests beside the learning need tests (learn.test_every > 0)");
  if (c.average_episodes > 0 && c.test_every == 0)
    l.at("average_episodes").fail("an averaged actor needs tests (learn.test_every > 0)");
  if (c.actor_structure != "full" && c.learner.actor_hidden != 0)
    l.at("actor_structure")
        .fail("'" + c.actor_structure +
              "' needs a linear actor (learn.learner.actor_hidden 0), not " +
              std::to_string(c.learner.actor_hidden) + " hidden units");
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

void read_learn(const ConfigNode& l, ExperimentConfig& c) {
  learn_keys().read(l, c);
  // a list left at its default sees the heading feature too
  if (c.state_heading) {
    if (!l.has("actor_inputs")) c.actor_inputs.push_back(kHeadingGroup);
    if (!l.has("critic_inputs")) c.critic_inputs.push_back(kHeadingGroup);
  }
  read_groups(l, "actor_inputs", c.state_heading, c.actor_inputs);
  read_groups(l, "critic_inputs", c.state_heading, c.critic_inputs);
  if (l.has("retest")) retest_keys().read(l.at("retest"), c);
  if (l.has("randomize")) {
    randomize_keys().read(l.at("randomize"), c);
    check_randomize(l.at("randomize"), c.randomize);
  }
  if (l.has("reward")) reward_keys().read(l.at("reward"), c);
  if (l.has("heading_estimate")) {
    const std::string m = l.choice("heading_estimate", {"rate", "attitude"});
    parse_heading_method(m, c.heading_method);
  }
  if (l.has("steer")) c.steer = SteerConfig::from_config(l.at("steer"));
  if (l.has("gate")) c.gate = ResidualGate::from_config(l.at("gate"));
  if (l.has("learner")) c.learner = LearnerConfig::from_config(l.at("learner"), c.learner);
  if (l.has("retest")) read_scales(l.at("retest"), c);
  c.learner.seed = c.seed;
  c.learner.state_dim = c.state_dim();  // as the run builds its learner (stored with it)
  check_learn(l, c);
}
}  // namespace

ExperimentConfig ExperimentConfig::parse(const std::string& text, const std::string& origin) {
  const ConfigNode n = ConfigNode::parse(text, origin);
  ExperimentConfig c;
  top_keys().read(n, c);
  // one seed for every stream
  c.record.seed = c.seed;
  c.fit.train.seed = c.seed;
  c.learner.seed = c.seed;
  if (n.has("record")) record_keys().read(n.at("record"), c);
  if (n.has("fit")) fit_keys().read(n.at("fit"), c);
  c.fit.train.max_seconds = 1e9;  // reproducible: no wall-clock limit
  if (n.has("learn")) read_learn(n.at("learn"), c);
  if (n.has("eval")) eval_keys().read(n.at("eval"), c);
  return c;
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
  nlohmann::json j = nlohmann::json::object(), learn = j, retest = j, reward_j = j, rnd = j;
  nlohmann::json record_j = j, fit_j = j, eval_j = j;
  top_keys().write(*this, j);
  record_keys().write(*this, record_j);
  fit_keys().write(*this, fit_j);
  learn_keys().write(*this, learn);
  retest_keys().write(*this, retest);
  randomize_keys().write(*this, rnd);
  reward_keys().write(*this, reward_j);
  eval_keys().write(*this, eval_j);
  learn["actor_inputs"] = actor_inputs;
  learn["critic_inputs"] = critic_inputs;
  retest["scales"] = retest_scales;
  learn["retest"] = retest;
  learn["randomize"] = rnd;
  learn["reward"] = reward_j;
  learn["learner"] = learner.to_json();
  // written only when on: a config from before them reads back the same
  if (steer.enabled()) learn["steer"] = steer.to_json();
  if (gate.enabled()) learn["gate"] = gate.to_json();
  if (heading_method != HeadingMethod::kRate)
    learn["heading_estimate"] = heading_method_name(heading_method);
  j["record"] = record_j;
  j["fit"] = fit_j;
  j["learn"] = learn;
  j["eval"] = eval_j;
  return j;
}

std::vector<ConfigKeyDoc> ExperimentConfig::keys() {
  const ExperimentConfig d;
  std::vector<ConfigKeyDoc> k;
  top_keys().document(d, "", k);
  record_keys().document(d, "record.", k);
  fit_keys().document(d, "fit.", k);
  learn_keys().document(d, "learn.", k);
  retest_keys().document(d, "learn.retest.", k);
  randomize_keys().document(d, "learn.randomize.", k);
  reward_keys().document(d, "learn.reward.", k);
  LearnerConfig::schema().document(d.learner, "learn.learner.", k);
  FallRiskConfig::schema().document(d.learner.risk, "learn.learner.risk.", k);
  Td3Config::schema().document(d.learner.td3, "learn.learner.td3.", k);
  SteerConfig::schema().document(d.steer, "learn.steer.", k);
  eval_keys().document(d, "eval.", k);
  return k;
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

nlohmann::json estimator_record(const std::string& path) {
  const std::string file = estimator_config_of(path);
  return {{"file", file}, {"config", ConfigNode::load_file(file).json()}};
}

}  // namespace bipedlab
