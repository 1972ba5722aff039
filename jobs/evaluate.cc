#include "jobs/evaluate.h"

#include <algorithm>
#include <atomic>
#include <chrono>
#include <cmath>
#include <mutex>
#include <random>
#include <set>
#include <thread>
#include <utility>

#include "core/config.h"
#include "jobs/open_robot.h"
#include "jobs/stoppable_link.h"
#include "sim/sim_config.h"

namespace bipedlab {

namespace {
constexpr double kG = 9.81;

EvalCondition parse_condition(const ConfigNode& c) {
  c.expect_keys({"name", "sim", "durations_s", "push"});
  EvalCondition e;
  e.name = c.string("name");
  if (e.name.empty()) c.at("name").fail("expected a name");
  if (c.has("sim")) {
    const ConfigNode s = c.at("sim");
    s.expect_object();
    e.sim = s.json();
    try {  // the overlay must make a sim config the simulator accepts
      sim::SimConfig::load(sim::SimConfig::default_path(), e.sim);
    } catch (const ConfigError& err) {
      s.fail(std::string("the sim config refuses this overlay: ") + err.what());
    }
  }
  if (c.has("durations_s")) {
    const ConfigNode d = c.at("durations_s");
    d.expect_array();
    if (d.size() == 0) d.fail("expected at least one walk length");
    e.durations_s = d.as_numbers(d.size(), 1.0, 3600.0);
  } else {
    e.durations_s = {60.0};
  }
  if (c.has("push")) {
    const ConfigNode p = c.at("push");
    p.expect_keys({"impulse_ns", "every_s", "duration_s"});
    e.push_impulse_ns = p.number("impulse_ns", 1e-3, 100.0);
    e.push_every_s = p.number_or("every_s", 1.0, 3600.0, e.push_every_s);
    e.push_s = p.number_or("duration_s", 0.01, 1.0, e.push_s);
  }
  return e;
}

// the mean of a set of figures and its standard error (0 for fewer than two)
std::pair<double, double> mean_se(const std::vector<double>& v) {
  const double n = double(v.size());
  double mean = 0.0, ss = 0.0;
  for (double x : v) mean += x / std::max(n, 1.0);
  for (double x : v) ss += (x - mean) * (x - mean);
  return {mean, n > 1 ? std::sqrt(ss / (n - 1)) / std::sqrt(n) : 0.0};
}

// the figures of a set of walks (a condition's walks of one length, a condition, the suite)
struct Tally {
  int walks = 0, falls = 0, without_fall = 0, fell_walks = 0;
  double walk_s = 0.0, distance_m = 0.0, energy_j = 0.0, mass_g_m = 0.0;
  double first_fall_sum_s = 0.0, heading_sum = 0.0, lateral_sum = 0.0;
  std::vector<double> speeds, until_fall;
  void add(const nlohmann::json& w) {
    ++walks;
    const double d = w["duration_s"].get<double>();
    const int f = w["falls"].get<int>();
    falls += f;
    without_fall += f == 0 ? 1 : 0;
    if (f > 0) {
      ++fell_walks;
      first_fall_sum_s += w["fall_events"][0]["t_s"].get<double>();
    }
    walk_s += d;
    distance_m += w["distance_m"].get<double>();
    energy_j += w["mech_energy_j"].get<double>();
    mass_g_m += w["mass_kg"].get<double>() * kG * w["distance_m"].get<double>();
    speeds.push_back(w["speed_cm_s"].get<double>());
    until_fall.push_back(w["speed_until_fall_cm_s"].get<double>());
    const double minutes = std::max(d, 1e-9) / 60.0;
    heading_sum += w["heading_turned_deg"].get<double>() / minutes;
    lateral_sum += 100.0 * w["lateral_m"].get<double>() / minutes;
  }
  nlohmann::json to_json() const {
    const auto [mean, se] = mean_se(speeds);
    const auto [until_mean, until_se] = mean_se(until_fall);
    const double hours = walk_s / 3600.0;
    nlohmann::json j = {{"walks", walks},
                        {"walking_hours", hours},
                        {"speed_cm_s", mean},
                        {"speed_se_cm_s", se},
                        {"speed_until_fall_cm_s", until_mean},
                        {"speed_until_fall_se_cm_s", until_se},
                        {"falls", falls},
                        {"falls_per_hour", hours > 0 ? falls / hours : 0.0},
                        {"walks_without_fall", without_fall},
                        {"share_without_fall", walks > 0 ? double(without_fall) / walks : 0.0},
                        {"heading_drift_deg_min", walks > 0 ? heading_sum / walks : 0.0},
                        {"lateral_drift_cm_min", walks > 0 ? lateral_sum / walks : 0.0}};
    // the mean walk time to the first fall over the walks that fell (null: none fell)
    j["first_fall_s"] =
        fell_walks > 0 ? nlohmann::json(first_fall_sum_s / fell_walks) : nlohmann::json();
    // mechanical energy over weight × distance (null: no net forward distance)
    j["cost_of_transport"] = mass_g_m > 0 ? nlohmann::json(energy_j / mass_g_m) : nlohmann::json();
    return j;
  }
};

// one robot under one condition: its walks in order
struct EvalJob {
  int robot = 0;
  std::size_t condition = 0;
};

// the walks of one job, each as its JSON (condition, robot, seed, length, mass added)
std::vector<nlohmann::json> run_job(const EvalSubject& subject, const EvalSuite& suite,
                                    const EvalJob& job, std::uint64_t seed0) {
  const EvalCondition& c = suite.conditions[job.condition];
  RobotSpec spec;
  spec.key = private_key();  // in-process robots only
  spec.seed = seed0 + std::uint64_t(job.robot);
  spec.estimator = subject.estimator;
  spec.estimator_json = subject.estimator_json;
  spec.sim_overlay = c.sim;
  spec.calibrate = true;  // as `walk` does
  RobotHandle h = open_robot(spec);
  const double mass = h.embedded->backend().total_mass_kg();
  const RobotDescription& robot = h.embedded->robot();
  const ResidualFactory residual =
      subject.gait_mode ? ResidualFactory{} : subject.policy.residuals();
  std::vector<nlohmann::json> out;
  for (std::size_t i = 0; i < c.durations_s.size(); ++i) {
    WalkConfig wc;
    wc.duration_s = c.durations_s[i];
    wc.seed = run_seed(spec.seed, int(i));  // the first: `walk --seed S`'s
    wc.pushes = push_schedule(c, wc.duration_s, wc.seed);
    const Gait& gait = h.embedded->gait();
    const WalkResult w = subject.gait_mode ? walk_gait(*h.link, robot, gait, wc)
                                           : walk_policy(*h.link, robot, gait,
                                                         subject.policy.policy, wc, {}, residual);
    if (!w.ok)
      throw std::runtime_error(c.name + ", robot " + std::to_string(job.robot) + ": " + w.error);
    nlohmann::json j = w.to_json();
    j["condition"] = c.name;
    j["robot"] = job.robot;
    j["seed"] = wc.seed;
    j["mass_kg"] = mass;
    j["walk_length_s"] = wc.duration_s;  // asked for (duration_s: walked, standing excluded)
    out.push_back(std::move(j));
  }
  return out;
}

// the report's figures from every walk, in the suite's order
nlohmann::json summarize(const EvalSuite& suite, const std::vector<nlohmann::json>& walks) {
  nlohmann::json conditions = nlohmann::json::array();
  Tally all;
  for (const EvalCondition& c : suite.conditions) {
    Tally cond;
    nlohmann::json lengths = nlohmann::json::array();
    for (double d : c.durations_s) {
      Tally len;
      for (const nlohmann::json& w : walks)
        if (w["condition"] == c.name && std::abs(w["walk_length_s"].get<double>() - d) < 1e-9) {
          len.add(w);
          cond.add(w);
          all.add(w);
        }
      nlohmann::json lj = len.to_json();
      lj["duration_s"] = d;
      lengths.push_back(lj);
    }
    nlohmann::json cj = cond.to_json();
    cj["name"] = c.name;
    cj["sim"] = c.sim;
    cj["lengths"] = lengths;
    conditions.push_back(cj);
  }
  return {{"conditions", conditions}, {"overall", all.to_json()}};
}
}  // namespace

EvalSuite EvalSuite::parse(const std::string& text, const std::string& origin) {
  const ConfigNode n = ConfigNode::parse(text, origin);
  n.expect_keys({"description", "robots", "seed", "conditions"});
  EvalSuite s;
  s.origin = origin;
  if (n.has("description")) s.description = n.string("description");
  s.robots = int(n.integer_or("robots", 1, 1000, s.robots));
  s.seed = std::uint64_t(n.integer_or("seed", 0, 1LL << 62, 1));
  const ConfigNode c = n.at("conditions");
  c.expect_array();
  if (c.size() == 0) c.fail("expected at least one condition");
  std::set<std::string> names;
  for (std::size_t i = 0; i < c.size(); ++i) {
    s.conditions.push_back(parse_condition(c.at(i)));
    if (!names.insert(s.conditions.back().name).second)
      c.at(i).at("name").fail("'" + s.conditions.back().name + "' is given twice");
  }
  return s;
}

EvalSuite EvalSuite::load(const std::string& path) {
  return parse(ConfigNode::load_file(path).json().dump(), path);
}

std::string EvalSuite::default_path() { return resource_path("eval/robustness.json"); }

std::vector<WalkConfig::Push> push_schedule(const EvalCondition& c, double duration_s,
                                            std::uint64_t seed) {
  return draw_pushes(c.push_impulse_ns, c.push_every_s, c.push_s, duration_s, seed, false);
}

nlohmann::json evaluate(const EvalSubject& subject, const EvalSuite& suite,
                        const EvalOptions& options) {
  const auto t0 = std::chrono::steady_clock::now();
  std::vector<EvalJob> jobs;
  for (int r = 0; r < options.robots; ++r)
    for (std::size_t c = 0; c < suite.conditions.size(); ++c) jobs.push_back({r, c});
  std::vector<std::vector<nlohmann::json>> done(jobs.size());
  std::atomic<std::size_t> next{0};
  std::mutex mu;
  std::string error;
  std::size_t finished = 0;
  auto worker = [&] {
    for (std::size_t i = next++; i < jobs.size(); i = next++) {
      if (options.stop && options.stop->load()) {
        std::lock_guard<std::mutex> lock(mu);
        if (error.empty()) error = kStoppedByOperator;
        return;
      }
      try {
        done[i] = run_job(subject, suite, jobs[i], options.seed);
      } catch (const std::exception& e) {
        std::lock_guard<std::mutex> lock(mu);
        if (error.empty()) error = e.what();
        next = jobs.size();  // no new jobs
      }
      std::lock_guard<std::mutex> lock(mu);
      ++finished;
      if (options.progress && error.empty())
        options.progress("evaluate: " + std::to_string(finished) + " / " +
                         std::to_string(jobs.size()) + " (" +
                         suite.conditions[jobs[i].condition].name + ", robot " +
                         std::to_string(jobs[i].robot) + ")");
    }
  };
  std::vector<std::thread> pool;
  for (int t = 0; t < std::max(1, options.threads); ++t) pool.emplace_back(worker);
  for (std::thread& t : pool) t.join();
  if (error == kStoppedByOperator) throw std::runtime_error(error);
  if (!error.empty()) throw std::runtime_error("evaluate: " + error);
  std::vector<nlohmann::json> walks;
  for (auto& d : done)
    for (auto& w : d) walks.push_back(std::move(w));
  nlohmann::json report = summarize(suite, walks);
  report["command"] = "evaluate";
  report["suite"] = suite.origin;
  report["subject"] = subject.name;
  report["robots"] = options.robots;
  report["seed"] = options.seed;
  report["threads"] = options.threads;
  report["walks"] = walks;
  report["wall_seconds"] =
      std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
  return report;
}

EvalSubject policy_subject(const std::string& path) {
  EvalSubject e;
  e.policy = LearnedPolicy::load(path);
  if (!e.policy.estimator.is_null()) {
    e.estimator = e.policy.estimator["file"].get<std::string>();
    e.estimator_json = e.policy.estimator["config"];
  }
  e.name = e.policy.controller_name();
  return e;
}

nlohmann::json evaluate_with_baseline(const EvalSubject& subject, const EvalSuite& suite,
                                      const EvalOptions& options) {
  nlohmann::json report = evaluate(subject, suite, options);
  EvalSubject gait = subject;
  gait.gait_mode = true;
  gait.name = "initial_gait";
  if (options.progress)
    options.progress("evaluate: the baseline, the initial gait on the same robots");
  nlohmann::json base = evaluate(gait, suite, options);
  base.erase("walks");
  for (std::size_t i = 0; i < report["conditions"].size(); ++i) {
    const double v0 = base["conditions"][i]["speed_cm_s"].get<double>();
    const double v1 = report["conditions"][i]["speed_cm_s"].get<double>();
    report["conditions"][i]["speed_vs_baseline_pct"] =
        v0 != 0.0 ? 100.0 * (v1 - v0) / std::abs(v0) : 0.0;
  }
  report["baseline"] = base;
  return report;
}

PlotSpec evaluation_plot(const nlohmann::json& report, const nlohmann::json* baseline) {
  PlotSpec p;
  p.title = "speed per condition (mean ± s.e. over the robots)";
  p.x_label = "condition (in the suite's order)";
  p.y_label = "speed (cm/s)";
  auto series = [](const nlohmann::json& r, const std::string& name, double dx) {
    PlotSeries s;
    s.name = name;
    s.style = PlotSeries::Style::kDots;
    for (std::size_t i = 0; i < r["conditions"].size(); ++i) {
      s.x.push_back(double(i) + dx);
      s.y.push_back(r["conditions"][i]["speed_cm_s"].get<double>());
      s.err.push_back(r["conditions"][i]["speed_se_cm_s"].get<double>());
    }
    return s;
  };
  p.series.push_back(series(report, report.value("subject", "policy"), 0.0));
  if (baseline) p.series.push_back(series(*baseline, baseline->value("subject", "baseline"), 0.15));
  return p;
}

}  // namespace bipedlab
