#include "sim/ins_eval.h"

#include <chrono>
#include <cmath>
#include <deque>
#include <stdexcept>

namespace bipedlab::sim {

namespace {
constexpr double kPi = 3.14159265358979323846;

int steps_of(double seconds) { return static_cast<int>(std::lround(seconds / kControlPeriod)); }

double angle_deg(const Eigen::Vector3d& a, const Eigen::Vector3d& b) {
  const double na = a.norm(), nb = b.norm();
  if (na < 1e-12 || nb < 1e-12) return 180.0;
  return std::acos(std::clamp(a.dot(b) / (na * nb), -1.0, 1.0)) * 180.0 / kPi;
}

// the head frame's forward (x) axis made horizontal by a gravity vector in the head frame
Eigen::Vector3d forward_axis(const Eigen::Vector3d& gravity) {
  const Eigen::Vector3d down = gravity.normalized();
  Eigen::Vector3d x = Eigen::Vector3d::UnitX() - down * down.x();
  return x.norm() > 1e-6 ? Eigen::Vector3d(x.normalized()) : Eigen::Vector3d::UnitX();
}

Eigen::Vector3d heading_of(const Eigen::Quaterniond& q) {
  Eigen::Vector3d x = q.toRotationMatrix().col(0);
  x.z() = 0.0;
  return x.norm() > 1e-6 ? Eigen::Vector3d(x.normalized()) : Eigen::Vector3d::UnitX();
}

bool step(SimBackend& b, const RobotDescription& robot, const JointVector& q, RawState& s) {
  return b.write(ServoCommand::hold(robot, q)) == Result::kOk && b.read(s) == Result::kOk;
}
}  // namespace

SimCalibrationResult calibrate_imu(SimBackend& backend, const RobotDescription& robot,
                                   const CalibrationConfig& config,
                                   const SimCalibrationOptions& options) {
  SimCalibrationResult r;
  backend.set_standing_posture(options.standing);
  backend.reset(options.seed);
  if (options.after_reset) options.after_reset(backend);
  if (backend.activate() != Result::kOk) {
    r.message = backend.last_error();
    return r;
  }
  // the resident's procedure (core/calibration_procedure.h), its goals written straight to the
  // servos: one implementation for the simulated and the real robot
  CalibrationProcedureOptions po;
  po.gyro = options.gyro;
  po.accel = options.accel;
  po.transition_s = options.transition_s;
  po.settle_s = options.settle_s;
  CalibrationProcedure proc(robot, config, po);
  RawState s;
  long long steps = 1;
  if (!step(backend, robot, options.standing, s)) {
    r.message = backend.last_error();
    return r;
  }
  if (proc.start(options.standing, joint_angles(robot, s))) {
    for (;;) {
      const JointVector& goal = proc.step(s, joint_angles(robot, s));
      if (!proc.running()) break;
      ++steps;
      if (!step(backend, robot, goal, s)) {
        proc.abort(backend.last_error());
        break;
      }
    }
  }
  r.postures = proc.postures();
  r.posture_means = proc.posture_means();
  r.sim_time_s = static_cast<double>(steps) * kControlPeriod;
  if (proc.state() != CalibrationState::kDone) {
    r.message = proc.progress().text;
    return r;
  }
  r.calibration = proc.result();
  r.ok = true;
  return r;
}

InsEvalResult run_ins_eval(SimBackend& backend, const RobotDescription& robot, const Gait& gait,
                           const EstimatorConfig& config, const InsEvalOptions& options,
                           const InsEvalHook& hook) {
  InsEvalResult r;
  const JointVector& p0 = gait.postures[0];
  if (options.calibrate_gyro || options.calibrate_accel) {
    SimCalibrationOptions co;
    co.seed = options.seed;
    co.standing = p0;
    co.gyro = options.calibrate_gyro;
    co.accel = options.calibrate_accel;
    r.calibration = calibrate_imu(backend, robot, config.calibration, co);
    if (!r.calibration.ok) {
      r.error = true;
      r.error_message = "calibration: " + r.calibration.message;
      return r;
    }
  } else {
    r.calibration.ok = true;
    r.calibration.message = "not run";
  }
  Estimator est(robot, config, r.calibration.calibration);
  backend.set_standing_posture(p0);
  backend.reset(options.seed);
  if (backend.activate() != Result::kOk) {
    r.error = true;
    r.error_message = backend.last_error();
    return r;
  }
  RawState s;
  double update_s = 0.0;
  long long updates = 0;
  auto feed = [&](bool walking) {
    const auto t0 = std::chrono::steady_clock::now();
    est.update(s);
    update_s += std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
    ++updates;
    if (hook) hook({s, est.estimate(), backend.ground_truth(), walking});
  };
  for (int k = 0; k < steps_of(options.stand_s); ++k) {
    if (!step(backend, robot, p0, s)) {
      r.error = true;
      r.error_message = backend.last_error();
      return r;
    }
    feed(false);
  }

  const int total = steps_of(options.duration_s);
  const int window = std::min(total, steps_of(options.speed_window_s));
  const int lag = est.delay_steps();
  const double touch = backend.config().touch_threshold_n;
  std::deque<Eigen::Vector3d> truth_vel;  // the truth of the last τ_d, for the aligned model
  std::deque<Eigen::Vector3d> fused_g;    // the fused gravity of the last τ_d
  double sq_imu = 0, sq_model = 0, sq_aligned = 0, sq_fused = 0;
  double sq_g_imu = 0, sq_g_model = 0, sq_g_fused = 0, sq_w_imu = 0, sq_w_model = 0;
  int n = 0, n_aligned = 0, single = 0, agree = 0, dbl = 0, agree_dbl = 0;
  double fwd_est = 0, fwd_true = 0, fwd_model = 0;
  int n_fwd = 0;
  Eigen::Vector3d window_start = backend.ground_truth().base_pos;
  Eigen::Vector3d window_heading = heading_of(backend.ground_truth().base_quat);
  bool window_fell = false;
  double episode_t0 = 0.0;
  for (int c = 0; c < total; ++c) {
    const double t = c * kControlPeriod;
    if (!step(backend, robot, gait.at_time(t - episode_t0), s)) {
      r.error = true;
      r.error_message = backend.last_error();
      break;
    }
    feed(true);
    const GroundTruth& g = backend.ground_truth();
    const Estimate& e = est.estimate();
    r.duration_s = t + kControlPeriod;
    r.max_tilt_deg = std::max(r.max_tilt_deg, g.tilt_deg);
    if (c == total - window) {
      window_start = g.base_pos;
      window_heading = heading_of(g.base_quat);
    }
    truth_vel.push_back(g.imu_lin_vel);
    if (static_cast<int>(truth_vel.size()) > lag + 1) truth_vel.pop_front();
    fused_g.push_back(e.fused.gravity);
    if (static_cast<int>(fused_g.size()) > lag + 1) fused_g.pop_front();
    if (g.fallen) {
      ++r.falls;
      if (c >= total - window) window_fell = true;
      backend.reset(options.seed + static_cast<std::uint64_t>(r.falls));
      est.reset();
      truth_vel.clear();
      fused_g.clear();
      episode_t0 = t + kControlPeriod;
      continue;
    }
    if (!e.valid) continue;
    if (e.fallen) ++r.fall_alarms;
    ++n;
    sq_imu += (e.imu.lin_vel - g.imu_lin_vel).squaredNorm();
    sq_model += (e.model.lin_vel - g.imu_lin_vel).squaredNorm();
    sq_fused += (e.fused.lin_vel - g.imu_lin_vel).squaredNorm();
    if (static_cast<int>(truth_vel.size()) == lag + 1) {
      sq_aligned += (e.model.lin_vel - truth_vel.front()).squaredNorm();
      ++n_aligned;
    }
    sq_g_imu += std::pow(angle_deg(e.imu.gravity, g.gravity_imu), 2);
    sq_g_model += std::pow(angle_deg(e.model.gravity, g.gravity_imu), 2);
    sq_g_fused += std::pow(angle_deg(e.fused.gravity, g.gravity_imu), 2);
    sq_w_imu += (e.imu.ang_vel - g.imu_ang_vel).squaredNorm();
    sq_w_model += (e.model.ang_vel - g.imu_ang_vel).squaredNorm();
    const bool l = g.foot_force[0] >= touch, rr = g.foot_force[1] >= touch;
    if (l != rr) {
      ++single;
      if (e.support == g.support) ++agree;
    } else if (l && rr) {
      ++dbl;
      if (e.support == g.support) ++agree_dbl;
    }
    if (c >= total - window) {
      fwd_est += e.fused.lin_vel.dot(forward_axis(e.fused.gravity));
      // the model's velocity describes t − τ_d, in the head frame of then
      fwd_model += e.model.lin_vel.dot(forward_axis(fused_g.front()));
      fwd_true += g.imu_lin_vel.dot(forward_axis(g.gravity_imu));
      ++n_fwd;
    }
  }
  backend.deactivate();
  auto rms = [](double sq, int k) { return k > 0 ? std::sqrt(sq / k) : 0.0; };
  r.samples = n;
  r.vel_rms_imu = rms(sq_imu, n);
  r.vel_rms_model = rms(sq_model, n);
  r.vel_rms_fused = rms(sq_fused, n);
  r.vel_rms_model_aligned = rms(sq_aligned, n_aligned);
  r.gravity_err_deg_imu = rms(sq_g_imu, n);
  r.gravity_err_deg_model = rms(sq_g_model, n);
  r.gravity_err_deg_fused = rms(sq_g_fused, n);
  r.ang_vel_rms_imu = rms(sq_w_imu, n);
  r.ang_vel_rms_model = rms(sq_w_model, n);
  r.single_support_s = single * kControlPeriod;
  r.phase_agreement = single > 0 ? static_cast<double>(agree) / single : 0.0;
  r.phase_agreement_double = dbl > 0 ? static_cast<double>(agree_dbl) / dbl : 0.0;
  r.speed_est_cm_s = n_fwd > 0 ? 100.0 * fwd_est / n_fwd : 0.0;
  r.speed_true_cm_s = n_fwd > 0 ? 100.0 * fwd_true / n_fwd : 0.0;
  r.speed_model_cm_s = n_fwd > 0 ? 100.0 * fwd_model / n_fwd : 0.0;
  if (!window_fell && window > 0)
    r.speed_world_cm_s = 100.0 *
                         (backend.ground_truth().base_pos - window_start).dot(window_heading) /
                         (window * kControlPeriod);
  r.estimator_us_per_step = updates > 0 ? 1e6 * update_s / static_cast<double>(updates) : 0.0;
  return r;
}

nlohmann::json to_json(const InsEvalResult& r) {
  nlohmann::json j = {{"duration_s", r.duration_s},
                      {"samples", r.samples},
                      {"vel_rms_imu", r.vel_rms_imu},
                      {"vel_rms_model", r.vel_rms_model},
                      {"vel_rms_model_aligned", r.vel_rms_model_aligned},
                      {"vel_rms_fused", r.vel_rms_fused},
                      {"gravity_err_deg_imu", r.gravity_err_deg_imu},
                      {"gravity_err_deg_model", r.gravity_err_deg_model},
                      {"gravity_err_deg_fused", r.gravity_err_deg_fused},
                      {"ang_vel_rms_imu", r.ang_vel_rms_imu},
                      {"ang_vel_rms_model", r.ang_vel_rms_model},
                      {"phase_agreement", r.phase_agreement},
                      {"single_support_s", r.single_support_s},
                      {"phase_agreement_double", r.phase_agreement_double},
                      {"speed_est_cm_s", r.speed_est_cm_s},
                      {"speed_true_cm_s", r.speed_true_cm_s},
                      {"speed_model_cm_s", r.speed_model_cm_s},
                      {"speed_world_cm_s", r.speed_world_cm_s},
                      {"estimator_us_per_step", r.estimator_us_per_step},
                      {"falls", r.falls},
                      {"fall_alarms", r.fall_alarms},
                      {"max_tilt_deg", r.max_tilt_deg},
                      {"ok", !r.error}};
  nlohmann::json cal = {{"ok", r.calibration.ok},
                        {"message", r.calibration.message},
                        {"sim_time_s", r.calibration.sim_time_s}};
  if (r.calibration.ok) cal.update(r.calibration.calibration.to_json());
  j["calibration"] = cal;
  if (r.error) j["error"] = r.error_message;
  return j;
}

}  // namespace bipedlab::sim
