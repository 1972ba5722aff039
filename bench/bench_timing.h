// bench_timing: the wall clock and the machine's peak of the benchmarks, one implementation for
// every bench target (each reports its figures as a ratio to the same Eigen GEMM peak)
#pragma once

#include <Eigen/Core>
#include <algorithm>
#include <chrono>
#include <cstdio>

namespace bipedlab::bench {

using Clock = std::chrono::steady_clock;

inline double since(Clock::time_point t0) {
  return std::chrono::duration<double>(Clock::now() - t0).count();
}

// the best of timed runs of C = A·B (n × n) for `seconds`, in GFLOP/s
inline double gemm_gflops(int n, double seconds) {
  Eigen::MatrixXd A = Eigen::MatrixXd::Random(n, n), B = Eigen::MatrixXd::Random(n, n), C(n, n);
  double best = 0.0;
  const auto t0 = Clock::now();
  while (since(t0) < seconds) {
    const auto t = Clock::now();
    C.noalias() = A * B;
    best = std::max(best, 2.0 * double(n) * n * n / since(t) * 1e-9);
  }
  if (C(0, 0) == 12345.678) std::printf(" ");  // keep C alive
  return best;
}

}  // namespace bipedlab::bench
