#include "rec/replay.h"

#include <algorithm>
#include <cmath>

#include "core/observation.h"

namespace bipedlab::rec {

namespace {

Eigen::Vector3d v3(const wire::Vec3& v) { return {v.x(), v.y(), v.z()}; }

double angle_deg(const Eigen::Vector3d& a, const Eigen::Vector3d& b) {
  const double na = a.norm(), nb = b.norm();
  if (na < 1e-12 || nb < 1e-12) return 0.0;
  // atan2 of sine and cosine: exact 0 for equal vectors (acos loses ~1e-6° near 1)
  return std::atan2(a.cross(b).norm(), a.dot(b)) * 180.0 / M_PI;
}

bool same_calibration(const ImuCalibration& a, const ImuCalibration& b) {
  return a.has_gyro == b.has_gyro && a.has_accel == b.has_accel &&
         (!a.has_gyro || a.gyro_bias == b.gyro_bias) &&
         (!a.has_accel || a.accel_bias == b.accel_bias);
}

// running RMS / max of one compared quantity
struct Stat {
  double sum2 = 0.0, max = 0.0;
  std::uint64_t n = 0;
  void add(double e) {
    sum2 += e * e;
    max = std::max(max, std::fabs(e));
    ++n;
  }
  double rms() const { return n ? std::sqrt(sum2 / double(n)) : 0.0; }
  nlohmann::json json() const { return {{"rms", rms()}, {"max", max}}; }
};

// the forward speed (m/s) of a head-frame velocity: along the head's x axis made horizontal
double forward_of(const Eigen::Vector3d& v, const Eigen::Vector3d& gravity) {
  Observation o;
  o.lin_vel = v;
  o.gravity = gravity;
  return forward_speed(o);
}

// the truth comparison of one estimate stream (the thesis's figures, as sim/ins_eval names them)
// over every frame, and over the walking frames alone (gait and external modes) with the mean
// forward speeds the learner's reward and a walk's speed are made of
struct TruthStats {
  Stat vel_imu, vel_km, vel_fused, grav_fused, grav_imu;
  Stat walk_vel_km, walk_vel_fused, walk_grav_fused;
  double walk_fwd_fused = 0.0, walk_fwd_km = 0.0, walk_fwd_true = 0.0;
  void add(const Estimate& e, const wire::GroundTruth& t, bool walking) {
    const Eigen::Vector3d v = v3(t.imu_lin_vel()), g = v3(t.gravity_imu());
    vel_imu.add((e.imu.lin_vel - v).norm());
    vel_km.add((e.model.lin_vel - v).norm());
    vel_fused.add((e.fused.lin_vel - v).norm());
    grav_fused.add(angle_deg(e.fused.gravity, g));
    grav_imu.add(angle_deg(e.imu.gravity, g));
    if (!walking) return;
    walk_vel_km.add((e.model.lin_vel - v).norm());
    walk_vel_fused.add((e.fused.lin_vel - v).norm());
    walk_grav_fused.add(angle_deg(e.fused.gravity, g));
    walk_fwd_fused += forward_of(e.fused.lin_vel, e.fused.gravity);
    walk_fwd_km += forward_of(e.model.lin_vel, e.fused.gravity);
    walk_fwd_true += forward_of(v, g);
  }
  nlohmann::json json() const {
    const double n = static_cast<double>(std::max<std::uint64_t>(walk_vel_km.n, 1));
    return {{"vel_rms_imu", vel_imu.rms()},
            {"vel_rms_km", vel_km.rms()},
            {"vel_rms_fused", vel_fused.rms()},
            {"gravity_err_deg_imu", grav_imu.rms()},
            {"gravity_err_deg_fused", grav_fused.rms()},
            {"walking",
             {{"frames", walk_vel_km.n},
              {"vel_rms_km", walk_vel_km.rms()},
              {"vel_rms_fused", walk_vel_fused.rms()},
              {"gravity_err_deg_fused", walk_grav_fused.rms()},
              {"speed_fused_cm_s", 100.0 * walk_fwd_fused / n},
              {"speed_km_cm_s", 100.0 * walk_fwd_km / n},
              {"speed_true_cm_s", 100.0 * walk_fwd_true / n}}}};
  }
};

}  // namespace

RawState raw_from_frame(const wire::StateFrame& f) {
  RawState r;
  r.time = f.time();
  r.cycle = f.cycle();
  for (int i = 0; i < kNumJoints && i < f.servos_size(); ++i) {
    const wire::ServoFrame& s = f.servos(i);
    ServoState& o = r.servos[static_cast<std::size_t>(i)];
    o.present_position = static_cast<std::uint16_t>(s.present_position());
    o.present_speed = static_cast<std::uint16_t>(s.present_speed());
    o.present_load = static_cast<std::uint16_t>(s.present_load());
    o.voltage = static_cast<std::uint8_t>(s.voltage_dv());
    o.temperature = static_cast<std::uint8_t>(s.temperature_c());
    o.error = static_cast<std::uint8_t>(s.error());
    o.torque_enabled = s.torque_enabled();
    o.responding = s.responding();
    o.goal_position = static_cast<std::uint16_t>(s.goal_position());
    o.torque_limit = static_cast<std::uint16_t>(s.torque_limit());
  }
  // a frame with fewer servos: the missing ones did not answer
  for (int i = f.servos_size(); i < kNumJoints; ++i)
    r.servos[static_cast<std::size_t>(i)].responding = false;
  r.gyro = v3(f.gyro());
  r.accel = v3(f.accel());
  r.touch = {f.touch_left(), f.touch_right()};
  return r;
}

ImuCalibration calibration_from_frame(const wire::StateFrame& f) {
  ImuCalibration c;
  if (!f.has_calibration()) return c;
  const wire::CalibrationStatus& s = f.calibration();
  c.has_gyro = s.has_gyro_bias();
  if (c.has_gyro) c.gyro_bias = v3(s.gyro_bias_rad_s());
  c.has_accel = s.has_accel_bias();
  if (c.has_accel) {
    c.accel_bias = v3(s.accel_bias_m_s2());
    c.accel_residual_m_s2 = s.accel_residual_m_s2();
  }
  return c;
}

Estimate estimate_from_frame(const wire::StateFrame& f) {
  const wire::Estimate& w = f.estimate();
  Estimate e;
  e.time = f.time();
  e.valid = w.valid();
  e.imu = {v3(w.gravity_imu()), v3(w.velocity_imu()), v3(w.angular_velocity_imu())};
  e.model = {v3(w.gravity_km()), v3(w.velocity_km()), v3(w.angular_velocity_km())};
  e.fused = {v3(w.gravity()), v3(w.velocity()), v3(w.angular_velocity())};
  e.force = {w.force_left(), w.force_right()};
  e.phase = w.phase();
  e.fallen = w.falling();
  return e;
}

ReplayResult replay_estimator(LogReader& log, const RobotDescription& robot,
                              const EstimatorConfig& config, const ReplayFrameFn& on_frame) {
  ReplayResult res;
  std::unique_ptr<Estimator> est;
  ImuCalibration cal;
  bool pending_reset = false, have_last = false;
  double last_time = 0.0;
  std::uint64_t last_cycle = 0, truth_frames = 0, fall_mismatch = 0;
  Stat grav_fused, grav_imu, grav_km, vel_fused, vel_imu, vel_km, angvel, phase, force;
  TruthStats truth_rec, truth_rep;
  LogRecord r;
  wire::StateFrame f;
  std::uint64_t bad = 0, first_cycle = 0;
  bool started_mid_run = false;
  while (log.next(r)) {
    if (r.kind() == RecordType::kSimControl) {
      wire::SimControl sc;
      if (sc.ParseFromString(r.payload) && sc.has_reset()) pending_reset = true;
      continue;
    }
    if (r.kind() != RecordType::kState) continue;
    if (!f.ParseFromString(r.payload)) {
      ++bad;
      continue;
    }
    if (!est) {
      first_cycle = f.cycle();
      started_mid_run = f.cycle() > 1 || f.estimate().valid();  // a loop's first step is cycle 1
      cal = calibration_from_frame(f);
      est = std::make_unique<Estimator>(robot, config, cal);
    }
    // the resident resets its estimator with a sim reset; a log recorded by an observer has no
    // command, but the robot's time starts again
    if (pending_reset || (have_last && f.time() < last_time - 1e-9)) {
      est->reset();
      ++res.resets;
      pending_reset = false;
    } else if (have_last && f.cycle() > last_cycle + 1) {
      res.gaps += f.cycle() - last_cycle - 1;
    }
    have_last = true;
    last_time = f.time();
    last_cycle = f.cycle();
    est->update(raw_from_frame(f));
    ++res.frames;
    const Estimate& mine = est->estimate();
    if (on_frame) on_frame(f, mine);
    const Estimate rec = estimate_from_frame(f);
    if (mine.valid != rec.valid) ++res.validity_mismatches;
    if (mine.valid && rec.valid) {
      ++res.compared;
      auto vdiff = [&](const Eigen::Vector3d& a, const Eigen::Vector3d& b) {
        res.max_abs_diff = std::max(res.max_abs_diff, (a - b).cwiseAbs().maxCoeff());
        return (a - b).norm();
      };
      grav_fused.add(angle_deg(mine.fused.gravity, rec.fused.gravity));
      grav_imu.add(angle_deg(mine.imu.gravity, rec.imu.gravity));
      grav_km.add(angle_deg(mine.model.gravity, rec.model.gravity));
      vdiff(mine.fused.gravity, rec.fused.gravity);
      vdiff(mine.imu.gravity, rec.imu.gravity);
      vdiff(mine.model.gravity, rec.model.gravity);
      vel_fused.add(vdiff(mine.fused.lin_vel, rec.fused.lin_vel));
      vel_imu.add(vdiff(mine.imu.lin_vel, rec.imu.lin_vel));
      vel_km.add(vdiff(mine.model.lin_vel, rec.model.lin_vel));
      angvel.add(vdiff(mine.fused.ang_vel, rec.fused.ang_vel));
      vdiff(mine.imu.ang_vel, rec.imu.ang_vel);
      vdiff(mine.model.ang_vel, rec.model.ang_vel);
      phase.add(mine.phase - rec.phase);
      force.add(std::max(std::fabs(mine.force[0] - rec.force[0]),
                         std::fabs(mine.force[1] - rec.force[1])));
      res.max_abs_diff = std::max({res.max_abs_diff, std::fabs(mine.phase - rec.phase),
                                   std::fabs(mine.force[0] - rec.force[0]),
                                   std::fabs(mine.force[1] - rec.force[1])});
      if (mine.fallen != rec.fallen) ++fall_mismatch;
      if (f.has_truth()) {
        ++truth_frames;
        const bool walking = f.mode() == wire::MODE_GAIT || f.mode() == wire::MODE_EXTERNAL;
        truth_rec.add(rec, f.truth(), walking);
        truth_rep.add(mine, f.truth(), walking);
      }
    }
    // a calibration applied at this step changes the estimator from the next step on
    const ImuCalibration now = calibration_from_frame(f);
    if (!same_calibration(now, cal)) {
      cal = now;
      est->set_calibration(cal);
      ++res.calibrations;
    }
  }
  res.stop = log.stop();
  res.started_mid_run = started_mid_run;
  res.report = {
      {"frames", res.frames},
      {"bad_frames", bad},
      {"frames_compared", res.compared},
      {"validity_mismatches", res.validity_mismatches},
      {"fall_flag_mismatches", fall_mismatch},
      {"missing_steps", res.gaps},
      {"resets", res.resets},
      {"calibration_changes", res.calibrations},
      {"max_abs_diff", res.max_abs_diff},
      {"identical", res.compared > 0 && res.max_abs_diff <= 1e-9 && res.validity_mismatches == 0},
      {"first_cycle", first_cycle},
      {"started_mid_run", started_mid_run},
      {"replay_vs_recorded",
       {{"gravity_fused_deg", grav_fused.json()},
        {"gravity_imu_deg", grav_imu.json()},
        {"gravity_km_deg", grav_km.json()},
        {"velocity_fused_m_s", vel_fused.json()},
        {"velocity_imu_m_s", vel_imu.json()},
        {"velocity_km_m_s", vel_km.json()},
        {"angular_velocity_fused_rad_s", angvel.json()},
        {"phase", phase.json()},
        {"force_n", force.json()}}}};
  if (truth_frames > 0)
    res.report["truth"] = {
        {"frames", truth_frames}, {"recorded", truth_rec.json()}, {"replayed", truth_rep.json()}};
  return res;
}

}  // namespace bipedlab::rec
