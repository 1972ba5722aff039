#include "sim/sim_backend.h"

#include <algorithm>
#include <cmath>
#include <thread>

#include "core/ax12.h"
#include "core/config.h"

namespace bipedlab::sim {

namespace {
constexpr double kPi = 3.14159265358979323846;
constexpr double kDeg = kPi / 180.0;
constexpr double kG = 9.81;
constexpr double kRadPerUnit = ax12::kDegPerPositionUnit * kDeg;
constexpr double kNoLoadRadS = ax12::kNoLoadSpeedRpm * 2.0 * kPi / 60.0;
constexpr double kStallPowerW = 12.0 * 1.5;  // copper loss at stall, 12 V × 1.5 A
constexpr std::uint8_t kShutdownMask = ax12::kErrOverheating | ax12::kErrOverload;  // default 36
constexpr double kGyroLsb = 0.05 * kDeg;     // ADIS16360: 0.05 °/s per LSB
constexpr double kAccelLsb = 3.333e-3 * kG;  // 3.333 mg per LSB
constexpr double kGyroRange = 300.0 * kDeg;  // ±300 °/s
constexpr double kAccelRange = 18.0 * kG;    // ±18 g

double quantise(double v, double lsb, double range) {
  return std::clamp(std::round(v / lsb) * lsb, -range, range);
}
}  // namespace

SimBackend::SimBackend(const RobotDescription& robot, std::shared_ptr<const RobotModel> model,
                       const SimConfig& config, std::uint64_t seed, Clock clock)
    : robot_(robot),
      rm_(std::move(model)),
      nominal_(config),
      cfg_(config),
      clock_(clock),
      seed_(seed),
      rng_(seed) {}

SimBackend::~SimBackend() = default;

Result SimBackend::configure() {
  // a private copy of the model, scaled by the sim config (randomisable per instance)
  model_.reset(mj_copyModel(nullptr, rm_->model()));
  if (!model_) {
    error_ = "cannot copy the MuJoCo model";
    return Result::kError;
  }
  mjModel* m = model_.get();
  m->opt.timestep = cfg_.timestep_s;
  substeps_ = static_cast<int>(std::lround(kControlPeriod / cfg_.timestep_s));
  scale_model();
  data_.reset(mj_makeData(m));
  speed_ring_.assign(static_cast<std::size_t>(std::lround(cfg_.speed_lag_s / kControlPeriod)) + 1,
                     std::array<double, kNumJoints>{});
  configured_ = true;
  reset(seed_);
  return Result::kOk;
}

Result SimBackend::activate() {
  if (!configured_) {
    error_ = "activate() before configure()";
    return Result::kError;
  }
  active_ = true;
  next_tick_ = std::chrono::steady_clock::now();
  return Result::kOk;
}

Result SimBackend::deactivate() {
  for (Servo& s : servos_) s.torque_enable = false;
  active_ = false;
  return Result::kOk;
}

void SimBackend::scale_model() {
  const mjModel* base = rm_->model();
  mjModel* m = model_.get();
  for (int g = 0; g < m->ngeom; ++g)
    m->geom_friction[3 * g] = base->geom_friction[3 * g] * cfg_.friction_scale;
  for (int b = 0; b < m->nbody; ++b) {
    m->body_mass[b] = base->body_mass[b] * cfg_.mass_scale;
    for (int k = 0; k < 3; ++k)
      m->body_inertia[3 * b + k] = base->body_inertia[3 * b + k] * cfg_.mass_scale;
  }
  for (int v = 0; v < m->nv; ++v) {
    m->dof_damping[v] = base->dof_damping[v] * cfg_.joint_damping_scale;
    m->dof_frictionloss[v] = base->dof_frictionloss[v] * cfg_.joint_friction_scale;
  }
}

int SimBackend::body_id(const std::string& name) const {
  int id = mj_name2id(model_.get(), mjOBJ_BODY, name.c_str());
  if (id < 0) throw ConfigError("sim: no body named '" + name + "'");
  return id;
}

double SimBackend::total_mass_kg() const {
  double kg = 0.0;
  for (int b = 0; b < model_->nbody; ++b) kg += model_->body_mass[b];
  return kg;
}

// each servo's horn calibration error, uniform in ± calibration_offset_deg, from a stream of its
// own: without offsets no draw is made, so every other random stream is the same
void SimBackend::draw_calibration_offsets(std::uint64_t seed) {
  if (cfg_.calibration_offset_deg <= 0.0) return;
  std::mt19937_64 rng(seed ^ 0x6a09e667f3bcc908ULL);
  std::uniform_real_distribution<double> u(-cfg_.calibration_offset_deg * kDeg,
                                           cfg_.calibration_offset_deg * kDeg);
  for (Servo& s : servos_) s.offset = u(rng);
}

void SimBackend::reset(std::uint64_t seed, double settle_s, const PhysicsVariation& physics) {
  const std::string bad = physics.invalid();
  if (!bad.empty()) throw ConfigError("sim reset: physics." + bad + " out of its range");
  cfg_ = nominal_;
  cfg_.friction_scale *= physics.friction_scale;
  cfg_.mass_scale *= physics.mass_scale;
  cfg_.strength_scale *= physics.strength_scale;
  if (physics.voltage > 0.0) cfg_.voltage = physics.voltage;
  if (model_) scale_model();
  seed_ = seed;
  rng_.seed(seed);
  const mjModel* m = model_.get();
  mjData* d = data_.get();
  mj_resetData(m, d);
  // each seed is a slightly different robot start: joint angles near the standing posture
  std::normal_distribution<double> n01(0.0, 1.0);
  JointVector start = standing_;
  for (int i = 0; i < kNumJoints; ++i)
    start[i] = robot_.joint(i).clamp(start[i] + cfg_.reset_posture_noise_deg * kDeg * n01(rng_));
  rm_->set_joints(d, start);
  // put the lowest sole on the floor
  d->qpos[2] = 0.0;
  mj_kinematics(m, d);
  double lowest = std::min(d->site_xpos[3 * rm_->sole_site(Side::kLeft) + 2],
                           d->site_xpos[3 * rm_->sole_site(Side::kRight) + 2]);
  d->qpos[2] = -lowest + 0.0005;
  mj_forward(m, d);
  for (int k = 0; k < 3; ++k) warn_count_[static_cast<std::size_t>(k)] = 0;
  for (int w : {mjWARN_BADQACC, mjWARN_BADQPOS, mjWARN_BADQVEL}) d->warning[w].number = 0;
  diverged_ = false;
  pushes_.clear();
  holds_.clear();
  // servos hold the standing posture, as a robot that was standing
  std::normal_distribution<double> temp_jitter(0.0, 0.5);
  for (int i = 0; i < kNumJoints; ++i) {
    Servo& s = servos_[static_cast<std::size_t>(i)];
    s = Servo{};
    s.goal = static_cast<std::uint16_t>(robot_.joint(i).position_from_angle(standing_[i]));
    s.torque_enable = true;
    s.setpoint = start[i];
    s.temperature = cfg_.ambient_c + temp_jitter(rng_);
    s.strength = std::clamp(1.0 + cfg_.unit_variation * n01(rng_), 0.5, 1.5) *
                 cfg_.group_strength[static_cast<std::size_t>(servo_group(robot_.joint(i).name))];
    // the 59 rpm no-load speed is the output's, with the gear's friction and damping (the
    // joint's frictionloss and damping in the MJCF): the motor alone turns a little faster,
    // τ_stall (1 − ω0/ω_m) = friction + damping · ω0; the model's nominal losses: a gear that
    // wore (joint_*_scale) slows the output, not the motor
    const int dof = rm_->dof_adr(i);
    const double stall = ax12::kStallTorqueNm * s.strength * cfg_.strength_scale;
    const mjModel* nominal = rm_->model();
    const double loss = nominal->dof_frictionloss[dof] + nominal->dof_damping[dof] * kNoLoadRadS;
    s.motor_no_load = kNoLoadRadS * stall / std::max(0.2 * stall, stall - loss);
  }
  draw_calibration_offsets(seed);
  for (auto& r : speed_ring_) r.fill(0.0);
  ring_pos_ = 0;
  // start-up biases of the IMU, drawn from the seed at power-up (the first reset): placing the
  // robot back on its feet does not power-cycle the IMU, so a calibration stays valid; with
  // bias_redrawn_on_reset every reset is a power-up. The draws are made either way, so the
  // other random streams of a reset do not depend on the choice.
  Eigen::Vector3d gb, ab;
  for (int k = 0; k < 3; ++k) gb[k] = cfg_.gyro_bias_deg_s * kDeg * n01(rng_);
  for (int k = 0; k < 3; ++k) ab[k] = cfg_.accel_bias_mg * 1e-3 * kG * n01(rng_);
  if (!powered_up_ || cfg_.bias_redrawn_on_reset) {
    gyro_bias_ = gb;
    accel_bias_ = ab;
    powered_up_ = true;
  }
  // settle on the floor, then restart the clock
  time_ = 0.0;
  int steps = static_cast<int>(std::lround(settle_s / kControlPeriod));
  for (int k = 0; k < steps * substeps_ && !diverged_; ++k) physics_step();
  time_ = 0.0;
  cycle_ = 0;
  d->time = 0.0;
  update_truth();
}

void SimBackend::servo_torques(double dt) {
  const mjModel* m = model_.get();
  mjData* d = data_.get();
  const double vscale = cfg_.voltage / 12.0;
  const double stall = ax12::kStallTorqueNm * cfg_.strength_scale * vscale;
  const double margin = cfg_.compliance_margin * kRadPerUnit;
  const double slope = cfg_.compliance_slope * kRadPerUnit;
  const double punch = cfg_.punch / 1023.0;
  for (int i = 0; i < kNumJoints; ++i) {
    Servo& s = servos_[static_cast<std::size_t>(i)];
    const Joint& j = robot_.joint(i);
    const double q = d->qpos[rm_->qpos_adr(i)];
    const double w = d->qvel[rm_->dof_adr(i)];
    const double st = stall * s.strength;
    double tau = 0.0;
    if (!s.torque_enable || s.torque_limit == 0) {
      s.setpoint = q;  // a relaxed servo's profile starts where the joint is
      s.saturated_s = 0.0;
    } else {
      // the servo's profile moves towards the goal no faster than the moving-speed register
      const double goal = j.angle_from_position(s.goal) + s.offset;  // the horn's error
      const double cap = ax12::rad_s_from_moving_speed(s.moving_speed);
      const double step = std::isinf(cap) ? 1e9 : cap * dt;
      s.setpoint += std::clamp(goal - s.setpoint, -step, step);
      // compliance: no drive inside the margin, then punch + a ramp over the slope
      const double e = s.setpoint - q;
      const double limit = s.torque_limit / 1023.0;
      double duty = 0.0;
      if (std::fabs(e) > margin)
        duty = std::copysign(std::min(1.0, punch + (std::fabs(e) - margin) / slope), e);
      duty = std::clamp(duty, -limit, limit);
      // DC motor behind the gear: torque = stall · (duty − ω/ω_no-load), current-limited;
      // this caps the speed at 59 rpm (12 V) with no load
      tau = std::clamp(st * (duty - w / (s.motor_no_load * vscale)), -st * limit, st * limit);
      const bool saturated = std::fabs(duty) >= limit - 1e-12 && std::fabs(w) < 0.1 * kNoLoadRadS;
      s.saturated_s = saturated ? s.saturated_s + dt : 0.0;
    }
    s.torque = tau;
    s.power_acc += kStallPowerW * (tau / (ax12::kStallTorqueNm * vscale)) *
                   (tau / (ax12::kStallTorqueNm * vscale)) * dt;
    d->ctrl[rm_->actuator(i)] = tau;
  }
  (void)m;
}

void SimBackend::physics_step() {
  const mjModel* m = model_.get();
  mjData* d = data_.get();
  const double dt = m->opt.timestep;
  servo_torques(dt);
  // external pushes and spring holds
  mju_zero(d->xfrc_applied, 6 * m->nbody);
  for (const Push& p : pushes_)
    if (time_ < p.until)
      for (int k = 0; k < 3; ++k) d->xfrc_applied[6 * p.body + k] += p.force[k];
  mj_step(m, d);
  // holds: the torso hold freezes the floating base; a limb hold keeps its joints' angles
  for (const Hold& h : holds_) {
    if (time_ >= h.until) continue;
    if (h.body == rm_->torso_body()) {
      for (int k = 0; k < 7; ++k) d->qpos[k] = h.qpos[static_cast<std::size_t>(k)];
      for (int k = 0; k < 6; ++k) d->qvel[k] = 0.0;
    }
    for (std::size_t j = 0; j < h.joints.size(); ++j) {
      d->qpos[h.joints[j][0]] = h.angles[j];
      d->qvel[h.joints[j][1]] = 0.0;
    }
  }
  time_ += dt;
  if (check_divergence()) diverged_ = true;
}

bool SimBackend::check_divergence() {
  // MuJoCo 2.2.2 resets the data silently on bad accelerations: watch its warning counters
  const mjData* d = data_.get();
  bool bad = false;
  const int kinds[3] = {mjWARN_BADQACC, mjWARN_BADQPOS, mjWARN_BADQVEL};
  for (int k = 0; k < 3; ++k) {
    if (d->warning[kinds[k]].number > warn_count_[static_cast<std::size_t>(k)]) bad = true;
    warn_count_[static_cast<std::size_t>(k)] = d->warning[kinds[k]].number;
  }
  for (int k = 0; k < model_->nq && !bad; ++k) bad = !std::isfinite(d->qpos[k]);
  if (bad && !diverged_) {
    error_ = "simulation diverged at t = " + std::to_string(time_) +
             " s (bad acceleration/position/velocity); reset required";
  }
  return bad;
}

Result SimBackend::write(const ServoCommand& cmd) {
  if (!active_) {
    error_ = "write() while not active";
    return Result::kError;
  }
  for (int i = 0; i < kNumJoints; ++i) {
    auto k = static_cast<std::size_t>(i);
    Servo& s = servos_[k];
    if (s.silent) continue;  // a silent servo hears nothing either
    // an out-of-range value is refused by the servo with the range error bit
    s.range_error =
        cmd.goal_position[k] > 1023 || cmd.moving_speed[k] > 1023 || cmd.torque_limit[k] > 1023;
    if (s.range_error) continue;
    s.goal = cmd.goal_position[k];
    s.moving_speed = cmd.moving_speed[k];
    s.torque_enable = cmd.torque_enable[k];
    // the torque-limit register is written when the commanded value changes, so that a
    // shutdown (limit 0) stays until the operator rewrites a limit
    if (cmd.torque_limit[k] != s.last_written_limit) {
      s.torque_limit = cmd.torque_limit[k];
      s.last_written_limit = cmd.torque_limit[k];
    }
  }
  return Result::kOk;
}

Result SimBackend::read(RawState& state) {
  if (!active_) {
    error_ = "read() while not active";
    return Result::kError;
  }
  if (diverged_) return Result::kError;
  if (clock_ == Clock::kRealTime) {
    // pace at 100 Hz of wall clock; an overrun is counted and skipped, never caught up
    next_tick_ += std::chrono::microseconds(10000);
    auto now = std::chrono::steady_clock::now();
    if (now > next_tick_ + std::chrono::microseconds(10000)) {
      ++overruns_;
      next_tick_ = now;
    } else {
      std::this_thread::sleep_until(next_tick_);
    }
  }
  for (Servo& s : servos_) s.power_acc = 0.0;
  for (int k = 0; k < substeps_; ++k) {
    physics_step();
    if (diverged_) return Result::kError;
  }
  ++cycle_;
  time_ = static_cast<double>(cycle_) * kControlPeriod;  // no drift from summing dt
  sample_sensors(state);
  update_truth();
  return Result::kOk;
}

void SimBackend::sample_sensors(RawState& st) {
  const mjData* d = data_.get();
  const double vscale = cfg_.voltage / 12.0;
  // the present-speed register lags: report the speed of speed_lag_s ago
  auto& slot = speed_ring_[ring_pos_];
  for (int i = 0; i < kNumJoints; ++i) slot[static_cast<std::size_t>(i)] = d->qvel[rm_->dof_adr(i)];
  const std::size_t oldest = (ring_pos_ + 1) % speed_ring_.size();
  const auto& lagged = speed_ring_[oldest];
  ring_pos_ = oldest;

  st.time = time_;
  st.cycle = cycle_;
  for (int i = 0; i < kNumJoints; ++i) {
    auto k = static_cast<std::size_t>(i);
    Servo& s = servos_[k];
    const Joint& j = robot_.joint(i);
    // temperature: first order towards ambient + R_th · mean copper loss
    const double p = s.power_acc / kControlPeriod;
    s.temperature += (cfg_.ambient_c + cfg_.thermal_resistance_c_per_w * p - s.temperature) *
                     (kControlPeriod / cfg_.thermal_time_constant_s);
    std::uint8_t err = s.forced_error;
    if (s.temperature >= robot_.temperature_limit()) err |= ax12::kErrOverheating;
    if (s.saturated_s >= cfg_.overload_time_s) err |= ax12::kErrOverload;
    if (s.range_error) err |= ax12::kErrRange;
    if (cfg_.voltage < 6.0 || cfg_.voltage > 14.0) err |= ax12::kErrInputVoltage;
    s.error = err;
    // shutdown: the servo sets its torque limit to 0 and keeps it until rewritten
    if (err & kShutdownMask) s.torque_limit = 0;
    if (s.silent) {
      st.servos[k] = s.last_reported;
      st.servos[k].responding = false;
      continue;
    }
    ServoState& o = st.servos[k];
    o.present_position =
        static_cast<std::uint16_t>(j.position_from_angle(d->qpos[rm_->qpos_adr(i)] - s.offset));
    o.present_speed = ax12::raw_from_speed_rad_s(j.servo_velocity(lagged[k]));
    o.present_load =
        ax12::raw_from_load_fraction(j.servo_velocity(s.torque) / (ax12::kStallTorqueNm * vscale));
    o.voltage = ax12::raw_from_volts(cfg_.voltage);
    o.temperature = static_cast<std::uint8_t>(std::clamp(std::lround(s.temperature), 0L, 255L));
    o.error = s.error;
    o.torque_enabled = s.torque_enable;
    o.responding = true;
    o.goal_position = s.goal;
    o.torque_limit = s.torque_limit;
    s.last_reported = o;
  }
  // IMU: truth + bias (slow random walk) + white noise, quantised to the ADIS16360's LSBs
  std::normal_distribution<double> n01(0.0, 1.0);
  const double sq = std::sqrt(kControlPeriod);
  for (int k = 0; k < 3; ++k) {
    gyro_bias_[k] += cfg_.gyro_drift_deg_s_per_sqrt_s * kDeg * sq * n01(rng_);
    accel_bias_[k] += cfg_.accel_drift_mg_per_sqrt_s * 1e-3 * kG * sq * n01(rng_);
    double g = d->sensordata[rm_->gyro_adr() + k] + gyro_bias_[k] +
               cfg_.gyro_noise_deg_s * kDeg * n01(rng_);
    double a = d->sensordata[rm_->accel_adr() + k] + accel_bias_[k] +
               cfg_.accel_noise_mg * 1e-3 * kG * n01(rng_);
    st.gyro[k] = quantise(g, kGyroLsb, kGyroRange);
    st.accel[k] = quantise(a, kAccelLsb, kAccelRange);
  }
  st.touch[0] = d->sensordata[rm_->touch_adr(Side::kLeft)] > cfg_.touch_threshold_n;
  st.touch[1] = d->sensordata[rm_->touch_adr(Side::kRight)] > cfg_.touch_threshold_n;
}

void SimBackend::update_truth() {
  const mjModel* m = model_.get();
  const mjData* d = data_.get();
  GroundTruth& t = truth_;
  t.time = time_;
  const int torso = rm_->torso_body();
  t.base_pos = Eigen::Vector3d(d->xpos[3 * torso], d->xpos[3 * torso + 1], d->xpos[3 * torso + 2]);
  t.base_quat = Eigen::Quaterniond(d->xquat[4 * torso], d->xquat[4 * torso + 1],
                                   d->xquat[4 * torso + 2], d->xquat[4 * torso + 3]);
  Eigen::Matrix3d r;
  site_pose(d, rm_->imu_site(), r, t.imu_pos);
  mjtNum vel[6];
  mj_objectVelocity(m, d, mjOBJ_SITE, rm_->imu_site(), vel, 1);  // [rot, lin], local frame
  t.imu_ang_vel = Eigen::Vector3d(vel[0], vel[1], vel[2]);
  t.imu_lin_vel = Eigen::Vector3d(vel[3], vel[4], vel[5]);
  t.gravity_imu = r.transpose() * Eigen::Vector3d(0, 0, -kG);
  for (int k = 0; k < 3; ++k) {
    t.gyro_true[k] = d->sensordata[rm_->gyro_adr() + k];
    t.accel_true[k] = d->sensordata[rm_->accel_adr() + k];
  }
  t.foot_force = {0.0, 0.0};
  for (int c = 0; c < d->ncon; ++c) {
    const mjContact& con = d->contact[c];
    for (Side s : {Side::kLeft, Side::kRight}) {
      int sole = rm_->sole_geom(s);
      if ((con.geom1 == sole && con.geom2 == rm_->floor_geom()) ||
          (con.geom2 == sole && con.geom1 == rm_->floor_geom())) {
        mjtNum f[6];
        mj_contactForce(m, d, c, f);
        t.foot_force[s == Side::kLeft ? 0 : 1] += f[0];
      }
    }
  }
  const double thr = cfg_.touch_threshold_n;
  t.support = (t.foot_force[0] < thr && t.foot_force[1] < thr)
                  ? -1
                  : (t.foot_force[0] >= t.foot_force[1] ? 0 : 1);
  Eigen::Vector3d z = t.base_quat.toRotationMatrix().col(2);
  t.tilt_deg = std::acos(std::clamp(z.z(), -1.0, 1.0)) / kDeg;
  t.fallen = t.tilt_deg > cfg_.fall_tilt_deg || t.base_pos.z() < 0.10;
  t.q = rm_->joints(d);
  t.qdot = rm_->joint_velocities(d);
}

void SimBackend::apply_force(const std::string& body, const Eigen::Vector3d& force,
                             double duration_s) {
  pushes_.push_back({body_id(body), force, time_ + duration_s});
}

void SimBackend::hold_body(const std::string& body, double duration_s) {
  Hold h;
  h.body = body_id(body);
  h.until = time_ + duration_s;
  const mjModel* m = model_.get();
  const mjData* d = data_.get();
  for (int k = 0; k < 7; ++k) h.qpos[static_cast<std::size_t>(k)] = d->qpos[k];
  // a limb: every hinge between the body and the torso
  for (int b = h.body; b > 0 && b != rm_->torso_body(); b = m->body_parentid[b])
    for (int j = m->body_jntadr[b]; j >= 0 && j < m->body_jntadr[b] + m->body_jntnum[b]; ++j) {
      if (m->jnt_type[j] != mjJNT_HINGE) continue;
      h.joints.push_back({m->jnt_qposadr[j], m->jnt_dofadr[j]});
      h.angles.push_back(d->qpos[m->jnt_qposadr[j]]);
    }
  holds_.push_back(h);
}

void SimBackend::inject_fault(int joint, const ServoFault& fault) {
  Servo& s = servos_.at(static_cast<std::size_t>(joint));
  s.forced_error = 0;
  s.silent = false;
  switch (fault.kind) {
    case ServoFault::Kind::kNone:
      break;
    case ServoFault::Kind::kErrorBits:
      s.forced_error = fault.bits;
      break;
    case ServoFault::Kind::kOverheat:
      s.temperature = robot_.temperature_limit() + 5.0;
      break;
    case ServoFault::Kind::kSilence:
      s.silent = true;
      break;
  }
}

bool SimBackend::recover(int joint, std::string* why) {
  if (joint < -1 || joint >= kNumJoints) {
    if (why) *why = "sim: no joint " + std::to_string(joint);
    return false;
  }
  for (int i = 0; i < kNumJoints; ++i) {
    Servo& s = servos_[static_cast<std::size_t>(i)];
    // a silent servo hears nothing, as in write()
    if ((joint < 0 || joint == i) && !s.silent) s.torque_limit = s.last_written_limit;
  }
  return true;
}

void SimBackend::set_imu_bias(const Eigen::Vector3d& gyro_rad_s,
                              const Eigen::Vector3d& accel_m_s2) {
  gyro_bias_ = gyro_rad_s;
  accel_bias_ = accel_m_s2;
}

}  // namespace bipedlab::sim
