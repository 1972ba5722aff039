// robot_variation: domain randomisation of the learning — each learning episode (and, as
// configured, each test and re-test) stands up a robot whose friction, masses, servo strength
// and battery are drawn anew (learn.randomize, docs/learning.md). The thesis's robot had none:
// it learned on one robot, in one room.
#pragma once

#include <cstdint>

#include "core/sim_controls.h"

namespace bipedlab {

struct RobotVariation {
  // each a relative half-width: the multiplier is uniform in [1 − x, 1 + x] (0: fixed)
  double friction = 0.0, mass = 0.0, strength = 0.0;
  // the battery, uniform in [voltage_min, voltage_max] V (both 0: the sim config's)
  double voltage_min = 0.0, voltage_max = 0.0;
  bool tests = false;   // the tests after episodes walk drawn robots too (false: the config's)
  bool retests = true;  // the finalists' re-tests walk drawn robots
  bool any() const { return friction > 0.0 || mass > 0.0 || strength > 0.0 || voltage_max > 0.0; }
};

// the robot of a standing start's seed: a stream of its own, so the same seed gives the same
// robot, whatever else the run draws
PhysicsVariation draw_physics(const RobotVariation& v, std::uint64_t seed);

}  // namespace bipedlab
