#include "jobs/robot_variation.h"

#include <algorithm>
#include <cmath>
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

std::vector<TorsoPush> draw_pushes(double impulse_ns, double every_s, double push_s, double walk_s,
                                   std::uint64_t seed, bool drawn_size) {
  std::vector<TorsoPush> p;
  if (impulse_ns <= 0.0 || every_s <= 0.0 || push_s <= 0.0) return p;
  std::mt19937_64 rng(seed ^ 0xbb67ae8584caa73bULL);
  std::uniform_real_distribution<double> u01(0.0, 1.0);
  for (double t0 = 1.0; t0 + 1e-9 < walk_s; t0 += every_s) {
    TorsoPush push;
    push.t_s = std::min(t0 + every_s * u01(rng), walk_s);
    const double a = 2.0 * M_PI * u01(rng);
    const double size = drawn_size ? u01(rng) : 1.0;
    const double f = size * impulse_ns / push_s;
    push.force = Eigen::Vector3d(f * std::cos(a), f * std::sin(a), 0.0);
    push.duration_s = push_s;
    if (push.t_s < walk_s) p.push_back(push);
  }
  return p;
}

std::vector<TorsoPush> draw_pushes(const RobotVariation& v, double walk_s, std::uint64_t seed) {
  return draw_pushes(v.push_ns, v.push_every_s, 0.1, walk_s, seed ^ 0xa54ff53a5f1d36f1ULL, true);
}

}  // namespace bipedlab
