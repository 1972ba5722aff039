// bench_acer: replay steps per second of the optimisation thread at the thesis's sizes (state 47,
// action 8, N_A 240, N_C 480, λ 0.8, N = 10^4) for each step-size method, against the machine's
// peak from an Eigen GEMM in the same process; then the replay steps/s of each MLP kernel path
// (learn/mlp_kernel.h) side by side, as ratios to the baseline path. Prints one JSON object.
//   bench_acer [--seconds S]   (per measurement, default 2)
#include <Eigen/Core>
#include <algorithm>
#include <chrono>
#include <cmath>
#include <cstdio>
#include <cstring>
#include <nlohmann/json.hpp>
#include <random>
#include <string>

#include "bench/bench_timing.h"
#include "learn/acer.h"
#include "learn/adam_kernel.h"
#include "learn/experience_replay.h"
#include "learn/mlp_kernel.h"
#include "learn/rl_learner.h"
#include "learn/rl_policy.h"
#include "learn/step_size.h"

using namespace bipedlab;
using bench::Clock;
using bench::gemm_gflops;
using bench::since;

namespace {

// FLOPs of one forward pass of sizes {in, h, out} on B columns, and of one column's backward
double forward_flops(int in, int h, int out, double B) {
  return 2.0 * (double(in) * h + double(h) * out) * B;
}
double backward_flops(int in, int h, int out) {
  // dW = d·aᵀ for both layers, plus the hidden layer's back-propagated delta
  return 2.0 * (double(in) * h + double(h) * out) + 2.0 * double(h) * out;
}

struct ReplayRate {
  double steps_per_s = 0.0;
  double window = 0.0;  // the mean window length L
};

// replay steps per second of Acer::step with the named step-size method for `seconds`
ReplayRate replay_rate(const char* method, const GaussianActor& actor, const Critic& critic,
                       const ReplayBuffer& db, std::mt19937_64& rng, double seconds) {
  StepSizeConfig c;
  c.method = method;
  c.rate = 1e-6;
  auto as = make_step_size(c), cs = make_step_size(c);
  Acer acer;
  GaussianActor a = actor;
  Critic v = critic;
  long long steps = 0, window_sum = 0;
  const auto t0 = Clock::now();
  double el = 0.0;
  while ((el = since(t0)) < seconds) {
    for (int k = 0; k < 100; ++k) {
      window_sum += acer.step(a, v, db, rng, *as, *cs).length;
      ++steps;
    }
  }
  return {double(steps) / el, double(window_sum) / double(steps)};
}

// the best of timed runs of the path's layer_product on 512 rows × 64 deep × 512 columns, in
// GFLOP/s: the peak of the dense kernel the layers use, on that path's vector unit
double kernel_peak_gflops(double seconds) {
  const int m = 512, k = 64, n = 512;
  const Eigen::MatrixXd W = Eigen::MatrixXd::Random(m, k), X = Eigen::MatrixXd::Random(k, n);
  Eigen::MatrixXd Z(m, n);
  double best = 0.0;
  const auto t0 = Clock::now();
  while (since(t0) < seconds) {
    const auto t = Clock::now();
    layer_product(W.data(), m, k, X.data(), n, Z.data());
    best = std::max(best, 2.0 * double(m) * k * n / since(t) * 1e-9);
  }
  return best;
}

// per kernel path (learn/mlp_kernel.h) in this process: replay steps/s with a constant step and
// with Adam, their ratio to the baseline path's, the path's dense-kernel peak and the constant
// step's GFLOP/s (flops_of(mean window) per step) as a ratio to that peak
template <typename FlopsOf>
nlohmann::json kernel_paths(const GaussianActor& actor, const Critic& critic,
                            const ReplayBuffer& db, std::mt19937_64& rng, double seconds,
                            FlopsOf flops_of) {
  const std::string chosen = mlp_kernel_path();
  nlohmann::json out = nlohmann::json::object();
  double base_constant = 0.0, base_adam = 0.0;
  for (const char* path : {"baseline", "avx2", "avx512f"}) {
    if (!set_mlp_kernel_path(path)) continue;
    const ReplayRate constant = replay_rate("constant", actor, critic, db, rng, seconds);
    const double adam = replay_rate("adam", actor, critic, db, rng, seconds).steps_per_s;
    if (std::strcmp(path, "baseline") == 0) base_constant = constant.steps_per_s, base_adam = adam;
    const double peak = kernel_peak_gflops(seconds / 2);
    const double gflops = constant.steps_per_s * flops_of(constant.window) * 1e-9;
    out[path] = {{"constant_replay_steps_per_s", constant.steps_per_s},
                 {"adam_replay_steps_per_s", adam},
                 {"constant_ratio_to_baseline", constant.steps_per_s / base_constant},
                 {"adam_ratio_to_baseline", adam / base_adam},
                 {"kernel_peak_gflops", peak},
                 {"constant_ratio_to_kernel_peak", gflops / peak}};
  }
  set_mlp_kernel_path(chosen.c_str());
  out["chosen"] = chosen;
  return out;
}
}  // namespace

