// prepare_fit_arrays: the one preparation of the inverse-prediction fit's training arrays (the
// fit and bench_ip_fit share it) — pairs x_t with u_{t+τ} within a run, standardises both,
// appends the noisy copies, and gives the unit scale of the MSE in servo units².
#include <gtest/gtest.h>

#include <cmath>
#include <random>

#include "core/ax12.h"
#include "jobs/policy_jobs.h"

using namespace bipedlab;

namespace {

// two runs (12 and 10 samples) of a reduced-state dataset with distinct, known values
InverseDataset two_runs() {
  InverseDataset d;
  const int n = 22;
  d.x.resize(state_dim(StateSet::kReduced), n);
  d.u.resize(kNumJoints, n);
  std::mt19937_64 rng(3);
  std::normal_distribution<double> n01;
  for (int i = 0; i < n; ++i) {
    for (Eigen::Index r = 0; r < d.x.rows(); ++r) d.x(r, i) = double(r) + n01(rng);
    for (Eigen::Index r = 0; r < d.u.rows(); ++r) d.u(r, i) = 0.01 * double(i) + 0.1 * n01(rng);
    d.time.push_back(0.01 * i);
    d.run.push_back(i < 12 ? 0 : 1);
  }
  return d;
}

}  // namespace

TEST(FitArrays, PairsTheHorizonWithinRunsStandardisesAndAugments) {
  const InverseDataset d = two_runs();
  FitConfig fc;
  fc.horizon = 3;  // x_t with u_{t+3}, the dataset's u_{t+1} two samples later
  fc.augment = 2;
  fc.noise = 0.1;
  const FitArrays a = prepare_fit_arrays(d, fc);
  ASSERT_TRUE(a.ok) << a.error;
  // run 0: t = 0..9, run 1: t = 12..19 (no pair across the runs' boundary)
  std::vector<int> keep;
  for (int i = 0; i < 10; ++i) keep.push_back(i);
  for (int i = 12; i < 20; ++i) keep.push_back(i);
  const Eigen::Index n = Eigen::Index(keep.size());
  ASSERT_EQ(a.X.cols(), 3 * n);
  ASSERT_EQ(a.Y.cols(), 3 * n);
  ASSERT_EQ(a.X.rows(), 21);
  ASSERT_EQ(a.Y.rows(), 18);
  for (Eigen::Index k = 0; k < n; ++k) {
    EXPECT_LT((a.input.apply(Eigen::VectorXd(d.x.col(keep[size_t(k)]))) - a.X.col(k)).norm(),
              1e-12);
    EXPECT_LT((a.output.apply(Eigen::VectorXd(d.u.col(keep[size_t(k)] + 2))) - a.Y.col(k)).norm(),
              1e-12);
  }
  // the first copy is standardised: per feature mean 0, std 1
  const Eigen::MatrixXd first = a.X.leftCols(n);
  EXPECT_LT(first.rowwise().mean().cwiseAbs().maxCoeff(), 1e-12);
  const Eigen::VectorXd sd =
      ((first.colwise() - first.rowwise().mean()).array().square().rowwise().mean()).sqrt();
  EXPECT_LT((sd.array() - 1.0).abs().maxCoeff(), 1e-9);
  // the copies: the same targets, the inputs moved by noise of ≈ 0.1 std
  for (int c = 1; c <= 2; ++c) {
    EXPECT_EQ(a.Y.middleCols(c * n, n), a.Y.leftCols(n));
    const Eigen::MatrixXd dx = a.X.middleCols(c * n, n) - first;
    const double rms = std::sqrt(dx.squaredNorm() / double(dx.size()));
    EXPECT_GT(rms, 0.07);
    EXPECT_LT(rms, 0.13);
  }
  // the unit scale: (standardised error) × unit = error in servo units
  const double rad_per_unit = ax12::kDegPerPositionUnit * M_PI / 180.0;
  EXPECT_LT((a.unit - a.output.scale / rad_per_unit).norm(), 1e-12);
  // deterministic for a seed; another seed draws other noise
  const FitArrays b = prepare_fit_arrays(d, fc);
  EXPECT_EQ(a.X, b.X);
  fc.train.seed = 2;
  const FitArrays c = prepare_fit_arrays(d, fc);
  EXPECT_EQ(a.X.leftCols(n), c.X.leftCols(n));
  EXPECT_NE(a.X, c.X);
}

TEST(FitArrays, RefusesTooFewSamplesNonFiniteValuesAndAnOverlongHorizon) {
  InverseDataset d = two_runs();
  FitConfig fc;
  fc.horizon = 10;  // leaves 3 + 1 pairs within the runs
  FitArrays a = prepare_fit_arrays(d, fc);
  EXPECT_FALSE(a.ok);
  EXPECT_NE(a.error.find("horizon 10"), std::string::npos) << a.error;
  fc.horizon = 3;
  d.x(4, 7) = std::nan("");
  a = prepare_fit_arrays(d, fc);
  EXPECT_FALSE(a.ok);
  EXPECT_NE(a.error.find("non-finite"), std::string::npos) << a.error;
  InverseDataset small = two_runs();
  small.x = small.x.leftCols(9).eval();
  small.u = small.u.leftCols(9).eval();
  small.run.resize(9);
  a = prepare_fit_arrays(small, fc);
  EXPECT_FALSE(a.ok);
  EXPECT_NE(a.error.find("9 samples"), std::string::npos) << a.error;
}
