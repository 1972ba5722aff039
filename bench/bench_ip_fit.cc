// bench_ip_fit: training time of the inverse-prediction network (thesis §5.3: the thesis needed
// about 50 minutes) to the MSE thresholds in servo units² — the thesis's 5 and ours 1 — on a
// recorded dataset, with the arrays fit_inverse_policy trains on (prepare_fit_arrays: horizon,
// noise augmentation, standardisation). Times iRprop+ (full batch) and Adam (mini-batches, a
// small grid of learning rates), the time of a fixed number of epochs, and the peak of an Eigen
// GEMM in the same process; writes the arrays and the initial weights for the reference trainer
// (bench/torch_ip_fit.py), so both train on identical data from identical weights.
//   bench_ip_fit [--dataset FILE | --seed N --runs R --cycles C] [--save-dataset FILE]
//                [--export DIR] [--no-train] [--seconds S] [--lr-grid A,B,..] [--batch B]
//                [--epochs-full E] [--epochs-mini E]
// Progress and figures on stderr, one JSON line on stdout.
#include <Eigen/Core>
#include <algorithm>
#include <chrono>
#include <cstdio>
#include <cstdlib>
#include <cstring>
#include <ctime>
#include <fstream>
#include <iostream>
#include <memory>
#include <nlohmann/json.hpp>
#include <sstream>
#include <string>
#include <vector>

#include "bench/bench_timing.h"
#include "core/config.h"
#include "jobs/embedded_robot.h"
#include "jobs/policy_jobs.h"
#include "learn/mlp_train.h"
#include "net/auth.h"

using namespace bipedlab;
using bench::Clock;
using bench::gemm_gflops;
using bench::since;

