// supervisor: the robot's modes and their safety rules, one update per 10 ms control step.
// Pure logic on the robot's clock (no threads, no I/O): the resident loop feeds it commands
// and the measured joint angles, and writes the servo command it returns.
#pragma once

#include <cstdint>
#include <string>

#include "core/backend.h"
#include "core/fall_protection.h"
#include "core/gait.h"
#include "core/motion.h"
#include "core/robot.h"

namespace bipedlab {

enum class Mode {
  kRelax,      // torque off on every servo
  kHome,       // move smoothly to the home posture (all joints 0)
  kStand,      // move smoothly to the gait's standing posture p0
  kPosture,    // move smoothly to the uploaded posture
  kGait,       // move smoothly to p0, then play the initial gait (eq. 5.3)
  kExternal,   // follow JointTargets from the controller, under the watchdog
  kStop,       // hold where the robot is (targets = measured positions at the stop)
  kCalibrate,  // the IMU calibration procedure: follow its slowly moving goals (the loop runs it)
  kProtect,    // a fall: the protective posture at a low torque limit, held until a request
  kGetup,      // play the get-up motion for the way the robot lies, then hold p0
};
const char* mode_name(Mode m);
// parse a mode name ("relax", "home", ...); false if unknown
bool parse_mode(const std::string& name, Mode& out);

// what to do when the external-mode watchdog's second stage fires
enum class SafeAction { kStandSlowly, kRelax };

struct SupervisorConfig {
  double transition_speed_rad_s = 1.0;  // joint speed cap while moving into a mode's posture
  double watchdog_hold_s = 0.1;         // external: no valid targets/heartbeat → HOLD
  double watchdog_safe_s = 1.0;         // external: still nothing → the safe action
  SafeAction safe_action = SafeAction::kStandSlowly;
  // fall protection: armed in home, stand, posture, gait, external and stop (docs/falls.md)
  FallProtectionConfig protection;
  // the get-up motions (empty: getup refuses that side; the resident loop loads
  // resources/motions/getup_front.json and getup_back.json when both are empty)
  Motion getup_front, getup_back;
  double getup_done_deg = 15.0;  // getup: done when the tilt is below this once standing
  double getup_settle_s = 0.5;   // ... judged this long after reaching p0
};

class Supervisor {
 public:
  Supervisor(const RobotDescription& robot, const Gait& gait, SupervisorConfig cfg = {});

  // a mode request at robot time t; false (with the reason in *why) if refused
  bool request_mode(Mode m, double t, std::string* why = nullptr);
  // the posture kPosture moves to (clamped to the joint limits)
  void set_posture(const JointVector& q);
  // a new gait (takes effect at the next entry into kGait)
  void set_gait(const Gait& g);
  // external mode: joint targets valid until robot time `expiry`; expired targets are never
  // applied; targets are clamped to the joint limits
  void external_targets(const JointVector& q, double expiry, double t);
  // the controller is alive (external mode's watchdog)
  void heartbeat(double t);
  // the controller disconnected: in external mode, the same as a silent watchdog
  void controller_lost(double t);
  // calibrate mode: the procedure's joint goal of this step (clamped to the joint limits); the
  // targets ramp to it at no more than the transition speed. Before the first goal of an entry
  // the targets hold the measured angles
  void set_calibration_goal(const JointVector& q);
  // counts the entries into kCalibrate: a new value means a new calibration was requested
  std::uint64_t calibration_epoch() const { return calib_epoch_; }
  // the standing posture of the active gait (p0), where the calibration stands
  const JointVector& standing() const { return gait_.postures[0]; }
  const SupervisorConfig& config() const { return cfg_; }

  // one control step at robot time t, from the measured joint angles and what the estimate
  // says of the tilt (fall protection, getup; none: an invalid estimate); never returns a
  // command that jumps: every mode change ramps from where the robot is at a capped speed.
  // A fall predicted or detected in this step switches to kProtect in this step's command
  ServoCommand update(double t, const JointVector& measured, const FallSignals& fall = {});
  // how many times the protection engaged since the start
  std::uint64_t protections() const { return protections_; }

  Mode mode() const { return mode_; }
  // a short state text for the operator, e.g. "external", "external: HOLD (watchdog)",
  // "external: stand (watchdog)", "gait: moving to p0"
  std::string status() const;
  // the joint targets of the last update (rad)
  const JointVector& targets() const { return out_; }
  bool watchdog_holding() const { return wd_stage_ >= 1; }
  bool watchdog_safe_action() const { return wd_stage_ >= 2; }

 private:
  const RobotDescription& robot_;
  Gait gait_;
  SupervisorConfig cfg_;
  Mode mode_ = Mode::kStop;
  // implementation state (the helper filling this in may add members)
  JointVector out_ = JointVector::Zero();
  JointVector posture_ = JointVector::Zero();
  JointVector hold_ = JointVector::Zero();
  JointVector ext_target_ = JointVector::Zero();
  double ext_expiry_ = -1.0;
  double last_alive_ = 0.0;
  double mode_t0_ = 0.0;
  double gait_t0_ = -1.0;
  int wd_stage_ = 0;
  bool have_out_ = false;
  bool reached_ = false;
  bool pending_measured_ = true;
  Gait next_gait_;                                   // set_gait's gait, active at the next entry
  JointVector ext_pending_q_ = JointVector::Zero();  // the latest target, not yet applied
  bool ext_pending_ = false;
  bool have_ext_ = false;      // a target has been applied since entering external mode
  bool hold_capture_ = false;  // HOLD: take the measured angles at the next update
  double last_t_ = 0.0;        // robot time of the previous update
  JointVector calib_goal_ = JointVector::Zero();
  bool have_calib_goal_ = false;
  std::uint64_t calib_epoch_ = 0;
  // fall protection and getup
  FallSignals signals_;          // the last update's
  bool upright_seen_ = false;    // armed: upright for arm_hold_s since the mode's entry
  double upright_since_ = -1.0;  // robot time the current upright stretch began (-1: none)
  const char* protect_why_ = "requested";  // the status's reason in kProtect
  std::uint64_t protections_ = 0;
  const Motion* getup_motion_ = nullptr;  // null: upright at the request, straight to p0
  JointVector getup_start_ = JointVector::Zero();
  double getup_t0_ = -1.0;    // the first update of the entry
  double getup_p0_t_ = -1.0;  // when p0 was reached after the motion
  int getup_result_ = 0;      // 0 running, 1 done, -1 failed

  // move the targets towards goal by at most one capped step of dt; sets reached_ on arrival;
  // `capped`: at the transition speed even once reached
  void ramp_to(const JointVector& goal, double dt, bool capped = false);
  // move the targets towards goal by at most max_step (rad); true when on it
  bool step_towards(const JointVector& goal, double max_step);
  // the protection's trigger: armed in this mode and a fall predicted or detected
  bool fall_trigger();
  void engage_protection(const JointVector& measured);
  // getup: refuse a robot on its side (or a side without a motion), choose the motion
  bool start_getup(std::string* why);
  void update_getup(double t, double dt);
  // external mode: apply a queued target, advance the watchdog's stages
  void update_watchdog(double t, const JointVector& measured);
};

}  // namespace bipedlab
