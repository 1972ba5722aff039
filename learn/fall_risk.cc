#include "learn/fall_risk.h"

namespace bipedlab {

const ConfigSection<FallRiskConfig>& FallRiskConfig::schema() {
  using T = ConfigSection<FallRiskConfig>;
  static const T t = T().number(
                            "gamma", [](auto& c) -> auto& { return c.gamma; }, 0.0, 1.0,
                            "γ_f of the fall-risk critic F (0: none, the thesis)")
                         .refuse([](const FallRiskConfig& c) { return c.gamma >= 1.0; },
                                 "expected γ_f in [0, 1)", "[0, 1)")
                         .number(
                             "target", [](auto& c) -> auto& { return c.target; }, 0.0, 1.0,
                             "ε, the falls per learner step the constraint allows")
                         .number(
                             "multiplier", [](auto& c) -> auto& { return c.multiplier; }, 0.0, 1e6,
                             "μ at the start (the actor climbs D − μ·D_f)")
                         .number(
                             "multiplier_rate", [](auto& c) -> auto& { return c.multiplier_rate; },
                             0.0, 1e6, "β_μ: μ += β_μ·(c − ε) per registered sample")
                         .number(
                             "multiplier_max", [](auto& c) -> auto& { return c.multiplier_max; },
                             0.0, 1e6, "μ's upper bound");
  return t;
}

FallRiskConfig FallRiskConfig::from_config(const ConfigNode& n) {
  FallRiskConfig c;
  schema().read(n, c);
  if (c.multiplier > c.multiplier_max)
    n.at("multiplier").fail("μ at the start is above multiplier_max");
  return c;
}

nlohmann::json FallRiskConfig::to_json() const {
  nlohmann::json j = nlohmann::json::object();
  schema().write(*this, j);
  return j;
}

}  // namespace bipedlab
