#include <gtest/gtest.h>

#include <cmath>
#include <random>

#include "core/config.h"
#include "learn/mlp.h"
#include "learn/mlp_train.h"

using namespace bipedlab;

namespace {
// loss = Σ c ⊙ Y for a fixed random c: dL/dY = c
double linear_loss(const Mlp& net, const Eigen::MatrixXd& X, const Eigen::MatrixXd& C) {
  Mlp::Workspace ws;
  return (net.forward(X, ws).array() * C.array()).sum();
}
}  // namespace

TEST(Mlp, BackpropEqualsFiniteDifferences) {
  std::mt19937_64 rng(7);
  std::normal_distribution<double> n01;
  for (Activation act : {Activation::kSigmoid, Activation::kTanh}) {
    for (const std::vector<int>& sizes :
         {std::vector<int>{3, 5, 2}, std::vector<int>{4, 7, 6, 3}, std::vector<int>{21, 10, 18}}) {
      Mlp net(sizes, act);
      net.init(rng());
      net.params() +=
          0.3 * Eigen::VectorXd::NullaryExpr(net.num_params(), [&] { return n01(rng); });
      const int B = 4;
      Eigen::MatrixXd X = Eigen::MatrixXd::NullaryExpr(sizes.front(), B, [&] { return n01(rng); });
      Eigen::MatrixXd C = Eigen::MatrixXd::NullaryExpr(sizes.back(), B, [&] { return n01(rng); });
      Mlp::Workspace ws;
      net.forward(X, ws);
      Eigen::VectorXd grad = Eigen::VectorXd::Zero(net.num_params());
      Eigen::MatrixXd dX;
      net.backward(ws, C, grad, &dX);
      // central differences with a step that balances truncation and rounding
      const double h = 1e-5;
      for (Eigen::Index i = 0; i < net.num_params(); ++i) {
        Mlp p = net, m = net;
        p.params()[i] += h;
        m.params()[i] -= h;
        const double fd = (linear_loss(p, X, C) - linear_loss(m, X, C)) / (2 * h);
        EXPECT_NEAR(grad[i], fd, 1e-6 * std::max(1.0, std::abs(fd)))
            << activation_name(act) << " param " << i;
      }
      for (Eigen::Index r = 0; r < X.rows(); ++r)
        for (Eigen::Index c = 0; c < X.cols(); ++c) {
          Eigen::MatrixXd Xp = X, Xm = X;
          Xp(r, c) += h;
          Xm(r, c) -= h;
          const double fd = (linear_loss(net, Xp, C) - linear_loss(net, Xm, C)) / (2 * h);
          EXPECT_NEAR(dX(r, c), fd, 1e-6 * std::max(1.0, std::abs(fd)));
        }
    }
  }
}

TEST(Mlp, SingleSampleForwardMatchesBatch) {
  Mlp net({5, 8, 3});
  net.init(3);
  Eigen::MatrixXd X = Eigen::MatrixXd::Random(5, 6);
  Mlp::Workspace ws;
  const Eigen::MatrixXd Y = net.forward(X, ws);
  for (int c = 0; c < 6; ++c)
    EXPECT_LT((net.forward(Eigen::VectorXd(X.col(c))) - Y.col(c)).norm(), 1e-12);
}

TEST(Mlp, JsonRoundTripAndShapeErrors) {
  Mlp net({4, 6, 2}, Activation::kTanh);
  net.init(11);
  const std::string text = net.to_json().dump();
  Mlp back = Mlp::from_config(ConfigNode::parse(text, "net.json"));
  EXPECT_EQ(back.sizes(), net.sizes());
  EXPECT_EQ(back.hidden_activation(), Activation::kTanh);
  EXPECT_EQ((back.params() - net.params()).norm(), 0.0);

  nlohmann::json bad = net.to_json();
  bad["sizes"] = {4, 7, 2};  // parameters of another shape
  try {
    Mlp::from_config(ConfigNode::parse(bad.dump(), "net.json"));
    FAIL() << "a parameter vector of another shape must be refused";
  } catch (const ConfigError& e) {
    EXPECT_NE(std::string(e.what()).find("net.json"), std::string::npos);
    EXPECT_NE(std::string(e.what()).find("params"), std::string::npos);
  }
  bad = net.to_json();
  bad["hidden"] = "relu6";
  EXPECT_THROW(Mlp::from_config(ConfigNode::parse(bad.dump(), "net.json")), ConfigError);
}

