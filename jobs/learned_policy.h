// learned_policy: a policy file as a controller — the inverse-prediction policy
// (learn/inverse_policy.h) and, when the file carries one, the reinforcement-learning stage's
// actor, whose mean (no exploration noise) is added to the policy's action. The headless `walk` and
// the app's "Walk (learned policy)" load it the same way.
#pragma once

#include <memory>
#include <string>

#include "jobs/policy_jobs.h"
#include "learn/rl_policy.h"

namespace bipedlab {

// a walk's residual from a learned actor: its mean over the learner's state (with the heading
// feature when `heading`: the fused yaw rate integrated from the walk's first step), held for
// `repeat` control steps as the learner held its actions, expanded to the joints (§5.4.1). One
// per standing start (ResidualFactory): its heading and its hold start with its first call.
Residual actor_residual(std::shared_ptr<const GaussianActor> actor, int repeat, bool heading);

struct LearnedPolicy {
  InversePolicy policy;
  std::shared_ptr<const GaussianActor> actor;  // null: the policy alone
  int action_repeat = 1;  // control steps the actor's output is held (the file's action_repeat)
  bool state_heading = false;  // the actor reads the heading feature (the file's state_heading)
  // the estimator it learned with ({"file", "config"}; null: a file from before it was kept)
  nlohmann::json estimator;

  // actor_residual of the file's actor, a fresh one per standing start; empty without one
  ResidualFactory residuals() const;
  // "inverse_prediction" or "inverse_prediction+actor"
  const char* controller_name() const;
  // throws ConfigError naming the file and the field (wrong format, shape, an actor of the
  // wrong size, an action space other than this program's)
  static LearnedPolicy load(const std::string& path);
};

}  // namespace bipedlab
