// calibration: the IMU's start-up biases (thesis §4.4.1) — the gyro bias by averaging at rest,
// the accelerometer bias by least squares over static postures (eq 4.4) — as pure-logic
// procedures a resident drives one control step at a time, and the calibration file that keeps
// the result. See docs/estimator.md.
#pragma once

#include <Eigen/Core>
#include <array>
#include <cstdint>
#include <nlohmann/json.hpp>
#include <string>
#include <vector>

#include "core/backend.h"
#include "core/config.h"
#include "core/kinematics.h"

namespace bipedlab {

// durations and stillness thresholds of the calibration procedures (the "calibration" section
// of resources/robot/estimator.json)
struct CalibrationConfig {
  double gyro_duration_s = 30.0;      // gyro bias: average at rest this long (thesis: 30 s)
  double posture_duration_s = 2.0;    // accelerometer: average each static posture this long
  int min_postures = 5;               // eq 4.4 needs ≥ 5 postures (thesis: five)
  double block_s = 1.0;               // stillness is checked over blocks of this length
  double max_gyro_std_deg_s = 2.5;    // per-axis gyro std within a block (sensor noise: 0.8)
  double max_accel_std_m_s2 = 0.4;    // per-axis accelerometer std within a block (noise: 0.09)
  double max_accel_drift_m_s2 = 0.3;  // block mean vs the first block's (a slow turn)
  int max_joint_motion_units = 3;     // any servo's present position vs the first sample
  double min_posture_separation_deg = 10.0;  // accelerometer postures must differ this much
  double posture_tilt_deg = 20.0;            // the tilt of the four tilted calibration postures
  double gravity_m_s2 = 9.81;                // a_g of eq 4.4

  // read a validated "calibration" object (unknown keys are errors); throws ConfigError
  static CalibrationConfig from_node(const ConfigNode& node);
};

// the result of the calibrations, subtracted from the raw IMU by the estimator
struct ImuCalibration {
  bool has_gyro = false;
  Eigen::Vector3d gyro_bias = Eigen::Vector3d::Zero();  // rad/s, IMU frame
  double gyro_duration_s = 0.0;
  bool has_accel = false;
  Eigen::Vector3d accel_bias = Eigen::Vector3d::Zero();  // m/s², IMU frame
  int accel_postures = 0;
  double accel_residual_m_s2 = 0.0;  // RMS of ‖a_i − a_b‖ − a_g after the fit

  static constexpr const char* kFormat = "bipedlab-imu-calibration";
  static constexpr int kVersion = 1;

  nlohmann::json to_json() const;
  // write the calibration file atomically (a temporary file beside it, flushed to disk, then
  // renamed over it: a crash never leaves a half file); throws ConfigError naming the file
  // when it cannot be written
  void save(const std::string& path) const;
  // where the resident keeps its calibration: $XDG_CONFIG_HOME/bipedlab/imu-calibration.json,
  // else ~/.config/bipedlab/imu-calibration.json
  static std::string default_path();
  // read and validate a calibration file (format, version, 3-vectors, unknown keys are errors);
  // throws ConfigError naming the file and the field
  static ImuCalibration load(const std::string& path);
  static ImuCalibration parse(const std::string& text, const std::string& origin);
};

// checks, sample by sample, that the robot holds still: every IMU sample finite, no servo
// moving, the gyro and accelerometer spread within a block below the thresholds, and the
// accelerometer's block mean not drifting (a slow turn)
class StillnessCheck {
 public:
  explicit StillnessCheck(const CalibrationConfig& config);
  void restart();
  // false, with a one-line reason in `why`, as soon as the robot is seen moving
  bool add(const RawState& raw, std::string& why);
  // after a false add(): the measured figure against its limit, e.g. "gyro std 3.21 °/s >
  // limit 2.50 °/s"
  const std::string& reason() const { return reason_; }

