// ins_eval: the inertial navigation evaluated against the simulator's ground truth — the IMU
// calibration procedures run on the simulated robot, then the initial gait with the Estimator
// fed the raw state only, each estimate (IMU-only, kinematic model, fused) compared with the
// truth at the IMU site. Evaluation only: the estimator never sees the truth.
#pragma once

#include <cstdint>
#include <functional>
#include <nlohmann/json.hpp>
#include <string>
#include <vector>

#include "core/calibration.h"
#include "core/calibration_procedure.h"
#include "core/estimator.h"
#include "core/gait.h"
#include "sim/sim_backend.h"

namespace bipedlab::sim {

// --- the calibration procedures on the simulated robot ---

struct SimCalibrationOptions {
  std::uint64_t seed = 1;
  JointVector standing = JointVector::Zero();  // the posture the robot stands in (gait p0)
  bool gyro = true;                            // the gyro-bias procedure (standing still)
  bool accel = true;                           // the five-posture accelerometer procedure
  double transition_s = 1.0;                   // move between postures this slowly
  double settle_s = 1.0;                       // then hold still this long before collecting
  // called after the backend's reset (e.g. to inject IMU biases with set_imu_bias)
  std::function<void(SimBackend&)> after_reset;
};

struct SimCalibrationResult {
  bool ok = false;
  std::string message;  // why not ok (the procedure's own message)
  ImuCalibration calibration;
  std::vector<CalibrationPosture> postures;
  std::vector<Eigen::Vector3d> posture_means;  // the accelerometer's mean in each posture
  double sim_time_s = 0.0;                     // simulated time the procedures took
};

// reset the robot to `standing` with the seed, activate it and run the resident's procedure
// (CalibrationProcedure) on it, its goals written to the servos: to standing, the gyro average
// standing still, then the five postures of accel_calibration_postures(), each reached slowly,
// held, and collected, back to standing, eq 4.4 solved
SimCalibrationResult calibrate_imu(SimBackend& backend, const RobotDescription& robot,
                                   const CalibrationConfig& config,
                                   const SimCalibrationOptions& options);

// --- the evaluation run ---

struct InsEvalOptions {
  double duration_s = 60.0;  // walking time evaluated
  std::uint64_t seed = 1;
  double stand_s = 1.0;          // standing in p0 before the gait (the estimator's initial gravity)
  bool calibrate_gyro = true;    // run the gyro procedure before (otherwise no gyro bias)
  bool calibrate_accel = true;   // run the accelerometer procedure before
  double speed_window_s = 10.0;  // the speeds are means over the last window of walking
};

// what the per-step hook sees (the truth only to compare: the estimator saw `raw` alone)
struct InsEvalStep {
  const RawState& raw;
  const Estimate& estimate;
  const GroundTruth& truth;
  bool walking;  // false while standing before the gait
};
using InsEvalHook = std::function<void(const InsEvalStep&)>;

struct InsEvalResult {
  double duration_s = 0.0;  // walking time evaluated
  int samples = 0;          // control steps compared (valid estimates while walking)
  // RMS of ‖v_est − v_true‖ (m/s), each estimate as available at t against the truth at t
  double vel_rms_imu = 0.0, vel_rms_model = 0.0, vel_rms_fused = 0.0;
  // the model against the truth of t − τ_d, the instant its joint velocities describe
  double vel_rms_model_aligned = 0.0;
  // RMS angle between the estimated and the true gravity direction (deg)
  double gravity_err_deg_imu = 0.0, gravity_err_deg_model = 0.0, gravity_err_deg_fused = 0.0;
  double ang_vel_rms_imu = 0.0, ang_vel_rms_model = 0.0;  // rad/s
  double phase_agreement = 0.0;  // fraction of true single-support time with the right foot
  double single_support_s = 0.0;
  // in double support: how often the detected support foot is the one with more normal force
  double phase_agreement_double = 0.0;
  // means over the last speed_window_s: forward = the head's x axis made horizontal (by the
  // fused gravity for the estimate, by the true gravity for the truth)
  double speed_est_cm_s = 0.0, speed_true_cm_s = 0.0;
  double speed_model_cm_s = 0.0;  // the kinematic model's (of t − τ_d, forward as of then)
  double speed_world_cm_s = 0.0;  // the torso's displacement along its heading over the window
  double estimator_us_per_step = 0.0;
  int falls = 0;              // true falls while walking (each resets the robot)
  int fall_alarms = 0;        // steps the estimator flagged a fall the truth did not have
  double max_tilt_deg = 0.0;  // true
  SimCalibrationResult calibration;
  bool error = false;
  std::string error_message;
};

// run the evaluation on a configured backend: calibration (as options say), reset to p0 with
// the seed, stand, walk the gait for duration_s feeding the Estimator each step; on a true
// fall the robot is reset (seed + falls, as run_gait) and the estimator re-initialised
InsEvalResult run_ins_eval(SimBackend& backend, const RobotDescription& robot, const Gait& gait,
                           const EstimatorConfig& config, const InsEvalOptions& options,
                           const InsEvalHook& hook = {});

// the report keys (vel_rms_*, gravity_err_deg_*, phase_agreement, speed_*_cm_s,
// estimator_us_per_step, duration_s, ...)
nlohmann::json to_json(const InsEvalResult& r);

}  // namespace bipedlab::sim
