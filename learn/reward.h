// reward: the learning's reward of one control step (thesis eqs 5.5-5.9) and the forward speed it
// pays, from the observation alone (raw sensors and the estimator, never the ground truth)
#pragma once

#include <string>

#include "core/observation.h"

namespace bipedlab {

// eqs 5.5-5.9, weights α0..α5 (α4, α5 were lost in the thesis's transcription: our choice)
struct RewardConfig {
  double a0 = 0.2;   // forward speed v_x, in cm/s (docs/learning.md: the unit is our reading)
  double a1 = 1e-3;  // |ω_y| (rad/s): back-and-forth pitching
  double a2 = 40.0;  // max(‖g_xy‖ − g_max, 0) (m/s²): tilt beyond g_max
  double a3 = 0.02;  // ‖g_xy‖ (m/s²): any tilt
  double a4 = 1e-3;  // |ω_z| (rad/s): turning
  double a5 = 0.01;  // single support (one touch sensor on)
  double g_max = 9.81 * 0.70710678;  // m/s²: 9.81·sin 45°
  double fall_penalty = 200.0;       // added once, negatively, at a detected fall
  // v_x is clipped to ± this before eq. 5.5: a robot diving forward in a fall measures a speed
  // that no walk reaches, and must not be paid for it
  double v_clip_cm_s = 6.0;
  // the forward speed is low-passed (exponential, this time constant in s; 0: off) before the
  // clip: the per-step estimate swings through each step, and a clip of a swinging signal
  // biases its mean towards 0
  double speed_filter_s = 0.0;
  // v_x of eq. 5.5: "body", the estimated velocity along the head's forward axis (the thesis),
  // or "start", along the heading the episode started with (the yaw rate integrated:
  // HeadingTracker), so a gait that turns away is not paid for walking in a circle
  std::string heading = "body";
  // −a_heading·|ψ|, ψ the heading turned since the episode's start (rad, HeadingTracker): not
  // in the thesis (0: off); a gait that keeps its heading is paid for it
  double a_heading = 0.0;
  double reward(const Observation& o) const;
  // heading_rad: ψ (only a_heading uses it)
  double reward(const Observation& o, double v_forward_cm_s, double heading_rad = 0.0) const;
};

// the forward speed of the reward (cm/s), low-passed with time constant tau (0: the raw
// estimate); along the start heading when along_start (RewardConfig::heading "start"). The
// heading is tracked either way (the learner's heading feature reads it)
struct SpeedFilter {
  double tau = 0.0;
  bool along_start = false;
  double cm_s = 0.0;
  bool started = false;
  HeadingTracker heading{};
  // the filter of a reward config, its heading measured by `m`
  static SpeedFilter of(const RewardConfig& r, HeadingMethod m = HeadingMethod::kRate) {
    SpeedFilter f{r.speed_filter_s, r.heading == "start"};
    f.heading.method = m;
    return f;
  }
  // one control period's observation
  void add(const Observation& o);
};

// one step's reward through a speed filter: the filter takes o, then eq. 5.5 with its speed and
// heading (the fall penalty is the caller's: it is added once, at the fall)
inline double step_reward(const RewardConfig& r, SpeedFilter& v, const Observation& o) {
  v.add(o);
  return r.reward(o, v.cm_s, v.heading.heading);  // eq. 5.5
}

}  // namespace bipedlab
