// steering: the heading held through the hip yaws (ours, not in the thesis, whose action space
// leaves the hip yaws to the inverse-prediction policy). A biped turns by yawing the hip of its
// stance leg: with the foot planted, the body turns over it, and the swing leg's foot lands
// turned with the body. Both hip yaws get ±δ·c, c a stance clock that ramps up while the left
// foot carries the robot and down while the right one does (the estimator's load phase, eq.
// 4.24, integrated and bounded to ±1), so the hip yaws move while a foot is planted whatever the
// gait's cadence; δ is a proportional correction of the heading turned since the walk started
// (HeadingTracker, no ground truth).
#pragma once

#include <nlohmann/json.hpp>

#include "core/config.h"
#include "core/config_schema.h"
#include "core/observation.h"

namespace bipedlab {

struct SteerConfig {
  double gain = 0.0;     // δ (deg of hip yaw) per degree of heading turned; 0: off
  double max_deg = 2.0;  // |δ|'s bound (past 2-3° it costs the walk speed)
  double ramp_s = 0.3;   // the stance clock's time from 0 to ±1 on one foot
  bool enabled() const { return gain > 0.0; }

  // {"gain", "max_deg", "ramp_s"}, all optional; impossible values throw ConfigError naming
  // the key
  static SteerConfig from_config(const ConfigNode& n);
  nlohmann::json to_json() const;
  static const ConfigSection<SteerConfig>& schema();
};

// one walk's steering: its stance clock starts at 0 with the walk
class HeadingHold {
 public:
  explicit HeadingHold(const SteerConfig& c = {}) : cfg_(c) {}
  // one control step of dt seconds: the hip yaw offsets (l_hip_yaw, r_hip_yaw; every other joint
  // 0) that turn a walk that has turned by heading_rad back towards its start heading; zero
  // without steering
  JointVector step(const Observation& o, double heading_rad, double dt);
  double clock() const { return clock_; }  // c, in [−1, 1]

 private:
  SteerConfig cfg_;
  double clock_ = 0.0;
};

}  // namespace bipedlab
