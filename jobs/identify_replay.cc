#include "jobs/identify_replay.h"

#include <cmath>

#include "core/ax12.h"
#include "sim/sim_backend.h"

namespace bipedlab {

namespace {

constexpr double kRadToDeg = 180.0 / 3.14159265358979323846;
constexpr int kMaxLag = 30;
// each signal's scale: about its sensor's noise (docs/identify.md, "The cost")
constexpr std::array<double, kSignals> kScale = {0.3, 1.0, 2.0, 1.0, 0.1, 0.1};

ServoCommand command_of(const RawState& f) {
  ServoCommand c;
  for (std::size_t i = 0; i < static_cast<std::size_t>(kNumJoints); ++i) {
    c.goal_position[i] = f.servos[i].goal_position;
    c.moving_speed[i] = 0;  // the resident never caps it (ServoCommand::hold)
    c.torque_limit[i] = f.servos[i].torque_limit;
    c.torque_enable[i] = f.servos[i].torque_enabled;
  }
  return c;
}

// the command of a tick a share `w` of the way from frame a's to frame b's (w = 1: b's own)
ServoCommand command_between(const RawState& a, const RawState& b, double w) {
  ServoCommand c = command_of(b);
  for (std::size_t i = 0; i < static_cast<std::size_t>(kNumJoints); ++i)
    c.goal_position[i] = static_cast<std::uint16_t>(std::lround(
        a.servos[i].goal_position + w * (b.servos[i].goal_position - a.servos[i].goal_position)));
  return c;
}

JointVector goal_angles(const RobotDescription& robot, const RawState& f) {
  JointVector q;
  for (int i = 0; i < kNumJoints; ++i)
    q[i] = robot.joint(i).angle_from_position(f.servos[static_cast<std::size_t>(i)].goal_position);
  return q;
}

double load_pct(const ServoState& s) {
  return 100.0 * ax12::load_fraction_from_raw(s.present_load);
}

// the mean-square of the speed residuals with the simulated speed shifted by `lag` cycles
double speed_ms(const IdentifyLog& log, const std::vector<RawState>& sim, std::size_t a,
                std::size_t b, int lag) {
  double s = 0.0;
  std::size_t n = 0;
  for (std::size_t k = a; k < b; ++k) {
    if (k < static_cast<std::size_t>(lag)) continue;
    for (std::size_t i = 0; i < static_cast<std::size_t>(kNumJoints); ++i) {
      const double d = ax12::speed_rad_s_from_raw(log.frames[k].servos[i].present_speed) -
                       ax12::speed_rad_s_from_raw(
                           sim[k - static_cast<std::size_t>(lag)].servos[i].present_speed);
      s += d * d;
      ++n;
    }
  }
  return n ? s / static_cast<double>(n) : 0.0;
}

int best_lag(const IdentifyLog& log, const std::vector<RawState>& sim, std::size_t a,
             std::size_t b) {
  int best = 0;
  double best_ms = speed_ms(log, sim, a, b, 0);
  for (int lag = 1; lag <= kMaxLag; ++lag) {
    const double ms = speed_ms(log, sim, a, b, lag);
    if (ms < best_ms) best_ms = ms, best = lag;
  }
  return best;
}

// the residuals of one 3-axis IMU signal, each axis's mean removed (the sensor's bias)
void imu_residuals(std::vector<double>& out, const IdentifyLog& log,
                   const std::vector<RawState>& sim, std::size_t a, std::size_t b, bool gyro,
                   double unit) {
  for (int ax = 0; ax < 3; ++ax) {
    double mean = 0.0;
    std::vector<double> d;
    for (std::size_t k = a; k < b; ++k) {
      const double rec = gyro ? log.frames[k].gyro[ax] : log.frames[k].accel[ax];
      const double sm = gyro ? sim[k].gyro[ax] : sim[k].accel[ax];
      d.push_back((rec - sm) * unit);
      mean += d.back();
    }
    mean /= static_cast<double>(std::max<std::size_t>(1, d.size()));
    for (double v : d) out.push_back(v - mean);
  }
}

}  // namespace

sim::SimConfig model_config(const sim::SimConfig& base, double voltage) {
  sim::SimConfig c = base;
  c.unit_variation = 0.0;
  c.reset_posture_noise_deg = 0.0;
  c.calibration_offset_deg = 0.0;
  c.gyro_noise_deg_s = c.gyro_bias_deg_s = c.gyro_drift_deg_s_per_sqrt_s = 0.0;
  c.accel_noise_mg = c.accel_bias_mg = c.accel_drift_mg_per_sqrt_s = 0.0;
  c.speed_lag_s = 0.0;
  c.voltage = voltage;
  return c;
}

SimRun replay_commands(const IdentifyLog& log, const sim::SimConfig& cfg,
                       const RobotDescription& robot,
                       std::shared_ptr<const sim::RobotModel> model) {
  SimRun run;
  if (log.frames.empty()) return run;
  sim::SimBackend sim(robot, std::move(model), cfg, 1, sim::Clock::kLockstep);
  sim.set_standing_posture(goal_angles(robot, log.frames[0]));
  if (sim.configure() != Result::kOk || sim.activate() != Result::kOk) {
    run.error = sim.last_error();
    return run;
  }
  run.frames.reserve(log.frames.size());
  RawState s;
  const RawState* prev = &log.frames[0];
  for (const RawState& f : log.frames) {
    // frames the log misses (a stream's dropped frames, a bus timeout): the sim steps through
    // their ticks with goals interpolated between the frames', so it stays on the log's clock
    const std::uint64_t ticks =
        f.cycle > prev->cycle ? std::min<std::uint64_t>(f.cycle - prev->cycle, 50) : 1;
    for (std::uint64_t t = 1; t <= ticks && run.error.empty(); ++t) {
      sim.write(command_between(*prev, f, static_cast<double>(t) / static_cast<double>(ticks)));
      if (sim.read(s) != Result::kOk) run.error = sim.last_error();
    }
    if (!run.error.empty()) break;
    run.frames.push_back(s);
    prev = &f;
  }
  return run;
}

const char* signal_name(int s) {
  static const char* kNames[] = {"position", "load", "speed", "gyro", "accel", "touch"};
  return kNames[s];
}

const char* signal_unit(int s) {
  static const char* kUnits[] = {"deg", "%", "deg/s", "deg/s", "m/s2", "share"};
  return kUnits[s];
}

Residuals residuals(const IdentifyLog& log, const std::vector<RawState>& sim,
                    const RobotDescription& robot, int lag_cycles) {
  Residuals res;
  const std::size_t a = log.seg_start.front(), b = std::min(log.routine_end, sim.size());
  res.lag_cycles = lag_cycles >= 0 ? lag_cycles : best_lag(log, sim, a, b);
  std::array<std::vector<double>, kSignals> phys;
  for (std::size_t k = a; k < b; ++k) {
    const JointVector qr = joint_angles(robot, log.frames[k]), qs = joint_angles(robot, sim[k]);
    for (std::size_t i = 0; i < static_cast<std::size_t>(kNumJoints); ++i) {
      phys[kPosition].push_back((qr[static_cast<int>(i)] - qs[static_cast<int>(i)]) * kRadToDeg);
      phys[kLoad].push_back(load_pct(log.frames[k].servos[i]) - load_pct(sim[k].servos[i]));
      if (k >= static_cast<std::size_t>(res.lag_cycles)) {
        const RawState& lagged = sim[k - static_cast<std::size_t>(res.lag_cycles)];
        phys[kSpeed].push_back((ax12::speed_rad_s_from_raw(log.frames[k].servos[i].present_speed) -
                                ax12::speed_rad_s_from_raw(lagged.servos[i].present_speed)) *
                               kRadToDeg);
      }
    }
    for (std::size_t side = 0; side < 2; ++side)
      phys[kTouch].push_back(log.frames[k].touch[side] != sim[k].touch[side] ? 1.0 : 0.0);
  }
  imu_residuals(phys[kGyro], log, sim, a, b, true, kRadToDeg);
  imu_residuals(phys[kAccel], log, sim, a, b, false, 1.0);
  for (int g = 0; g < kSignals; ++g) {
    double ss = 0.0;
    for (double v : phys[static_cast<std::size_t>(g)]) {
      ss += v * v;
      res.r[static_cast<std::size_t>(g)].push_back(v / kScale[static_cast<std::size_t>(g)]);
    }
    const double n =
        static_cast<double>(std::max<std::size_t>(1, phys[static_cast<std::size_t>(g)].size()));
    res.rms[static_cast<std::size_t>(g)] = std::sqrt(ss / n);
    // the concentrated Gaussian likelihood with an unknown variance per signal: the mean of
    // log(mean square), so each signal counts by its relative improvement whatever its unit
    // (floored at 1 % of the signal's scale)
    const double sc = kScale[static_cast<std::size_t>(g)];
    res.cost += std::log(ss / n / (sc * sc) + 1e-4) / kSignals;
  }
  return res;
}

}  // namespace bipedlab
