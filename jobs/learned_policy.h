// learned_policy: a policy file as a controller — the inverse-prediction policy
// (learn/inverse_policy.h) and, when the file carries one, the reinforcement-learning stage's
// actor, whose mean (no exploration noise) is added to the policy's action. The headless `walk` and
// the app's "Walk (learned policy)" load it the same way.
#pragma once

#include <memory>
#include <string>

#include "jobs/policy_jobs.h"
#include "learn/residual_gate.h"
#include "learn/rl_policy.h"
#include "learn/steering.h"

namespace bipedlab {

// what a walk adds to the inverse-prediction policy's action, per control step
struct ResidualSpec {
  std::shared_ptr<const GaussianActor> actor;  // the learned actor (null: none)
  int repeat = 1;        // control steps its mean is held, as the learner held its actions
  bool heading = false;  // it reads the heading feature
  HeadingMethod heading_method = HeadingMethod::kRate;  // the heading's measure (feature, steering)
  SteerConfig steer;  // the heading held through the hip yaws (learn/steering.h; off: none)
  ResidualGate gate;  // the actor's share faded out far from the initial gait's tilt (off: none)
  bool any() const { return actor || steer.enabled(); }
};

// a walk's residual: the actor's mean over the learner's state (with the heading feature: the
// heading turned since the walk's first step, measured by heading_method), held for `repeat`
// control steps,
// expanded to the joints (§5.4.1) and scaled at every control step by the gate's factor, plus the
// steering's hip yaws. One per standing start
// (ResidualFactory): its heading and hold start with its first call.
Residual make_residual(const ResidualSpec& spec);

struct LearnedPolicy {
  InversePolicy policy;
  std::shared_ptr<const GaussianActor> actor;  // null: the policy alone
  int action_repeat = 1;  // control steps the actor's output is held (the file's action_repeat)
  bool state_heading = false;  // the actor reads the heading feature (the file's state_heading)
  HeadingMethod heading_method = HeadingMethod::kRate;  // state.heading_estimate (none: rate)
  SteerConfig steer;  // the steering it walks with (meta "steer", initial policies too)
  ResidualGate gate;  // the gate its actor learned behind (meta "gate"; none: off)
  // the estimator it learned with ({"file", "config"}; null: a file from before it was kept)
  nlohmann::json estimator;

  // make_residual of the file's actor and steering, a fresh one per standing start; empty
  // without either
  ResidualFactory residuals() const;
  // "inverse_prediction", with "+actor" and "+steer" when the file has them
  const char* controller_name() const;
  // throws ConfigError naming the file and the field (wrong format, shape, an actor of the
  // wrong size, an action space other than this program's)
  static LearnedPolicy load(const std::string& path);
};

}  // namespace bipedlab
