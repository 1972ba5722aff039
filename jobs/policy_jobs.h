// policy_jobs: the inverse-prediction stage of the pipeline (thesis §5.3) as jobs on a ControlLink
// — record the initial gait's (x_t, u_{t+1}) pairs, fit the policy, walk a policy (or the gait
// itself, for comparison) and measure it. The learner's path reads only the StateFrame's raw
// sensors and estimates; the ground truth, where the link has it, only measures the walk.
#pragma once

#include <functional>
#include <nlohmann/json.hpp>
#include <string>

#include "core/gait.h"
#include "jobs/control_link.h"
#include "jobs/robot_variation.h"
#include "learn/inverse_policy.h"
#include "learn/mlp_train.h"

namespace bipedlab {

// a line of progress for the operator ("record: cycle 2/3")
using JobProgress = std::function<void(const std::string&)>;

struct RecordConfig {
  double cycles = 3.0;  // walking cycles recorded per run (thesis: 2-3)
  int runs = 3;         // runs, each from standing (seeds seed, seed + 1, ...)
  StateSet state = StateSet::kReduced;
  std::uint64_t seed = 1;
  double stand_s = 1.0;  // standing in p0 before the gait starts
};

struct RecordResult {
  bool ok = false;
  std::string error;
  InverseDataset data;
};

// stand, play the initial gait (the resident's gait mode) and record; a fall stops the
// recording with an error (nothing is returned to save)
RecordResult record_gait(ControlLink& link, const RobotDescription& robot, const Gait& gait,
                         const RecordConfig& cfg, const JobProgress& progress = {});

struct FitConfig {
  int hidden = 100;  // N_w (thesis)
  // τ of §3.2 (u_{t+τ} = g(x_t)), in control steps: 1 is eq. 5.4's next command; a longer
  // horizon makes the command lead the posture by the servos' lag
  int horizon = 2;
  // input-noise augmentation: each sample repeated `augment` times with Gaussian noise of
  // `noise` (in units of each feature's std) on the standardised state, so the policy also
  // knows what to do a little off the recorded cycle (0 copies: off)
  int augment = 4;
  double noise = 0.1;
  TrainConfig train;  // mse_target in servo units² (thesis: 5; ours: 1, docs/learning.md)
  PdGains pd;
  FitConfig() { train.mse_target = 1.0; }
};

struct FitResult {
  bool ok = false;
  std::string error;
  InversePolicy policy;
  TrainResult train;
};

// the arrays the fit trains on, made from a dataset by one implementation (the fit and the
// training benchmark share it): the pairs (x_t, u_{t+τ}) within a run, the scalers fitted on
// them, the standardised inputs X and targets Y (augmented copies appended), and the unit scale
// that makes the MSE of (ŷ − y) · unit servo units²
struct FitArrays {
  bool ok = false;
  std::string error;
  Standardizer input, output;
  Eigen::MatrixXd X, Y;  // inputs × M, 18 × M
  Eigen::VectorXd unit;  // per output: std / (rad per servo unit)
};
FitArrays prepare_fit_arrays(const InverseDataset& data, const FitConfig& cfg);

// fit the inverse-prediction network on a dataset: inputs divided by their std (§5.3), outputs
// standardised and scaled back; the MSE is in servo units² of the joint commands
FitResult fit_inverse_policy(const InverseDataset& data, const RobotDescription& robot,
                             const FitConfig& cfg, const TrainProgress& progress = {});

struct WalkConfig {
  double duration_s = 60.0;
  std::uint64_t seed = 1;
  double stand_s = 1.0;  // standing in p0 (the gait's) before walking
  // sim only: hold these bodies (comma-separated) in place for hold_s from hold_at_s
  // (time-independence test)
  std::string hold_body;
  double hold_at_s = -1.0, hold_s = 1.0;
  // sim only: pushes of the torso during the walk, at walk times (counted over the whole walk,
  // its standing starts after falls excluded): a world-frame force for a duration
  using Push = TorsoPush;
  std::vector<Push> pushes;
};

// the seed of walk k of a series that starts from `seed` (experiment's eval.runs and check_runs,
// walk --runs): k·2^32 apart, clear of the +1000 a walk adds to its seed per fall
inline std::uint64_t run_seed(std::uint64_t seed, int k) { return seed + (std::uint64_t(k) << 32); }

struct WalkResult {
  bool ok = false;
  std::string error;
  double duration_s = 0.0;  // walking time (episodes summed)
  double distance_m = 0.0;
  double speed_cm_s = 0.0;
  // the distance walked before the first fall (all of it without one), over the whole walk's
  // time: the speed of a walk that ends at its first fall, as on a robot nobody picks up
  double distance_before_fall_m = 0.0;
  double speed_until_fall_cm_s = 0.0;
  std::string speed_source;  // "ground_truth" (sim) or "estimate" (fused velocity)
  // the fused velocity's forward component integrated over the walk (what a robot without a
  // ground truth measures; in the sim its difference to speed_cm_s is the estimate's bias)
  double speed_estimate_cm_s = 0.0;
  int falls = 0;
  double heading_change_deg = 0.0;  // the ground truth's (sim)
  // the drifts, summed over the walk's stretches between falls (sim: the ground truth): how far
  // the heading turned (|Δψ| of each stretch, degrees) and how far the robot went sideways of
  // its start heading (|Δy| of each stretch, m)
  double heading_turned_deg = 0.0, lateral_m = 0.0;
  // the servos' mechanical energy Σ |τ·ω| Δt over every joint (J; τ from the present load,
  // ω the present speed): the numerator of the cost of transport
  double mech_energy_j = 0.0;
  int pushes = 0;                            // pushes applied
  double heading_change_estimate_deg = 0.0;  // the fused yaw rate integrated (HeadingTracker)
  double heading_change_attitude_deg = 0.0;  // the integrated attitude's (HeadingMethod::kAttitude)
  // while holding: RMS over the leg joints of (command − measured), mean over the hold (deg)
  double hold_gap_deg = -1.0;
  double gap_deg = 0.0;                  // the same over the whole walk outside the hold
  std::vector<double> trace_t, trace_x;  // walk time and forward distance, every 0.1 s
  // each fall: when (walk time of its episode), and how it looked to the simulator (base height,
  // tilt; sim only, -1 without) and to the estimator (its tilt and fall flag)
  struct Fall {
    double t = 0.0, base_z_m = -1.0, tilt_true_deg = -1.0, tilt_est_deg = 0.0;
    // how far the walk's measure (ground truth in the sim, else the estimate) moved forward in
    // the last second before the fall was detected (or since the standing start, if sooner):
    // with the walk's speed it tells a fall's lunge from the gait's progress
    double advance_last_s_m = 0.0, advance_window_s = 0.0;
    bool estimator_flag = false;
  };
  std::vector<Fall> fall_events;
  nlohmann::json to_json() const;
};

// an addition to the policy's action (the learned actor's mean), or empty
using Residual = std::function<JointVector(const Observation&)>;
// a fresh residual for each standing start of a walk (its first, and each after a fall): a
// residual with a state (the action held, the heading turned) starts it afresh where the robot
// does
using ResidualFactory = std::function<Residual()>;

// walk with the policy in external mode: ū = π_w(x_r) (+ residual) through the PD attractor
// (eq. 5.10)
WalkResult walk_policy(ControlLink& link, const RobotDescription& robot, const Gait& gait,
                       const InversePolicy& policy, const WalkConfig& cfg,
                       const JobProgress& progress = {}, const ResidualFactory& residuals = {});

// the resident's IMU calibration (MODE_CALIBRATE: gyro still, five static postures, eq. 4.4),
// from standing; true when it finished and the estimator applies it (its result line in *text);
// `progress` gets the fraction done and returns false to stop
bool calibrate_imu(ControlLink& link, std::uint64_t seed, std::string* text, std::string* why,
                   const std::function<bool(double)>& progress = {});

// the episode's start (ControlLink::start_episode: a sim reset in lockstep, with `physics`
// until the next reset, null: the sim config's; the operator on a robot without resets), then
// stand in p0 for stand_s; false with the reason
bool stand_up(ControlLink& link, std::uint64_t seed, double stand_s, wire::StateFrame& f,
              std::string* why, const PhysicsVariation* physics = nullptr);
// the pushes of `pushes` (in time order) due by the walk time t_s, from *next on, applied to the
// torso (sim only); *next moves past them. False with the reason
bool apply_pushes(ControlLink& link, const std::vector<TorsoPush>& pushes, std::size_t* next,
                  double t_s, std::string* why);
// the same measurement of the time-indexed initial gait (the resident's gait mode)
WalkResult walk_gait(ControlLink& link, const RobotDescription& robot, const Gait& gait,
                     const WalkConfig& cfg, const JobProgress& progress = {});

// principal components of a dataset's states and actions (thesis Fig 5.3): per sample the
// first two PCs of x and the first PC of u, and the variance fractions
struct PcaResult {
  Eigen::MatrixXd state_pc;                    // N × 2
  Eigen::VectorXd action_pc;                   // N
  double state_var2 = 0.0, action_var1 = 0.0;  // explained variance fractions
};
PcaResult pca_of(const InverseDataset& data);

}  // namespace bipedlab
