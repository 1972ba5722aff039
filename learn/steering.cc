#include "learn/steering.h"

#include <algorithm>
#include <cmath>

namespace bipedlab {

namespace {
constexpr int kHipYaw[2] = {6, 7};  // l_hip_yaw, r_hip_yaw
constexpr double kDeg = M_PI / 180.0;
}  // namespace

const ConfigSection<SteerConfig>& SteerConfig::schema() {
  using T = ConfigSection<SteerConfig>;
  static const T t =
      T().number(
             "gain", [](auto& c) -> auto& { return c.gain; }, 0.0, 20.0,
             "hip yaw (deg) per degree of heading turned since the start (0: no steering)")
          .number(
              "max_deg", [](auto& c) -> auto& { return c.max_deg; }, 0.0, 15.0,
              "the hip yaw correction's bound (deg)")
          .number(
              "ramp_s", [](auto& c) -> auto& { return c.ramp_s; }, 0.01, 5.0,
              "the stance clock's time from 0 to ±1 on one foot");
  return t;
}

SteerConfig SteerConfig::from_config(const ConfigNode& n) {
  SteerConfig c;
  schema().read(n, c);
  return c;
}

nlohmann::json SteerConfig::to_json() const {
  nlohmann::json j = nlohmann::json::object();
  schema().write(*this, j);
  return j;
}

JointVector HeadingHold::step(const Observation& o, double heading_rad, double dt) {
  JointVector d = JointVector::Zero();
  if (!cfg_.enabled()) return d;
  // the load phase: +1 on the left foot, −1 on the right (eq. 4.24)
  clock_ = std::clamp(clock_ + o.phase * dt / cfg_.ramp_s, -1.0, 1.0);
  // a walk turned counter-clockwise (ψ > 0) is turned back by δ > 0
  const double delta =
      std::clamp(cfg_.gain * heading_rad, -cfg_.max_deg * kDeg, cfg_.max_deg * kDeg);
  d[kHipYaw[0]] = delta * clock_;
  d[kHipYaw[1]] = -delta * clock_;
  return d;
}

}  // namespace bipedlab
