// point_mass: the toy control task the learners' tests learn (test_rl, test_td3) — a 1-D point
// mass to be driven to the origin, p' = clip(p + 0.5 u, ±2), r = −p'², 10 steps — with the
// deterministic policy's mean return over fixed starts and a training loop in lockstep.
#pragma once

#include <Eigen/Core>
#include <algorithm>
#include <cstdint>
#include <random>

#include "learn/experience_replay.h"
#include "learn/rl_learner.h"
#include "learn/rl_policy.h"

namespace bipedlab::test {

struct PointMass {
  static constexpr int kSteps = 10;
  double p = 0.0;
  Eigen::VectorXd state() const { return Eigen::VectorXd::Constant(1, p); }
  double step(double u) {
    p = std::clamp(p + 0.5 * u, -2.0, 2.0);
    return -p * p;
  }
};

// the mean return of the deterministic policy μ over fixed starts
inline double evaluate(Learner& l) {
  double total = 0.0;
  for (int s = 0; s < 11; ++s) {
    PointMass m;
    m.p = -1.5 + 0.3 * s;
    for (int t = 0; t < PointMass::kSteps; ++t) total += m.step(l.mean_action(m.state())[0]);
  }
  return total / 11;
}

// episodes from uniform starts in ±1.5, the pending replay steps after every sample; returns
// evaluate(l)
inline double train(Learner& l, int episodes, std::uint64_t seed) {
  std::mt19937_64 rng(seed);
  std::uniform_real_distribution<double> start(-1.5, 1.5);
  for (int e = 0; e < episodes; ++e) {
    PointMass m;
    m.p = start(rng);
    for (int t = 0; t < PointMass::kSteps; ++t) {
      const Eigen::VectorXd x = m.state();
      const Learner::Action a = l.act(x);
      Transition tr;
      tr.x = x;
      tr.u = a.u;
      tr.log_density = a.log_density;
      tr.r = m.step(a.u[0]);
      tr.x_next = m.state();
      tr.time_limit = t + 1 == PointMass::kSteps;
      l.register_sample(tr);
      l.run_pending();
    }
  }
  return evaluate(l);
}

inline Standardizer toy_scaler() {
  return Standardizer{Eigen::VectorXd::Zero(1), Eigen::VectorXd::Constant(1, 0.9)};
}

}  // namespace bipedlab::test
