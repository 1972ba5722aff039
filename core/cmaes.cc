#include "core/cmaes.h"

#include <Eigen/Eigenvalues>
#include <algorithm>
#include <cmath>
#include <limits>
#include <numeric>
#include <random>
#include <stdexcept>

namespace bipedlab {

namespace {

// the strategy's constants for n dimensions and λ candidates (Hansen 2016, Table 1)
struct Constants {
  int n = 0, lambda = 0, mu = 0;
  Eigen::VectorXd w;  // recombination weights, positive, summing to 1
  double mu_eff = 0, c_sigma = 0, d_sigma = 0, c_c = 0, c_1 = 0, c_mu = 0, chi_n = 0;
};

Constants constants(int n, int lambda) {
  Constants k;
  k.n = n;
  k.lambda = lambda > 0 ? lambda : 4 + static_cast<int>(std::floor(3.0 * std::log(n)));
  k.lambda = std::max(k.lambda, 4);
  k.mu = k.lambda / 2;
  k.w.resize(k.mu);
  for (int i = 0; i < k.mu; ++i) k.w[i] = std::log(k.mu + 0.5) - std::log(i + 1.0);
  k.w /= k.w.sum();
  k.mu_eff = 1.0 / k.w.squaredNorm();  // μ_eff = 1 / Σ w_i²
  const double dn = n;
  k.c_sigma = (k.mu_eff + 2.0) / (dn + k.mu_eff + 5.0);
  k.d_sigma = 1.0 + 2.0 * std::max(0.0, std::sqrt((k.mu_eff - 1.0) / (dn + 1.0)) - 1.0) + k.c_sigma;
  k.c_c = (4.0 + k.mu_eff / dn) / (dn + 4.0 + 2.0 * k.mu_eff / dn);
  k.c_1 = 2.0 / ((dn + 1.3) * (dn + 1.3) + k.mu_eff);
  k.c_mu = std::min(1.0 - k.c_1,
                    2.0 * (k.mu_eff - 2.0 + 1.0 / k.mu_eff) / ((dn + 2.0) * (dn + 2.0) + k.mu_eff));
  k.chi_n = std::sqrt(dn) * (1.0 - 1.0 / (4.0 * dn) + 1.0 / (21.0 * dn * dn));  // E‖N(0, I)‖
  return k;
}

// the strategy's state in normalised coordinates
struct State {
  Eigen::VectorXd m, p_sigma, p_c;
  Eigen::MatrixXd C, B;  // C = B D² Bᵀ
  Eigen::VectorXd D;
  double sigma = 0.3;
};

void decompose(State& s) {
  s.C = 0.5 * (s.C + s.C.transpose());  // keep it symmetric against rounding
  Eigen::SelfAdjointEigenSolver<Eigen::MatrixXd> es(s.C);
  s.B = es.eigenvectors();
  s.D = es.eigenvalues().cwiseMax(1e-20).cwiseSqrt();
}

// candidates y_k = B D z_k (the sampled steps before σ), one per column
Eigen::MatrixXd sample(const State& s, int lambda, std::mt19937_64& rng) {
  std::normal_distribution<double> n01(0.0, 1.0);
  Eigen::MatrixXd z(s.m.size(), lambda);
  for (int k = 0; k < lambda; ++k)
    for (int i = 0; i < s.m.size(); ++i) z(i, k) = n01(rng);
  return s.B * s.D.asDiagonal() * z;
}

// the strategy's update from the sorted steps (columns of y, best first), generation g ≥ 1
void update(State& s, const Constants& k, const Eigen::MatrixXd& y_sorted, int g) {
  const Eigen::VectorXd y_w = y_sorted.leftCols(k.mu) * k.w;  // weighted mean step
  s.m += s.sigma * y_w;
  // cumulative step-size adaptation: p_σ ← (1−c_σ)p_σ + √(c_σ(2−c_σ)μ_eff) C^{-1/2} y_w
  const Eigen::VectorXd c_inv_half_y = s.B * (s.B.transpose() * y_w).cwiseQuotient(s.D);
  s.p_sigma = (1.0 - k.c_sigma) * s.p_sigma +
              std::sqrt(k.c_sigma * (2.0 - k.c_sigma) * k.mu_eff) * c_inv_half_y;
  const double ps_norm = s.p_sigma.norm();
  const bool h_sigma = ps_norm / std::sqrt(1.0 - std::pow(1.0 - k.c_sigma, 2.0 * g)) <
                       (1.4 + 2.0 / (k.n + 1.0)) * k.chi_n;
  s.p_c =
      (1.0 - k.c_c) * s.p_c + (h_sigma ? std::sqrt(k.c_c * (2.0 - k.c_c) * k.mu_eff) : 0.0) * y_w;
  // covariance: rank-one (p_c p_cᵀ) and rank-μ (Σ w_i y_i y_iᵀ) updates
  Eigen::MatrixXd rank_mu = Eigen::MatrixXd::Zero(k.n, k.n);
  for (int i = 0; i < k.mu; ++i) rank_mu += k.w[i] * y_sorted.col(i) * y_sorted.col(i).transpose();
  const double lost = h_sigma ? 0.0 : k.c_c * (2.0 - k.c_c);
  s.C = (1.0 - k.c_1 - k.c_mu) * s.C + k.c_1 * (s.p_c * s.p_c.transpose() + lost * s.C) +
        k.c_mu * rank_mu;
  // σ ← σ exp((c_σ/d_σ)(‖p_σ‖/E‖N(0,I)‖ − 1))
  s.sigma *= std::exp((k.c_sigma / k.d_sigma) * (ps_norm / k.chi_n - 1.0));
  decompose(s);
}

void check_box(const Eigen::VectorXd& x0, const Eigen::VectorXd& lo, const Eigen::VectorXd& hi) {
  if (x0.size() == 0 || lo.size() != x0.size() || hi.size() != x0.size())
    throw std::invalid_argument("cmaes: x0, lo and hi must have the same nonzero size");
  for (int i = 0; i < x0.size(); ++i)
    if (!(hi[i] > lo[i]))
      throw std::invalid_argument("cmaes: empty box in dimension " + std::to_string(i));
}

}  // namespace

CmaesResult cmaes_minimize(const BatchObjective& f, const Eigen::VectorXd& x0,
                           const Eigen::VectorXd& lo, const Eigen::VectorXd& hi,
                           const CmaesOptions& opt, const CmaesProgressFn& progress) {
  check_box(x0, lo, hi);
  const int n = static_cast<int>(x0.size());
  const Constants k = constants(n, opt.population);
  const Eigen::VectorXd range = hi - lo;
  State s;
  s.m = ((x0 - lo).cwiseQuotient(range)).cwiseMax(0.0).cwiseMin(1.0);
  s.p_sigma = s.p_c = Eigen::VectorXd::Zero(n);
  s.C = Eigen::MatrixXd::Identity(n, n);
  if (opt.covariance0.size()) {
    if (opt.covariance0.rows() != n || opt.covariance0.cols() != n)
      throw std::invalid_argument("cmaes: covariance0 must be n × n");
    s.C = opt.covariance0;
  }
  s.sigma = opt.sigma0;
  decompose(s);
  std::mt19937_64 rng(opt.seed);
  CmaesResult r;
  r.f = std::numeric_limits<double>::infinity();
  std::vector<double> recent;  // the best value of each recent generation
  for (int g = 1;; ++g) {
    const Eigen::MatrixXd y = sample(s, k.lambda, rng);
    std::vector<Eigen::VectorXd> xs(k.lambda);
    std::vector<double> penalty(k.lambda);
    for (int j = 0; j < k.lambda; ++j) {
      const Eigen::VectorXd u = s.m + s.sigma * y.col(j);
      const Eigen::VectorXd u_in = u.cwiseMax(0.0).cwiseMin(1.0);  // projection onto the box
      penalty[j] = opt.penalty * (u - u_in).squaredNorm();
      xs[j] = lo + u_in.cwiseProduct(range);
    }
    const std::vector<double> fx = f(xs);
    if (fx.size() != xs.size()) throw std::invalid_argument("cmaes: batch returned a wrong size");
    r.evaluations += k.lambda;
    r.generations = g;
    std::vector<int> order(k.lambda);
    std::iota(order.begin(), order.end(), 0);
    auto value = [&](int j) { return std::isfinite(fx[j]) ? fx[j] + penalty[j] : 1e300; };
    std::sort(order.begin(), order.end(), [&](int a, int b) { return value(a) < value(b); });
    if (fx[order[0]] < r.f && penalty[order[0]] == 0.0) {
      r.f = fx[order[0]];
      r.x = xs[order[0]];
    }
    Eigen::MatrixXd y_sorted(n, k.lambda);
    for (int j = 0; j < k.lambda; ++j) y_sorted.col(j) = y.col(order[j]);
    update(s, k, y_sorted, g);
    recent.push_back(value(order[0]));
    if (recent.size() > static_cast<std::size_t>(10 + 30 * n / k.lambda))
      recent.erase(recent.begin());
    if (progress) progress({g, r.evaluations, r.f, s.sigma, r.x});
    const auto [mn, mx] = std::minmax_element(recent.begin(), recent.end());
    if (s.sigma * s.D.maxCoeff() < opt.tol_x)
      r.stop = "tol_x";
    else if (recent.size() >= 10 && *mx - *mn < opt.tol_f)
      r.stop = "tol_f";
    else if (r.evaluations + k.lambda > opt.max_evaluations)
      r.stop = "max_evaluations";
    if (!r.stop.empty()) break;
  }
  if (r.x.size() == 0) {  // every sample was outside the box: the mean, projected
    r.x = lo + s.m.cwiseMax(0.0).cwiseMin(1.0).cwiseProduct(range);
    r.f = f({r.x})[0];
    ++r.evaluations;
  }
  return r;
}

}  // namespace bipedlab
