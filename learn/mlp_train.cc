#include "learn/mlp_train.h"

#include <algorithm>
#include <chrono>
#include <cmath>
#include <numeric>
#include <random>

namespace bipedlab {

namespace {
using WallClock = std::chrono::steady_clock;

double seconds_since(WallClock::time_point t0) {
  return std::chrono::duration<double>(WallClock::now() - t0).count();
}

// loss = mean over samples and outputs of (w ⊙ (ŷ − y))², its gradient added to grad
double loss_and_gradient(const Mlp& net, Mlp::Workspace& ws, const Eigen::MatrixXd& X,
                         const Eigen::MatrixXd& Y, const Eigen::VectorXd& w2,
                         Eigen::VectorXd& grad) {
  const Eigen::MatrixXd& out = net.forward(X, ws);
  const double n = double(X.cols()) * double(Y.rows());
  Eigen::MatrixXd e = out - Y;
  const double loss = (e.array().square().colwise() * w2.array()).sum() / n;
  e = (e.array().colwise() * (2.0 / n * w2.array())).matrix();
  grad.setZero();
  net.backward(ws, e, grad);
  return loss;
}
}  // namespace

double evaluate_mse(const Mlp& net, const Eigen::MatrixXd& X, const Eigen::MatrixXd& Y,
                    const Eigen::VectorXd& unit_scale) {
  Mlp::Workspace ws;
  const Eigen::MatrixXd& out = net.forward(X, ws);
  const Eigen::ArrayXd w2 = unit_scale.array().square();
  return ((out - Y).array().square().colwise() * w2).sum() / (double(X.cols()) * double(Y.rows()));
}

TrainResult train_mse(Mlp& net, const Eigen::MatrixXd& X, const Eigen::MatrixXd& Y,
                      const Eigen::VectorXd& unit_scale, const TrainConfig& cfg,
                      const TrainProgress& progress) {
  TrainResult r;
  const auto t0 = WallClock::now();
  const Eigen::VectorXd w2 = unit_scale.array().square().matrix();
  const Eigen::Index P = net.num_params();
  Eigen::VectorXd grad(P), best = net.params();
  double best_mse = evaluate_mse(net, X, Y, unit_scale);
  if (!std::isfinite(best_mse)) {
    r.message = "the initial network's MSE is not finite (bad data?)";
    return r;
  }
  Mlp::Workspace ws;
  auto finish = [&](int epoch) {
    net.params() = best;
    r.epochs = epoch;
    r.mse = best_mse;
    r.seconds = seconds_since(t0);
    r.reached_target = best_mse < cfg.mse_target;
    return r;
  };
  auto record = [&](int epoch, double mse) {
    if (mse < best_mse) {
      best_mse = mse;
      best = net.params();
    }
    if (best_mse < cfg.mse_target && r.seconds_to_target < 0)
      r.seconds_to_target = seconds_since(t0);
    if (epoch % std::max(cfg.curve_every, 1) == 0) {
      r.curve.emplace_back(epoch, mse);
      if (progress && !progress(epoch, mse)) return false;
    }
    return true;
  };
  r.curve.emplace_back(0, best_mse);
  r.ok = true;

  if (cfg.method == "rprop") {
    // iRprop+: Δ_i grows by η+ while the gradient's sign holds, shrinks by η− when it flips;
    // on a flip after an error increase the previous step is taken back
    Eigen::VectorXd step = Eigen::VectorXd::Constant(P, cfg.rprop_step0);
    Eigen::VectorXd prev_grad = Eigen::VectorXd::Zero(P), prev_dw = Eigen::VectorXd::Zero(P);
    double prev_loss = best_mse;
    for (int epoch = 1; epoch <= cfg.max_epochs; ++epoch) {
      const double loss = loss_and_gradient(net, ws, X, Y, w2, grad);
      if (!std::isfinite(loss) || !grad.allFinite()) {
        r.ok = false;
        r.message = "training diverged: the MSE is not finite at epoch " + std::to_string(epoch);
        return finish(epoch);
      }
      // `loss` is the error of the current parameters (those of the previous update)
      if (!record(epoch - 1, loss)) return finish(epoch - 1);
      if (loss < cfg.mse_target || seconds_since(t0) > cfg.max_seconds) return finish(epoch - 1);
      Eigen::VectorXd& w = net.params();
      for (Eigen::Index i = 0; i < P; ++i) {
        const double s = prev_grad[i] * grad[i];
        if (s > 0) {
          step[i] = std::min(step[i] * cfg.rprop_eta_plus, cfg.rprop_step_max);
          prev_dw[i] = -(grad[i] > 0 ? step[i] : -step[i]);
          w[i] += prev_dw[i];
          prev_grad[i] = grad[i];
        } else if (s < 0) {
          step[i] = std::max(step[i] * cfg.rprop_eta_minus, cfg.rprop_step_min);
          if (loss > prev_loss) w[i] -= prev_dw[i];  // weight backtracking (the "+")
          prev_dw[i] = 0.0;
          prev_grad[i] = 0.0;
        } else {
          prev_dw[i] = grad[i] > 0 ? -step[i] : (grad[i] < 0 ? step[i] : 0.0);
          w[i] += prev_dw[i];
          prev_grad[i] = grad[i];
        }
      }
      prev_loss = loss;
    }
    const double last = evaluate_mse(net, X, Y, unit_scale);
    if (std::isfinite(last)) record(cfg.max_epochs, last);
    r.message = "stopped at the epoch limit";
    return finish(cfg.max_epochs);
  }

  if (cfg.method == "adam") {
    std::mt19937_64 rng(cfg.seed);
    const Eigen::Index N = X.cols();
    std::vector<Eigen::Index> order(static_cast<std::size_t>(N));
    std::iota(order.begin(), order.end(), Eigen::Index(0));
    Eigen::VectorXd m = Eigen::VectorXd::Zero(P), v = Eigen::VectorXd::Zero(P);
    const Eigen::Index B = std::max<Eigen::Index>(1, std::min<Eigen::Index>(cfg.batch, N));
    Eigen::MatrixXd xb(X.rows(), B), yb(Y.rows(), B);
    long long t = 0;
    for (int epoch = 1; epoch <= cfg.max_epochs; ++epoch) {
      std::shuffle(order.begin(), order.end(), rng);
      for (Eigen::Index s = 0; s + B <= N; s += B) {
        for (Eigen::Index k = 0; k < B; ++k) {
          xb.col(k) = X.col(order[std::size_t(s + k)]);
          yb.col(k) = Y.col(order[std::size_t(s + k)]);
        }
        loss_and_gradient(net, ws, xb, yb, w2, grad);
        ++t;
        m = cfg.adam_beta1 * m + (1 - cfg.adam_beta1) * grad;
        v = cfg.adam_beta2 * v + (1 - cfg.adam_beta2) * grad.cwiseProduct(grad);
        const double c1 = 1 - std::pow(cfg.adam_beta1, double(t));
        const double c2 = 1 - std::pow(cfg.adam_beta2, double(t));
        net.params().array() -=
            cfg.adam_lr * (m.array() / c1) / ((v.array() / c2).sqrt() + cfg.adam_eps);
      }
      const double loss = evaluate_mse(net, X, Y, unit_scale);
      if (!std::isfinite(loss)) {
        r.ok = false;
        r.message = "training diverged: the MSE is not finite at epoch " + std::to_string(epoch);
        return finish(epoch);
      }
      if (!record(epoch, loss)) return finish(epoch);
      if (loss < cfg.mse_target || seconds_since(t0) > cfg.max_seconds) return finish(epoch);
    }
    r.message = "stopped at the epoch limit";
    return finish(cfg.max_epochs);
  }
  r.ok = false;
  r.message = "unknown training method '" + cfg.method + "' (expected rprop or adam)";
  return r;
}

}  // namespace bipedlab
