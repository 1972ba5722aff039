// CMA-ES (core/cmaes.h) on functions whose minima are known
#include <gtest/gtest.h>

#include <cmath>

#include "core/cmaes.h"

using namespace bipedlab;

namespace {

BatchObjective batch(std::function<double(const Eigen::VectorXd&)> f, int* calls = nullptr) {
  return [f, calls](const std::vector<Eigen::VectorXd>& xs) {
    std::vector<double> out;
    for (const auto& x : xs) out.push_back(f(x));
    if (calls) *calls += static_cast<int>(xs.size());
    return out;
  };
}

double rosenbrock(const Eigen::VectorXd& x) {
  double s = 0.0;
  for (int i = 0; i + 1 < x.size(); ++i)
    s += 100.0 * std::pow(x[i + 1] - x[i] * x[i], 2) + std::pow(1.0 - x[i], 2);
  return s;
}

}  // namespace

TEST(Cmaes, FindsTheMinimumOfAShiftedSphere) {
  const Eigen::VectorXd c = (Eigen::VectorXd(3) << 0.3, -1.2, 2.0).finished();
  auto f = [&](const Eigen::VectorXd& x) { return (x - c).squaredNorm(); };
  const Eigen::VectorXd lo = Eigen::VectorXd::Constant(3, -5), hi = Eigen::VectorXd::Constant(3, 5);
  CmaesOptions o;
  o.tol_x = 1e-7;
  const CmaesResult r = cmaes_minimize(batch(f), Eigen::VectorXd::Zero(3), lo, hi, o);
  EXPECT_LT((r.x - c).norm(), 1e-4) << r.x.transpose();
  EXPECT_LT(r.f, 1e-8);
  EXPECT_EQ(r.stop, "tol_x");
}

TEST(Cmaes, SolvesRosenbrockInFourDimensions) {
  const Eigen::VectorXd lo = Eigen::VectorXd::Constant(4, -2), hi = Eigen::VectorXd::Constant(4, 2);
  CmaesOptions o;
  o.max_evaluations = 20000;
  o.tol_x = 1e-8;
  o.tol_f = 1e-14;
  int calls = 0;
  const CmaesResult r =
      cmaes_minimize(batch(rosenbrock, &calls), Eigen::VectorXd::Constant(4, -1.0), lo, hi, o);
  EXPECT_LT((r.x - Eigen::VectorXd::Ones(4)).norm(), 1e-3) << r.x.transpose();
  EXPECT_LT(r.f, 1e-6);
  EXPECT_EQ(calls, r.evaluations);
  EXPECT_LT(r.evaluations, 20000);
}

TEST(Cmaes, AdaptsToABadlyScaledEllipsoid) {
  // condition number 1e6: a search without covariance adaptation stalls on it
  auto f = [](const Eigen::VectorXd& x) {
    double s = 0.0;
    for (int i = 0; i < x.size(); ++i)
      s += std::pow(1e3, 2.0 * double(i) / double(x.size() - 1)) * x[i] * x[i];
    return s;
  };
  const Eigen::VectorXd lo = Eigen::VectorXd::Constant(5, -3), hi = Eigen::VectorXd::Constant(5, 4);
  CmaesOptions o;
  o.max_evaluations = 10000;
  o.tol_x = 1e-9;
  o.tol_f = 1e-16;
  const CmaesResult r = cmaes_minimize(batch(f), Eigen::VectorXd::Constant(5, 2.0), lo, hi, o);
  EXPECT_LT(r.f, 1e-8);
}

TEST(Cmaes, StaysInTheBoxAndFindsAMinimumOnItsEdge) {
  // unconstrained minimum at (3, -3); the box's closest point is (1, -1)
  auto f = [](const Eigen::VectorXd& x) {
    EXPECT_TRUE(x[0] >= 0.0 && x[0] <= 1.0 && x[1] >= -1.0 && x[1] <= 1.0) << x.transpose();
    return std::pow(x[0] - 3.0, 2) + std::pow(x[1] + 3.0, 2);
  };
  const Eigen::VectorXd lo = (Eigen::VectorXd(2) << 0.0, -1.0).finished();
  const Eigen::VectorXd hi = (Eigen::VectorXd(2) << 1.0, 1.0).finished();
  const CmaesResult r = cmaes_minimize(batch(f), Eigen::VectorXd::Constant(2, 0.5), lo, hi);
  EXPECT_NEAR(r.x[0], 1.0, 1e-3);
  EXPECT_NEAR(r.x[1], -1.0, 1e-3);
}

