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
    if (n.has("state") && n.at("state").has("heading_estimate") &&
        !parse_heading_method(n.at("state").at("heading_estimate").as_string(), lp.heading_method))
      n.at("state").at("heading_estimate").fail("expected 'rate' or 'attitude'");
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
  if (lp.policy.meta.is_object() && lp.policy.meta.contains("steer"))
    lp.steer = SteerConfig::from_config(
        ConfigNode::parse(lp.policy.meta.dump(), path + ": meta").at("steer"));
  if (lp.policy.meta.is_object() && lp.policy.meta.contains("gate"))
    lp.gate = ResidualGate::from_config(
        ConfigNode::parse(lp.policy.meta.dump(), path + ": meta").at("gate"));
  return lp;
}

Residual make_residual(const ResidualSpec& spec) {
  struct Walk {
    long long calls = 0;
    JointVector held = JointVector::Zero();
    HeadingTracker heading;
    HeadingHold steer;
    GateTracker gate;
  };
  auto w = std::make_shared<Walk>();
  w->heading.method = spec.heading_method;
  w->steer = HeadingHold(spec.steer);
  w->gate = GateTracker(spec.gate);
  const int repeat = std::max(1, spec.repeat);
  return [spec, w, repeat](const Observation& o) -> JointVector {
    // as the learning's SpeedFilter tracks it: ψ = 0 at the standing start's frame, then each
    // step's frame added before the action of that step
    if (w->calls > 0) w->heading.add(o, kControlPeriod);
    JointVector du = w->steer.step(o, w->heading.heading, kControlPeriod);
    if (spec.actor) {
      if (w->calls % repeat == 0)
        w->held =
            expand_action(spec.actor->mean(learner_state(o, spec.heading ? &w->heading : nullptr)));
      du += spec.gate.enabled()
                ? JointVector(w->gate.step(ResidualGate::deviation(o, spec.actor->scaler()),
                                           kControlPeriod) *
                              w->held)
                : w->held;
    }
    ++w->calls;
    return du;
  };
}

ResidualFactory LearnedPolicy::residuals() const {
  const ResidualSpec spec{actor, action_repeat, state_heading, heading_method, steer, gate};
  if (!spec.any()) return {};
  return [spec] { return make_residual(spec); };
}

const char* LearnedPolicy::controller_name() const {
  if (steer.enabled()) return actor ? "inverse_prediction+actor+steer" : "inverse_prediction+steer";
  return actor ? "inverse_prediction+actor" : "inverse_prediction";
}

}  // namespace bipedlab
