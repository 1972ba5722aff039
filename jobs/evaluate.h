// evaluate: a policy (or the initial gait) walked over N simulated robots × the conditions of an
// evaluation suite (resources/eval/*.json) — each condition an overlay of the sim config, its
// walk lengths and optional pushes — and what a researcher asks of a gait: speed, falls per
// walking hour, walks without a fall, time to the first fall, heading and lateral drift, cost of
// transport. The walks are independent: they run on both cores, each on its own embedded
// lockstep robot, and the figures do not depend on which core ran which.
#pragma once

#include <atomic>
#include <cstdint>
#include <functional>
#include <nlohmann/json.hpp>
#include <string>
#include <vector>

#include "core/plot_spec.h"
#include "jobs/learned_policy.h"

namespace bipedlab {

// one condition of a suite
struct EvalCondition {
  std::string name;
  nlohmann::json sim = nlohmann::json::object();  // merge patch on resources/robot/sim.json
  std::vector<double> durations_s;                // its walks, in order, on one robot
  // pushes: a horizontal impulse (N·s over push_s) at the torso, at random times (one every
  // push_every_s on average, uniform in each interval), in a random direction; 0: none
  double push_impulse_ns = 0.0, push_every_s = 10.0, push_s = 0.1;
};

struct EvalSuite {
  std::string origin;  // the file, for messages
  std::string description;
  int robots = 10;         // default number of robots (seeds)
  std::uint64_t seed = 1;  // robot k is the seed seed + k
  std::vector<EvalCondition> conditions;
  // throws ConfigError naming the file and the key: unknown keys, an empty list, a duration or a
  // scale out of range, a sim overlay the sim config refuses, repeated condition names
  static EvalSuite load(const std::string& path);
  static EvalSuite parse(const std::string& text, const std::string& origin);
  static std::string default_path();  // resources/eval/robustness.json
};

// what walks: the policy (with its actor, if any) or the initial gait (the resident's gait mode)
struct EvalSubject {
  bool gait_mode = false;
  LearnedPolicy policy;
  std::string estimator;              // the embedded robots' estimator file ('': the default)
  nlohmann::json estimator_json;      // or its config itself (a policy's own; null: the file)
  std::string name = "initial_gait";  // for the report
};

struct EvalOptions {
  int robots = 10;
  std::uint64_t seed = 1;
  int threads = 2;
  std::function<void(const std::string&)> progress;  // a line per robot and condition done
  // set: no further robot × condition starts, and evaluate throws "stopped by the operator"
  const std::atomic<bool>* stop = nullptr;
};

// the push times of a walk: uniform in each push_every_s interval of [0, duration), seeded
std::vector<WalkConfig::Push> push_schedule(const EvalCondition& c, double duration_s,
                                            std::uint64_t seed);

// walks every robot × condition × duration; the report (docs/learning.md, "Evaluation"):
// per condition and walk length and overall, the figures and every walk
nlohmann::json evaluate(const EvalSubject& subject, const EvalSuite& suite,
                        const EvalOptions& options);

// a policy file as the subject: its actor, and the estimator it learned with when the file keeps
// one (ConfigError naming the file and the field)
EvalSubject policy_subject(const std::string& path);

// evaluate, then the initial gait on the same robots and conditions beside it: report["baseline"]
// holds its figures (without its walks) and each condition its speed_vs_baseline_pct
nlohmann::json evaluate_with_baseline(const EvalSubject& subject, const EvalSuite& suite,
                                      const EvalOptions& options);

// the report's speeds per condition (mean ± s.e.) of the subject and, when given, a baseline's
PlotSpec evaluation_plot(const nlohmann::json& report, const nlohmann::json* baseline = nullptr);

}  // namespace bipedlab
