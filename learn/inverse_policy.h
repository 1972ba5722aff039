// inverse_policy: the inverse-prediction walking policy of thesis ch. 3 and §5.3 — an MLP that maps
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
#include "core/observation.h"
#include "core/robot.h"
#include "learn/mlp.h"

namespace bipedlab {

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
struct InverseDataset {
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
  static InverseDataset load(const std::string& path);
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

// the inverse-prediction policy's controller of one walk (§5.3): each control step the command
// ū = π_w(x) (+ du, the learned actor's residual), clamped to the joint limits, through the PD
// attractor (eq. 5.10). The one control step of the walks, the learning episodes, the tests and
// the evaluation
class PolicyController {
 public:
  // both must outlive the controller
  PolicyController(const RobotDescription& robot, const InversePolicy& policy)
      : robot_(robot), policy_(policy), pd_(robot, policy.pd) {}
  // at a standing start: the attractor starts from the posture q
  void reset(const JointVector& q) {
    pd_.reset(q);
    added_yaw_[0] = added_yaw_[1] = 0.0;
  }
  // the command of this control step (du: null for the policy alone). The hip yaws a residual
  // adds (the steering's: learn/steering.h) are hidden from the policy's input — it sees the
  // present hip yaws less the previous step's added ones — since it learned from a gait whose
  // hip yaws stay at 0 and reads a few degrees there as a posture it never saw
  JointVector command(const Observation& o, const JointVector* du = nullptr);

 private:
  const RobotDescription& robot_;
  const InversePolicy& policy_;
  PdAttractor pd_;
  double added_yaw_[2] = {0.0, 0.0};  // the hip yaws the previous step's residual added
};

// write text to path atomically: path.tmp then rename; throws std::runtime_error
void write_file_atomic(const std::string& path, const std::string& text);

}  // namespace bipedlab
