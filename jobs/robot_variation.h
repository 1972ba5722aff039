// robot_variation: domain randomisation of the learning — each learning episode (and, as
// configured, each test and re-test) stands up a robot whose friction, masses, servo strength
// and battery are drawn anew, and its torso may be pushed at random times (learn.randomize,
// docs/learning.md). The thesis's robot had none: it learned on one robot, in one room.
#pragma once

#include <Eigen/Core>
#include <cstdint>
#include <vector>

#include "core/sim_controls.h"

namespace bipedlab {

struct RobotVariation {
  // each a relative half-width: the multiplier is uniform in [1 − x, 1 + x] (0: fixed)
  double friction = 0.0, mass = 0.0, strength = 0.0;
  // the battery, uniform in [voltage_min, voltage_max] V (both 0: the sim config's)
  double voltage_min = 0.0, voltage_max = 0.0;
  // pushes of the torso: a horizontal impulse of U[0, push_ns] N·s over 0.1 s in a random
  // direction, at a random time in each push_every_s of a walk (0: none)
  double push_ns = 0.0, push_every_s = 10.0;
  bool tests = false;   // the tests after episodes walk drawn robots too (false: the config's)
  bool retests = true;  // the finalists' re-tests walk drawn robots
  // the physics varies (the pushes aside)
  bool any() const { return friction > 0.0 || mass > 0.0 || strength > 0.0 || voltage_max > 0.0; }
  bool pushes() const { return push_ns > 0.0; }
};

// a push of the torso at a walk time: a world-frame force for a duration
struct TorsoPush {
  double t_s = 0.0;
  Eigen::Vector3d force = Eigen::Vector3d::Zero();  // N
  double duration_s = 0.1;
};

// the pushes of a walk of walk_s: one at a uniform time in each every_s interval after its first
// second, in a uniform horizontal direction, of impulse_ns N·s over push_s (drawn_size: of
// U[0, 1]·impulse_ns), from a stream of `seed`; the times in order
std::vector<TorsoPush> draw_pushes(double impulse_ns, double every_s, double push_s, double walk_s,
                                   std::uint64_t seed, bool drawn_size);

// the robot of a standing start's seed: a stream of its own, so the same seed gives the same
// robot, whatever else the run draws
PhysicsVariation draw_physics(const RobotVariation& v, std::uint64_t seed);

// the pushes of a walk of walk_s from the standing start `seed` (none without push_ns): a stream
// of their own, apart from the physics'
std::vector<TorsoPush> draw_pushes(const RobotVariation& v, double walk_s, std::uint64_t seed);

}  // namespace bipedlab
