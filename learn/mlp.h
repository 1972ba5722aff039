// mlp: the multilayer perceptrons of the thesis's policies (§5.3, §5.4) — sigmoid hidden units,
// linear outputs — with exact gradients by backpropagation, batched on Eigen matrices (one
// column per sample). The parameters live in one flat vector, so that optimisers (trainer,
// Adam, the step-size estimator of eqs 2.13-2.17) work on vectors alone.
#pragma once

#include <Eigen/Core>
#include <cstdint>
#include <nlohmann/json.hpp>
#include <string>
#include <vector>

#include "core/config.h"

namespace bipedlab {

enum class Activation { kSigmoid, kTanh, kLinear };
const char* activation_name(Activation a);
// false if unknown
bool parse_activation(const std::string& name, Activation& out);

class Mlp {
 public:
  Mlp() = default;
  // sizes = {inputs, hidden..., outputs}; the hidden layers use `hidden`, the output is linear.
  // Throws std::invalid_argument for fewer than two sizes or a size < 1.
  explicit Mlp(std::vector<int> sizes, Activation hidden = Activation::kSigmoid);

  // weights uniform in ±1/sqrt(fan_in), biases zero; the output layer scaled by `output_gain`
  // (a small gain makes a fresh network's output ≈ 0, as an actor added to a policy needs)
  void init(std::uint64_t seed, double output_gain = 1.0);

  int inputs() const { return sizes_.empty() ? 0 : sizes_.front(); }
  int outputs() const { return sizes_.empty() ? 0 : sizes_.back(); }
  int layers() const { return static_cast<int>(sizes_.size()) - 1; }
  const std::vector<int>& sizes() const { return sizes_; }
  Activation hidden_activation() const { return hidden_; }
  Eigen::Index num_params() const { return params_.size(); }
  Eigen::VectorXd& params() { return params_; }
  const Eigen::VectorXd& params() const { return params_; }

  // the cache of one batched forward pass (reused between calls: no allocation once sized)
  struct Workspace {
    std::vector<Eigen::MatrixXd> act;    // act[0] = X, act[l+1] = output of layer l
    std::vector<Eigen::MatrixXd> delta;  // backward pass scratch
  };

  // one sample
  Eigen::VectorXd forward(const Eigen::VectorXd& x) const;
  // a batch: X is inputs × B; returns outputs × B (a reference into ws)
  const Eigen::MatrixXd& forward(const Eigen::MatrixXd& X, Workspace& ws) const;
  // backpropagation after forward(X, ws): adds dL/dparams for dL/dY = dY (outputs × B) to
  // grad (num_params), and writes dL/dX (inputs × B) to *dX if given
  void backward(Workspace& ws, const Eigen::MatrixXd& dY, Eigen::Ref<Eigen::VectorXd> grad,
                Eigen::MatrixXd* dX = nullptr) const;

  // weights of layer l (n_{l+1} × n_l) and its biases, views into params()
  Eigen::Map<const Eigen::MatrixXd> weights(int l) const;
  Eigen::Map<const Eigen::VectorXd> biases(int l) const;

  // {"sizes":[..], "hidden":"sigmoid", "params":[..]}
  nlohmann::json to_json() const;
  // throws ConfigError naming the file and the field when the shape or values are wrong
  static Mlp from_config(const ConfigNode& n);

 private:
  std::vector<int> sizes_;
  Activation hidden_ = Activation::kSigmoid;
  Eigen::VectorXd params_;
  std::vector<Eigen::Index> offset_;  // start of layer l's weights; biases follow them
};

// per-feature affine scaling: scaled = (x − mean) / scale
struct Standardizer {
  Eigen::VectorXd mean;
  Eigen::VectorXd scale;

  // from the columns' statistics of X (features × N); a feature whose std is below
  // `min_scale` gets scale = min_scale (a constant feature must not blow up)
  static Standardizer fit(const Eigen::MatrixXd& X, double min_scale = 1e-6);
  static Standardizer identity(int n);
  Eigen::Index size() const { return mean.size(); }
  Eigen::VectorXd apply(const Eigen::VectorXd& x) const;
  Eigen::MatrixXd apply(const Eigen::MatrixXd& X) const;
  Eigen::VectorXd invert(const Eigen::VectorXd& y) const;
  nlohmann::json to_json() const;
  // throws ConfigError unless both vectors have `expected_size` finite entries (scale > 0)
  static Standardizer from_config(const ConfigNode& n, int expected_size);
};

}  // namespace bipedlab
