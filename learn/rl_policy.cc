#include "learn/rl_policy.h"

#include <algorithm>
#include <cmath>
#include <limits>
#include <stdexcept>
#include <string>
#include <vector>

namespace bipedlab {

namespace {
constexpr double kLog2Pi = 1.8378770664093454836;

std::vector<double> to_vec(const Eigen::VectorXd& v) {
  return std::vector<double>(v.data(), v.data() + v.size());
}
Eigen::VectorXd read_vec(const ConfigNode& n, int size, double lo, double hi) {
  const std::vector<double> v = n.as_numbers(std::size_t(size), lo, hi);
  return Eigen::Map<const Eigen::VectorXd>(v.data(), size);
}

// every entry 0 or 1 (a mask)
template <typename Derived>
bool zero_one(const Eigen::DenseBase<Derived>& m) {
  return ((m.derived().array() == 0.0) || (m.derived().array() == 1.0)).all();
}

// an input mask (1 keeps a standardised feature, 0 holds it at its mean), checked; all ones
// becomes empty (every input)
Eigen::VectorXd checked_input_mask(const Eigen::VectorXd& mask, int state_dim, const char* who) {
  if (mask.size() != 0 && mask.size() != state_dim)
    throw std::invalid_argument(std::string(who) + ": the input mask must have the state's size");
  if (mask.size() > 0 && !zero_one(mask))
    throw std::invalid_argument(std::string(who) + ": the input mask must hold 0 or 1");
  return mask.size() > 0 && (mask.array() == 1.0).all() ? Eigen::VectorXd() : mask;
}
Eigen::VectorXd masked(Eigen::VectorXd s, const Eigen::VectorXd& mask) {
  if (mask.size() > 0) s.array() *= mask.array();
  return s;
}
Eigen::MatrixXd masked(Eigen::MatrixXd s, const Eigen::VectorXd& mask) {
  if (mask.size() > 0) s.array().colwise() *= mask.array();
  return s;
}
// "input_mask" of a saved actor or critic: absent = every input
void input_mask_to_json(const Eigen::VectorXd& mask, nlohmann::json& j) {
  if (mask.size() > 0) j["input_mask"] = to_vec(mask);
}
Eigen::VectorXd input_mask_from_config(const ConfigNode& n, int state_dim) {
  if (!n.has("input_mask")) return {};
  const Eigen::VectorXd m = read_vec(n.at("input_mask"), state_dim, 0.0, 1.0);
  if (!zero_one(m)) n.at("input_mask").fail("expected 0 or 1 per input");
  return m;
}
}  // namespace

const char* actor_output_name(ActorOutput o) { return o == ActorOutput::kTanh ? "tanh" : "linear"; }

ActorOutput parse_actor_output(const std::string& name) {
  if (name == "linear") return ActorOutput::kLinear;
  if (name == "tanh") return ActorOutput::kTanh;
  throw std::invalid_argument("actor: unknown output '" + name + "' (linear, tanh)");
}

void backward_column(const Mlp& net, const Mlp::Workspace& ws, Eigen::Index col,
                     const Eigen::VectorXd& dy, Eigen::Ref<Eigen::VectorXd> grad,
                     Mlp::Workspace& scratch) {
  scratch.act.resize(ws.act.size());
  for (std::size_t l = 0; l < ws.act.size(); ++l) scratch.act[l] = ws.act[l].col(col);
  net.backward(scratch, dy, grad);
}

// ---- actor ----

GaussianActor::GaussianActor(int state_dim, int hidden, Eigen::VectorXd a_min,
                             Eigen::VectorXd a_max, Eigen::VectorXd sigma, Standardizer scaler)
    : net_(hidden > 0 ? std::vector<int>{state_dim, hidden, int(a_min.size())}
                      : std::vector<int>{state_dim, int(a_min.size())},  // 0: a linear actor
           Activation::kSigmoid),
      scaler_(std::move(scaler)),
      a_min_(std::move(a_min)),
      a_max_(std::move(a_max)),
      sigma_(std::move(sigma)) {
  if (a_max_.size() != a_min_.size() || sigma_.size() != a_min_.size())
    throw std::invalid_argument("actor: a_min, a_max and sigma must have the action's size");
  if ((a_max_.array() <= a_min_.array()).any())
    throw std::invalid_argument("actor: a_max must exceed a_min");
  if (!(sigma_.array() > 0.0).all() || !sigma_.allFinite())
    throw std::invalid_argument("actor: sigma must be positive");
  if (scaler_.size() != state_dim)
    throw std::invalid_argument("actor: the scaler must have the state's size");
  derive();
  derive_connections();
}

Eigen::VectorXd GaussianActor::inputs(const Eigen::VectorXd& x) const {
  return masked(scaler_.apply(x), mask_);
}

Eigen::MatrixXd GaussianActor::inputs(const Eigen::MatrixXd& X) const {
  return masked(scaler_.apply(X), mask_);
}

void GaussianActor::set_input_mask(const Eigen::VectorXd& mask) {
  mask_ = checked_input_mask(mask, state_dim(), "actor");
  derive_connections();
}

void GaussianActor::set_state_dependent_noise(bool on) {
  sde_ = on;
  derive_connections();
}

void GaussianActor::derive_connections() {
  connect_ =
      weight_mask_.size() > 0 ? weight_mask_ : Eigen::MatrixXd::Ones(action_dim(), state_dim());
  if (mask_.size() > 0) connect_.array().rowwise() *= mask_.transpose().array();
  connect_n_ = connect_.rowwise().sum().cwiseMax(1.0);
}

Eigen::VectorXd GaussianActor::noise_std_of_inputs(
    const Eigen::Ref<const Eigen::VectorXd>& z) const {
  if (!sde_) return sigma_;
  const Eigen::VectorXd v =
      (connect_ * z.cwiseMax(-kSdeClip).cwiseMin(kSdeClip).cwiseAbs2()).cwiseQuotient(connect_n_);
  return sigma_.cwiseProduct((v.array() + kSdeFloor * kSdeFloor).sqrt().matrix());
}

Eigen::VectorXd GaussianActor::noise_std(const Eigen::VectorXd& x) const {
  return noise_std_of_inputs(inputs(x));
}

double GaussianActor::log_density_of(const Eigen::VectorXd& u, const Eigen::VectorXd& mu,
                                     const Eigen::VectorXd& s) const {
  // ln N(u; μ, diag s²)
  return -0.5 * (u - mu).cwiseQuotient(s).squaredNorm() - s.array().log().sum() -
         0.5 * double(s.size()) * kLog2Pi;
}

void GaussianActor::set_weight_mask(const Eigen::MatrixXd& mask) {
  if (mask.size() == 0) {
    weight_mask_.resize(0, 0);
    derive_connections();
    return;
  }
  if (net_.layers() != 1)
    throw std::invalid_argument("actor: a weight mask needs a linear actor (no hidden layer)");
  if (mask.rows() != action_dim() || mask.cols() != state_dim())
    throw std::invalid_argument("actor: the weight mask must be action_dim × state_dim");
  if (!zero_one(mask)) throw std::invalid_argument("actor: the weight mask must hold 0 or 1");
  weight_mask_ = (mask.array() == 1.0).all() ? Eigen::MatrixXd() : mask;
  apply_weight_mask(net_.params());
  derive_connections();
}

// the linear layer's weights lead the parameter vector, column-major (Mlp's layout)
void GaussianActor::apply_weight_mask(Eigen::Ref<Eigen::VectorXd> params) const {
  if (weight_mask_.size() == 0) return;
  Eigen::Map<Eigen::MatrixXd>(params.data(), action_dim(), state_dim()).array() *=
      weight_mask_.array();
}

void GaussianActor::derive() {
  center_ = 0.5 * (a_max_ + a_min_);
  half_ = 0.5 * (a_max_ - a_min_);
  log_norm_ = sigma_.array().log().sum() + 0.5 * double(sigma_.size()) * kLog2Pi;
}

void GaussianActor::set_sigma(const Eigen::VectorXd& sigma) {
  if (sigma.size() != sigma_.size() || !(sigma.array() > 0.0).all())
    throw std::invalid_argument("actor: sigma must be positive with the action's size");
  sigma_ = sigma;
  derive();
}

void GaussianActor::init(std::uint64_t seed, double output_gain) {
  init(seed, output_gain, Eigen::VectorXd::Zero(action_dim()));
}

void GaussianActor::init(std::uint64_t seed, double output_gain,
                         const Eigen::VectorXd& initial_mean) {
  const Eigen::VectorXd y0 = (initial_mean - center_).cwiseQuotient(half_);  // φ(b) = y0
  if (output_ == ActorOutput::kTanh && !(y0.array().abs() < 1.0).all())
    throw std::invalid_argument(
        "actor: a tanh output's initial mean must lie inside (a_min, a_max)");
  net_.init(seed, output_gain);
  apply_weight_mask(net_.params());
  // the output biases are the last entries of the parameter vector: μ = c + h ⊙ φ(b) = initial_mean
  net_.params().tail(action_dim()) =
      output_ == ActorOutput::kTanh ? Eigen::VectorXd(y0.array().atanh().matrix()) : y0;
}

// §5.4: the actor's output "is scaled to cover [a_min, a_max]"
Eigen::VectorXd GaussianActor::mean_of(const Eigen::Ref<const Eigen::VectorXd>& y) const {
  if (output_ == ActorOutput::kLinear) return center_ + half_.cwiseProduct(y);
  // tanh: μ ∈ [a_min, a_max] for any y; the clamp only catches c ± h rounding past a bound
  return (center_ + half_.cwiseProduct(y.array().tanh().matrix()))
      .cwiseMax(a_min_)
      .cwiseMin(a_max_);
}

Eigen::VectorXd GaussianActor::mean(const Eigen::VectorXd& x) const {
  return mean_of(net_.forward(inputs(x)));
}

GaussianActor::Sample GaussianActor::sample(const Eigen::VectorXd& x, std::mt19937_64& rng) const {
  if (sde_) {  // a fresh ε for this draw alone
    std::normal_distribution<double> n01;
    Eigen::MatrixXd eps(action_dim(), state_dim());
    for (Eigen::Index i = 0; i < eps.size(); ++i) eps.data()[i] = n01(rng);
    return sample(x, eps, rng);
  }
  Sample s;
  s.mean = mean(x);
  std::normal_distribution<double> n01;
  Eigen::VectorXd z(action_dim());
  for (Eigen::Index j = 0; j < z.size(); ++j) z[j] = n01(rng);
  s.u = s.mean + sigma_.cwiseProduct(z);               // eq. 2.4: u = g(x; θ) + η
  s.log_density = -0.5 * z.squaredNorm() - log_norm_;  // ln N(u; μ, diag σ²)
  return s;
}

GaussianActor::Sample GaussianActor::sample(const Eigen::VectorXd& x, const Eigen::MatrixXd& eps,
                                            std::mt19937_64& rng) const {
  if (!sde_) throw std::logic_error("actor: a held ε needs state-dependent noise");
  if (eps.rows() != action_dim() || eps.cols() != state_dim())
    throw std::invalid_argument("actor: ε must be action_dim × state_dim");
  const Eigen::VectorXd z = inputs(x);
  Sample s;
  s.mean = mean_of(net_.forward(z));
  std::normal_distribution<double> n01;
  Eigen::VectorXd xi(action_dim());
  for (Eigen::Index k = 0; k < xi.size(); ++k) xi[k] = n01(rng);
  const Eigen::VectorXd zc = z.cwiseMax(-kSdeClip).cwiseMin(kSdeClip);
  const Eigen::VectorXd e =
      (connect_.cwiseProduct(eps) * zc).cwiseQuotient(connect_n_.cwiseSqrt()) + kSdeFloor * xi;
  s.u = s.mean + sigma_.cwiseProduct(e);  // eq. 2.4 with η = σ ⊙ (ε x̃ / √n + f ξ)
  s.log_density = log_density_of(s.u, s.mean, noise_std_of_inputs(z));
  return s;
}

double GaussianActor::log_density(const Eigen::VectorXd& x, const Eigen::VectorXd& u) const {
  if (sde_) return log_density_of(u, mean(x), noise_std(x));
  return -0.5 * (u - mean(x)).cwiseQuotient(sigma_).squaredNorm() - log_norm_;
}

Eigen::VectorXd GaussianActor::grad_log_density(const Eigen::VectorXd& x,
                                                const Eigen::VectorXd& u) const {
  Mlp::Workspace ws, scratch;
  log_density_batch(x, u, ws);
  Eigen::VectorXd g = Eigen::VectorXd::Zero(num_params());
  add_grad_log_density(ws, 0, u, 1.0, g, scratch);
  return g;
}

Eigen::VectorXd GaussianActor::log_density_batch(const Eigen::MatrixXd& X, const Eigen::MatrixXd& U,
                                                 Mlp::Workspace& ws) const {
  const Eigen::MatrixXd& Y = net_.forward(inputs(X), ws);
  Eigen::VectorXd out(X.cols());
  if (sde_) {  // ws.act[0]: the standardised, masked inputs
    for (Eigen::Index c = 0; c < X.cols(); ++c)
      out[c] =
          log_density_of(U.col(c), mean_of(Y.col(c)), noise_std_of_inputs(ws.act.front().col(c)));
    return out;
  }
  if (output_ == ActorOutput::kTanh) {
    for (Eigen::Index c = 0; c < X.cols(); ++c)
      out[c] = -0.5 * (U.col(c) - mean_of(Y.col(c))).cwiseQuotient(sigma_).squaredNorm() -
               log_norm_;  // ln N(u; μ, diag σ²)
    return out;
  }
  for (Eigen::Index c = 0; c < X.cols(); ++c)
    out[c] = -0.5 * ((U.col(c) - center_ - half_.cwiseProduct(Y.col(c))).array() / sigma_.array())
                        .square()
                        .sum() -
             log_norm_;
  return out;
}

void GaussianActor::add_grad_log_density(const Mlp::Workspace& ws, Eigen::Index col,
                                         const Eigen::VectorXd& u, double weight,
                                         Eigen::Ref<Eigen::VectorXd> grad,
                                         Mlp::Workspace& scratch) const {
  // ∂ln π/∂y = ∂μ/∂y ⊙ (u − μ)/s² (s does not depend on θ); ∂μ/∂y = h (linear) or
  // h ⊙ (1 − tanh² y) (tanh)
  const auto y = ws.act.back().col(col);
  const Eigen::VectorXd mu = mean_of(y);
  const Eigen::VectorXd s = noise_std_of_inputs(ws.act.front().col(col));
  const Eigen::VectorXd dmu =
      output_ == ActorOutput::kLinear
          ? half_
          : Eigen::VectorXd(half_.array() * (1.0 - y.array().tanh().square()));
  const Eigen::VectorXd dy = weight * dmu.cwiseProduct((u - mu).cwiseQuotient(s.cwiseAbs2()));
  backward_column(net_, ws, col, dy, grad, scratch);
  apply_weight_mask(grad);  // every term added to grad is masked, so masking the sum is exact
}

Eigen::MatrixXd GaussianActor::means(const Eigen::MatrixXd& X, Mlp::Workspace& ws) const {
  const Eigen::MatrixXd& Y = net_.forward(inputs(X), ws);
  Eigen::MatrixXd M(action_dim(), X.cols());
  for (Eigen::Index c = 0; c < X.cols(); ++c) M.col(c) = mean_of(Y.col(c));
  return M;
}

void GaussianActor::add_grad_mean(Mlp::Workspace& ws, const Eigen::MatrixXd& G,
                                  Eigen::Ref<Eigen::VectorXd> grad) const {
  // ∂μ/∂y = h (linear) or h ⊙ (1 − tanh² y) (tanh), per column
  const Eigen::MatrixXd& Y = ws.act.back();
  Eigen::MatrixXd dY = G.array().colwise() * half_.array();
  if (output_ == ActorOutput::kTanh) dY.array() *= 1.0 - Y.array().tanh().square();
  net_.backward(ws, dY, grad);
  apply_weight_mask(grad);
}

nlohmann::json GaussianActor::to_json() const {
  nlohmann::json j = {{"net", net_.to_json()},
                      {"scaler", scaler_.to_json()},
                      {"a_min", to_vec(a_min_)},
                      {"a_max", to_vec(a_max_)},
                      {"sigma", to_vec(sigma_)}};
  input_mask_to_json(mask_, j);
  if (sde_) j["noise"] = "state_dependent";  // absent: independent
  if (output_ != ActorOutput::kLinear) j["output"] = actor_output_name(output_);  // absent: linear
  if (weight_mask_.size() > 0) {  // absent: every weight
    nlohmann::json rows = nlohmann::json::array();
    for (Eigen::Index k = 0; k < weight_mask_.rows(); ++k)
      rows.push_back(to_vec(weight_mask_.row(k).transpose()));
    j["weight_mask"] = rows;
  }
  return j;
}

GaussianActor GaussianActor::from_config(const ConfigNode& n, int state_dim, int action_dim) {
  n.expect_keys(
      {"net", "scaler", "a_min", "a_max", "sigma", "input_mask", "weight_mask", "noise", "output"});
  Mlp net = Mlp::from_config(n.at("net"));
  if (net.layers() < 1 || net.layers() > 2 || net.inputs() != state_dim ||
      net.outputs() != action_dim)
    n.at("net").at("sizes").fail("expected [" + std::to_string(state_dim) + ", hidden, " +
                                 std::to_string(action_dim) + "] or [" + std::to_string(state_dim) +
                                 ", " + std::to_string(action_dim) + "]");
  if (net.hidden_activation() != Activation::kSigmoid)
    n.at("net").at("hidden").fail("expected sigmoid");
  Standardizer sc = Standardizer::from_config(n.at("scaler"), state_dim);
  Eigen::VectorXd lo = read_vec(n.at("a_min"), action_dim, -1e6, 1e6);
  Eigen::VectorXd hi = read_vec(n.at("a_max"), action_dim, -1e6, 1e6);
  if ((hi.array() <= lo.array()).any()) n.at("a_max").fail("expected a_max > a_min");
  Eigen::VectorXd sigma = read_vec(n.at("sigma"), action_dim, 1e-12, 1e6);
  GaussianActor a(state_dim, net.layers() == 2 ? net.sizes()[1] : 0, lo, hi, sigma, sc);
  a.net_ = std::move(net);
  a.set_input_mask(input_mask_from_config(n, state_dim));
  if (n.has("output")) a.output_ = parse_actor_output(n.choice("output", {"linear", "tanh"}));
  if (n.has("noise"))
    a.set_state_dependent_noise(n.choice("noise", {"independent", "state_dependent"}) ==
                                "state_dependent");
  if (n.has("weight_mask")) {
    const ConfigNode w = n.at("weight_mask");
    if (a.net_.layers() != 1)
      w.fail("a weight mask needs a linear actor (net sizes [inputs, outputs])");
    w.expect_array();
    if (w.size() != std::size_t(action_dim))
      w.fail("expected " + std::to_string(action_dim) + " rows (one per output)");
    Eigen::MatrixXd m(action_dim, state_dim);
    for (int k = 0; k < action_dim; ++k) {
      const ConfigNode row = w.at(std::size_t(k));
      m.row(k) = read_vec(row, state_dim, 0.0, 1.0).transpose();
      if (!zero_one(m.row(k))) row.fail("expected 0 or 1 per input");
    }
    if (((m.array() == 0.0) && (a.net_.weights(0).array() != 0.0)).any())
      w.fail("the net has a non-zero weight where the mask holds it at 0");
    a.set_weight_mask(m);
  }
  return a;
}

// ---- critic ----

Critic::Critic(int state_dim, int hidden, Standardizer scaler)
    : net_({state_dim, hidden, 1}, Activation::kSigmoid), scaler_(std::move(scaler)) {
  if (scaler_.size() != state_dim)
    throw std::invalid_argument("critic: the scaler must have the state's size");
}

void Critic::init(std::uint64_t seed, double output_gain) { net_.init(seed, output_gain); }

void Critic::set_input_mask(const Eigen::VectorXd& mask) {
  mask_ = checked_input_mask(mask, state_dim(), "critic");
}

double Critic::value(const Eigen::VectorXd& x) const {
  return net_.forward(masked(scaler_.apply(x), mask_))[0];
}

Eigen::VectorXd Critic::grad_value(const Eigen::VectorXd& x) const {
  Mlp::Workspace ws, scratch;
  values(x, ws);
  Eigen::VectorXd g = Eigen::VectorXd::Zero(num_params());
  add_grad_value(ws, 0, 1.0, g, scratch);
  return g;
}

Eigen::VectorXd Critic::values(const Eigen::MatrixXd& X, Mlp::Workspace& ws) const {
  return net_.forward(masked(scaler_.apply(X), mask_), ws).row(0).transpose();
}

void Critic::add_grad_value(const Mlp::Workspace& ws, Eigen::Index col, double weight,
                            Eigen::Ref<Eigen::VectorXd> grad, Mlp::Workspace& scratch) const {
  backward_column(net_, ws, col, Eigen::VectorXd::Constant(1, weight), grad, scratch);
}

nlohmann::json Critic::to_json() const {
  nlohmann::json j = {{"net", net_.to_json()}, {"scaler", scaler_.to_json()}};
  input_mask_to_json(mask_, j);
  return j;
}

Critic Critic::from_config(const ConfigNode& n, int state_dim) {
  n.expect_keys({"net", "scaler", "input_mask"});
  Mlp net = Mlp::from_config(n.at("net"));
  if (net.layers() != 2 || net.inputs() != state_dim || net.outputs() != 1)
    n.at("net").at("sizes").fail("expected [" + std::to_string(state_dim) + ", hidden, 1]");
  if (net.hidden_activation() != Activation::kSigmoid)
    n.at("net").at("hidden").fail("expected sigmoid");
  Critic c(state_dim, net.sizes()[1], Standardizer::from_config(n.at("scaler"), state_dim));
  c.net_ = std::move(net);
  c.set_input_mask(input_mask_from_config(n, state_dim));
  return c;
}

ParameterAverage::ParameterAverage(int window) : window_(window) {
  if (window < 1) throw std::invalid_argument("parameter average: the window must be >= 1");
}

void ParameterAverage::add(const Eigen::VectorXd& p) {
  if (count_ > 0 && p.size() != mean_.size())
    throw std::invalid_argument("parameter average: " + std::to_string(p.size()) +
                                " parameters added to an average of " +
                                std::to_string(mean_.size()));
  if (!p.allFinite()) throw std::invalid_argument("parameter average: a non-finite parameter");
  if (count_ == 0) {
    mean_ = p;
  } else {
    // the running mean while count < window, then the exponential average of weight 1/window
    const double w = 1.0 / double(std::min<long long>(count_ + 1, window_));
    mean_ += w * (p - mean_);
  }
  ++count_;
}

void ParameterAverage::reset(const Eigen::VectorXd& p) {
  count_ = 0;
  add(p);
}

nlohmann::json ParameterAverage::to_json() const {
  return {{"window", window_}, {"count", count_}, {"mean", to_vec(mean_)}};
}

ParameterAverage ParameterAverage::from_config(const ConfigNode& n, int window, Eigen::Index size) {
  n.expect_keys({"window", "count", "mean"});
  ParameterAverage a(window);
  n.integer("window", window, window);
  a.count_ = n.integer("count", 0, std::numeric_limits<long long>::max());
  if (a.count_ > 0) a.mean_ = read_vec(n.at("mean"), int(size), -1e300, 1e300);
  return a;
}

}  // namespace bipedlab
