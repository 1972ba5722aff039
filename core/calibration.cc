#include "core/calibration.h"

#include <fcntl.h>
#include <unistd.h>

#include <Eigen/Dense>
#include <algorithm>
#include <cerrno>
#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <cstring>
#include <fstream>
#include <sstream>
#include <stdexcept>
#include <utility>

namespace bipedlab {

namespace {
constexpr double kPi = 3.14159265358979323846;
constexpr double kDeg = kPi / 180.0;

std::string fmt(double v, int precision = 3) {
  std::ostringstream s;
  s.setf(std::ios::fixed);
  s.precision(precision);
  s << v;
  return s.str();
}

int samples_for(double seconds) {
  return std::max(1, static_cast<int>(std::lround(seconds / kControlPeriod)));
}

Eigen::Vector3d vector3(const ConfigNode& n, double lo, double hi) {
  std::vector<double> v = n.as_numbers(3, lo, hi);
  return Eigen::Vector3d(v[0], v[1], v[2]);
}

nlohmann::json json3(const Eigen::Vector3d& v) { return {v.x(), v.y(), v.z()}; }

Eigen::Matrix3d rotation_of(const Eigen::Vector3d& phi) {
  const double a = phi.norm();
  if (a < 1e-15) return Eigen::Matrix3d::Identity();
  return Eigen::AngleAxisd(a, phi / a).toRotationMatrix();
}
}  // namespace

// ---------------------------------------------------------------------------------------------
// config

CalibrationConfig CalibrationConfig::from_node(const ConfigNode& n) {
  n.expect_keys({"gyro_duration_s", "posture_duration_s", "min_postures", "block_s",
                 "max_gyro_std_deg_s", "max_accel_std_m_s2", "max_accel_drift_m_s2",
                 "max_joint_motion_units", "min_posture_separation_deg", "posture_tilt_deg",
                 "gravity_m_s2"});
  CalibrationConfig c;
  c.gyro_duration_s = n.number("gyro_duration_s", 1.0, 600.0);
  c.posture_duration_s = n.number("posture_duration_s", 0.1, 60.0);
  c.min_postures = static_cast<int>(n.integer("min_postures", 4, 50));
  c.block_s = n.number("block_s", 0.1, 10.0);
  if (c.block_s > c.gyro_duration_s || c.block_s > c.posture_duration_s)
    n.at("block_s").fail("must not exceed gyro_duration_s and posture_duration_s");
  c.max_gyro_std_deg_s = n.number("max_gyro_std_deg_s", 0.01, 100.0);
  c.max_accel_std_m_s2 = n.number("max_accel_std_m_s2", 0.001, 10.0);
  c.max_accel_drift_m_s2 = n.number("max_accel_drift_m_s2", 0.001, 10.0);
  c.max_joint_motion_units = static_cast<int>(n.integer("max_joint_motion_units", 0, 1023));
  c.min_posture_separation_deg = n.number("min_posture_separation_deg", 0.0, 90.0);
  c.posture_tilt_deg = n.number("posture_tilt_deg", 5.0, 30.0);
  c.gravity_m_s2 = n.number("gravity_m_s2", 9.7, 9.9);
  return c;
}

// ---------------------------------------------------------------------------------------------
// calibration file

nlohmann::json ImuCalibration::to_json() const {
  nlohmann::json j = {{"format", kFormat}, {"version", kVersion}};
  if (has_gyro) j["gyro"] = {{"bias_rad_s", json3(gyro_bias)}, {"duration_s", gyro_duration_s}};
  if (has_accel)
    j["accel"] = {{"bias_m_s2", json3(accel_bias)},
                  {"postures", accel_postures},
                  {"residual_m_s2", accel_residual_m_s2}};
  return j;
}

void ImuCalibration::save(const std::string& path) const {
  const std::string text = to_json().dump(2) + "\n";
  // the temporary file beside the target (same file system: rename is atomic)
  const std::string tmp = path + ".tmp." + std::to_string(::getpid());
  const int fd = ::open(tmp.c_str(), O_WRONLY | O_CREAT | O_TRUNC | O_CLOEXEC, 0644);
  if (fd < 0) throw ConfigError(path + ": cannot open file for writing");
  std::size_t done = 0;
  bool ok = true;
  while (ok && done < text.size()) {
    const ssize_t n = ::write(fd, text.data() + done, text.size() - done);
    if (n < 0 && errno == EINTR) continue;
    ok = n > 0;
    if (ok) done += static_cast<std::size_t>(n);
  }
  const int err = ok ? 0 : errno;
  ok = ok && ::fsync(fd) == 0;
  ok = (::close(fd) == 0) && ok;
  if (!ok || std::rename(tmp.c_str(), path.c_str()) != 0) {
    const std::string why = std::strerror(err ? err : errno);
    std::remove(tmp.c_str());
    throw ConfigError(path + ": write error (" + why + ")");
  }
}

std::string ImuCalibration::default_path() {
  const char* xdg = std::getenv("XDG_CONFIG_HOME");
  std::string dir;
  if (xdg && *xdg) {
    dir = xdg;
  } else {
    const char* home = std::getenv("HOME");
    dir = std::string(home && *home ? home : ".") + "/.config";
  }
  return dir + "/bipedlab/imu-calibration.json";
}

namespace {
ImuCalibration calibration_from(const ConfigNode& root) {
  root.expect_keys({"format", "version", "gyro", "accel", "comment"});
  if (root.string("format") != ImuCalibration::kFormat)
    root.at("format").fail(std::string("expected \"") + ImuCalibration::kFormat + "\"");
  root.integer("version", ImuCalibration::kVersion, ImuCalibration::kVersion);
  ImuCalibration c;
  if (root.has("gyro")) {
    ConfigNode g = root.at("gyro");
    g.expect_keys({"bias_rad_s", "duration_s"});
    c.has_gyro = true;
    c.gyro_bias = vector3(g.at("bias_rad_s"), -1.0, 1.0);  // ±57 °/s: far beyond any real bias
    c.gyro_duration_s = g.number("duration_s", 0.0, 1e6);
  }
  if (root.has("accel")) {
    ConfigNode a = root.at("accel");
    a.expect_keys({"bias_m_s2", "postures", "residual_m_s2"});
    c.has_accel = true;
    c.accel_bias = vector3(a.at("bias_m_s2"), -5.0, 5.0);
    c.accel_postures = static_cast<int>(a.integer("postures", 0, 1000));
    c.accel_residual_m_s2 = a.number("residual_m_s2", 0.0, 100.0);
  }
  return c;
}
}  // namespace

ImuCalibration ImuCalibration::load(const std::string& path) {
  return calibration_from(ConfigNode::load_file(path));
}

ImuCalibration ImuCalibration::parse(const std::string& text, const std::string& origin) {
  return calibration_from(ConfigNode::parse(text, origin));
}

// ---------------------------------------------------------------------------------------------
// stillness

StillnessCheck::StillnessCheck(const CalibrationConfig& config)
    : cfg_(config), block_n_(samples_for(config.block_s)) {
  restart();
}

void StillnessCheck::restart() {
  n_ = 0;
  g_sum_.setZero();
  g_sq_.setZero();
  a_sum_.setZero();
  a_sq_.setZero();
  have_first_ = false;
  have_first_block_ = false;
  reason_.clear();
}

bool StillnessCheck::add(const RawState& raw, std::string& why) {
  if (!raw.gyro.allFinite() || !raw.accel.allFinite()) {
    why = "non-finite IMU sample at t = " + fmt(raw.time) + " s";
    reason_ = "non-finite IMU sample";
    return false;
  }
  if (!have_first_) {
    for (std::size_t i = 0; i < first_pos_.size(); ++i)
      first_pos_[i] = raw.servos[i].present_position;
    have_first_ = true;
  }
  for (std::size_t i = 0; i < first_pos_.size(); ++i) {
    if (!raw.servos[i].responding) continue;
    const int moved = std::abs(static_cast<int>(raw.servos[i].present_position) -
                               static_cast<int>(first_pos_[i]));
    if (moved > cfg_.max_joint_motion_units) {
      why = std::string("joint ") + kJointNames[i] + " moved " + std::to_string(moved) +
            " servo units (limit " + std::to_string(cfg_.max_joint_motion_units) +
            "): the robot is not static";
      reason_ = std::string("joint ") + kJointNames[i] + " moved " + std::to_string(moved) +
                " servo units > limit " + std::to_string(cfg_.max_joint_motion_units);
      return false;
    }
  }
  g_sum_ += raw.gyro;
  g_sq_ += raw.gyro.cwiseAbs2();
  a_sum_ += raw.accel;
  a_sq_ += raw.accel.cwiseAbs2();
  if (++n_ < block_n_) return true;
  const double n = static_cast<double>(n_);
  const Eigen::Vector3d gm = g_sum_ / n, am = a_sum_ / n;
  const double g_std = std::sqrt((g_sq_ / n - gm.cwiseAbs2()).cwiseMax(0.0).maxCoeff()) / kDeg;
  const double a_std = std::sqrt((a_sq_ / n - am.cwiseAbs2()).cwiseMax(0.0).maxCoeff());
  n_ = 0;
  g_sum_.setZero();
  g_sq_.setZero();
  a_sum_.setZero();
  a_sq_.setZero();
  if (g_std > cfg_.max_gyro_std_deg_s) {
    why = "gyro std " + fmt(g_std, 2) + " deg/s over " + fmt(cfg_.block_s, 1) + " s (limit " +
          fmt(cfg_.max_gyro_std_deg_s, 2) + "): the robot is not static";
    reason_ =
        "gyro std " + fmt(g_std, 2) + " °/s > limit " + fmt(cfg_.max_gyro_std_deg_s, 2) + " °/s";
    return false;
  }
  if (a_std > cfg_.max_accel_std_m_s2) {
    why = "accelerometer std " + fmt(a_std, 3) + " m/s^2 over " + fmt(cfg_.block_s, 1) +
          " s (limit " + fmt(cfg_.max_accel_std_m_s2, 3) + "): the robot is not static";
    reason_ = "accelerometer std " + fmt(a_std, 3) + " m/s² > limit " +
              fmt(cfg_.max_accel_std_m_s2, 3) + " m/s²";
    return false;
  }
  if (!have_first_block_) {
    first_accel_mean_ = am;
    have_first_block_ = true;
  } else if ((am - first_accel_mean_).norm() > cfg_.max_accel_drift_m_s2) {
    why = "accelerometer mean moved " + fmt((am - first_accel_mean_).norm(), 3) + " m/s^2 (limit " +
          fmt(cfg_.max_accel_drift_m_s2, 3) + "): the robot is turning";
    reason_ = "accelerometer mean moved " + fmt((am - first_accel_mean_).norm(), 3) +
              " m/s² > limit " + fmt(cfg_.max_accel_drift_m_s2, 3) + " m/s²";
    return false;
  }
  return true;
}

// ---------------------------------------------------------------------------------------------
// gyro

GyroBiasCalibration::GyroBiasCalibration(const CalibrationConfig& config)
    : cfg_(config), still_(config), needed_(samples_for(config.gyro_duration_s)) {}

void GyroBiasCalibration::restart() {
  still_.restart();
  n_ = 0;
  sum_.setZero();
  status_ = Status::kCollecting;
  message_.clear();
}

GyroBiasCalibration::Status GyroBiasCalibration::add(const RawState& raw) {
  if (status_ != Status::kCollecting) return status_;
  std::string why;
  if (!still_.add(raw, why)) {
    status_ = Status::kRejected;
    message_ = "gyro calibration rejected after " + fmt(n_ * kControlPeriod, 2) + " s: " + why;
    return status_;
  }
  sum_ += raw.gyro;
  if (++n_ >= needed_) status_ = Status::kDone;
  return status_;
}

double GyroBiasCalibration::progress() const {
  return std::min(1.0, static_cast<double>(n_) / static_cast<double>(needed_));
}

Eigen::Vector3d GyroBiasCalibration::bias() const {
  return n_ > 0 ? Eigen::Vector3d(sum_ / static_cast<double>(n_)) : Eigen::Vector3d::Zero();
}

// ---------------------------------------------------------------------------------------------
// accelerometer

AccelBiasFit fit_accel_bias(const std::vector<Eigen::Vector3d>& samples, double gravity) {
  AccelBiasFit fit;
  const auto n = static_cast<Eigen::Index>(samples.size());
  if (n < 3) {
    fit.message = "eq 4.4 needs at least 3 postures, got " + std::to_string(n);
    return fit;
  }
  // residuals r_i = ‖a_i − b‖ − g and their Jacobian dr_i/db = −(a_i − b)ᵀ / ‖a_i − b‖
  auto evaluate = [&](const Eigen::Vector3d& b, Eigen::VectorXd& r, Eigen::MatrixXd& j) {
    r.resize(n);
    j.resize(n, 3);
    for (Eigen::Index i = 0; i < n; ++i) {
      const Eigen::Vector3d d = samples[static_cast<std::size_t>(i)] - b;
      const double norm = std::max(d.norm(), 1e-9);
      r[i] = norm - gravity;
      j.row(i) = -d.transpose() / norm;
    }
    return 0.5 * r.squaredNorm();  // eq 4.4: f(a_b) = ½ Σ (‖a_i − a_b‖ − a_g)²
  };
  Eigen::Vector3d b = Eigen::Vector3d::Zero();
  Eigen::VectorXd r;
  Eigen::MatrixXd j;
  double cost = evaluate(b, r, j);
  double lambda = 1e-3;
  int it = 0;
  for (; it < 200; ++it) {
    const Eigen::Matrix3d h = j.transpose() * j;
    const Eigen::Vector3d grad = j.transpose() * r;
    Eigen::Matrix3d damped = h;
    damped.diagonal() += lambda * h.diagonal().cwiseMax(1e-12);
    const Eigen::Vector3d step = damped.ldlt().solve(-grad);  // Levenberg-Marquardt step
    Eigen::VectorXd r2;
    Eigen::MatrixXd j2;
    const double cost2 = evaluate(b + step, r2, j2);
    if (cost2 <= cost) {
      b += step;
      const bool converged = step.norm() < 1e-13 || cost - cost2 < 1e-20;
      cost = cost2;
      r = r2;
      j = j2;
      lambda = std::max(lambda * 0.1, 1e-12);
      if (converged) break;
    } else {
      lambda *= 10.0;
      if (lambda > 1e12) break;
    }
  }
  fit.iterations = it + 1;
  fit.bias = b;
  fit.residual_rms = std::sqrt(2.0 * cost / static_cast<double>(n));
  Eigen::JacobiSVD<Eigen::MatrixXd> svd(j);
  fit.min_singular = svd.singularValues().minCoeff();
  if (!b.allFinite()) {
    fit.message = "the fit diverged";
    return fit;
  }
  // each row of the Jacobian is a unit vector along a posture's gravity: postures in a single
  // plane or around a single direction leave a bias component unobservable
  if (fit.min_singular < 0.1) {
    fit.message = "the postures do not span the three axes (smallest singular value " +
                  fmt(fit.min_singular, 3) + " < 0.1): tilt the robot in more directions";
    return fit;
  }
  fit.ok = true;
  return fit;
}

std::vector<CalibrationPosture> accel_calibration_postures(const RobotDescription& robot,
                                                           const JointVector& standing,
                                                           double tilt_deg) {
  const Kinematics kin(robot);
  auto log_so3 = [](const Eigen::Matrix3d& r) -> Eigen::Vector3d {
    const Eigen::AngleAxisd aa(r);
    return aa.angle() * aa.axis();
  };
  // everything in the left sole's frame: the head, the right sole and the pelvis
  const Eigen::Isometry3d head0 = kin.head_in_foot(standing, Side::kLeft);
  const Eigen::Isometry3d foot0 = kin.swing_foot_in_foot(standing, Side::kLeft);
  const Eigen::Vector3d pelvis0 = kin.pelvis_in_foot(standing, Side::kLeft).translation();
  constexpr int kLeg[12] = {kLHipYaw,     kRHipYaw,     kLHipRoll,   kRHipRoll,
                            kLHipPitch,   kRHipPitch,   kLKnee,      kRKnee,
                            kLAnklePitch, kRAnklePitch, kLAnkleRoll, kRAnkleRoll};
  using Residual = Eigen::Matrix<double, 11, 1>;
  auto residual = [&](const JointVector& q, const Eigen::Matrix3d& head_target) {
    Residual r;
    r.segment<3>(0) = log_so3(head_target.transpose() * kin.head_in_foot(q, Side::kLeft).linear());
    const Eigen::Isometry3d foot = kin.swing_foot_in_foot(q, Side::kLeft);
    r.segment<3>(3) = log_so3(foot0.linear().transpose() * foot.linear());  // flat, same yaw
    r.segment<3>(6) = foot.translation() - foot0.translation();             // in place
    r.segment<2>(9) = (kin.pelvis_in_foot(q, Side::kLeft).translation() - pelvis0).head<2>();
    return r;
  };
  const double t = tilt_deg * kDeg;
  // head tilts (rotation vectors in the sole frame): forward = pitch about +y (x forward, y
  // left, z up), left = roll about −x
  const std::array<std::pair<const char*, Eigen::Vector3d>, 5> targets = {{
      {"standing", Eigen::Vector3d::Zero()},
      {"forward", Eigen::Vector3d(0, t, 0)},
      {"backward", Eigen::Vector3d(0, -t, 0)},
      {"left", Eigen::Vector3d(-t, 0, 0)},
      {"right", Eigen::Vector3d(t, 0, 0)},
  }};
  std::vector<CalibrationPosture> out;
  for (const auto& [name, tilt] : targets) {
    const Eigen::Matrix3d head_target = rotation_of(tilt) * head0.linear();
    JointVector q = standing;
    Residual r = residual(q, head_target);
    for (int it = 0; it < 100 && r.norm() > 1e-10; ++it) {
      // damped least squares over the 12 leg joints: the smallest joint change (numerical J)
      Eigen::Matrix<double, 11, 12> j;
      for (int c = 0; c < 12; ++c) {
        JointVector qp = q, qm = q;
        qp[kLeg[c]] += 1e-6;
        qm[kLeg[c]] -= 1e-6;
        j.col(c) = (residual(qp, head_target) - residual(qm, head_target)) / 2e-6;
      }
      const Eigen::Matrix<double, 11, 11> jj =
          j * j.transpose() + 1e-9 * Eigen::Matrix<double, 11, 11>::Identity();
      const Eigen::Matrix<double, 12, 1> dq = -j.transpose() * jj.ldlt().solve(r);
      for (int c = 0; c < 12; ++c) q[kLeg[c]] += dq[c];
      r = residual(q, head_target);
    }
    if (r.norm() > 1e-6)
      throw std::runtime_error(std::string("calibration posture '") + name +
                               "' is out of reach of the legs");
    if (!robot.within_limits(q))
      throw std::runtime_error(std::string("calibration posture '") + name +
                               "' is outside the joint limits");
    out.push_back({name, q, tilt});
  }
  return out;
}

AccelBiasCalibration::AccelBiasCalibration(const CalibrationConfig& config)
    : cfg_(config), still_(config), needed_(samples_for(config.posture_duration_s)) {}

void AccelBiasCalibration::restart() {
  means_.clear();
  names_.clear();
  status_ = Status::kIdle;
  message_.clear();
  fit_ = AccelBiasFit{};
}

void AccelBiasCalibration::begin_posture(const std::string& name) {
  still_.restart();
  n_ = 0;
  sum_.setZero();
  name_ = name.empty() ? "posture " + std::to_string(means_.size() + 1) : name;
  status_ = Status::kCollecting;
  message_.clear();
}

AccelBiasCalibration::Status AccelBiasCalibration::add(const RawState& raw) {
  if (status_ != Status::kCollecting) return status_;
  std::string why;
  if (!still_.add(raw, why)) {
    status_ = Status::kRejected;
    message_ = "accelerometer calibration: " + name_ + " rejected: " + why;
    return status_;
  }
  sum_ += raw.accel;
  if (++n_ < needed_) return status_;
  const Eigen::Vector3d mean = sum_ / static_cast<double>(n_);
  for (std::size_t i = 0; i < means_.size(); ++i) {
    const double c = std::clamp(mean.normalized().dot(means_[i].normalized()), -1.0, 1.0);
    const double angle = std::acos(c) / kDeg;
    if (angle < cfg_.min_posture_separation_deg) {
      status_ = Status::kRejected;
      message_ = "accelerometer calibration: " + name_ + " is only " + fmt(angle, 1) +
                 " deg from " + names_[i] + " (need " + fmt(cfg_.min_posture_separation_deg, 1) +
                 " deg): tilt the robot further";
      return status_;
    }
  }
  means_.push_back(mean);
  names_.push_back(name_);
  status_ = Status::kPostureDone;
  return status_;
}

double AccelBiasCalibration::progress() const {
  return std::min(1.0, static_cast<double>(n_) / static_cast<double>(needed_));
}

bool AccelBiasCalibration::solve() {
  if (postures() < cfg_.min_postures) {
    message_ = "accelerometer calibration needs " + std::to_string(cfg_.min_postures) +
               " postures, got " + std::to_string(postures());
    fit_ = AccelBiasFit{};
    fit_.message = message_;
    return false;
  }
  fit_ = fit_accel_bias(means_, cfg_.gravity_m_s2);
  if (!fit_.ok) message_ = "accelerometer calibration failed: " + fit_.message;
  return fit_.ok;
}

}  // namespace bipedlab
