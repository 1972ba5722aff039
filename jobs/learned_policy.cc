#include "jobs/learned_policy.h"

#include "jobs/experiment.h"

namespace bipedlab {

LearnedPolicy LearnedPolicy::load(const std::string& path) {
  LearnedPolicy lp;
  lp.policy = InversePolicy::load(path);
  if (lp.policy.actor.is_object() && lp.policy.actor.contains("actor")) {
    const ConfigNode n = ConfigNode::parse(lp.policy.actor.dump(), path + ": actor");
    lp.state_heading = n.boolean_or("state_heading", false);
    try {
      lp.actor = std::make_shared<const GaussianActor>(
          GaussianActor::from_config(n.at("actor"), learner_state_dim(lp.state_heading), 8));
    } catch (const ConfigError& e) {
      throw ConfigError(std::string(e.what()) + " (the file's state_heading " +
                        (lp.state_heading ? "true" : "false") + " takes " +
                        std::to_string(learner_state_dim(lp.state_heading)) + " inputs)");
    }
    if (n.has("action_repeat")) lp.action_repeat = int(n.integer_or("action_repeat", 1, 1000, 1));
    if (n.has("action") && n.at("action").json().value("output_joints", nlohmann::json()) !=
                               nlohmann::json(output_joints()))
      n.at("action").at("output_joints").fail("not this program's action space (§5.4.1)");
  }
  if (lp.policy.meta.is_object() && lp.policy.meta.contains("estimator")) {
    const ConfigNode e = ConfigNode::parse(lp.policy.meta["estimator"].dump(), path + ": meta");
    e.expect_keys({"file", "config"});
    e.at("config").expect_object();
    lp.estimator = e.json();
  }
  return lp;
}

Residual actor_residual(std::shared_ptr<const GaussianActor> actor, int repeat, bool heading) {
  struct Walk {
    long long calls = 0;
    JointVector held = JointVector::Zero();
    HeadingTracker heading;
  };
  auto w = std::make_shared<Walk>();
  repeat = std::max(1, repeat);
  return [actor, w, repeat, heading](const Observation& o) {
    // as the learning's SpeedFilter tracks it: ψ = 0 at the standing start's frame, then each
    // step's yaw rate added before the action of that step
    if (w->calls > 0) w->heading.add(o, kControlPeriod);
    if (w->calls++ % repeat == 0)
      w->held = expand_action(actor->mean(learner_state(o, heading ? &w->heading : nullptr)));
    return w->held;
  };
}

ResidualFactory LearnedPolicy::residuals() const {
  if (!actor) return {};
  return [a = actor, repeat = action_repeat, heading = state_heading] {
    return actor_residual(a, repeat, heading);
  };
}

const char* LearnedPolicy::controller_name() const {
  return actor ? "inverse_prediction+actor" : "inverse_prediction";
}

}  // namespace bipedlab
