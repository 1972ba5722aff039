// residual_gate: the learned residual faded out where the robot's tilt and turn rate leave the
// range the initial gait walks in (ours, not in the thesis). The inverse-prediction policy holds
// pushes and changed physics that the residual's faster, longer-stepping gaits fall in; the gate
// hands the robot back to it when the estimated gravity direction and body rates are far from
// where the initial policy's check walk had them (the learner's state scaler, fitted on that
// walk). The gate is part of the plant the learner learns in: it reads only the estimator.
#pragma once

#include <Eigen/Core>
#include <nlohmann/json.hpp>

#include "core/config.h"
#include "core/config_schema.h"
#include "core/observation.h"
#include "learn/mlp.h"

namespace bipedlab {

struct ResidualGate {
  // the RMS standardised deviation d of the six tilt and rate features: at most `from` the
  // residual acts in full, from `to` on not at all, linearly between; to 0: off
  double from = 1.0, to = 0.0;
  // a deviation of `to` or more trips the gate: the residual stays off for hold_s, then comes
  // back linearly over ramp_s (hold_s 0: no trip, the fade alone)
  double hold_s = 0.0, ramp_s = 0.5;
  bool enabled() const { return to > 0.0; }

  // d over the full state x (gravity 0-2, angular velocity 6-8 of the 47 features), standardised
  // by `scaler` (the learner's: the check walk's mean and spread)
  static double deviation(const Eigen::VectorXd& x, const Standardizer& scaler);
  // the same of an observation's full state (core/observation.h)
  static double deviation(const Observation& o, const Standardizer& scaler);
  // the residual's factor in [0, 1] at deviation d (1 when off)
  double factor(double d) const;

  // {"from", "to", "hold_s", "ramp_s"}; to ≤ from or out of range throws ConfigError naming
  // the key
  static ResidualGate from_config(const ConfigNode& n);
  nlohmann::json to_json() const;
  static const ConfigSection<ResidualGate>& schema();
};

// one walk's gate, from its standing start: the fade, and the time since it last tripped
class GateTracker {
 public:
  explicit GateTracker(const ResidualGate& g = {}) : g_(g) {}
  // the residual's factor at a control step of dt seconds with deviation d
  double step(double d, double dt);

 private:
  ResidualGate g_;
  double since_trip_ = 1e300;  // s (never tripped)
};

}  // namespace bipedlab
