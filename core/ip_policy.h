// ip_policy: the inverse-prediction walking policy of thesis ch. 3 and §5.3 — an MLP that maps
// the robot's current state to its next motor command, u_{t+1} = g(x_t) (Fig 3.3), so the
// robot walks with no clock in the loop — with the PD point attractor of eq. 5.10 that turns
// the policy's action into the servo command, the dataset it is fitted on, and the one policy
// file format that also carries the learned actor of the reinforcement-learning stage.
#pragma once

#include <Eigen/Core>
#include <array>
#include <nlohmann/json.hpp>
#include <string>
#include <vector>

#include "core/backend.h"
#include "core/config.h"
#include "core/estimator.h"
#include "core/mlp.h"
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

// eq. 5.10: ü = k_v (dū/dt − q̇) + k_p (ū − q), integrated for the command u each control step
// from the policy's action ū and the measured q, q̇. Stable with a servo of time constant τ as
// long as k_v > τ·k_p (docs/learning.md). The command stays within the joint limits and within
// `max_offset` of ū (no wind-up when a joint is blocked). kp = 0 disables it: u = ū.
struct PdGains {
  double kp = 0.0;           // 1/s²
  double kv = 0.0;           // 1/s
  double max_offset = 0.17;  // rad (≈ 10°)
  nlohmann::json to_json() const;
  static PdGains from_config(const ConfigNode& n);
};

class PdAttractor {
 public:
  PdAttractor(const RobotDescription& robot, PdGains gains) : robot_(&robot), g_(gains) {}
  // start from the robot's posture (the command there, at rest)
  void reset(const JointVector& q);
  JointVector step(const JointVector& ubar, const JointVector& q, const JointVector& qdot,
                   double dt);

 private:
  const RobotDescription* robot_;
  PdGains g_;
  JointVector u_ = JointVector::Zero(), udot_ = JointVector::Zero(),
              prev_ubar_ = JointVector::Zero();
  bool have_ = false;
};

// recorded pairs (x_t, u_{t+1}) of a walk under the initial gait (eq. 5.4), one column each
struct IpDataset {
  static constexpr int kVersion = 1;
  StateSet state = StateSet::kReduced;
  Eigen::MatrixXd x;         // state_dim × N
  Eigen::MatrixXd u;         // 18 × N, rad
  std::vector<double> time;  // robot time of each x
  std::vector<int> run;      // which recording run each sample belongs to (0, 1, ...)
  nlohmann::json meta;       // where it was recorded (seed, gait, cycles ...)

  Eigen::Index size() const { return x.cols(); }
  // versioned JSON ("format": "bipedlab-ip-dataset"); written to a temporary file and renamed,
  // so an interrupted save never leaves half a file
  void save(const std::string& path, const RobotDescription& robot) const;
  // throws ConfigError naming the file and the field (wrong format, version, shape, NaN)
  static IpDataset load(const std::string& path);
};

// the policy file: the inverse-prediction network with its scalers, the PD gains, and
// optionally the learned actor on top (kept as its own JSON object)
struct InversePolicy {
  static constexpr int kVersion = 1;
  StateSet state = StateSet::kReduced;
  Mlp net;
  Standardizer input, output;  // output: the network's output → rad
  PdGains pd;
  nlohmann::json actor;  // null, or the reinforcement-learning stage's actor
  nlohmann::json meta;   // training figures

  // u_ip = π_w(x): the next joint command (rad), clamped to the joint limits
  JointVector act(const Observation& o, const RobotDescription& robot) const;
  void save(const std::string& path) const;  // atomic (temporary file + rename)
  static InversePolicy load(const std::string& path);
  static InversePolicy parse(const std::string& text, const std::string& origin);
};

// write text to path atomically: path.tmp then rename; throws std::runtime_error
void write_file_atomic(const std::string& path, const std::string& text);

}  // namespace bipedlab
