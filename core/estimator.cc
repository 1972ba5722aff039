#include "core/estimator.h"

#include <algorithm>
#include <cmath>

#include "core/config.h"

namespace bipedlab {

namespace {
constexpr double kPi = 3.14159265358979323846;
constexpr double kDeg = kPi / 180.0;

int steps_of(double seconds) { return static_cast<int>(std::lround(seconds / kControlPeriod)); }

// the rotation of angle |φ| about φ (exact, also for small angles)
Eigen::Matrix3d rotation(const Eigen::Vector3d& phi) {
  const double a = phi.norm();
  if (a < 1e-12) return Eigen::Matrix3d::Identity();
  return Eigen::AngleAxisd(a, phi / a).toRotationMatrix();
}

EstimatorConfig config_from(const ConfigNode& root) {
  root.expect_keys(
      {"format", "version", "comment", "imu", "model", "fusion", "fall", "calibration"});
  if (root.string("format") != "bipedlab-estimator")
    root.at("format").fail("expected \"bipedlab-estimator\"");
  root.integer("version", 1, 1);
  EstimatorConfig c;
  ConfigNode imu = root.at("imu");
  imu.expect_keys({"gravity_m_s2", "init_duration_s"});
  c.gravity_m_s2 = imu.number("gravity_m_s2", 9.7, 9.9);
  c.init_duration_s = imu.number("init_duration_s", 0.01, 10.0);
  ConfigNode m = root.at("model");
  m.expect_keys({"joint_velocity_source", "difference_steps", "mass_kg", "force_split",
                 "support_hysteresis", "contact", "sole_half_length_m", "sole_half_width_m",
                 "contact_softness_m"});
  c.velocity_source =
      m.choice("joint_velocity_source", {"register", "position_difference"}) == "register"
          ? JointVelocitySource::kRegister
          : JointVelocitySource::kPositionDifference;
  c.difference_steps = static_cast<int>(m.integer("difference_steps", 1, 50));
  c.mass_kg = m.number("mass_kg", 0.1, 100.0);
  c.force_split = m.choice("force_split", {"lateral", "foot_line"}) == "lateral"
                      ? ForceSplit::kLateral
                      : ForceSplit::kFootLine;
  c.support_hysteresis = m.number("support_hysteresis", 0.0, 0.9);
  if (m.has("contact"))
    c.contact = m.choice("contact", {"flat", "rolling"}) == "flat" ? FootContact::kFlat
                                                                   : FootContact::kRolling;
  c.sole_half_length_m = m.number_or("sole_half_length_m", 0.001, 0.5, c.sole_half_length_m);
  c.sole_half_width_m = m.number_or("sole_half_width_m", 0.001, 0.5, c.sole_half_width_m);
  c.contact_softness_m = m.number_or("contact_softness_m", 1e-5, 0.1, c.contact_softness_m);
  ConfigNode f = root.at("fusion");
  f.expect_keys({"beta_v", "beta_g", "delay_s"});
  c.beta_v = f.number("beta_v", 0.0, 1.0);
  c.beta_g = f.number("beta_g", 0.0, 1.0);
  c.delay_s = f.number("delay_s", 0.0, 0.5);
  const double ratio = c.delay_s / kControlPeriod;
  if (std::fabs(ratio - std::round(ratio)) > 1e-6)
    f.at("delay_s").fail("must be a multiple of the 10 ms control period");
  ConfigNode fall = root.at("fall");
  fall.expect_keys({"tilt_deg", "clear_deg"});
  c.fall_tilt_deg = fall.number("tilt_deg", 5.0, 90.0);
  c.fall_clear_deg = fall.number("clear_deg", 0.0, 90.0);
  if (c.fall_clear_deg > c.fall_tilt_deg) fall.at("clear_deg").fail("must not exceed tilt_deg");
  c.calibration = CalibrationConfig::from_node(root.at("calibration"));
  return c;
}
}  // namespace

EstimatorConfig EstimatorConfig::load(const std::string& path) {
  return config_from(ConfigNode::load_file(path));
}

EstimatorConfig EstimatorConfig::parse(const std::string& text, const std::string& origin) {
  return config_from(ConfigNode::parse(text, origin));
}

std::string EstimatorConfig::default_path() { return resource_path("robot/estimator.json"); }

// ---------------------------------------------------------------------------------------------

Estimator::Estimator(const RobotDescription& robot, const EstimatorConfig& config,
                     const ImuCalibration& calibration)
    : robot_(robot),
      cfg_(config),
      cal_(calibration),
      kin_(robot),
      delay_steps_(std::max(0, steps_of(config.delay_s))),
      init_samples_(std::max(1, steps_of(config.init_duration_s))) {
  hist_.resize(static_cast<std::size_t>(delay_steps_) + 1);
  const int joint_steps = std::max(delay_steps_, cfg_.difference_steps) + 1;
  joints_.resize(static_cast<std::size_t>(joint_steps));
  reset();
}

void Estimator::set_calibration(const ImuCalibration& calibration) {
  cal_ = calibration;
  reset();
}

void Estimator::reset() {
  initialised_ = false;
  init_n_ = 0;
  init_sum_.setZero();
  have_time_ = false;
  hist_n_ = 0;
  joints_n_ = 0;
  last_support_ = -1;
  est_.valid = false;
  est_.status = "initialising";
  est_.fallen = false;
  est_.corrected = false;
}

void Estimator::invalidate(const char* why) {
  // the values stay the last good ones; everything restarts from the next good sample
  reset();
  est_.status = why;
  est_.model_valid = false;
}

const Estimator::JointEntry& Estimator::joints_back(int steps) const {
  const int n = static_cast<int>(joints_.size());
  const int back = std::min(steps, joints_n_ - 1);
  return joints_[static_cast<std::size_t>((static_cast<int>(joints_head_) - back + n) % n)];
}

Estimator::Entry& Estimator::hist_back(int steps) {
  const int n = static_cast<int>(hist_.size());
  return hist_[static_cast<std::size_t>((static_cast<int>(hist_head_) - steps + n) % n)];
}

void Estimator::detect_phase(const JointVector& q, const std::array<bool, 2>& touch) {
  const double fg = cfg_.mass_kg * cfg_.gravity_m_s2;  // F_g
  double right_share = 0.5;
  if (!touch[0] && !touch[1]) {
    est_.force = {0.0, 0.0};
    est_.phase = 0.0;
    est_.support = -1;
    return;
  }
  if (touch[0] != touch[1]) {
    // one touch sensor: the other foot is in the air and carries nothing
    right_share = touch[1] ? 1.0 : 0.0;
  } else {
    // both feet down: static equilibrium of the robot pivoted at its CoM (the pelvis frame C),
    // everything in the left sole's frame; "horizontal" is perpendicular to the estimated
    // gravity (the sole's own x-y plane until the IMU is initialised)
    const Eigen::Isometry3d head = kin_.head_in_foot(q, Side::kLeft);
    const Eigen::Isometry3d pelvis = kin_.pelvis_in_foot(q, Side::kLeft);
    const Eigen::Vector3d c = pelvis.translation();
    const Eigen::Vector3d p_r = (head * kin_.head_in_foot(q, Side::kRight).inverse()).translation();
    Eigen::Vector3d up(0, 0, 1);
    if (initialised_) up = -(head.linear() * hist_back(0).g).normalized();
    const Eigen::Matrix3d horizontal = Eigen::Matrix3d::Identity() - up * up.transpose();
    Eigen::Vector3d axis;
    if (cfg_.force_split == ForceSplit::kLateral)
      axis = -(horizontal * pelvis.linear().col(1));  // from the left sole towards the right
    else
      axis = horizontal * p_r;  // the left sole is the origin
    const double len = axis.norm();
    if (len > 1e-3) {
      axis /= len;
      // r_l, r_r: horizontal distances from the left and right sole to the CoM
      const double r_l = c.dot(axis);
      const double r_r = (p_r - c).dot(axis);
      // eq 4.23: F_l + F_r = F_g;  eq 4.24: F_l·r_l − F_r·r_r = 0 (moments about the CoM)
      if (r_l + r_r > 1e-3) right_share = std::clamp(r_l / (r_l + r_r), 0.0, 1.0);
    }
  }
  est_.force = {fg * (1.0 - right_share), fg * right_share};
  est_.phase = 1.0 - 2.0 * right_share;  // (F_l − F_r) / F_g
  // the support leg carries more weight; near an even split the previous one is kept
  if (last_support_ < 0 || std::fabs(est_.phase) > cfg_.support_hysteresis)
    est_.support = est_.phase >= 0.0 ? 0 : 1;
  else
    est_.support = last_support_;
}

void Estimator::propagate(const Eigen::Vector3d& w, const Eigen::Vector3d& f, double dt) {
  // eq 4.1: θ = ∫ ω dt over the step (trapezoid of the two gyro samples), as a quaternion of
  // angle α about the unit axis k
  const Eigen::Vector3d theta = 0.5 * (w + last_w_) * dt;
  const double alpha = theta.norm();
  const Eigen::Quaterniond dq = alpha < 1e-15
                                    ? Eigen::Quaterniond::Identity()
                                    : Eigen::Quaterniond(Eigen::AngleAxisd(alpha, theta / alpha));
  // the head frame turned by dq: a vector fixed in the world, expressed in the head frame,
  // turns by the conjugate: x_t = dq⁻¹ x_{t−1} dq (eq 4.2, the thesis's θ being dq⁻¹)
  const Eigen::Matrix3d rt = dq.conjugate().toRotationMatrix();
  // eq 4.3: v_t = v_{t−1} + ∫ (a − g) dt, with the accelerometer's specific force f = a − g and
  // our gravity pointing down: the acceleration is f + g (trapezoid over the step)
  auto step = [&](Eigen::Vector3d& v, Eigen::Vector3d& g) {
    const Eigen::Vector3d a_prev = last_f_ + g;
    g = rt * g;                                             // eq 4.2: g_t = θ g_{t−1} θ⁻¹
    v = rt * (v + 0.5 * dt * a_prev) + 0.5 * dt * (f + g);  // eqs 4.2-4.3
  };
  step(imu_v_, imu_g_);  // IMU only, never corrected
  Entry next = hist_back(0);
  next.orientation = (next.orientation * dq).normalized();
  step(next.v, next.g);
  hist_head_ = (hist_head_ + 1) % hist_.size();
  hist_[hist_head_] = next;
  hist_n_ = std::min(hist_n_ + 1, static_cast<int>(hist_.size()));
}

void Estimator::correct(const Eigen::Vector3d& v_km) {
  // delay compensation: the kinematic model at t describes t − τ_d; correct the old estimate at
  // t − τ_d and carry the same correction through the increment to every later step of the
  // history, so that the newest entry is old' + increment (eqs 4.18, 4.20) and the next steps
  // see the corrected past (no correction is counted twice)
  const Entry& old = hist_back(delay_steps_);
  const Eigen::Vector3d e = v_km - old.v;      // eq 4.22: the fusion drives this to 0
  const Eigen::Vector3d dv = cfg_.beta_v * e;  // eq 4.19: v_old' = v_old + β_v (v_KM − v_old)
  // eq 4.21: rotate the old gravity towards ĝ_old + β_g (v_KM − v_old): a velocity error that
  // persists means the gravity is tilted along −e (the IMU integrates f + ĝ), so ĝ turns by
  // the small rotation φ = β_g (ĝ × e) / |ĝ|², i.e. ĝ' ≈ ĝ + β_g e_⊥
  const Eigen::Vector3d phi = cfg_.beta_g * old.g.cross(e) / std::max(old.g.squaredNorm(), 1e-9);
  const Eigen::Matrix3d r_old = old.orientation.toRotationMatrix();
  for (int k = delay_steps_; k >= 0; --k) {
    Entry& en = hist_back(k);
    // the correction, made in the old head frame, expressed in this entry's head frame
    const Eigen::Matrix3d r_ko = en.orientation.toRotationMatrix().transpose() * r_old;
    en.v += r_ko * dv;
    en.g = rotation(r_ko * phi) * en.g;
  }
}

Eigen::Vector3d Estimator::rolling_velocity(const JointVector& q, Side support,
                                            const Eigen::Vector3d& leg_ang_vel) {
  // the model's time t − τ_d: its joints, the gyro over the differencing window, the fused
  // gravity of then (head frame)
  const int k = cfg_.velocity_source == JointVelocitySource::kRegister
                    ? 1
                    : std::min(cfg_.difference_steps, joints_n_ - 1);
  Eigen::Vector3d gyro = Eigen::Vector3d::Zero();
  if (k <= 0 || cfg_.velocity_source == JointVelocitySource::kRegister) {
    gyro = joints_back(delay_steps_).gyro;
  } else {
    // trapezoid mean over the window the position difference spans
    for (int j = 0; j <= k; ++j) gyro += (j == 0 || j == k ? 0.5 : 1.0) * joints_back(j).gyro;
    gyro /= static_cast<double>(k);
  }
  const Eigen::Vector3d g = hist_back(delay_steps_).g;
  if (g.squaredNorm() < 1e-6) return Eigen::Vector3d::Zero();
  const Eigen::Vector3d up = -g.normalized();
  // the sole's corners in the head frame; the lowest carries the contact (softmin of heights)
  const Eigen::Isometry3d foot = kin_.head_in_foot(q, support).inverse();
  std::array<Eigen::Vector3d, 4> corner;
  std::array<double, 4> height{};
  double lowest = 1e9;
  for (int i = 0; i < 4; ++i) {
    const double x = (i & 1) ? cfg_.sole_half_length_m : -cfg_.sole_half_length_m;
    const double y = (i & 2) ? cfg_.sole_half_width_m : -cfg_.sole_half_width_m;
    corner[static_cast<std::size_t>(i)] = foot * Eigen::Vector3d(x, y, 0.0);
    height[static_cast<std::size_t>(i)] = corner[static_cast<std::size_t>(i)].dot(up);
    lowest = std::min(lowest, height[static_cast<std::size_t>(i)]);
  }
  Eigen::Vector3d p_c = Eigen::Vector3d::Zero();
  double sum = 0.0;
  for (std::size_t i = 0; i < 4; ++i) {
    const double w = std::exp(-(height[i] - lowest) / cfg_.contact_softness_m);
    p_c += w * corner[i];
    sum += w;
  }
  p_c /= sum;
  // the foot turns by the head's rotation less the leg's; p_c stays put, so the head (the
  // origin of its frame) moves by ω_foot × (0 − p_c) besides the leg's own motion
  const Eigen::Vector3d w_foot = gyro - leg_ang_vel;
  return -w_foot.cross(p_c);
}

void Estimator::update(const RawState& raw) {
  est_.time = raw.time;
  est_.corrected = false;
  if (!std::isfinite(raw.time)) return invalidate("non-finite time");
  if (!raw.gyro.allFinite() || !raw.accel.allFinite()) return invalidate("non-finite IMU sample");
  double dt = kControlPeriod;
  if (have_time_) {
    const double gap = raw.time - last_time_;
    // a backend reset (time restarts) or a long gap: the integration has lost the robot
    if (gap <= 0.0 || gap > 10.0 * kControlPeriod) {
      invalidate("time jump");
      est_.time = raw.time;
    } else {
      dt = std::clamp(gap, 0.5 * kControlPeriod, 3.0 * kControlPeriod);
    }
  }
  have_time_ = true;
  last_time_ = raw.time;

  // bias correction (calibration file)
  const Eigen::Vector3d w = raw.gyro - (cal_.has_gyro ? cal_.gyro_bias : Eigen::Vector3d::Zero());
  const Eigen::Vector3d f =
      raw.accel - (cal_.has_accel ? cal_.accel_bias : Eigen::Vector3d::Zero());

  // joint data of this step
  const JointVector q = joint_angles(robot_, raw);
  bool legs_ok = true;
  for (int i = kLHipYaw; i <= kRAnkleRoll; ++i)
    legs_ok = legs_ok && raw.servos[static_cast<std::size_t>(i)].responding;
  JointVector qdot;
  if (cfg_.velocity_source == JointVelocitySource::kRegister) {
    qdot = joint_velocities(robot_, raw);  // the speed of ~100 ms ago
  } else if (joints_n_ > 0) {
    const JointEntry& before = joints_back(cfg_.difference_steps - 1);
    const int k = std::min(cfg_.difference_steps, joints_n_);
    qdot = (q - before.q) / (k * kControlPeriod);
  } else {
    qdot.setZero();
  }

  // IMU: initial gravity (average of the first samples, the robot standing), then eqs 4.1-4.3
  if (!initialised_) {
    init_sum_ += f;
    if (++init_n_ >= init_samples_) {
      // g_in: the accelerometer reads the specific force, +g up at rest; gravity points down
      const Eigen::Vector3d g_in = -init_sum_ / static_cast<double>(init_n_);
      imu_g_ = g_in;
      imu_v_.setZero();  // v_0 = 0 (eq 4.2)
      Entry e0;
      e0.g = g_in;
      for (Entry& e : hist_) e = e0;
      hist_head_ = 0;
      hist_n_ = 1;
      last_w_ = w;
      last_f_ = f;
      initialised_ = true;
    }
  } else {
    propagate(w, f, dt);
    last_w_ = w;
    last_f_ = f;
  }

  // walking phase (eqs 4.23-4.24) on this step's joints and touch sensors
  detect_phase(q, raw.touch);
  last_support_ = est_.support;
  joints_head_ = (joints_head_ + 1) % joints_.size();
  joints_[joints_head_] = {q, est_.support, legs_ok, w};
  joints_n_ = std::min(joints_n_ + 1, static_cast<int>(joints_.size()));

  // kinematic model (eqs 4.14-4.17): gravity from this step's joints; the velocities from the
  // joint velocities, which describe t − τ_d, with the joints and support leg of t − τ_d
  const JointEntry& lagged = joints_back(delay_steps_);
  const int side_now =
      est_.support >= 0 ? est_.support : (lagged.support >= 0 ? lagged.support : 0);
  const Side now = side_now == 0 ? Side::kLeft : Side::kRight;
  const int side_old = lagged.support >= 0 ? lagged.support : side_now;
  const Side then = side_old == 0 ? Side::kLeft : Side::kRight;
  est_.model.gravity =
      kin_.gravity_in_head(q, now, Eigen::Vector3d(0, 0, -cfg_.gravity_m_s2));  // eq 4.14
  const Vector6 twist = kin_.head_twist(lagged.q, qdot, then);                  // eqs 4.15-4.17
  est_.model.lin_vel = twist.head<3>();
  if (cfg_.contact == FootContact::kRolling && initialised_ && hist_n_ > delay_steps_)
    est_.model.lin_vel += rolling_velocity(lagged.q, then, twist.tail<3>());
  est_.model.ang_vel = twist.tail<3>();
  est_.model_valid = est_.support >= 0 && legs_ok;

  if (!initialised_) {
    est_.valid = false;
    est_.status = "initialising";
    return;
  }

  // falling detection: the thesis's ‖(g_x, g_y)‖ bound, as the tilt from the upright −z
  const Eigen::Vector3d& g_now = hist_back(0).g;
  est_.tilt_deg = std::atan2(g_now.head<2>().norm(), -g_now.z()) / kDeg;
  if (est_.tilt_deg > cfg_.fall_tilt_deg) est_.fallen = true;
  if (est_.tilt_deg < cfg_.fall_clear_deg) est_.fallen = false;

  // data fusion: only with a full history, the support foot of t − τ_d on the ground, every
  // leg servo answering then and now, and not while falling (thesis §4.4.4)
  if (!est_.fallen && hist_n_ > delay_steps_ && lagged.support >= 0 && lagged.legs_ok && legs_ok &&
      est_.support >= 0) {
    correct(est_.model.lin_vel);
    est_.corrected = true;
  }

  const Entry& cur = hist_back(0);
  est_.imu = {imu_g_, imu_v_, w};
  est_.fused = {cur.g, cur.v, w};
  est_.valid = true;
  est_.status = "ok";
}

}  // namespace bipedlab
