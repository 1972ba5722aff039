// step sizes: the fixed-point estimator (eqs 2.13-2.17) against hand-tuned constant rates on a
// noisy quadratic of unknown scale; Adam and constant behind the same interface; state JSON.
#include <gtest/gtest.h>

#include <cmath>
#include <cstdio>
#include <random>

#include "core/config.h"
#include "learn/adam_kernel.h"
#include "learn/step_size.h"

using namespace bipedlab;

namespace {
// J(θ) = s/2 Σ h_j θ_j², g(θ, ξ) = s (h ⊙ θ + σ ξ), ξ ~ N(0, I): the scale s is unknown to the
// estimator, the best constant rate is ∝ 1/s
struct NoisyQuadratic {
  Eigen::VectorXd h;
  double s = 1.0, sigma = 1.0;
  double loss(const Eigen::VectorXd& th) const {
    return 0.5 * s * (h.array() * th.array().square()).sum();
  }
};

// the mean loss over the last 10 % of T steps from θ = 1
double run(const NoisyQuadratic& q, StepSize& st, int T, std::uint64_t seed) {
  std::mt19937_64 rng(seed);
  std::normal_distribution<double> n01;
  Eigen::VectorXd th = Eigen::VectorXd::Ones(q.h.size()), xi(q.h.size()), g;
  const GradientAt at = [&](const Eigen::VectorXd& p, Eigen::VectorXd& out) {
    out = q.s * (q.h.cwiseProduct(p) + q.sigma * xi);
  };
  double acc = 0.0;
  int cnt = 0;
  for (int t = 0; t < T; ++t) {
    for (Eigen::Index j = 0; j < xi.size(); ++j) xi[j] = n01(rng);
    g = q.s * (q.h.cwiseProduct(th) + q.sigma * xi);
    st.step(th, g, at);
    if (t >= T - T / 10) {
      acc += q.loss(th);
      ++cnt;
    }
  }
  return acc / cnt;
}
}  // namespace

TEST(StepSize, FixedPointWithoutRateMatchesBestConstantRateOnNoisyQuadratic) {
  const int T = 5000, seeds = 3;
  for (double s : {1e-2, 1.0, 1e2}) {
    NoisyQuadratic q;
    q.h = Eigen::VectorXd::LinSpaced(10, 0.1, 1.0);
    q.s = s;
    double best = INFINITY, best_rate = 0.0;
    for (int k = -24; k <= 4; ++k) {  // the grid 10^(k/4)/s
      const double rate = std::pow(10.0, k / 4.0) / s;
      double L = 0.0;
      for (int sd = 0; sd < seeds; ++sd) {
        ConstantStep c(rate);
        L += run(q, c, T, std::uint64_t(100 + sd)) / seeds;
      }
      if (L < best) best = L, best_rate = rate;
    }
    double L = 0.0;
    long long returns = 0;
    for (int sd = 0; sd < seeds; ++sd) {
      FixedPointStep f(1e-4, FixedPointConfig{});  // the same first β for every scale
      L += run(q, f, T, std::uint64_t(100 + sd)) / seeds;
      returns += f.returns();
    }
    EXPECT_LE(L, 1.10 * best) << "scale " << s << ": fixed point " << L << ", best constant "
                              << best << " at rate " << best_rate;
    EXPECT_EQ(returns, 0) << "scale " << s;
  }
}

TEST(StepSize, FixedPointReturnsAndDecreasesWhenThePathTurnsBack) {
  // a rate far beyond 2/h: the path diverges within the window, θ goes back to θ_t
  NoisyQuadratic q;
  q.h = Eigen::VectorXd::Constant(3, 1.0);
  q.sigma = 0.0;
  FixedPointStep f(50.0, FixedPointConfig{});
  Eigen::VectorXd th = Eigen::VectorXd::Ones(3), g;
  const GradientAt at = [&](const Eigen::VectorXd& p, Eigen::VectorXd& out) { out = p; };
  for (int t = 0; t < 200; ++t) {
    g = th;
    f.step(th, g, at);
    ASSERT_TRUE(th.allFinite());
  }
  EXPECT_GE(f.returns(), 1);
  EXPECT_LT(f.rate(), 2.0);
  EXPECT_LT(q.loss(th), 1e-3);
}

