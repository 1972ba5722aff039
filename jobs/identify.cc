#include "jobs/identify.h"

#include <Eigen/Eigenvalues>
#include <algorithm>
#include <atomic>
#include <cmath>
#include <limits>
#include <stdexcept>
#include <thread>

#include "core/backend.h"
#include "core/cmaes.h"
#include "jobs/stoppable_link.h"

namespace bipedlab {

namespace {

constexpr double kInf = std::numeric_limits<double>::infinity();
constexpr double kLagGrid = kControlPeriod;  // the present speed's lag is a whole number of ticks
// the cost rise that bounds a parameter's half-width (docs/identify.md, "Determinacy")
constexpr double kCostRise = 0.1;

// the fit's problem: the continuous (or integer) parameters CMA-ES searches, and the lag
struct Problem {
  const IdentifyLog& log;
  sim::SimConfig base;  // the model's config (model_config), the start values in it
  const RobotDescription& robot;
  std::shared_ptr<const sim::RobotModel> model;
  std::vector<IdentParam> searched;  // every parameter but speed_lag_s
  bool fit_lag = false;
  int fixed_lag = 0;

  sim::SimConfig config(const Eigen::VectorXd& x) const {
    sim::SimConfig c = base;
    for (std::size_t i = 0; i < searched.size(); ++i)
      set_param(c, searched[i], x[static_cast<Eigen::Index>(i)]);
    return c;
  }
  // the residuals at x with the lag given (≥ 0) or fitted (< 0); a failed replay is infinite
  Residuals eval(const Eigen::VectorXd& x, int lag, std::vector<RawState>* frames = nullptr) const {
    SimRun run = replay_commands(log, config(x), robot, model);
    Residuals r;
    if (!run.error.empty() || run.frames.size() < log.routine_end) {
      r.cost = kInf;
      return r;
    }
    r = residuals(log, run.frames, robot, lag);
    if (frames) *frames = std::move(run.frames);
    return r;
  }
};

// f(0..n-1) on `threads` threads
std::vector<double> parallel(const std::function<double(std::size_t)>& f, std::size_t n,
                             int threads) {
  std::vector<double> out(n);
  std::atomic<std::size_t> next{0};
  auto work = [&] {
    for (std::size_t i = next++; i < n; i = next++) out[i] = f(i);
  };
  std::vector<std::thread> pool;
  for (int t = 1; t < std::min<int>(threads, static_cast<int>(n)); ++t) pool.emplace_back(work);
  work();
  for (std::thread& t : pool) t.join();
  return out;
}

// the cost's Gauss-Newton curvature A (half its Hessian) from the residuals' sensitivities J at
// a point (one matrix per signal, rows samples, columns parameters): the cost is the mean over
// the G signals of log(mean square), so A = Σ_g J_gᵀJ_g / (G n_g MS_g). The touch and the
// accelerometer are left out: their residuals jump with the contacts' details (a touch flips a
// cycle early, an impact peak moves), so their differences are not smooth sensitivities and
// would make the parameters look better separated than they are
Eigen::MatrixXd curvature(const std::vector<Eigen::MatrixXd>& J, const Residuals& at) {
  const Eigen::Index p = J[0].cols();
  Eigen::MatrixXd A = Eigen::MatrixXd::Zero(p, p);
  for (std::size_t g = 0; g < static_cast<std::size_t>(kSignals); ++g) {
    if (g == kTouch || g == kAccel) continue;
    const auto& r = at.r[g];
    if (r.empty() || J[g].rows() == 0) continue;
    const double n = static_cast<double>(r.size());
    double ms = 0.0;
    for (double v : r) ms += v * v / n;
    A += J[g].transpose() * J[g] / (kSignals * n * std::max(ms, 1e-4));
  }
  return A;
}

// A's inverse, directions A does not see (eigenvalues below 1e-10 of the largest) infinite
Eigen::MatrixXd inverse_curvature(const Eigen::MatrixXd& A) {
  const Eigen::Index p = A.rows();
  Eigen::SelfAdjointEigenSolver<Eigen::MatrixXd> es(A);
  const Eigen::VectorXd lam = es.eigenvalues();
  const Eigen::MatrixXd V = es.eigenvectors();
  Eigen::VectorXd inv = Eigen::VectorXd::Zero(p);
  for (Eigen::Index i = 0; i < p; ++i)
    if (lam[i] > 1e-10 * std::max(lam.maxCoeff(), 1e-300)) inv[i] = 1.0 / lam[i];
  Eigen::MatrixXd out = V * inv.asDiagonal() * V.transpose();
  for (Eigen::Index i = 0; i < p; ++i)
    if (inv[i] == 0.0)
      for (Eigen::Index k = 0; k < p; ++k)
        if (std::fabs(V(k, i)) > 1e-3) out(k, k) = kInf;
  return out;
}

// central differences of the residuals at x, one column per searched parameter, per signal
std::vector<Eigen::MatrixXd> sensitivities(const Problem& pb, const Eigen::VectorXd& x, int lag,
                                           int threads) {
  const std::size_t p = pb.searched.size();
  std::vector<Residuals> side(2 * p);
  std::vector<double> h(p);
  std::vector<Eigen::VectorXd> pts(2 * p, x);
  for (std::size_t i = 0; i < p; ++i) {
    const IdentParam& q = pb.searched[i];
    const auto k = static_cast<Eigen::Index>(i);
    pts[2 * i][k] = std::min(q.hi, x[k] + q.fd_step);
    pts[2 * i + 1][k] = std::max(q.lo, x[k] - q.fd_step);
    if (q.integer)
      pts[2 * i][k] = std::round(pts[2 * i][k]), pts[2 * i + 1][k] = std::round(pts[2 * i + 1][k]);
    h[i] = pts[2 * i][k] - pts[2 * i + 1][k];
  }
  parallel(
      [&](std::size_t j) {
        side[j] = pb.eval(pts[j], lag);
        return 0.0;
      },
      2 * p, threads);
  std::vector<Eigen::MatrixXd> J(kSignals);
  for (std::size_t g = 0; g < static_cast<std::size_t>(kSignals); ++g) {
    const std::size_t n = side[0].r[g].size();
    J[g] = Eigen::MatrixXd::Zero(static_cast<Eigen::Index>(n), static_cast<Eigen::Index>(p));
    for (std::size_t i = 0; i < p; ++i) {
      if (!std::isfinite(side[2 * i].cost) || !std::isfinite(side[2 * i + 1].cost)) continue;
      for (std::size_t s = 0; s < n && s < side[2 * i + 1].r[g].size(); ++s)
        J[g](static_cast<Eigen::Index>(s), static_cast<Eigen::Index>(i)) =
            (side[2 * i].r[g][s] - side[2 * i + 1].r[g][s]) / h[i];
    }
  }
  return J;
}

// the lag's determinacy: its profile (the speed residual at the neighbouring lags) must rise
bool lag_determined(const Problem& pb, const Eigen::VectorXd& x, const Residuals& at) {
  const int k = at.lag_cycles;
  const double best = at.rms[kSpeed];
  for (int d : {-1, 1}) {
    if (k + d < 0) continue;
    if (pb.eval(x, k + d).rms[kSpeed] < 1.05 * best) return false;
  }
  return true;
}

std::string progress_line(const Problem& pb, const CmaesProgress& g) {
  std::string s = "identify: generation " + std::to_string(g.generation) + ", " +
                  std::to_string(g.evaluations) + " simulations, best cost " +
                  std::to_string(g.best_f);
  for (std::size_t i = 0; i < pb.searched.size() && g.best.size(); ++i)
    s += std::string(i ? ", " : " (") + pb.searched[i].name + " " +
         std::to_string(g.best[static_cast<Eigen::Index>(i)]) +
         (i + 1 == pb.searched.size() ? ")" : "");
  return s;
}

// the search box of the searched parameters
void box(const Problem& pb, Eigen::VectorXd& lo, Eigen::VectorXd& hi) {
  const auto n = static_cast<Eigen::Index>(pb.searched.size());
  lo.resize(n);
  hi.resize(n);
  for (Eigen::Index i = 0; i < n; ++i) {
    lo[i] = pb.searched[static_cast<std::size_t>(i)].lo;
    hi[i] = pb.searched[static_cast<std::size_t>(i)].hi;
  }
}

// CMA-ES's start covariance: the inverse curvature at the start in the search's normalised
// coordinates, its largest eigenvalue 1 and none below 1e-3 (the valleys the data leave, e.g.
// strength against mass, are searched along from the first generation)
Eigen::MatrixXd start_covariance(const Eigen::MatrixXd& A, const Eigen::VectorXd& range) {
  const Eigen::MatrixXd An = range.asDiagonal() * A * range.asDiagonal();
  Eigen::SelfAdjointEigenSolver<Eigen::MatrixXd> es(An);
  const Eigen::VectorXd lam = es.eigenvalues().cwiseMax(1e-300);
  Eigen::VectorXd c = lam.cwiseInverse();
  c /= c.maxCoeff();
  c = c.cwiseMax(1e-3);
  return es.eigenvectors() * c.asDiagonal() * es.eigenvectors().transpose();
}

Eigen::VectorXd search(const Problem& pb, const Eigen::VectorXd& x0, const Eigen::MatrixXd& A0,
                       const IdentifyOptions& opt, IdentifyResult& out) {
  Eigen::VectorXd lo, hi;
  box(pb, lo, hi);
  BatchObjective f = [&](const std::vector<Eigen::VectorXd>& xs) {
    return parallel(
        [&](std::size_t j) { return pb.eval(xs[j], pb.fit_lag ? -1 : pb.fixed_lag).cost; },
        xs.size(), opt.threads);
  };
  CmaesOptions co;
  co.max_evaluations = opt.max_evaluations;
  co.sigma0 = 0.2;
  co.tol_x = 2e-3;
  co.tol_f = 1e-4;
  co.seed = opt.seed;
  if (A0.allFinite() && A0.norm() > 0.0) co.covariance0 = start_covariance(A0, hi - lo);
  const CmaesResult r =
      cmaes_minimize(f, x0.cwiseMax(lo).cwiseMin(hi), lo, hi, co, [&](const CmaesProgress& g) {
        if (opt.progress) opt.progress(progress_line(pb, g));
        if (opt.simulations) opt.simulations(out.evaluations + g.evaluations, identify_budget(opt));
        if (opt.stop && opt.stop->load()) throw std::runtime_error(kStoppedByOperator);
      });
  out.evaluations += r.evaluations;
  out.stop = r.stop;
  return r.x;
}

// the problem of a fit: the parameters CMA-ES searches and whether the lag is profiled
Problem problem(const IdentifyLog& log, const sim::SimConfig& base, const RobotDescription& robot,
                std::shared_ptr<const sim::RobotModel> model, const IdentifyOptions& opt) {
  Problem pb{log, model_config(base, log.voltage), robot, std::move(model), {}, false, 0};
  pb.fixed_lag = static_cast<int>(std::lround(base.speed_lag_s / kLagGrid));
  for (const IdentParam& p : opt.params) {
    if (std::string(p.name) == "speed_lag_s")
      pb.fit_lag = true;
    else
      pb.searched.push_back(p);
  }
  return pb;
}

// the fitted parameters with their half-widths: the change, the others re-fitted, that raises
// the cost by kCostRise in the quadratic model of the cost at the fit, δ = √(kCostRise·A⁻¹_ii)
void fitted_params(const Problem& pb, const IdentifyOptions& opt, const sim::SimConfig& base,
                   const Eigen::VectorXd& x, const Eigen::MatrixXd& Ainv, IdentifyResult& out) {
  std::vector<double> values;
  std::size_t k = 0;
  for (const IdentParam& p : opt.params) {
    FittedParam fp{p, get_param(base, p), 0.0, kInf, false};
    if (std::string(p.name) == "speed_lag_s") {
      fp.fitted = out.after.lag_cycles * kLagGrid;
      if (lag_determined(pb, x, out.after)) fp.halfwidth = kLagGrid / 2.0;
    } else {
      const auto i = static_cast<Eigen::Index>(k++);
      fp.fitted = p.integer ? std::round(x[i]) : x[i];
      fp.halfwidth = std::sqrt(kCostRise * std::max(0.0, Ainv(i, i)));
    }
    const double tol = p.relative ? p.tolerance * std::fabs(fp.fitted) : p.tolerance;
    fp.determined = std::isfinite(fp.halfwidth) && fp.halfwidth < tol;
    values.push_back(fp.fitted);
    out.params.push_back(fp);
  }
  out.overlay = param_overlay(opt.params, values);
  out.overlay["servo"]["voltage"] = pb.base.voltage;  // the fit's: the log's servo supply
}

Eigen::MatrixXd correlation_of(const Eigen::MatrixXd& cov) {
  const Eigen::Index n = cov.rows();
  Eigen::MatrixXd c = Eigen::MatrixXd::Identity(n, n);
  for (Eigen::Index i = 0; i < n; ++i)
    for (Eigen::Index k = 0; k < n; ++k)
      if (i != k && std::isfinite(cov(i, i)) && std::isfinite(cov(k, k)) && cov(i, i) > 0 &&
          cov(k, k) > 0)
        c(i, k) = cov(i, k) / std::sqrt(cov(i, i) * cov(k, k));
  return c;
}

}  // namespace

int identify_budget(const IdentifyOptions& opt) {
  int n = 0;
  for (const IdentParam& p : opt.params) n += std::string(p.name) == "speed_lag_s" ? 0 : 1;
  return n ? opt.max_evaluations + 2 * (2 * n + 2) : 2;
}

IdentifyResult identify(const IdentifyLog& log, const sim::SimConfig& base,
                        const RobotDescription& robot, std::shared_ptr<const sim::RobotModel> model,
                        const IdentifyOptions& opt) {
  const Problem pb = problem(log, base, robot, std::move(model), opt);
  const auto n = static_cast<Eigen::Index>(pb.searched.size());
  Eigen::VectorXd x0(n);
  for (Eigen::Index i = 0; i < n; ++i)
    x0[i] = get_param(base, pb.searched[static_cast<std::size_t>(i)]);
  const int lag = pb.fit_lag ? -1 : pb.fixed_lag;
  IdentifyResult out;
  out.before = pb.eval(x0, pb.fixed_lag, &out.sim_before);
  if (!std::isfinite(out.before.cost))
    throw std::runtime_error(log.path + ": the replay failed on the simulator at the start values");
  Eigen::VectorXd x = x0;
  out.after = pb.eval(x0, lag, &out.sim_after);
  if (n > 0) {
    const Eigen::MatrixXd A0 =
        curvature(sensitivities(pb, x0, out.after.lag_cycles, opt.threads), out.after);
    out.evaluations = static_cast<int>(2 * n + 2);
    const Eigen::VectorXd xs = search(pb, x0, A0, opt, out);
    std::vector<RawState> frames;
    const Residuals rs = pb.eval(xs, lag, &frames);
    if (rs.cost < out.after.cost) {  // the start itself may be the best point CMA-ES saw
      x = xs;
      out.after = rs;
      out.sim_after = std::move(frames);
    }
  }
  const Eigen::MatrixXd Ainv =
      n ? inverse_curvature(
              curvature(sensitivities(pb, x, out.after.lag_cycles, opt.threads), out.after))
        : Eigen::MatrixXd();
  out.evaluations += static_cast<int>(2 * n + 2);
  out.correlation = correlation_of(Ainv);
  fitted_params(pb, opt, base, x, Ainv, out);
  if (opt.simulations) opt.simulations(out.evaluations, identify_budget(opt));
  return out;
}

nlohmann::json identify_report(const IdentifyResult& r) {
  nlohmann::json params = nlohmann::json::array(), before, after;
  for (const FittedParam& p : r.params)
    params.push_back({{"name", p.param.name},
                      {"start", p.start},
                      {"fitted", p.fitted},
                      {"halfwidth", std::isfinite(p.halfwidth) ? nlohmann::json(p.halfwidth)
                                                               : nlohmann::json("inf")},
                      {"tolerance", p.param.tolerance},
                      {"tolerance_relative", p.param.relative},
                      {"determined", p.determined}});
  for (int g = 0; g < kSignals; ++g) {
    const std::string key = std::string(signal_name(g)) + "_" + signal_unit(g);
    before[key] = r.before.rms[static_cast<std::size_t>(g)];
    after[key] = r.after.rms[static_cast<std::size_t>(g)];
  }
  before["cost"] = r.before.cost;
  after["cost"] = r.after.cost;
  std::vector<std::vector<double>> corr;
  for (Eigen::Index i = 0; i < r.correlation.rows(); ++i) {
    corr.emplace_back();
    for (Eigen::Index k = 0; k < r.correlation.cols(); ++k)
      corr.back().push_back(r.correlation(i, k));
  }
  return {{"params", params},
          {"residuals_rms_before", before},
          {"residuals_rms_after", after},
          {"speed_lag_cycles", r.after.lag_cycles},
          {"correlation", corr},
          {"simulations", r.evaluations},
          {"stop", r.stop},
          {"overlay", r.overlay}};
}

}  // namespace bipedlab