TEST(Cmaes, IsReproducibleForASeedAndHandsOverWholeGenerations) {
  CmaesOptions o;
  o.population = 7;
  o.max_evaluations = 700;
  std::vector<std::size_t> sizes;
  auto f = [&](const std::vector<Eigen::VectorXd>& xs) {
    sizes.push_back(xs.size());
    std::vector<double> v;
    for (const auto& x : xs) v.push_back(rosenbrock(x));
    return v;
  };
  const Eigen::VectorXd lo = Eigen::VectorXd::Constant(3, -2), hi = Eigen::VectorXd::Constant(3, 2);
  const CmaesResult a = cmaes_minimize(f, Eigen::VectorXd::Zero(3), lo, hi, o);
  for (std::size_t s : sizes) EXPECT_EQ(s, 7u);
  const CmaesResult b = cmaes_minimize(f, Eigen::VectorXd::Zero(3), lo, hi, o);
  EXPECT_EQ(a.x, b.x);
  EXPECT_EQ(a.evaluations, b.evaluations);
  o.seed = 2;
  const CmaesResult c = cmaes_minimize(f, Eigen::VectorXd::Zero(3), lo, hi, o);
  EXPECT_NE(a.x, c.x);
}

TEST(Cmaes, IgnoresNonFiniteValuesAndRefusesAnEmptyBox) {
  // NaN on half the box (a simulation that diverged): the minimum on the other half is found
  auto f = [](const Eigen::VectorXd& x) {
    return x[0] < 0.0 ? std::nan("") : std::pow(x[0] - 0.5, 2) + x[1] * x[1];
  };
  const Eigen::VectorXd lo = Eigen::VectorXd::Constant(2, -1), hi = Eigen::VectorXd::Constant(2, 1);
  const CmaesResult r = cmaes_minimize(batch(f), Eigen::VectorXd::Constant(2, 0.2), lo, hi);
  EXPECT_NEAR(r.x[0], 0.5, 1e-3);
  EXPECT_THROW(cmaes_minimize(batch(f), Eigen::VectorXd::Zero(2), hi, lo), std::invalid_argument);
}

TEST(Cmaes, AnInitialCovarianceAlongAValleySavesEvaluations) {
  // a long narrow valley along x0 = x1: started with the valley's covariance, the search needs
  // fewer evaluations than from the identity
  auto f = [](const Eigen::VectorXd& x) {
    const double u = x[0] + x[1] - 1.0, v = x[0] - x[1] - 0.4;
    return 1e4 * u * u + v * v;  // minimum at (0.7, 0.3)
  };
  const Eigen::VectorXd lo = Eigen::VectorXd::Constant(2, -2), hi = Eigen::VectorXd::Constant(2, 2);
  CmaesOptions o;
  o.tol_x = 1e-6;
  o.tol_f = 1e-14;
  o.max_evaluations = 20000;
  const Eigen::VectorXd start = (Eigen::VectorXd(2) << -0.8, 1.8).finished();  // on the floor
  const CmaesResult plain = cmaes_minimize(batch(f), start, lo, hi, o);
  Eigen::MatrixXd c(2, 2);
  c << 1.0, -0.9999, -0.9999, 1.0;  // the valley's direction (1, −1)
  o.covariance0 = c;
  const CmaesResult aligned = cmaes_minimize(batch(f), start, lo, hi, o);
  EXPECT_NEAR(aligned.x[0], 0.7, 1e-3);
  EXPECT_NEAR(aligned.x[1], 0.3, 1e-3);
  EXPECT_NEAR(plain.x[0], 0.7, 1e-3);
  EXPECT_LT(aligned.evaluations, plain.evaluations);
  o.covariance0 = Eigen::MatrixXd::Identity(3, 3);
  EXPECT_THROW(cmaes_minimize(batch(f), start, lo, hi, o), std::invalid_argument);
}
