#include "app/learned_policy.h"

#include "app/experiment.h"

namespace bipedlab {

LearnedPolicy LearnedPolicy::load(const std::string& path) {
  LearnedPolicy lp;
  lp.policy = InversePolicy::load(path);
  if (lp.policy.actor.is_object() && lp.policy.actor.contains("actor")) {
    const ConfigNode n = ConfigNode::parse(lp.policy.actor.dump(), path + ": actor");
    lp.actor = std::make_shared<const GaussianActor>(
        GaussianActor::from_config(n.at("actor"), state_dim(StateSet::kFull), 8));
    if (n.has("action_repeat")) lp.action_repeat = int(n.integer_or("action_repeat", 1, 1000, 1));
  }
  return lp;
}

Residual LearnedPolicy::residual() const {
  if (!actor) return {};
  std::shared_ptr<const GaussianActor> a = actor;
  // the mean is held for action_repeat control steps, as the learner held its actions
  auto calls = std::make_shared<long long>(0);
  auto held = std::make_shared<JointVector>(JointVector::Zero());
  const int repeat = action_repeat;
  return [a, calls, held, repeat](const Observation& o) {
    if ((*calls)++ % repeat == 0) *held = expand_action(a->mean(state_vector(StateSet::kFull, o)));
    return *held;
  };
}

const char* LearnedPolicy::controller_name() const {
  return actor ? "inverse_prediction+actor" : "inverse_prediction";
}

}  // namespace bipedlab
