#include "learn/inverse_policy.h"

#include <cmath>
#include <cstdio>
#include <fstream>
#include <stdexcept>

namespace bipedlab {

nlohmann::json PdGains::to_json() const {
  return {{"kp", kp}, {"kv", kv}, {"max_offset_rad", max_offset}};
}

PdGains PdGains::from_config(const ConfigNode& n) {
  n.expect_keys({"kp", "kv", "max_offset_rad"});
  PdGains g;
  g.kp = n.number("kp", 0.0, 1e6);
  g.kv = n.number("kv", 0.0, 1e4);
  g.max_offset = n.number_or("max_offset_rad", 0.0, 1.0, g.max_offset);
  return g;
}

void PdAttractor::reset(const JointVector& q) {
  u_ = q;
  udot_.setZero();
  prev_ubar_ = q;
  have_ = false;
}

JointVector PdAttractor::step(const JointVector& ubar, const JointVector& q,
                              const JointVector& qdot, double dt) {
  if (g_.kp <= 0.0) return robot_->clamp(ubar);
  if (!have_) {
    prev_ubar_ = ubar;
    have_ = true;
  }
  const JointVector ubar_dot = (ubar - prev_ubar_) / dt;
  prev_ubar_ = ubar;
  const JointVector acc = g_.kv * (ubar_dot - qdot) + g_.kp * (ubar - q);  // eq. 5.10
  udot_ += acc * dt;                                                       // semi-implicit Euler
  u_ += udot_ * dt;
  for (int i = 0; i < kNumJoints; ++i) {
    const double lo = std::max(ubar[i] - g_.max_offset, robot_->joint(i).min_rad);
    const double hi = std::min(ubar[i] + g_.max_offset, robot_->joint(i).max_rad);
    if (u_[i] < lo || u_[i] > hi) {
      u_[i] = std::min(std::max(u_[i], lo), hi);
      udot_[i] = 0.0;
    }
  }
  return u_;
}

void write_file_atomic(const std::string& path, const std::string& text) {
  const std::string tmp = path + ".tmp";
  {
    std::ofstream f(tmp, std::ios::binary | std::ios::trunc);
    if (!f) throw std::runtime_error(path + ": cannot write (" + tmp + ")");
    f << text;
    f.flush();
    if (!f) throw std::runtime_error(path + ": write failed");
  }
  if (std::rename(tmp.c_str(), path.c_str()) != 0)
    throw std::runtime_error(path + ": cannot rename " + tmp + " to it");
}

namespace {
nlohmann::json matrix_rows(const Eigen::MatrixXd& m) {
  // one row per sample (column of m)
  nlohmann::json rows = nlohmann::json::array();
  for (Eigen::Index c = 0; c < m.cols(); ++c)
    rows.push_back(std::vector<double>(m.col(c).data(), m.col(c).data() + m.rows()));
  return rows;
}

Eigen::MatrixXd read_rows(const ConfigNode& n, int dim, std::size_t count) {
  if (n.size() != count)
    n.fail("expected " + std::to_string(count) + " rows, got " + std::to_string(n.size()));
  Eigen::MatrixXd m(dim, Eigen::Index(count));
  for (std::size_t i = 0; i < count; ++i) {
    const auto v = n.at(i).as_numbers(std::size_t(dim), -1e9, 1e9);
    m.col(Eigen::Index(i)) = Eigen::Map<const Eigen::VectorXd>(v.data(), dim);
  }
  return m;
}

void expect_format(const ConfigNode& n, const char* format, int version) {
  if (n.string("format") != format) n.at("format").fail(std::string("expected \"") + format + "\"");
  const long long v = n.integer("version", 0, 1000000);
  if (v != version)
    n.at("version").fail("version " + std::to_string(v) + " is not supported (this build reads " +
                         std::to_string(version) + ")");
}
}  // namespace

void InverseDataset::save(const std::string& path, const RobotDescription& robot) const {
  nlohmann::json j = {{"format", "bipedlab-ip-dataset"},
                      {"version", kVersion},
                      {"state", state_set_name(state)},
                      {"state_names", state_names(state, robot)},
                      {"samples", size()},
                      {"time", time},
                      {"run", run},
                      {"x", matrix_rows(x)},
                      {"u_rad", matrix_rows(u)},
                      {"meta", meta.is_null() ? nlohmann::json::object() : meta}};
  write_file_atomic(path, j.dump());
}

InverseDataset InverseDataset::load(const std::string& path) {
  const ConfigNode n = ConfigNode::load_file(path);
  n.expect_keys({"format", "version", "state", "state_names", "samples", "time", "run", "x",
                 "u_rad", "meta"});
  expect_format(n, "bipedlab-ip-dataset", kVersion);
  InverseDataset d;
  if (!parse_state_set(n.string("state"), d.state)) n.at("state").fail("expected reduced or full");
  const auto count = std::size_t(n.integer("samples", 1, 100000000));
  if (n.at("state_names").size() != std::size_t(state_dim(d.state)))
    n.at("state_names")
        .fail("expected " + std::to_string(state_dim(d.state)) + " names for a " +
              state_set_name(d.state) + " state");
  d.x = read_rows(n.at("x"), state_dim(d.state), count);
  d.u = read_rows(n.at("u_rad"), kNumJoints, count);
  d.time = n.at("time").as_numbers(count, -1e9, 1e9);
  for (double v : n.at("run").as_numbers(count, 0, 1e6)) d.run.push_back(int(v));
  d.meta = n.at("meta").json();
  return d;
}

JointVector InversePolicy::act(const Observation& o, const RobotDescription& robot) const {
  const Eigen::VectorXd y = output.invert(net.forward(input.apply(state_vector(state, o))));
  JointVector u = y;
  return robot.clamp(u);
}

void InversePolicy::save(const std::string& path) const {
  nlohmann::json j = {{"format", "bipedlab-policy"},
                      {"version", kVersion},
                      {"state", state_set_name(state)},
                      {"inverse_prediction",
                       {{"net", net.to_json()},
                        {"input_scaler", input.to_json()},
                        {"output_scaler", output.to_json()}}},
                      {"pd", pd.to_json()},
                      {"actor", actor},
                      {"meta", meta.is_null() ? nlohmann::json::object() : meta}};
  write_file_atomic(path, j.dump());
}

InversePolicy InversePolicy::parse(const std::string& text, const std::string& origin) {
  const ConfigNode n = ConfigNode::parse(text, origin);
  n.expect_keys({"format", "version", "state", "inverse_prediction", "pd", "actor", "meta"});
  expect_format(n, "bipedlab-policy", kVersion);
  InversePolicy p;
  if (!parse_state_set(n.string("state"), p.state)) n.at("state").fail("expected reduced or full");
  const ConfigNode ip = n.at("inverse_prediction");
  ip.expect_keys({"net", "input_scaler", "output_scaler"});
  p.net = Mlp::from_config(ip.at("net"));
  if (p.net.inputs() != state_dim(p.state))
    ip.at("net").fail("the network has " + std::to_string(p.net.inputs()) + " inputs, a " +
                      state_set_name(p.state) + " state has " + std::to_string(state_dim(p.state)));
  if (p.net.outputs() != kNumJoints)
    ip.at("net").fail("the network has " + std::to_string(p.net.outputs()) + " outputs, expected " +
                      std::to_string(kNumJoints) + " joint commands");
  p.input = Standardizer::from_config(ip.at("input_scaler"), p.net.inputs());
  p.output = Standardizer::from_config(ip.at("output_scaler"), p.net.outputs());
  p.pd = PdGains::from_config(n.at("pd"));
  if (n.has("actor")) p.actor = n.at("actor").json();
  if (n.has("meta")) p.meta = n.at("meta").json();
  return p;
}

InversePolicy InversePolicy::load(const std::string& path) {
  std::ifstream f(path, std::ios::binary);
  if (!f) throw ConfigError(path + ": cannot open the policy file");
  std::string text((std::istreambuf_iterator<char>(f)), std::istreambuf_iterator<char>());
  return parse(text, path);
}

JointVector PolicyController::command(const Observation& o, const JointVector* du) {
  constexpr int kHipYaw[2] = {6, 7};  // l_hip_yaw, r_hip_yaw
  JointVector ubar;
  if (added_yaw_[0] != 0.0 || added_yaw_[1] != 0.0) {
    Observation seen = o;
    for (int s = 0; s < 2; ++s) seen.q[kHipYaw[s]] -= added_yaw_[s];
    ubar = policy_.act(seen, robot_);
  } else {
    ubar = policy_.act(o, robot_);
  }
  for (int s = 0; s < 2; ++s) added_yaw_[s] = du ? (*du)[kHipYaw[s]] : 0.0;
  if (du) ubar += *du;
  return pd_.step(robot_.clamp(ubar), o.q, o.qdot, kControlPeriod);  // eq. 5.10
}

}  // namespace bipedlab
