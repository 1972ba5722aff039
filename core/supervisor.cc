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
    {Mode::kStop, "stop"},       {Mode::kCalibrate, "calibrate"}, {Mode::kProtect, "protect"},
    {Mode::kGetup, "getup"},
};

// the modes in which the fall protection is armed (relax: torque off already; calibrate: the
// procedure tilts the robot on purpose; getup: lying is its starting point)
bool protection_armed_in(Mode m) {
  return m == Mode::kHome || m == Mode::kStand || m == Mode::kPosture || m == Mode::kGait ||
         m == Mode::kExternal || m == Mode::kStop;
}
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
  if (m == Mode::kGetup && !start_getup(why)) return false;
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
  // fall protection: armed once the robot has been upright in this mode
  upright_seen_ = false;
  upright_since_ = -1.0;
  protect_why_ = "requested";
  return true;
}

bool Supervisor::start_getup(std::string* why) {
  const Lying lying = signals_.valid ? classify_lying(signals_.gravity) : Lying::kSide;
  const Motion* motion = lying == Lying::kFront  ? &cfg_.getup_front
                         : lying == Lying::kBack ? &cfg_.getup_back
                                                 : nullptr;
  std::string refused;
  if (!signals_.valid)
    refused = "getup refused: no valid estimate of the gravity";
  else if (lying == Lying::kSide)
    refused = "getup refused: the robot lies on its side (roll it onto its front or back)";
  else if (motion && motion->empty())
    refused = std::string("getup refused: no get-up motion for a robot lying ") + lying_name(lying);
  if (!refused.empty()) {
    if (why) *why = refused;
    return false;
  }
  getup_motion_ = lying == Lying::kUpright ? nullptr : motion;
  getup_t0_ = -1.0;
  getup_p0_t_ = -1.0;
  getup_result_ = 0;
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
  // reached: the ramped targets are on the goal (the cap is lifted from the next step on)
  if (step_towards(goal, speed * dt)) reached_ = true;
}

bool Supervisor::step_towards(const JointVector& goal, double step) {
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
  return at_goal;
}

bool Supervisor::fall_trigger() {
  const FallProtectionConfig& p = cfg_.protection;
  if (!p.enabled || !signals_.valid || !protection_armed_in(mode_)) return false;
  if (!upright_seen_) {
    const bool settled = reached_ || mode_ == Mode::kExternal || mode_ == Mode::kStop;
    const bool upright = settled && signals_.tilt_deg < p.arm_below_deg && !signals_.fallen;
    if (!upright) upright_since_ = -1.0;
    if (upright && upright_since_ < 0.0) upright_since_ = last_t_;
    upright_seen_ = upright && last_t_ - upright_since_ >= p.arm_hold_s - kTimeEps;
    return false;
  }
  protect_why_ = signals_.fallen ? "fall detected" : "fall predicted";
  return signals_.fallen || predicted_tilt_deg(signals_, p.lead_s) >= p.predict_deg;
}

void Supervisor::engage_protection(const JointVector& measured) {
  // a mode entry of its own: from the measured angles, at the protection's speed
  mode_ = Mode::kProtect;
  mode_t0_ = last_t_;
  ++protections_;
  out_ = measured;
  reached_ = false;
  wd_stage_ = 0;
  ext_pending_ = false;
}

void Supervisor::update_getup(double t, double dt) {
  if (getup_t0_ < 0.0) {
    getup_t0_ = t;
    getup_start_ = out_;
  }
  const double since = t - getup_t0_;
  // the motion's postures at up to the servo's own speed (its last one for one step at least)
  if (getup_motion_ && since < getup_motion_->duration_s() + kControlPeriod - kTimeEps) {
    step_towards(getup_motion_->at(since, getup_start_), kServoSpeedRadS * dt);
    return;
  }
  // then to p0 at the transition speed, and the verdict once it has settled there
  ramp_to(gait_.postures[0], dt, true);
  if (!reached_) return;
  if (getup_p0_t_ < 0.0) getup_p0_t_ = t;
  if (getup_result_ == 0 && t - getup_p0_t_ >= cfg_.getup_settle_s - kTimeEps)
    getup_result_ = signals_.valid && signals_.tilt_deg < cfg_.getup_done_deg ? 1 : -1;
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

ServoCommand Supervisor::update(double t, const JointVector& measured, const FallSignals& fall) {
  const JointVector meas = robot_.clamp(measured);
  signals_ = fall;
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
  // a fall predicted or detected: the protection takes this very step's command
  if (fall_trigger()) engage_protection(measured);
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
    case Mode::kProtect:
      reached_ = step_towards(cfg_.protection.posture, cfg_.protection.speed_rad_s * dt);
      break;
    case Mode::kGetup:
      update_getup(t, dt);
      break;
  }
  // whatever the mode, the targets stay inside the joint limits
  out_ = robot_.clamp(out_);
  ServoCommand cmd = ServoCommand::hold(robot_, out_);
  if (!torque_on) cmd.torque_enable.fill(false);
  if (mode_ == Mode::kProtect) cmd.torque_limit.fill(cfg_.protection.torque_limit);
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
    case Mode::kProtect:
      return name + ": " + protect_why_;
    case Mode::kGetup:
      if (getup_result_ > 0) return name + ": done";
      if (getup_result_ < 0) return name + ": failed (still tilted)";
      if (getup_p0_t_ >= 0.0 || !getup_motion_) return name + ": standing up in p0";
      return name + ": " + getup_motion_->name;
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
