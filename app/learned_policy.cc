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
  }
  return lp;
}

Residual LearnedPolicy::residual() const {
  if (!actor) return {};
  std::shared_ptr<const GaussianActor> a = actor;
  return [a](const Observation& o) {
    return JointVector(expand_action(a->mean(state_vector(StateSet::kFull, o))));
  };
}

const char* LearnedPolicy::controller_name() const {
  return actor ? "inverse_prediction+actor" : "inverse_prediction";
}

}  // namespace bipedlab
