// observation: what a controller sees of the robot at one control step — raw sensors and the
// estimator's outputs, never the simulator's ground truth — and the state vectors the learning
// code reads from it. Robot-side (bipedlab_core): the links to a robot build it from a frame.
#pragma once

#include <Eigen/Core>
#include <array>
#include <string>
#include <vector>

#include "core/backend.h"
#include "core/estimator.h"
#include "core/robot.h"

namespace bipedlab {

// what a controller sees of the robot at one control step: raw sensors and the estimator's
// outputs only (never the simulator's ground truth)
struct Observation {
  double time = 0.0;
  JointVector q = JointVector::Zero();                // present positions (rad)
  JointVector qdot = JointVector::Zero();             // present speeds (rad/s)
  JointVector targets = JointVector::Zero();          // the supervisor's joint targets of this step
  Eigen::Vector3d gravity = Eigen::Vector3d::Zero();  // fused estimates, IMU frame
  Eigen::Vector3d lin_vel = Eigen::Vector3d::Zero();
  Eigen::Vector3d ang_vel = Eigen::Vector3d::Zero();
  std::array<double, 2> force{};  // reaction force of each leg [left, right] (N), eq. 4.23
  double phase = 0.0;             // walking-phase feature, eq. 4.24
  std::array<bool, 2> touch{};
  bool estimate_valid = false;
  bool fallen = false;    // the estimator's fall flag
  bool servos_ok = true;  // every servo responding
};

// the forward speed (m/s) of the fused velocity estimate: its component along the head frame's
// x axis made horizontal by the estimated gravity
double forward_speed(const Observation& o);
// the same along the head frame's y axis (left), made horizontal
double lateral_speed(const Observation& o);
// the turning rate (rad/s, counter-clockwise seen from above): the fused angular velocity about
// the estimated vertical
double yaw_rate(const Observation& o);
// how a HeadingTracker measures the heading
enum class HeadingMethod {
  // the fused yaw rate about the estimated vertical (yaw_rate), integrated (the rounds 1-14 of
  // docs/results/): blind to the yaw a wobbling gait gains from the coning of its tilt (a roll
  // and a pitch oscillating out of phase turn the body by the solid angle they enclose, with no
  // rate about the vertical at any instant) — on a learned gait it saw half the true turn
  kRate,
  // the attitude integrated from the fused body rates (R ← R·exp(ω dt)), levelled onto the
  // estimated gravity every step; the heading is the azimuth of the head's forward axis.
  // Tracks the simulator's true heading within about 1° per minute (docs/results/steering.md)
  kAttitude,
};
const char* heading_method_name(HeadingMethod m);
// "rate" or "attitude"; false for anything else
bool parse_heading_method(const std::string& name, HeadingMethod& out);

// the robot's heading relative to where it started (rad, counter-clockwise seen from above) and
// its horizontal velocity along that start heading: what a walk "forward" means for a robot that
// turns (ExperimentConfig's reward.heading "start")
struct HeadingTracker {
  HeadingTracker() = default;
  explicit HeadingTracker(HeadingMethod m) : method(m) {}
  HeadingMethod method = HeadingMethod::kRate;
  double heading = 0.0;
  void reset();
  // one control period dt: returns the speed along the start heading (m/s)
  double add(const Observation& o, double dt);

 private:
  double step_attitude(const Observation& o, double dt);    // kAttitude's change of heading
  Eigen::Vector4d attitude_ = Eigen::Vector4d(1, 0, 0, 0);  // w, x, y, z: IMU frame → world
  double azimuth_ = 0.0;
  bool started_ = false;
};

// the observation of a resident loop's step (in-process)
Observation observe(const RobotDescription& robot, const RawState& raw, const Estimate& est,
                    const JointVector& targets);

// which state the network reads
enum class StateSet {
  kReduced,  // x_r (eq. 5.4): 18 joint positions, 2 reaction forces, 1 phase feature = 21
  kFull,     // x: gravity 3, linear velocity 3, angular velocity 3, q 18, q̇ 18, touch 2 = 47
};
const char* state_set_name(StateSet s);
bool parse_state_set(const std::string& name, StateSet& out);
int state_dim(StateSet s);
std::vector<std::string> state_names(StateSet s, const RobotDescription& robot);
Eigen::VectorXd state_vector(StateSet s, const Observation& o);
// the full state's feature groups in their order (gravity 3, lin_vel 3, ang_vel 3, q 18, qdot 18,
// touch 2) and a 0/1 mask of the 47 features keeping the named groups; throws
// std::invalid_argument naming an unknown group
const std::vector<std::string>& full_state_groups();
// "gravity, lin_vel, ang_vel, q, qdot or touch", for messages
std::string full_state_group_list();
// with_heading: the learner's state with the heading feature (learner_state), whose group
// "heading" may then be named too (a 48th entry); without it "heading" is refused
Eigen::VectorXd full_state_mask(const std::vector<std::string>& groups, bool with_heading = false);
// a linear actor's structure on the full state (GaussianActor::set_weight_mask): output k sees
// the joint features (q, qdot) of its own joints output_joints[k] only, and every other feature
// (the heading feature too, with_heading); throws std::invalid_argument on a joint index outside
// 0..17
Eigen::MatrixXd own_joint_weight_mask(const std::vector<std::vector<int>>& output_joints,
                                      bool with_heading = false);

// the learner's state: the full state (47), and with the heading feature (not in the thesis) a
// 48th entry, ψ — the heading turned since the walk started (rad, HeadingTracker: the fused yaw
// rate integrated, no ground truth). The reward's heading term −a_heading·|ψ| depends on ψ, so
// without it the critic cannot tell the states the term pays apart, and the actor cannot steer.
constexpr const char* kHeadingGroup = "heading";
constexpr double kHeadingScale = 0.5;  // rad: the feature's fixed standardisation (≈ 29°)
int learner_state_dim(bool with_heading);
// heading null: the full state alone
Eigen::VectorXd learner_state(const Observation& o, const HeadingTracker* heading);

}  // namespace bipedlab
