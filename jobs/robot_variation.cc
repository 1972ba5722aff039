#include "jobs/robot_variation.h"

#include <random>

namespace bipedlab {

PhysicsVariation draw_physics(const RobotVariation& v, std::uint64_t seed) {
  std::mt19937_64 rng(seed ^ 0x3c6ef372fe94f82bULL);
  std::uniform_real_distribution<double> u(-1.0, 1.0);
  PhysicsVariation p;
  // the draws are made whether or not a range is 0, so each factor's draw is the same whatever
  // the others' ranges
  p.friction_scale = 1.0 + v.friction * u(rng);
  p.mass_scale = 1.0 + v.mass * u(rng);
  p.strength_scale = 1.0 + v.strength * u(rng);
  const double w = 0.5 * (u(rng) + 1.0);
  if (v.voltage_max > 0.0) p.voltage = v.voltage_min + w * (v.voltage_max - v.voltage_min);
  return p;
}

}  // namespace bipedlab