namespace {

constexpr double kThresholds[2] = {5.0, 1.0};  // servo units²: the thesis's, ours

// this process's CPU time (s): less sensitive than the wall clock to a loaded machine
double cpu_now() { return double(std::clock()) / CLOCKS_PER_SEC; }

// an NPY v1.0 file of float64: a column-major rows × cols matrix is the C-order array
// (cols, rows), i.e. one sample per row as numpy.load reads it
void write_npy(const std::string& path, const double* data, const std::vector<long long>& shape) {
  std::string dims;
  for (std::size_t i = 0; i < shape.size(); ++i) dims += std::to_string(shape[i]) + ", ";
  if (shape.size() > 1) dims.resize(dims.size() - 2);
  std::string header = "{'descr': '<f8', 'fortran_order': False, 'shape': (" + dims + "), }";
  const std::size_t total = 10 + header.size() + 1;
  header += std::string((64 - total % 64) % 64, ' ') + "\n";
  std::ofstream f(path, std::ios::binary);
  if (!f) throw std::runtime_error("cannot write " + path);
  const unsigned short len = static_cast<unsigned short>(header.size());
  f.write("\x93NUMPY\x01\x00", 8);
  const char le[2] = {char(len & 0xff), char(len >> 8)};
  f.write(le, 2);
  f.write(header.data(), std::streamsize(header.size()));
  long long n = 1;
  for (long long s : shape) n *= s;
  f.write(reinterpret_cast<const char*>(data),
          std::streamsize(n * static_cast<long long>(sizeof(double))));
  if (!f) throw std::runtime_error("cannot write " + path);
}

std::vector<double> parse_list(const std::string& s, const char* what) {
  std::vector<double> v;
  std::stringstream ss(s);
  for (std::string item; std::getline(ss, item, ',');) {
    char* end = nullptr;
    const double x = std::strtod(item.c_str(), &end);
    if (item.empty() || *end != '\0' || !(x > 0))
      throw std::invalid_argument(std::string(what) + ": expected positive numbers, got '" + s +
                                  "'");
    v.push_back(x);
  }
  if (v.empty()) throw std::invalid_argument(std::string(what) + ": empty list");
  return v;
}

// one training run to the lower threshold (or the time limit); the time each threshold was
// first crossed, from the start of train_mse (the initial evaluation included)
nlohmann::json timed_run(const Mlp& init, const FitArrays& a, TrainConfig cfg) {
  Mlp net = init;
  double t_at[2] = {-1.0, -1.0}, c_at[2] = {-1.0, -1.0};
  int e_at[2] = {-1, -1};
  cfg.mse_target = kThresholds[1];
  cfg.curve_every = 1;
  const auto t0 = Clock::now();
  const double c0 = cpu_now();
  const TrainResult r = train_mse(net, a.X, a.Y, a.unit, cfg, [&](int epoch, double mse) {
    for (int k = 0; k < 2; ++k)
      if (t_at[k] < 0 && mse < kThresholds[k]) {
        t_at[k] = since(t0);
        c_at[k] = cpu_now() - c0;
        e_at[k] = epoch;
      }
    return true;
  });
  const double total = since(t0), cpu = cpu_now() - c0;
  // iRprop+ stops on the loss of the current parameters before reporting it
  if (r.reached_target && t_at[1] < 0) {
    t_at[1] = total;
    c_at[1] = cpu;
    e_at[1] = r.epochs;
  }
  if (r.reached_target && t_at[0] < 0) {
    t_at[0] = t_at[1];
    c_at[0] = c_at[1];
    e_at[0] = e_at[1];
  }
  nlohmann::json j = {{"method", cfg.method},
                      {"ok", r.ok},
                      {"mse", r.mse},
                      {"epochs", r.epochs},
                      {"seconds", total},
                      {"cpu_seconds", cpu},
                      {"cpu_seconds_to_5", c_at[0]},
                      {"cpu_seconds_to_1", c_at[1]},
                      {"seconds_to_5", t_at[0]},
                      {"seconds_to_1", t_at[1]},
                      {"epochs_to_5", e_at[0]},
                      {"epochs_to_1", e_at[1]}};
  if (cfg.method == "adam") {
    j["lr"] = cfg.adam_lr;
    j["batch"] = cfg.batch;
  }
  if (!r.ok) j["error"] = r.message;
  return j;
}

// the wall time of exactly `epochs` epochs (no target), per epoch
std::pair<double, double> seconds_per_epoch(const Mlp& init, const FitArrays& a, TrainConfig cfg,
                                            int epochs) {
  Mlp net = init;
  cfg.mse_target = 0.0;
  cfg.max_epochs = epochs;
  cfg.max_seconds = 1e9;
  cfg.curve_every = epochs;
  const auto t0 = Clock::now();
  const double c0 = cpu_now();
  train_mse(net, a.X, a.Y, a.unit, cfg);
  return {since(t0) / epochs, (cpu_now() - c0) / epochs};
}

std::string fmt_s(double s) {
  if (s < 0) return "   never";
  char b[32];
  std::snprintf(b, sizeof b, "%7.2fs", s);
  return b;
}

int run(int argc, char** argv) {
  std::string dataset_path, save_path, export_dir;
  std::uint64_t seed = 1;
  RecordConfig rc;
  double seconds = 120.0;
  std::vector<double> lr_grid = {1e-3, 3e-3, 1e-2};
  int batch = 32, epochs_full = 200, epochs_mini = 5;
  bool train = true;
  for (int i = 1; i < argc; ++i) {
    const std::string a = argv[i];
    auto value = [&]() -> std::string {
      if (i + 1 >= argc) throw std::invalid_argument(a + ": expected a value");
      return argv[++i];
    };
    auto number = [&](double lo, double hi) {
      const std::string v = value();
      char* end = nullptr;
      const double x = std::strtod(v.c_str(), &end);
      if (v.empty() || *end != '\0' || !(x >= lo && x <= hi))
        throw std::invalid_argument(a + ": expected a number in [" + std::to_string(lo) + ", " +
                                    std::to_string(hi) + "], got '" + v + "'");
      return x;
    };
    if (a == "--dataset") {
      dataset_path = value();
    } else if (a == "--save-dataset") {
      save_path = value();
    } else if (a == "--export") {
      export_dir = value();
    } else if (a == "--no-train") {
      train = false;
    } else if (a == "--seed") {
      seed = std::uint64_t(number(0, 1e15));
    } else if (a == "--runs") {
      rc.runs = int(number(1, 100));
    } else if (a == "--cycles") {
      rc.cycles = number(1, 50);
    } else if (a == "--seconds") {
      seconds = number(0.1, 86400);
    } else if (a == "--lr-grid") {
      lr_grid = parse_list(value(), "--lr-grid");
    } else if (a == "--batch") {
      batch = int(number(1, 1e7));
    } else if (a == "--epochs-full") {
      epochs_full = int(number(1, 1e7));
    } else if (a == "--epochs-mini") {
      epochs_mini = int(number(1, 1e7));
    } else {
      throw std::invalid_argument("unknown argument '" + a +
                                  "' (usage: bench_ip_fit [--dataset FILE | --seed N --runs R "
                                  "--cycles C] [--save-dataset FILE] [--export DIR] [--no-train] "
                                  "[--seconds S] [--lr-grid A,B] [--batch B] [--epochs-full E] "
                                  "[--epochs-mini E])");
    }
  }

  const RobotDescription robot = RobotDescription::load(RobotDescription::default_path());
  InverseDataset data;
  const auto t_rec = Clock::now();
  if (!dataset_path.empty()) {
    data = InverseDataset::load(dataset_path);  // ConfigError: exit 2
  } else {
    const std::string key = "bench-ip-fit-key-0123456789abcdef";
    EmbeddedRobot sim(key, true, seed);
    net::ClientOptions o;
    o.key = key;
    o.port = sim.port();
    std::unique_ptr<ControlLink> link = connect_link(o, true);
    const Gait gait = Gait::load(Gait::default_path(), robot);
    rc.seed = seed;
    std::cerr << "bench_ip_fit: recording " << rc.runs << " run(s) of " << rc.cycles
              << " cycles of the initial gait (embedded sim, seed " << seed << ")" << std::endl;
    RecordResult rr = record_gait(*link, robot, gait, rc);
    if (!rr.ok) {
      std::cerr << "bench_ip_fit: " << rr.error << std::endl;
      return 1;
    }
    data = std::move(rr.data);
  }
  const double record_s = since(t_rec);
  if (!save_path.empty()) data.save(save_path, robot);

  FitConfig fc;  // the product's preparation: horizon 3, 4 noisy copies of 0.1 std
  fc.train.seed = seed;
  const FitArrays a = prepare_fit_arrays(data, fc);
  if (!a.ok) {
    std::cerr << "bench_ip_fit: " << a.error << std::endl;
    return 2;
  }
  Mlp init({state_dim(data.state), fc.hidden, kNumJoints}, Activation::kSigmoid);
  init.init(fc.train.seed);  // as fit_inverse_policy does

  nlohmann::json out;
  out["bench"] = "ip_fit";
  out["dataset"] = dataset_path.empty() ? "recorded" : dataset_path;
  out["dataset_samples"] = data.size();
  out["train_samples"] = a.X.cols();
  out["sizes"] = init.sizes();
  out["params"] = init.num_params();
  out["seed"] = seed;
  out["horizon_steps"] = fc.horizon;
  out["augment"] = fc.augment;
  out["augment_noise"] = fc.noise;
  out["thresholds_servo_units2"] = {kThresholds[0], kThresholds[1]};
  out["initial_mse"] = evaluate_mse(init, a.X, a.Y, a.unit);
  out["threads"] = Eigen::nbThreads();
  if (dataset_path.empty()) out["record_seconds"] = record_s;
  std::cerr << "bench_ip_fit: " << data.size() << " samples → " << a.X.cols()
            << " training columns (horizon " << fc.horizon << ", ×" << fc.augment + 1
            << " with noise " << fc.noise << "), sizes " << init.sizes()[0] << "-" << fc.hidden
            << "-" << kNumJoints << ", " << init.num_params() << " parameters, initial MSE "
            << out["initial_mse"].get<double>() << " servo units²" << std::endl;

  if (!export_dir.empty()) {
    write_npy(export_dir + "/X.npy", a.X.data(), {a.X.cols(), a.X.rows()});
    write_npy(export_dir + "/Y.npy", a.Y.data(), {a.Y.cols(), a.Y.rows()});
    write_npy(export_dir + "/unit.npy", a.unit.data(), {a.unit.size()});
    write_npy(export_dir + "/params0.npy", init.params().data(), {init.num_params()});
    nlohmann::json meta = {
        {"format", "bipedlab-ip-fit-arrays"},
        {"version", 1},
        {"sizes", init.sizes()},
        {"hidden", "sigmoid"},
        {"params_layout", "per layer: weights (out × in, column-major), then biases (out)"},
        {"mse", "mean over samples and outputs of ((yhat - y) * unit)^2"},
        {"thresholds_servo_units2", {kThresholds[0], kThresholds[1]}},
        {"initial_mse", out["initial_mse"]},
        {"seed", seed},
        {"threads", Eigen::nbThreads()}};
    write_file_atomic(export_dir + "/meta.json", meta.dump(2) + "\n");
    std::cerr << "bench_ip_fit: wrote the training arrays to " << export_dir << std::endl;
  }

  if (train) {
    out["eigen_gemm_512_gflops"] = gemm_gflops(512, 1.0);
    // time to the thresholds
    TrainConfig base = fc.train;
    base.max_seconds = seconds;
    base.max_epochs = 100000000;
    nlohmann::json runs = nlohmann::json::array();
    {
      TrainConfig c = base;
      c.method = "rprop";
      runs.push_back(timed_run(init, a, c));
    }
    for (double lr : lr_grid) {
      TrainConfig c = base;
      c.method = "adam";
      c.adam_lr = lr;
      c.batch = batch;
      runs.push_back(timed_run(init, a, c));
    }
    for (const auto& r : runs) {
      std::cerr << "  ours " << r["method"].get<std::string>();
      if (r.contains("lr")) std::cerr << " lr " << r["lr"].get<double>();
      std::cerr << ": MSE<5 " << fmt_s(r["seconds_to_5"]) << " (epoch " << r["epochs_to_5"]
                << "), MSE<1 " << fmt_s(r["seconds_to_1"]) << " (epoch " << r["epochs_to_1"]
                << "), final MSE " << r["mse"].get<double>() << std::endl;
    }
    out["runs"] = runs;
    // a fixed number of epochs: the cost of one epoch, whatever the convergence
    TrainConfig c = base;
    c.method = "rprop";
    const auto [full, full_cpu] = seconds_per_epoch(init, a, c, epochs_full);
    c.method = "adam";
    c.batch = batch;
    const auto [mini, mini_cpu] = seconds_per_epoch(init, a, c, epochs_mini);
    out["epoch_seconds"] = {{"rprop_full_batch", full}, {"adam_minibatch", mini}};
    out["epoch_cpu_seconds"] = {{"rprop_full_batch", full_cpu}, {"adam_minibatch", mini_cpu}};
    out["epochs_timed"] = {{"full", epochs_full}, {"mini", epochs_mini}};
    // FLOPs of a full-batch epoch: forward + backward (dW of both layers, the hidden delta)
    const double n = double(a.X.cols()), in = init.sizes()[0], h = fc.hidden, o = kNumJoints;
    const double flops = n * (2 * (in * h + h * o) + 2 * (in * h + h * o) + 2 * h * o);
    out["full_batch_gflops"] = flops / full * 1e-9;
    out["full_batch_gflops_cpu"] = flops / full_cpu * 1e-9;
    std::cerr << "  ours per epoch: iRprop+ full batch " << full * 1e3 << " ms ("
              << flops / full * 1e-9 << " GFLOP/s; Eigen GEMM 512 peak "
              << out["eigen_gemm_512_gflops"].get<double>() << " GFLOP/s), Adam batch " << batch
              << " " << mini * 1e3 << " ms" << std::endl;
  }
  std::cout << out.dump() << std::endl;
  return 0;
}

}  // namespace

int main(int argc, char** argv) {
  try {
    return run(argc, argv);
  } catch (const ConfigError& e) {
    std::cerr << "bench_ip_fit: " << e.what() << std::endl;
    return 2;
  } catch (const std::invalid_argument& e) {
    std::cerr << "bench_ip_fit: " << e.what() << std::endl;
    return 2;
  } catch (const std::exception& e) {
    std::cerr << "bench_ip_fit: " << e.what() << std::endl;
    return 1;
  }
}
