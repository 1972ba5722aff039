// fall_risk: a constraint on falls beside the reward (ours, not in the thesis). A second critic
// F(x; w) learns the discounted falls ahead, F(x_t) ≈ E Σ_k γ_f^k c_{t+k} with c = 1 on the
// sample that ends its episode in a fall (a terminal sample) and 0 otherwise, from the same
// replay windows and truncated weights as V (eqs 2.10-2.12 with c for r and γ_f for γ). The
// actor then climbs D − μ·D_f instead of D, and μ ≥ 0, the Lagrange multiplier of the
// constraint "falls per learner step ≤ ε", follows the falls the learning actually sees by dual
// ascent: μ ← clamp(μ + β_μ·(c_t − ε), 0, μ_max) at every registered sample.
#pragma once

#include <nlohmann/json.hpp>

#include "core/config.h"
#include "core/config_schema.h"

namespace bipedlab {

struct FallRiskConfig {
  double gamma = 0.0;              // γ_f of F (0: no fall-risk critic, the thesis)
  double target = 0.0;             // ε, falls per learner step the constraint allows
  double multiplier = 0.0;         // μ at the start
  double multiplier_rate = 1.0;    // β_μ, μ's change per fall (and −β_μ·ε per sample)
  double multiplier_max = 1000.0;  // μ_max
  bool enabled() const { return gamma > 0.0; }

  // {"gamma":..,"target":..,"multiplier":..,"multiplier_rate":..,"multiplier_max":..}, all
  // optional; impossible values throw ConfigError naming the key
  static FallRiskConfig from_config(const ConfigNode& n);
  nlohmann::json to_json() const;
  static const ConfigSection<FallRiskConfig>& schema();
};

// μ's dual ascent (the header's last line): one registered sample, fell = its terminal flag
inline double next_multiplier(const FallRiskConfig& c, double mu, bool fell) {
  const double next = mu + c.multiplier_rate * ((fell ? 1.0 : 0.0) - c.target);
  return next < 0.0 ? 0.0 : (next > c.multiplier_max ? c.multiplier_max : next);
}

}  // namespace bipedlab