int main(int argc, char** argv) {
  double seconds = 2.0;
  for (int i = 1; i < argc; ++i) {
    if (std::strcmp(argv[i], "--seconds") == 0 && i + 1 < argc) {
      seconds = std::atof(argv[++i]);
    } else {
      std::fprintf(stderr, "bench_acer: unknown argument '%s' (usage: bench_acer [--seconds S])\n",
                   argv[i]);
      return 2;
    }
  }
  const int S = 47, A = 8, NA = 240, NC = 480, N = 10000;
  std::mt19937_64 rng(1);
  std::normal_distribution<double> n01;
  const Standardizer sc = Standardizer::identity(S);
  GaussianActor actor(S, NA, Eigen::VectorXd::Constant(A, -0.5), Eigen::VectorXd::Constant(A, 0.5),
                      Eigen::VectorXd::Constant(A, 0.05), sc);
  actor.init(1, 0.01);
  Critic critic(S, NC, sc);
  critic.init(2);
  // a full database of 20 s episodes (2000 samples, time limit)
  ReplayBuffer db(N, S, A);
  Eigen::VectorXd x = Eigen::VectorXd::NullaryExpr(S, [&] { return n01(rng); });
  for (int t = 0; t < N; ++t) {
    Transition tr;
    tr.x = x;
    const auto s = actor.sample(x, rng);
    tr.u = s.u;
    tr.log_density = s.log_density;
    tr.r = n01(rng);
    tr.x_next = x + 0.1 * Eigen::VectorXd::NullaryExpr(S, [&] { return n01(rng); });
    tr.time_limit = t % 2000 == 1999;
    x = tr.x_next;
    db.add(tr);
  }

  const double peak = gemm_gflops(512, seconds);
  nlohmann::json out;
  out["sizes"] = {{"state", S},          {"action", A},   {"actor_hidden", NA},
                  {"critic_hidden", NC}, {"lambda", 0.8}, {"database", N}};
  out["eigen_gemm_512_gflops"] = peak;
  // FLOPs of a step of mean window L: forward, actor on L columns and critic on L + 1;
  // backward, one column each
  const auto flops_of = [&](double L) {
    return forward_flops(S, NA, A, L) + forward_flops(S, NC, 1, L + 1) + backward_flops(S, NA, A) +
           backward_flops(S, NC, 1);
  };
  for (const char* method : {"constant", "adam", "fixed_point"}) {
    const ReplayRate r = replay_rate(method, actor, critic, db, rng, seconds);
    // the fixed-point estimator repeats the passes at the window's start parameters
    double flops = flops_of(r.window);
    if (std::strcmp(method, "fixed_point") == 0) flops *= 2.0;
    const double gflops = r.steps_per_s * flops * 1e-9;
    out[method] = {{"replay_steps_per_s", r.steps_per_s},
                   {"mean_window", r.window},
                   {"mflop_per_step", flops * 1e-6},
                   {"gflops", gflops},
                   {"ratio_to_gemm_peak", gflops / peak}};
  }
  out["mlp_kernel_paths"] = kernel_paths(actor, critic, db, rng, seconds, flops_of);
  // the Learner's optimisation thread (fixed point, the default), control thread registering
  {
    LearnerConfig cfg;
    cfg.ramp = 1e9;
    cfg.cap = 1e9;  // always pending: measure the thread's own rate
    cfg.max_backlog = 1e12;
    Learner l(cfg, sc);
    for (int t = 0; t < 2000; ++t) l.register_sample(db.at(t));
    l.start();
    const long long s0 = l.stats().replay_steps;
    const auto t0 = Clock::now();
    std::this_thread::sleep_for(std::chrono::duration<double>(seconds));
    const long long s1 = l.stats().replay_steps;
    const double el = since(t0);
    l.stop();
    out["learner_thread_fixed_point_replay_steps_per_s"] = double(s1 - s0) / el;
    out["learner_thread_steps_per_control_step_at_100hz"] = double(s1 - s0) / el / 100.0;
  }
  // the walk45 configs' learner (state 48 with the heading, a linear actor, critic 480, Adam for
  // both), lockstep: run_pending in this thread, as the experiment's learn stage
  {
    const int S2 = 48;
    LearnerConfig cfg;
    cfg.state_dim = S2;
    cfg.actor_hidden = 0;
    cfg.a_min = Eigen::VectorXd::Constant(A, -0.09);
    cfg.a_max = Eigen::VectorXd::Constant(A, 0.09);
    cfg.sigma = Eigen::VectorXd::Constant(A, 0.017);
    cfg.acer.gamma = 0.9;
    cfg.ramp = 1e9;
    cfg.cap = 1e9;
    cfg.actor_step.method = cfg.critic_step.method = "adam";
    cfg.actor_step.rate = 3e-4;
    cfg.critic_step.rate = 1e-4;
    Learner l(cfg, Standardizer::identity(S2));
    Eigen::VectorXd y = Eigen::VectorXd::NullaryExpr(S2, [&] { return n01(rng); });
    for (int t = 0; t < N; ++t) {
      const Learner::Action a = l.act(y);
      const Eigen::VectorXd yn =
          0.9 * y + 0.3 * Eigen::VectorXd::NullaryExpr(S2, [&] { return n01(rng); });
      l.register_sample({y, a.u, a.log_density, n01(rng), yn, false, t % 200 == 199});
      y = yn;
    }
    long long steps = 0;
    const auto t0 = Clock::now();
    double el = 0.0;
    while ((el = since(t0)) < seconds) steps += l.run_pending(200);
    out["walk45_lockstep_adam_replay_steps_per_s"] = double(steps) / el;
  }
  // Adam's update of the walk45 critic's 24 001 parameters: the kernel against the Eigen
  // expression it replaced (SSE2), side by side in this process
  {
    const Eigen::Index n = 48 * 480 + 480 + 480 + 1;
    const Eigen::VectorXd g = Eigen::VectorXd::NullaryExpr(n, [&] { return n01(rng); });
    auto time_it = [&](bool kernel) {
      Eigen::VectorXd p = Eigen::VectorXd::Zero(n), m = p, v = p;
      long long t = 0;
      const auto t0 = Clock::now();
      double el = 0.0;
      while ((el = since(t0)) < seconds / 2) {
        for (int k = 0; k < 100; ++k) {
          ++t;
          const double c1 = 1.0 - std::pow(0.9, double(t)), c2 = 1.0 - std::pow(0.999, double(t));
          if (kernel) {
            adam_update(p.data(), m.data(), v.data(), g.data(), std::size_t(n),
                        {0.9, 0.999, 1e-4, c1, c2, 1e-8});
          } else {
            m = 0.9 * m + (1.0 - 0.9) * g;
            v = 0.999 * v + (1.0 - 0.999) * g.cwiseAbs2();
            p.array() -= 1e-4 * (m.array() / c1) / ((v.array() / c2).sqrt() + 1e-8);
          }
        }
      }
      return el / double(t) * 1e6;
    };
    const double expr_us = time_it(false), kernel_us = time_it(true);
    out["adam_update_us"] = {{"eigen_expression", expr_us},
                             {"kernel", kernel_us},
                             {"speedup", expr_us / kernel_us},
                             {"params", n}};
  }
  out["adam_kernel"] = adam_kernel_path();
  std::printf("%s\n", out.dump(2).c_str());
  return 0;
}
