// mlp_train: supervised training of a small MLP on a fixed dataset by mean squared error —
// the inverse-prediction policy's fit (thesis §5.3). Two methods:
//  - iRprop+ (Igel & Hüsken 2000): full-batch, per-weight adaptive steps driven by the sign of
//    the gradient only, with weight backtracking when the error rises. No learning rate to
//    tune, and the standard choice for small networks trained to a threshold.
//  - Adam (Kingma & Ba 2015) on shuffled mini-batches, the reference of the benchmark.
// Both are deterministic for a seed, stop at an MSE target or a limit, keep the best
// parameters seen, and refuse to go on from a non-finite error (the network is restored).
#pragma once

#include <Eigen/Core>
#include <cstdint>
#include <functional>
#include <string>
#include <vector>

#include "learn/mlp.h"

namespace bipedlab {

struct TrainConfig {
  std::string method = "rprop";  // "rprop" or "adam"
  int max_epochs = 20000;
  double max_seconds = 600.0;  // wall clock limit
  double mse_target = 5.0;     // stop when the MSE (in the units `unit_scale` defines) is below
  std::uint64_t seed = 1;      // initial weights and mini-batch order
  // iRprop+
  double rprop_step0 = 0.01, rprop_step_min = 1e-7, rprop_step_max = 1.0;
  double rprop_eta_plus = 1.2, rprop_eta_minus = 0.5;
  // Adam
  double adam_lr = 1e-3, adam_beta1 = 0.9, adam_beta2 = 0.999, adam_eps = 1e-8;
  int batch = 32;
  int curve_every = 10;  // record the MSE every this many epochs
};

struct TrainResult {
  bool ok = false;              // false: diverged (message says where); the net holds the best
  bool reached_target = false;  // MSE < mse_target
  std::string message;
  int epochs = 0;
  double mse = 0.0;  // of the returned parameters, over the whole dataset
  double seconds = 0.0;
  double seconds_to_target = -1.0;  // wall time when the target was first reached (-1: never)
  std::vector<std::pair<int, double>> curve;  // (epoch, MSE)
};

// called every curve_every epochs; return false to stop
using TrainProgress = std::function<bool(int epoch, double mse)>;

// X: inputs × N (already standardised), Y: outputs × N (standardised targets). The MSE reported
// and compared with the target is mean over samples and outputs of ((ŷ − y) · unit_scale)²,
// i.e. in the units of `unit_scale` (e.g. output std / servo unit → servo units²); training
// minimises exactly that. The net must already be initialised.
TrainResult train_mse(Mlp& net, const Eigen::MatrixXd& X, const Eigen::MatrixXd& Y,
                      const Eigen::VectorXd& unit_scale, const TrainConfig& cfg,
                      const TrainProgress& progress = {});

// the MSE of the net on a dataset, in the same units
double evaluate_mse(const Mlp& net, const Eigen::MatrixXd& X, const Eigen::MatrixXd& Y,
                    const Eigen::VectorXd& unit_scale);

}  // namespace bipedlab