TEST(Standardizer, FitsMeanAndStdAndInverts) {
  Eigen::MatrixXd X(2, 4);
  X << 1, 2, 3, 4, 5, 5, 5, 5;
  Standardizer s = Standardizer::fit(X, 1e-3);
  EXPECT_NEAR(s.mean[0], 2.5, 1e-12);
  EXPECT_NEAR(s.scale[0], std::sqrt(1.25), 1e-12);
  EXPECT_NEAR(s.scale[1], 1e-3, 1e-15);  // a constant feature does not blow up
  Eigen::VectorXd x(2);
  x << 3.3, -1.0;
  EXPECT_LT((s.invert(s.apply(x)) - x).norm(), 1e-12);
}

namespace {
// a smooth 2-in, 2-out function on [-1, 1]²
void smooth_dataset(Eigen::MatrixXd& X, Eigen::MatrixXd& Y, int n, std::uint64_t seed) {
  std::mt19937_64 rng(seed);
  std::uniform_real_distribution<double> u(-1, 1);
  X.resize(2, n);
  Y.resize(2, n);
  for (int i = 0; i < n; ++i) {
    X(0, i) = u(rng);
    X(1, i) = u(rng);
    Y(0, i) = std::sin(2 * X(0, i)) * std::cos(X(1, i));
    Y(1, i) = X(0, i) * X(1, i) + 0.3 * X(1, i) * X(1, i);
  }
}
}  // namespace

TEST(Trainer, BothMethodsReachTheTargetOnASmoothFunction) {
  Eigen::MatrixXd X, Y;
  smooth_dataset(X, Y, 400, 5);
  const Eigen::VectorXd unit = Eigen::VectorXd::Ones(2);
  for (const char* method : {"rprop", "adam"}) {
    Mlp net({2, 20, 2});
    net.init(1);
    TrainConfig cfg;
    cfg.method = method;
    cfg.mse_target = 1e-3;
    cfg.max_epochs = 5000;
    cfg.adam_lr = 0.01;
    const double before = evaluate_mse(net, X, Y, unit);
    TrainResult r = train_mse(net, X, Y, unit, cfg);
    EXPECT_TRUE(r.ok) << method << ": " << r.message;
    EXPECT_TRUE(r.reached_target) << method << ": MSE " << r.mse << " after " << r.epochs;
    EXPECT_LT(r.mse, before / 50);
    EXPECT_NEAR(evaluate_mse(net, X, Y, unit), r.mse, 1e-12);  // the net holds the result
    // generalises: a fresh sample of the same function
    Eigen::MatrixXd Xt, Yt;
    smooth_dataset(Xt, Yt, 200, 99);
    EXPECT_LT(evaluate_mse(net, Xt, Yt, unit), 3e-3) << method;
  }
}

TEST(Trainer, DeterministicForASeed) {
  Eigen::MatrixXd X, Y;
  smooth_dataset(X, Y, 200, 2);
  for (const char* method : {"rprop", "adam"}) {
    TrainConfig cfg;
    cfg.method = method;
    cfg.max_epochs = 200;
    cfg.mse_target = 0;
    Mlp a({2, 10, 2}), b({2, 10, 2});
    a.init(4);
    b.init(4);
    TrainResult ra = train_mse(a, X, Y, Eigen::VectorXd::Ones(2), cfg);
    TrainResult rb = train_mse(b, X, Y, Eigen::VectorXd::Ones(2), cfg);
    EXPECT_EQ(ra.mse, rb.mse) << method;
    EXPECT_EQ((a.params() - b.params()).norm(), 0.0) << method;
  }
}

TEST(Trainer, NonFiniteDataStopsWithAMessageAndKeepsTheNet) {
  Eigen::MatrixXd X, Y;
  smooth_dataset(X, Y, 50, 3);
  Mlp net({2, 5, 2});
  net.init(2);
  const Eigen::VectorXd before = net.params();
  Y(1, 7) = std::nan("");
  TrainResult r = train_mse(net, X, Y, Eigen::VectorXd::Ones(2), TrainConfig{});
  EXPECT_FALSE(r.ok);
  EXPECT_NE(r.message.find("not finite"), std::string::npos) << r.message;
  EXPECT_EQ((net.params() - before).norm(), 0.0);
}

TEST(Trainer, UnitScaleMakesTheMseInThoseUnits) {
  Eigen::MatrixXd X, Y;
  smooth_dataset(X, Y, 50, 3);
  Mlp net({2, 5, 2});
  net.init(2);
  const double m1 = evaluate_mse(net, X, Y, Eigen::VectorXd::Ones(2));
  const double m10 = evaluate_mse(net, X, Y, Eigen::VectorXd::Constant(2, 10.0));
  EXPECT_NEAR(m10, 100 * m1, 1e-9 * m10);
}
