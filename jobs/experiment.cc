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

}  // namespace bipedlab
