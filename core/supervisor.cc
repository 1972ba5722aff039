#include "core/supervisor.h"

#include <algorithm>
#include <cmath>

#include "core/ax12.h"

namespace bipedlab {

namespace {
constexpr double kPi = 3.14159265358979323846;
// the servo's own no-load speed (59 rpm): the cap once a mode's goal has been reached
constexpr double kServoSpeedRadS = ax12::kNoLoadSpeedRpm * 2.0 * kPi / 60.0;
// a late update never ramps by more than this much robot time at once
constexpr double kMaxStepS = 5.0 * kControlPeriod;
// slack on the watchdog's time comparisons (robot time built from 10 ms steps)
constexpr double kTimeEps = 1e-9;

// every mode in the order of the enum, with its name
struct ModeName {
  Mode mode;
  const char* name;
};
constexpr ModeName kModeNames[] = {
    {Mode::kRelax, "relax"},     {Mode::kHome, "home"},           {Mode::kStand, "stand"},
    {Mode::kPosture, "posture"}, {Mode::kGait, "gait"},           {Mode::kExternal, "external"},
    {Mode::kStop, "stop"},       {Mode::kCalibrate, "calibrate"},
};
}  // namespace

const char* mode_name(Mode m) {
  for (const ModeName& n : kModeNames)
    if (n.mode == m) return n.name;
  return "?";
}

bool parse_mode(const std::string& name, Mode& out) {
  for (const ModeName& n : kModeNames) {
    if (name == n.name) {
      out = n.mode;
      return true;
    }
  }
  return false;
}

Supervisor::Supervisor(const RobotDescription& robot, const Gait& gait, SupervisorConfig cfg)
    : robot_(robot), gait_(gait), cfg_(cfg), next_gait_(gait) {}

bool Supervisor::request_mode(Mode m, double t, std::string* why) {
  // only the modes of the enum exist; later rules may refuse more (with a reason in *why)
  if (std::string(mode_name(m)) == "?") {
    if (why) *why = "unknown mode " + std::to_string(static_cast<int>(m));
    return false;
  }
  // every request is a fresh entry: the next update ramps from the measured angles
  mode_ = m;
  mode_t0_ = t;
  pending_measured_ = true;
  reached_ = false;
  // a new gait (and its p0) takes effect at a mode entry
  gait_ = next_gait_;
  gait_t0_ = -1.0;
  // external mode: the controller has watchdog_hold_s from now to send targets
  wd_stage_ = 0;
  last_alive_ = t;
  have_ext_ = false;
  ext_pending_ = false;
  ext_expiry_ = -1.0;
  hold_capture_ = false;
  // calibrate mode: a new run; the targets hold until the procedure's first goal
  have_calib_goal_ = false;
  if (m == Mode::kCalibrate) ++calib_epoch_;
  return true;
}

void Supervisor::set_posture(const JointVector& q) {
  posture_ = robot_.clamp(q);
  // a new posture while in posture mode is a new goal: ramp to it at the transition speed
  if (mode_ == Mode::kPosture) reached_ = false;
}

void Supervisor::set_gait(const Gait& g) { next_gait_ = g; }

void Supervisor::set_calibration_goal(const JointVector& q) {
  if (mode_ != Mode::kCalibrate) return;
  calib_goal_ = robot_.clamp(q);
  have_calib_goal_ = true;
}

void Supervisor::external_targets(const JointVector& q, double expiry, double t) {
  // outside external mode, or after the safe action, targets are harmless no-ops
  if (mode_ != Mode::kExternal || wd_stage_ >= 2) return;
  // an expired target is never applied and does not count as a sign of life
  if (expiry < t) return;
  ext_pending_q_ = robot_.clamp(q);
  ext_expiry_ = expiry;
  ext_pending_ = true;
  last_alive_ = std::max(last_alive_, t);
}

void Supervisor::heartbeat(double t) {
  if (mode_ != Mode::kExternal || wd_stage_ >= 2) return;
  last_alive_ = std::max(last_alive_, t);
}

void Supervisor::controller_lost(double t) {
  if (mode_ != Mode::kExternal || wd_stage_ >= 2) return;
  // hold now (the measured angles of the next update), as if silent since t - watchdog_hold_s:
  // the safe action then follows at t + watchdog_safe_s - watchdog_hold_s
  if (wd_stage_ == 0) {
    wd_stage_ = 1;
    hold_capture_ = true;
  }
  last_alive_ = std::min(last_alive_, t - cfg_.watchdog_hold_s);
  // a target still queued from the lost controller is dropped
  ext_pending_ = false;
}

void Supervisor::ramp_to(const JointVector& goal, double dt, bool capped) {
  // at the transition speed until the goal is reached, then at the servo's own speed
  const double speed = reached_ && !capped ? kServoSpeedRadS : cfg_.transition_speed_rad_s;
  const double step = speed * dt;
  const JointVector g = robot_.clamp(goal);
  bool at_goal = true;
  for (int i = 0; i < kNumJoints; ++i) {
    const double d = g[i] - out_[i];
    // land exactly on the goal when it is within one step
    if (std::fabs(d) <= step) {
      out_[i] = g[i];
    } else {
      out_[i] += std::copysign(step, d);
      at_goal = false;
    }
  }
  out_ = robot_.clamp(out_);
  // reached: the ramped targets are on the goal (the cap is lifted from the next step on)
  if (at_goal) reached_ = true;
}

void Supervisor::update_watchdog(double t, const JointVector& measured) {
  // a queued target is applied if it is still valid now; an expired one is dropped
  if (ext_pending_ && wd_stage_ < 2) {
    ext_pending_ = false;
    if (ext_expiry_ >= t) {
      ext_target_ = ext_pending_q_;
      have_ext_ = true;
      // resuming from HOLD: ramp from the held posture at the transition speed
      if (wd_stage_ == 1) {
        wd_stage_ = 0;
        hold_capture_ = false;
        reached_ = false;
      }
    }
  }
  if (wd_stage_ >= 2) return;
  const double silent = t - last_alive_;
  if (silent >= cfg_.watchdog_safe_s - kTimeEps) {
    // stage 2: the safe action, ramping from where the robot is
    wd_stage_ = 2;
    hold_capture_ = false;
    out_ = measured;
    reached_ = false;
  } else if (wd_stage_ == 0 && silent >= cfg_.watchdog_hold_s - kTimeEps) {
    // stage 1: hold the measured positions of this moment
    wd_stage_ = 1;
    hold_capture_ = true;
  }
  if (hold_capture_) {
    hold_ = robot_.clamp(measured);
    out_ = hold_;
    hold_capture_ = false;
    reached_ = false;
  }
}

ServoCommand Supervisor::update(double t, const JointVector& measured) {
  const JointVector meas = robot_.clamp(measured);
  // the robot time since the previous update (one control period at the very first)
  double dt = have_out_ ? std::clamp(t - last_t_, 0.0, kMaxStepS) : kControlPeriod;
  // the first step of a new mode is at most one control period's, however long the pause was
  if (pending_measured_) dt = std::min(dt, kControlPeriod);
  last_t_ = t;
  // the first update ever and the first after a request start from the measured angles; the
  // ramp clamps after its first step, so a reading just past a limit does not add a jump
  if (pending_measured_ || !have_out_) {
    out_ = measured;
    hold_ = meas;
    pending_measured_ = false;
    reached_ = false;
  }
  have_out_ = true;
  bool torque_on = true;
  switch (mode_) {
    case Mode::kRelax:
      // torque off; the goal follows the measured angles so that re-enabling never jumps
      out_ = meas;
      torque_on = false;
      break;
    case Mode::kHome:
      ramp_to(JointVector::Zero(), dt);
      break;
    case Mode::kStand:
      ramp_to(gait_.postures[0], dt);
      break;
    case Mode::kPosture:
      ramp_to(posture_, dt);
      break;
    case Mode::kGait:
      if (!reached_) {
        // first to p0; the gait's clock starts at the update that reaches it
        ramp_to(gait_.postures[0], dt);
        if (reached_) gait_t0_ = t;
      } else {
        ramp_to(gait_.at_time(t - gait_t0_), dt);
      }
      break;
    case Mode::kExternal:
      update_watchdog(t, measured);
      if (wd_stage_ >= 2) {
        if (cfg_.safe_action == SafeAction::kRelax) {
          out_ = meas;
          torque_on = false;
        } else {
          ramp_to(gait_.postures[0], dt);
        }
      } else if (wd_stage_ == 0 && have_ext_) {
        ramp_to(ext_target_, dt);
      }
      // otherwise (HOLD, or no target yet) the targets stay where they are
      break;
    case Mode::kStop:
      // hold the measured angles of the first update after the request
      ramp_to(hold_, dt);
      break;
    case Mode::kCalibrate:
      // the procedure's goals move slowly; the ramp caps them at the transition speed whatever
      // they do (before the first goal: hold the measured angles of the entry)
      ramp_to(have_calib_goal_ ? calib_goal_ : hold_, dt, true);
      break;
  }
  // whatever the mode, the targets stay inside the joint limits
  out_ = robot_.clamp(out_);
  ServoCommand cmd = ServoCommand::hold(robot_, out_);
  if (!torque_on) cmd.torque_enable.fill(false);
  return cmd;
}

std::string Supervisor::status() const {
  const std::string name = mode_name(mode_);
  switch (mode_) {
    case Mode::kRelax:
    case Mode::kStop:
    case Mode::kCalibrate:  // the loop shows the procedure's progress instead
      return name;
    case Mode::kHome:
      return reached_ ? name : name + ": moving to home";
    case Mode::kStand:
    case Mode::kGait:
      return reached_ ? name : name + ": moving to p0";
    case Mode::kPosture:
      return reached_ ? name : name + ": moving to the posture";
    case Mode::kExternal:
      if (wd_stage_ >= 2)
        return name + (cfg_.safe_action == SafeAction::kRelax ? ": relax (watchdog)"
                                                              : ": stand (watchdog)");
      if (wd_stage_ == 1) return name + ": HOLD (watchdog)";
      if (!have_ext_) return name + ": waiting for targets";
      return reached_ ? name : name + ": moving to the targets";
  }
  return name;
}

}  // namespace bipedlab
