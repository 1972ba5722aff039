// cmaes: a derivative-free minimiser — CMA-ES (Hansen, "The CMA Evolution Strategy: A
// Tutorial", 2016: weighted recombination, cumulative step-size adaptation, rank-one and rank-μ
// covariance updates) on a box. The search runs in coordinates normalised to [0, 1] per
// parameter; a sample outside the box is evaluated at its projection onto the box with a
// quadratic penalty on the distance, so the objective is never called outside the bounds.
// Each generation's candidates are handed to the caller's batch function together, so the
// caller may evaluate them in parallel.
#pragma once

#include <Eigen/Core>
#include <cstdint>
#include <functional>
#include <string>
#include <vector>

namespace bipedlab {

struct CmaesOptions {
  int population = 0;   // λ; 0: 4 + ⌊3 ln n⌋
  double sigma0 = 0.3;  // initial step, as a fraction of each parameter's range
  // the initial covariance in normalised coordinates (empty: the identity), e.g. the inverse of
  // a local curvature, so that the search starts aligned with a valley; symmetric, n × n
  Eigen::MatrixXd covariance0;
  int max_evaluations = 2000;
  double tol_x = 1e-4;   // stop when σ·(largest axis) < tol_x (normalised units)
  double tol_f = 1e-10;  // stop when the best values of the last generations span < tol_f
  // weight of the squared distance (normalised units) of a sample outside the box to its
  // projection, added to f at the projection
  double penalty = 1e4;
  std::uint64_t seed = 1;
};

// one generation's summary, for progress
struct CmaesProgress {
  int generation = 0, evaluations = 0;
  double best_f = 0.0;   // best value so far
  double sigma = 0.0;    // step size (normalised units)
  Eigen::VectorXd best;  // best point so far (the caller's units)
};

struct CmaesResult {
  Eigen::VectorXd x;  // best point found (the caller's units, inside the box)
  double f = 0.0;
  int evaluations = 0, generations = 0;
  std::string stop;  // "tol_x", "tol_f" or "max_evaluations"
};

// f of every candidate of a generation (each inside [lo, hi]); the returned vector has one value
// per candidate, in order
using BatchObjective = std::function<std::vector<double>(const std::vector<Eigen::VectorXd>&)>;
using CmaesProgressFn = std::function<void(const CmaesProgress&)>;

// minimise over lo ≤ x ≤ hi from x0; throws std::invalid_argument on inconsistent sizes or an
// empty box
CmaesResult cmaes_minimize(const BatchObjective& f, const Eigen::VectorXd& x0,
                           const Eigen::VectorXd& lo, const Eigen::VectorXd& hi,
                           const CmaesOptions& opt = {}, const CmaesProgressFn& progress = {});

}  // namespace bipedlab