 private:
  CalibrationConfig cfg_;
  int block_n_ = 100;
  int n_ = 0;  // samples in the current block
  Eigen::Vector3d g_sum_, g_sq_, a_sum_, a_sq_;
  bool have_first_ = false;
  Eigen::Vector3d first_accel_mean_ = Eigen::Vector3d::Zero();
  bool have_first_block_ = false;
  std::array<std::uint16_t, kNumJoints> first_pos_{};
  std::string reason_;
};

// gyro-bias calibration (thesis §4.4.1): average the gyro at rest for gyro_duration_s, with the
// robot checked to be still all along
class GyroBiasCalibration {
 public:
  enum class Status { kCollecting, kDone, kRejected };
  explicit GyroBiasCalibration(const CalibrationConfig& config);
  // start again from nothing
  void restart();
  // feed one control step's raw state; returns the status after it (kDone and kRejected stay
  // until restart())
  Status add(const RawState& raw);
  Status status() const { return status_; }
  double progress() const;  // 0..1
  // the averaged gyro (rad/s); meaningful when kDone
  Eigen::Vector3d bias() const;
  int samples() const { return n_; }
  // why it was rejected, or "" (a one-line message for the operator)
  const std::string& message() const { return message_; }
  // rejected because the robot moved: the figure against its limit (StillnessCheck::reason)
  const std::string& motion() const { return still_.reason(); }

 private:
  CalibrationConfig cfg_;
  StillnessCheck still_;
  int needed_ = 3000;
  int n_ = 0;
  Eigen::Vector3d sum_ = Eigen::Vector3d::Zero();
  Status status_ = Status::kCollecting;
  std::string message_;
};

// eq 4.4: the accelerometer bias a_b minimising ½ Σ_i (‖a_i − a_b‖ − a_g)², by Levenberg-Marquardt
// from a_b = 0
struct AccelBiasFit {
  bool ok = false;
  std::string message;  // why not ok
  Eigen::Vector3d bias = Eigen::Vector3d::Zero();
  double residual_rms = 0.0;  // m/s²
  int iterations = 0;
  double min_singular = 0.0;  // smallest singular value of the residuals' Jacobian (observability)
};
AccelBiasFit fit_accel_bias(const std::vector<Eigen::Vector3d>& samples, double gravity);

// one static posture of the accelerometer calibration: joint angles that tilt the head (IMU)
// frame by `tilt` while both soles stay flat on the floor where they were
struct CalibrationPosture {
  std::string name;
  JointVector q = JointVector::Zero();
  Eigen::Vector3d tilt = Eigen::Vector3d::Zero();  // rotation vector of the head from standing
};

// the thesis's five postures (§4.4.1): standing, then tilted forward, backward, left and right
// by tilt_deg "with the knees down" — the torso pitched at the hips for the sagittal tilts, one
// leg shortened at the knee for the frontal ones. Solved on the DH model (both soles flat and
// in place, the pelvis above the same point between the feet, the smallest change of the leg
// joints from `standing`); throws std::runtime_error if a posture is out of reach or outside
// the joint limits
std::vector<CalibrationPosture> accel_calibration_postures(const RobotDescription& robot,
                                                           const JointVector& standing,
                                                           double tilt_deg);

// accelerometer-bias calibration (thesis §4.4.1): the robot is put into ≥ min_postures
// different static orientations (standing, tilted forward, backward, left, right); for each the
// resident calls begin_posture(), feeds add() until kPostureDone, moves the robot on, and at the
// end calls solve()
class AccelBiasCalibration {
 public:
  enum class Status { kIdle, kCollecting, kPostureDone, kRejected };
  explicit AccelBiasCalibration(const CalibrationConfig& config);
  // forget every posture
  void restart();
  // start collecting one posture (a rejected posture can be collected again this way)
  void begin_posture(const std::string& name = "");
  // feed one control step while the robot holds the posture
  Status add(const RawState& raw);
  Status status() const { return status_; }
  double progress() const;  // of the current posture, 0..1
  int postures() const { return static_cast<int>(means_.size()); }
  const std::vector<Eigen::Vector3d>& posture_means() const { return means_; }
  const std::vector<std::string>& posture_names() const { return names_; }
  const std::string& message() const { return message_; }
  // rejected because the robot moved (not for a posture too close to another): the figure
  // against its limit (StillnessCheck::reason), else ""
  const std::string& motion() const { return still_.reason(); }
  // fit eq 4.4 over the postures; false (with message()) with too few postures or a fit that
  // failed
  bool solve();
  const AccelBiasFit& fit() const { return fit_; }

 private:
  CalibrationConfig cfg_;
  StillnessCheck still_;
  int needed_ = 200;
  int n_ = 0;
  Eigen::Vector3d sum_ = Eigen::Vector3d::Zero();
  std::string name_;
  std::vector<Eigen::Vector3d> means_;
  std::vector<std::string> names_;
  Status status_ = Status::kIdle;
  std::string message_;
  AccelBiasFit fit_;
};

}  // namespace bipedlab