TEST(StepSize, WindowLengthFollowsGradientNoiseRatio) {
  // eq. 2.16: at a point with ‖∇J‖² ≪ E‖g‖² the next window is long, with no noise short
  for (double sigma : {0.0, 30.0}) {
    FixedPointConfig cfg;
    cfg.n_initial = 50;
    cfg.n_growth = 100.0;
    FixedPointStep f(1e-9, cfg);  // θ stays put: all gradients are at θ_t
    std::mt19937_64 rng(3);
    std::normal_distribution<double> n01;
    Eigen::VectorXd th = Eigen::VectorXd::Ones(4), xi(4), g;
    const GradientAt at = [&](const Eigen::VectorXd& p, Eigen::VectorXd& out) {
      out = p + sigma * xi;
    };
    for (int t = 0; t < 50; ++t) {
      for (Eigen::Index j = 0; j < 4; ++j) xi[j] = n01(rng);
      g = th + sigma * xi;
      f.step(th, g, at);
    }
    EXPECT_EQ(f.windows(), 1);
    // E‖g‖²/‖∇J‖² = (4 + 4σ²)/4 = 1 + σ² → n_min (4) without noise, ≈ 900 with σ = 30
    if (sigma == 0.0)
      EXPECT_EQ(f.window_length(), cfg.n_min);
    else
      EXPECT_GT(f.window_length(), 300);
  }
}

TEST(StepSize, AdamAndConstantMinimiseADeterministicQuadratic) {
  StepSizeConfig cc;
  cc.method = "constant";
  cc.rate = 0.1;
  StepSizeConfig ac;
  ac.method = "adam";
  ac.rate = 0.05;
  for (const StepSizeConfig& c : {cc, ac}) {
    auto st = make_step_size(c);
    EXPECT_FALSE(st->needs_gradient_at());
    Eigen::VectorXd th = Eigen::VectorXd::LinSpaced(5, -2, 2);
    for (int t = 0; t < 2000; ++t) st->step(th, th, {});
    EXPECT_LT(th.norm(), 1e-3) << c.method;
  }
}

TEST(StepSize, AdamsKernelGivesTheTextbookExpressionsBitsOnEveryVectorUnit) {
  // the replay step's Adam runs one pass per vector unit (learn/adam_kernel.h); each path this CPU
  // has must give bit for bit what the textbook expression in Eigen gives (SSE2, no fused
  // multiply-add), over a run of steps with gradients of mixed scales and a length that is no
  // multiple of any vector width
  const Eigen::Index n = 1003;
  std::mt19937_64 rng(5);
  std::normal_distribution<double> n01;
  const double b1 = 0.9, b2 = 0.999, rate = 3e-4, eps = 1e-8;
  int paths = 0;
  for (const char* path : {"baseline", "avx2", "avx512f"}) {
    Eigen::VectorXd p = Eigen::VectorXd::Ones(n), m = Eigen::VectorXd::Zero(n), v = m;
    Eigen::VectorXd rp = p, rm = m, rv = v;
    bool ran = true;
    for (int t = 1; t <= 50 && ran; ++t) {
      Eigen::VectorXd g(n);
      for (Eigen::Index i = 0; i < n; ++i) g[i] = n01(rng) * std::pow(10.0, double(i % 7) - 3.0);
      if (t % 10 == 0) g.head(100).setZero();  // zero gradients: v's decay alone
      const double c1 = 1.0 - std::pow(b1, double(t)), c2 = 1.0 - std::pow(b2, double(t));
      ran = adam_update_on(path, p.data(), m.data(), v.data(), g.data(), std::size_t(n),
                           {b1, b2, rate, c1, c2, eps});
      rm = b1 * rm + (1.0 - b1) * g;
      rv = b2 * rv + (1.0 - b2) * g.cwiseAbs2();
      rp.array() -= rate * (rm.array() / c1) / ((rv.array() / c2).sqrt() + eps);
    }
    if (!ran) {
      std::printf("adam kernel: no %s on this CPU\n", path);
      continue;
    }
    ++paths;
    EXPECT_EQ((p - rp).cwiseAbs().maxCoeff(), 0.0) << path;
    EXPECT_EQ((m - rm).cwiseAbs().maxCoeff(), 0.0) << path;
    EXPECT_EQ((v - rv).cwiseAbs().maxCoeff(), 0.0) << path;
    EXPECT_GT((p - Eigen::VectorXd::Ones(n)).cwiseAbs().minCoeff(), 0.0) << path;  // it moved
  }
  EXPECT_GE(paths, 1);
  double x = 0;
  EXPECT_FALSE(adam_update_on("sse9", &x, &x, &x, &x, 1, {b1, b2, rate, 1, 1, eps}));
  std::printf("adam kernel: %s on this CPU\n", adam_kernel_path());
}

