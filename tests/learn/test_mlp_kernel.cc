// The MLP's kernels (learn/mlp_kernel.h): every vector path this CPU has gives the bits of
// Eigen's baseline expressions, kernel by kernel and over seeded replay steps at the thesis's
// sizes.
#include <gtest/gtest.h>

#include <Eigen/Core>
#include <cmath>
#include <cstdio>
#include <cstring>
#include <limits>
#include <random>
#include <string>

#include "learn/acer.h"
#include "learn/experience_replay.h"
#include "learn/mlp_kernel.h"
#include "learn/rl_policy.h"
#include "learn/step_size.h"

using namespace bipedlab;

namespace {
const char* const kPaths[] = {"baseline", "avx2", "avx512f"};

bool same_bits(const Eigen::MatrixXd& a, const Eigen::MatrixXd& b) {
  return a.size() == b.size() &&
         std::memcmp(a.data(), b.data(), sizeof(double) * std::size_t(a.size())) == 0;
}

// restores the process's path when a test ends
struct PathGuard {
  std::string before = mlp_kernel_path();
  ~PathGuard() { set_mlp_kernel_path(before.c_str()); }
};

// the actor's and critic's parameters after `steps` seeded replay steps with Adam
Eigen::VectorXd replay_params(int steps) {
  const int S = 47, A = 8;
  std::mt19937_64 rng(3);
  std::normal_distribution<double> n01;
  const Standardizer sc = Standardizer::identity(S);
  GaussianActor actor(S, 240, Eigen::VectorXd::Constant(A, -0.5), Eigen::VectorXd::Constant(A, 0.5),
                      Eigen::VectorXd::Constant(A, 0.05), sc);
  actor.init(1, 0.01);
  Critic critic(S, 480, sc);
  critic.init(2);
  ReplayBuffer db(400, S, A);
  Eigen::VectorXd x = Eigen::VectorXd::NullaryExpr(S, [&] { return n01(rng); });
  for (int t = 0; t < 400; ++t) {
    const auto s = actor.sample(x, rng);
    const Eigen::VectorXd xn = x + 0.1 * Eigen::VectorXd::NullaryExpr(S, [&] { return n01(rng); });
    db.add({x, s.u, s.log_density, n01(rng), xn, false, t % 100 == 99});
    x = xn;
  }
  StepSizeConfig c;
  c.method = "adam";
  c.rate = 1e-3;
  auto as = make_step_size(c), cs = make_step_size(c);
  Acer acer;
  for (int k = 0; k < steps; ++k) acer.step(actor, critic, db, rng, *as, *cs);
  Eigen::VectorXd out(actor.num_params() + critic.num_params());
  out << actor.params(), critic.params();
  return out;
}
}  // namespace

TEST(MlpKernel, EveryPathGivesEigensProductBits) {
  PathGuard guard;
  int paths = 0;
  for (const char* path : kPaths) {
    if (!set_mlp_kernel_path(path)) {
      std::printf("mlp kernel: no %s on this CPU\n", path);
      continue;
    }
    ++paths;
    for (int rows : {1, 8, 10, 16, 24, 47, 240, 480})
      for (int depth : {1, 5, 47, 48, 64, 65, 240})
        for (int cols : {1, 2, 3, 4, 5, 6, 7, 13, 33}) {
          const Eigen::MatrixXd W = Eigen::MatrixXd::Random(rows, depth);
          const Eigen::MatrixXd A = Eigen::MatrixXd::Random(depth, cols);
          Eigen::MatrixXd want(rows, cols), got(rows, cols);
          want.noalias() = W * A;
          layer_product(W.data(), rows, depth, A.data(), cols, got.data());
          EXPECT_TRUE(same_bits(want, got)) << path << " " << rows << "x" << depth << "x" << cols;
        }
    const Eigen::VectorXd d = Eigen::VectorXd::Random(480), a = Eigen::VectorXd::Random(47);
    Eigen::MatrixXd want = Eigen::MatrixXd::Random(480, 47), got = want;
    want.noalias() += d * a.transpose();
    add_outer(got.data(), 480, 47, d.data(), a.data());
    EXPECT_TRUE(same_bits(want, got)) << path;
  }
  EXPECT_GE(paths, 1);
  EXPECT_FALSE(set_mlp_kernel_path("sse9"));
  std::printf("mlp kernel: %s on this CPU\n", guard.before.c_str());
}

TEST(MlpKernel, EveryPathGivesEigensSigmoidBits) {
  PathGuard guard;
  // ordinary, large, tiny, overflowing and non-finite inputs, in an odd count (a last lone entry)
  std::mt19937_64 rng(5);
  std::uniform_real_distribution<double> u(-1.0, 1.0);
  const double inf = std::numeric_limits<double>::infinity();
  Eigen::MatrixXd z(2001, 101);
  for (Eigen::Index i = 0; i < z.size(); ++i) {
    const double scale[] = {10.0, 800.0, 1e-300, 40.0};
    z.data()[i] = (i % 7 == 3 ? 730.0 : 0.0) * (i % 2 ? 1 : -1) + scale[i % 4] * u(rng);
  }
  const double special[] = {0.0, -0.0, inf, -inf, NAN, 709.784, -709.784, 708.4, -745.2, 1e308};
  for (int i = 0; i < 10; ++i) z.data()[i] = special[i];
  Eigen::MatrixXd want = z;
  want = (1.0 + (-want.array()).exp()).inverse().matrix();
  for (const char* path : kPaths) {
    if (!set_mlp_kernel_path(path)) continue;
    Eigen::MatrixXd got = z;
    sigmoid_inplace(got.data(), long(got.size()));
    EXPECT_TRUE(same_bits(want, got)) << path;
  }
}

TEST(MlpKernel, SeededReplayStepsHaveTheSameBitsOnEveryPath) {
  PathGuard guard;
  ASSERT_TRUE(set_mlp_kernel_path("baseline"));
  const Eigen::VectorXd want = replay_params(60);
  EXPECT_GT((want - replay_params(0)).cwiseAbs().maxCoeff(), 0.0);  // the steps moved them
  for (const char* path : kPaths) {
    if (set_mlp_kernel_path(path)) {
      EXPECT_TRUE(same_bits(want, replay_params(60))) << path;
    }
  }
}
