#include "learn/reward.h"

#include <algorithm>
#include <cmath>

#include "core/backend.h"

namespace bipedlab {

double RewardConfig::reward(const Observation& o) const {
  return reward(o, 100.0 * forward_speed(o));
}

double RewardConfig::reward(const Observation& o, double v_forward_cm_s, double heading_rad) const {
  const double gxy = std::hypot(o.gravity.x(), o.gravity.y());
  const bool single = o.touch[0] != o.touch[1];
  const double vx = std::clamp(v_forward_cm_s, -v_clip_cm_s, v_clip_cm_s);
  return a0 * vx                               // eq. 5.5 (v_x in cm/s, clipped)
         - a1 * std::abs(o.ang_vel.y())        // eq. 5.5
         - a2 * std::max(gxy - g_max, 0.0)     // eq. 5.6
         - a3 * gxy                            // eq. 5.7
         - a4 * std::abs(o.ang_vel.z())        // eq. 5.8
         + a5 * (single ? 1.0 : 0.0)           // eq. 5.9
         - a_heading * std::abs(heading_rad);  // ours: the heading kept
}

void SpeedFilter::add(const Observation& o) {
  const double along = heading.add(o, kControlPeriod);  // the heading is tracked either way
  const double v = 100.0 * (along_start ? along : forward_speed(o));
  const double a = tau > 0 ? kControlPeriod / (tau + kControlPeriod) : 1.0;
  cm_s = started ? cm_s + a * (v - cm_s) : v;
  started = true;
}

}  // namespace bipedlab