TEST(StepSize, StateRoundTripAndConfigErrors) {
  StepSizeConfig c;
  c.method = "adam";
  auto a = make_step_size(c);
  Eigen::VectorXd th = Eigen::VectorXd::Ones(3);
  a->step(th, th, {});
  auto b = make_step_size(c);
  b->load_state(ConfigNode::parse(a->state_json().dump(), "adam.json"), 3);
  Eigen::VectorXd t1 = th, t2 = th;
  a->step(t1, t1, {});
  b->step(t2, t2, {});
  EXPECT_EQ((t1 - t2).norm(), 0.0);
  try {
    b->load_state(ConfigNode::parse(a->state_json().dump(), "adam.json"), 4);
    FAIL() << "shape not checked";
  } catch (const ConfigError& e) {
    EXPECT_NE(std::string(e.what()).find("adam.json"), std::string::npos) << e.what();
    EXPECT_NE(std::string(e.what()).find("m"), std::string::npos) << e.what();
  }
  auto f = make_step_size(StepSizeConfig{});
  EXPECT_STREQ(f->method(), "fixed_point");
  EXPECT_THROW(f->load_state(ConfigNode::parse(a->state_json().dump(), "x.json"), 3), ConfigError);
  try {
    StepSizeConfig::from_config(
        ConfigNode::parse(R"({"method":"fixed_point","q_inc":1})", "s.json"));
    FAIL() << "unknown key accepted";
  } catch (const ConfigError& e) {
    EXPECT_NE(std::string(e.what()).find("q_inc"), std::string::npos) << e.what();
  }
  EXPECT_THROW(StepSizeConfig::from_config(ConfigNode::parse(R"({"method":"sgd"})", "s.json")),
               ConfigError);
}

namespace {
// `steps` steps of the noisy quadratic (h ∈ [0.1, 1], σ 1) whose gradients are scaled by `gain`
// (gain ≪ 1: a saturated unit's vanishing gradients, same curvature pattern and noise)
void walk(FixedPointStep& f, Eigen::VectorXd& th, double gain, int steps, std::mt19937_64& rng) {
  std::normal_distribution<double> n01;
  const Eigen::VectorXd h = Eigen::VectorXd::LinSpaced(th.size(), 0.1, 1.0);
  Eigen::VectorXd xi(th.size()), g;
  const GradientAt at = [&](const Eigen::VectorXd& p, Eigen::VectorXd& out) {
    out = gain * (h.cwiseProduct(p) + xi);
  };
  for (int t = 0; t < steps; ++t) {
    for (Eigen::Index j = 0; j < xi.size(); ++j) xi[j] = n01(rng);
    g = gain * (h.cwiseProduct(th) + xi);
    f.step(th, g, at);
  }
}
}  // namespace

