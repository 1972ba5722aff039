#include "learn/mlp.h"

#include <cmath>
#include <random>
#include <stdexcept>

#include "learn/mlp_kernel.h"

namespace bipedlab {

const char* activation_name(Activation a) {
  switch (a) {
    case Activation::kSigmoid:
      return "sigmoid";
    case Activation::kTanh:
      return "tanh";
    case Activation::kLinear:
      return "linear";
  }
  return "?";
}

bool parse_activation(const std::string& name, Activation& out) {
  for (Activation a : {Activation::kSigmoid, Activation::kTanh, Activation::kLinear})
    if (name == activation_name(a)) {
      out = a;
      return true;
    }
  return false;
}

Mlp::Mlp(std::vector<int> sizes, Activation hidden) : sizes_(std::move(sizes)), hidden_(hidden) {
  if (sizes_.size() < 2) throw std::invalid_argument("an MLP needs inputs and outputs");
  Eigen::Index n = 0;
  for (std::size_t l = 0; l + 1 < sizes_.size(); ++l) {
    if (sizes_[l] < 1 || sizes_[l + 1] < 1) throw std::invalid_argument("MLP layer size < 1");
    offset_.push_back(n);
    n += Eigen::Index(sizes_[l + 1]) * (sizes_[l] + 1);
  }
  params_ = Eigen::VectorXd::Zero(n);
}

void Mlp::init(std::uint64_t seed, double output_gain) {
  std::mt19937_64 rng(seed);
  for (int l = 0; l < layers(); ++l) {
    const double a =
        1.0 / std::sqrt(double(sizes_[size_t(l)])) * (l + 1 == layers() ? output_gain : 1.0);
    std::uniform_real_distribution<double> u(-a, a);
    const Eigen::Index nw = Eigen::Index(sizes_[size_t(l) + 1]) * sizes_[size_t(l)];
    for (Eigen::Index i = 0; i < nw; ++i) params_[offset_[size_t(l)] + i] = u(rng);
    for (int i = 0; i < sizes_[size_t(l) + 1]; ++i) params_[offset_[size_t(l)] + nw + i] = 0.0;
  }
}

Eigen::Map<const Eigen::MatrixXd> Mlp::weights(int l) const {
  return {params_.data() + offset_[size_t(l)], sizes_[size_t(l) + 1], sizes_[size_t(l)]};
}

Eigen::Map<const Eigen::VectorXd> Mlp::biases(int l) const {
  return {
      params_.data() + offset_[size_t(l)] + Eigen::Index(sizes_[size_t(l) + 1]) * sizes_[size_t(l)],
      sizes_[size_t(l) + 1]};
}

namespace {
template <typename M>
void activate(Activation a, M&& z) {
  switch (a) {
    case Activation::kSigmoid:  // 1 / (1 + e^−z), the bits of Eigen's expression
      sigmoid_inplace(z.data(), long(z.size()));
      break;
    case Activation::kTanh:
      z = z.array().tanh().matrix();
      break;
    case Activation::kLinear:
      break;
  }
}
// derivative expressed through the activation's output y
template <typename M, typename Y>
void scale_by_derivative(Activation a, M& d, const Y& y) {
  switch (a) {
    case Activation::kSigmoid:
      d.array() *= y.array() * (1.0 - y.array());
      break;
    case Activation::kTanh:
      d.array() *= 1.0 - y.array().square();
      break;
    case Activation::kLinear:
      break;
  }
}
}  // namespace

Eigen::VectorXd Mlp::forward(const Eigen::VectorXd& x) const {
  Eigen::VectorXd a = x;
  for (int l = 0; l < layers(); ++l) {
    Eigen::VectorXd z = weights(l) * a + biases(l);
    if (l + 1 < layers()) activate(hidden_, z);
    a.swap(z);
  }
  return a;
}

const Eigen::MatrixXd& Mlp::forward(const Eigen::MatrixXd& X, Workspace& ws) const {
  const int L = layers();
  ws.act.resize(size_t(L) + 1);
  ws.act[0] = X;
  for (int l = 0; l < L; ++l) {
    Eigen::MatrixXd& z = ws.act[size_t(l) + 1];
    const Eigen::MatrixXd& a = ws.act[size_t(l)];
    z.resize(sizes_[size_t(l) + 1], a.cols());
    // Z = W·A on the widest vector unit (learn/mlp_kernel.h: the bits of Eigen's product)
    layer_product(weights(l).data(), int(z.rows()), int(a.rows()), a.data(), int(a.cols()),
                  z.data());
    z.colwise() += biases(l);
    if (l + 1 < L) activate(hidden_, z);
  }
  return ws.act.back();
}

void Mlp::backward(Workspace& ws, const Eigen::MatrixXd& dY, Eigen::Ref<Eigen::VectorXd> grad,
                   Eigen::MatrixXd* dX) const {
  const int L = layers();
  ws.delta.resize(size_t(L));
  ws.delta[size_t(L) - 1] = dY;  // linear output layer
  for (int l = L - 1; l >= 0; --l) {
    const Eigen::MatrixXd& d = ws.delta[size_t(l)];
    const Eigen::MatrixXd& a = ws.act[size_t(l)];
    const Eigen::Index nw = Eigen::Index(sizes_[size_t(l) + 1]) * sizes_[size_t(l)];
    Eigen::Map<Eigen::MatrixXd> gW(grad.data() + offset_[size_t(l)], sizes_[size_t(l) + 1],
                                   sizes_[size_t(l)]);
    if (d.cols() == 1) {
      add_outer(gW.data(), int(gW.rows()), int(gW.cols()), d.data(), a.data());  // the same bits
    } else {
      gW.noalias() += d * a.transpose();
    }
    grad.segment(offset_[size_t(l)] + nw, sizes_[size_t(l) + 1]) += d.rowwise().sum();
    // the delta of the layer below (or dL/dX) in place: no allocation once the sizes are met
    if (l > 0) {
      Eigen::MatrixXd& back = ws.delta[size_t(l) - 1];
      back.noalias() = weights(l).transpose() * d;
      scale_by_derivative(hidden_, back, a);
    } else if (dX) {
      dX->noalias() = weights(l).transpose() * d;
    }
  }
}

nlohmann::json Mlp::to_json() const {
  return {{"sizes", sizes_},
          {"hidden", activation_name(hidden_)},
          {"params", std::vector<double>(params_.data(), params_.data() + params_.size())}};
}

Mlp Mlp::from_config(const ConfigNode& n) {
  n.expect_keys({"sizes", "hidden", "params"});
  const ConfigNode s = n.at("sizes");
  if (s.size() < 2) s.fail("expected at least 2 layer sizes");
  std::vector<int> sizes;
  for (std::size_t i = 0; i < s.size(); ++i) sizes.push_back(int(s.at(i).as_integer(1, 100000)));
  Activation act;
  if (!parse_activation(n.string("hidden"), act))
    n.at("hidden").fail("expected sigmoid, tanh or linear");
  Mlp m(sizes, act);
  const ConfigNode p = n.at("params");
  if (p.size() != std::size_t(m.num_params()))
    p.fail("expected " + std::to_string(m.num_params()) + " parameters for layer sizes " +
           s.json().dump() + ", got " + std::to_string(p.size()));
  const std::vector<double> v = p.as_numbers(p.size(), -1e12, 1e12);
  m.params_ = Eigen::Map<const Eigen::VectorXd>(v.data(), Eigen::Index(v.size()));
  return m;
}

Standardizer Standardizer::fit(const Eigen::MatrixXd& X, double min_scale) {
  Standardizer s;
  const double n = double(std::max<Eigen::Index>(X.cols(), 1));
  s.mean = X.rowwise().sum() / n;
  s.scale = ((X.colwise() - s.mean).array().square().rowwise().sum() / n).sqrt().matrix();
  s.scale = s.scale.cwiseMax(min_scale);
  return s;
}

Standardizer Standardizer::identity(int n) {
  return {Eigen::VectorXd::Zero(n), Eigen::VectorXd::Ones(n)};
}

Eigen::VectorXd Standardizer::apply(const Eigen::VectorXd& x) const {
  return (x - mean).cwiseQuotient(scale);
}

Eigen::MatrixXd Standardizer::apply(const Eigen::MatrixXd& X) const {
  return (X.colwise() - mean).array().colwise() / scale.array();
}

Eigen::VectorXd Standardizer::invert(const Eigen::VectorXd& y) const {
  return y.cwiseProduct(scale) + mean;
}

nlohmann::json Standardizer::to_json() const {
  return {{"mean", std::vector<double>(mean.data(), mean.data() + mean.size())},
          {"scale", std::vector<double>(scale.data(), scale.data() + scale.size())}};
}

Standardizer Standardizer::from_config(const ConfigNode& n, int expected_size) {
  n.expect_keys({"mean", "scale"});
  const auto m = n.at("mean").as_numbers(std::size_t(expected_size), -1e12, 1e12);
  const auto s = n.at("scale").as_numbers(std::size_t(expected_size), 1e-12, 1e12);
  Standardizer r;
  r.mean = Eigen::Map<const Eigen::VectorXd>(m.data(), expected_size);
  r.scale = Eigen::Map<const Eigen::VectorXd>(s.data(), expected_size);
  return r;
}

}  // namespace bipedlab