TEST(StepSize, FixedPointRefusesToIncreaseOnVanishingGradientWindows) {
  // 3000 steps at the gradients' usual scale, then 3000 with gradients 10⁻⁶ of it (10⁻¹² in
  // ‖g‖²): q (eq. 2.15) falls to ≈ 10⁻¹⁵ at the β the real gradients left, which the estimator
  // once read as "increase" (×4 per window, up to rate_max). With `vanish` (default 1e-6) β
  // stays; with 0 (off) the same windows blow it up — the case the check exists for
  for (double vanish : {1e-6, 0.0}) {
    FixedPointConfig cfg;
    cfg.vanish = vanish;
    cfg.n_max = 50;  // ≥ 60 windows per phase
    FixedPointStep f(1e-4, cfg);
    std::mt19937_64 rng(7);
    Eigen::VectorXd th = Eigen::VectorXd::Ones(10);
    walk(f, th, 1.0, 3000, rng);
    while (f.window_position() != 0) walk(f, th, 1.0, 1, rng);  // the phase ends with its window
    const double rate = f.rate();
    const long long increases = f.increases();
    EXPECT_GT(rate, 1e-3) << "the estimator climbed from 1e-4 on the real gradients";
    EXPECT_GT(f.gradient_scale(), 1.0);
    walk(f, th, 1e-6, 3000, rng);
    std::printf("vanish %g: rate %.3g -> %.3g, q %.3g, %lld vanishing windows\n", vanish, rate,
                f.rate(), f.last_q(), f.vanishing());
    if (vanish > 0.0) {
      EXPECT_LT(f.last_q(), 1e-8) << "the windows are vanishing ones";
      EXPECT_LE(f.rate(), rate) << "β grew on vanishing gradients";
      EXPECT_EQ(f.increases(), increases);
      EXPECT_GT(f.vanishing(), 30);
      // the gradients back at their scale: the estimator decides as before
      const long long before = f.increases() + f.decreases();
      walk(f, th, 1.0, 3000, rng);
      EXPECT_GT(f.increases() + f.decreases(), before);
      EXPECT_LT(f.rate(), 10.0);
    } else {
      EXPECT_GT(f.rate(), 1e4 * rate) << "without the check the same windows increase";
      EXPECT_EQ(f.vanishing(), 0);
    }
  }
}

TEST(StepSize, FixedPointStillIncreasesOnAGenuineSmallQWindow) {
  // the noisy quadratic at gradient scale 10⁻² from β = 1e-4: the first window's q is ≈ 2e-11,
  // from a β 10⁴× too small with gradients at their usual scale — the thesis's case for an
  // increase (eq. 2.15: curvature played no role), taken at the largest factor
  FixedPointStep f(1e-4, FixedPointConfig{});
  std::mt19937_64 rng(3);
  Eigen::VectorXd th = Eigen::VectorXd::Ones(10);
  walk(f, th, 1e-2, 10, rng);  // n_initial = 10: one window
  ASSERT_EQ(f.windows(), 1);
  EXPECT_LT(f.last_q(), 1e-8);
  EXPECT_EQ(f.increases(), 1);
  EXPECT_DOUBLE_EQ(f.rate(), 4e-4);
  walk(f, th, 1e-2, 100, rng);  // and on: ×4 per window while q stays tiny
  EXPECT_GE(f.increases(), 5);
  EXPECT_EQ(f.vanishing(), 0);
  EXPECT_GT(f.rate(), 0.1);
}

TEST(StepSize, FixedPointStateKeepsTheGradientScaleAndReadsStatesSavedBeforeIt) {
  FixedPointStep f(1e-4, FixedPointConfig{});
  std::mt19937_64 rng(5);
  Eigen::VectorXd th = Eigen::VectorXd::Ones(10);
  walk(f, th, 1.0, 500, rng);
  FixedPointStep g(1e-4, FixedPointConfig{});
  g.load_state(ConfigNode::parse(f.state_json().dump(), "fp.json"), 10);
  EXPECT_EQ(g.gradient_scale(), f.gradient_scale());
  EXPECT_EQ(g.rate(), f.rate());
  nlohmann::json old = f.state_json();
  old.erase("vanishing");
  old.erase("gradient_scale");
  FixedPointStep h(1e-4, FixedPointConfig{});
  h.load_state(ConfigNode::parse(old.dump(), "fp.json"), 10);
  EXPECT_EQ(h.gradient_scale(), 0.0);
  EXPECT_EQ(h.rate(), f.rate());
  EXPECT_DOUBLE_EQ(
      StepSizeConfig::from_config(ConfigNode::parse(R"({"vanish": 0})", "s.json")).fp.vanish, 0.0);
  EXPECT_THROW(StepSizeConfig::from_config(ConfigNode::parse(R"({"vanish": 2})", "s.json")),
               ConfigError);
}
