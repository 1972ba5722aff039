// estimator: the inertial navigation system of thesis §4.4 — gravity, linear and angular
// velocity of the IMU (head) frame from the IMU alone (eqs 4.1-4.3), from the kinematic model
// of the support leg (eqs 4.14-4.17) and fused with delay compensation (eqs 4.18-4.21), the
// walking phase by the static-equilibrium force split (eqs 4.23-4.24) with the touch sensors,
// and falling detection. Fed once per control step by the raw state alone, so the same code
// re-runs on a recorded stream; it never sees the simulator's ground truth. See docs/estimator.md.
#pragma once

#include <Eigen/Core>
#include <Eigen/Geometry>
#include <array>
#include <string>
#include <vector>

#include "core/backend.h"
#include "core/calibration.h"
#include "core/kinematics.h"
#include "core/robot.h"

namespace bipedlab {

// where the kinematic model's joint velocities come from
enum class JointVelocitySource {
  kRegister,            // the servos' present-speed registers (lag ~100 ms, 0.67 °/s units)
  kPositionDifference,  // (q_t − q_{t−k}) / (k·dt) of the present positions (lag k·dt/2)
};

// along which horizontal direction the force split measures the distances of eq 4.24
enum class ForceSplit {
  kLateral,   // along the pelvis's lateral (y) axis made horizontal: the thesis's frontal plane
  kFootLine,  // along the horizontal line from one sole to the other (the general 1-D split)
};

// how the support foot touches the ground in the kinematic model
enum class FootContact {
  kFlat,     // the thesis: the support foot's frame does not move (eqs 4.15-4.17)
  kRolling,  // the foot may roll about its lowest sole point; its rotation is the gyro's ω
             // minus the leg's (docs/estimator.md)
};

struct EstimatorConfig {
  // IMU
  double gravity_m_s2 = 9.81;
  double init_duration_s = 0.2;  // g_in: average the accelerometer this long (eq 4.2)
  // kinematic model and walking phase
  JointVelocitySource velocity_source = JointVelocitySource::kPositionDifference;
  int difference_steps = 4;  // k for kPositionDifference (its lag: k·dt/2)
  double mass_kg = 1.65;     // F_g = m·g of eq 4.23
  ForceSplit force_split = ForceSplit::kLateral;
  double support_hysteresis = 0.1;  // |phase| below this keeps the previous support leg
  FootContact contact = FootContact::kFlat;
  // the sole's rectangle about the foot frame's origin (m): the corners the foot rolls about
  double sole_half_length_m = 0.05, sole_half_width_m = 0.03;
  // how much lower (m) a corner must be to carry the contact alone (softmin of the heights)
  double contact_softness_m = 0.002;
  // data fusion
  double beta_v = 0.2;   // eq 4.19, per 10 ms step
  double beta_g = 0.05;  // eq 4.21, per 10 ms step (velocity error in m/s)
  // τ_d: the kinematic model's lag behind the IMU (multiple of 10 ms): k·dt/2 for position
  // differences, 0.1 s for the present-speed register
  double delay_s = 0.02;
  // falling detection: tilt of the estimated gravity from the head frame's upright -z
  double fall_tilt_deg = 45.0;
  double fall_clear_deg = 40.0;  // the fall flag clears below this tilt (hysteresis)
  CalibrationConfig calibration;

  // load and validate resources/robot/estimator.json (unknown keys are errors); throws
  // ConfigError naming the file and the field
  static EstimatorConfig load(const std::string& path);
  static EstimatorConfig parse(const std::string& text, const std::string& origin);
  static std::string default_path();
};

// gravity (m/s², pointing down), linear velocity (m/s) and angular velocity (rad/s) of the IMU
// (head) frame, expressed in that frame — the ground truth's gravity_imu, imu_lin_vel,
// imu_ang_vel
struct NavEstimate {
  Eigen::Vector3d gravity = Eigen::Vector3d::Zero();
  Eigen::Vector3d lin_vel = Eigen::Vector3d::Zero();
  Eigen::Vector3d ang_vel = Eigen::Vector3d::Zero();
};

struct Estimate {
  double time = 0.0;  // the raw state's time
  // false until the initial gravity is averaged, and from a bad sample (non-finite IMU or time,
  // a time jump) until re-initialised; the values are then the last good ones, never NaN
  bool valid = false;
  const char* status = "initialising";  // why not valid, or "ok"
  NavEstimate imu;                      // IMU only: eqs 4.1-4.3, never corrected (drifts)
  NavEstimate model;                    // kinematic model: eqs 4.14-4.17 (velocities lag by τ_d)
  NavEstimate fused;                    // eqs 4.18-4.21 (angular velocity: the calibrated gyro)
  bool model_valid = false;             // a foot on the ground and every leg servo responding
  bool corrected = false;               // the fusion corrected the IMU estimates at this step
  // eqs 4.23-4.24: reaction force of each leg [left, right] (N), the support leg (0 left,
  // 1 right, -1 no foot on the ground: GroundTruth::support's encoding) and the continuous
  // phase feature (F_l − F_r) / (F_l + F_r) in [-1, 1] (+1 all weight on the left foot)
  std::array<double, 2> force{};
  int support = -1;
  double phase = 0.0;
  // tilt of the fused gravity from the upright (deg) and the fall flag (tilt beyond
  // fall_tilt_deg, cleared below fall_clear_deg); while fallen nothing is corrected
  double tilt_deg = 0.0;
  bool fallen = false;
};

class Estimator {
 public:
  Estimator(const RobotDescription& robot, const EstimatorConfig& config,
            const ImuCalibration& calibration = {});

  // one control step (10 ms) of raw state
  void update(const RawState& raw);
  const Estimate& estimate() const { return est_; }

  // forget everything and initialise again from the next samples (e.g. the robot was stood up)
  void reset();
  void set_calibration(const ImuCalibration& calibration);
  const ImuCalibration& calibration() const { return cal_; }
  const EstimatorConfig& config() const { return cfg_; }
  const Kinematics& kinematics() const { return kin_; }
  // τ_d in control steps
  int delay_steps() const { return delay_steps_; }

 private:
  // one step of the fused IMU estimate's history (the ring keeps t − τ_d .. t)
  struct Entry {
    Eigen::Quaterniond orientation = Eigen::Quaterniond::Identity();  // head → navigation frame
    Eigen::Vector3d v = Eigen::Vector3d::Zero();
    Eigen::Vector3d g = Eigen::Vector3d::Zero();
  };
  // the joint data of one step (the ring keeps the model's inputs of the last steps)
  struct JointEntry {
    JointVector q = JointVector::Zero();
    int support = -1;
    bool legs_ok = false;
    Eigen::Vector3d gyro = Eigen::Vector3d::Zero();  // the calibrated gyro of the step
  };

  void invalidate(const char* why);
  void detect_phase(const JointVector& q, const std::array<bool, 2>& touch);
  const JointEntry& joints_back(int steps) const;
  Entry& hist_back(int steps);
  void propagate(const Eigen::Vector3d& w, const Eigen::Vector3d& f, double dt);
  void correct(const Eigen::Vector3d& v_km);
  // the rolling-contact term −ω_foot × p_c of the head's velocity (head frame)
  Eigen::Vector3d rolling_velocity(const JointVector& q, Side support,
                                   const Eigen::Vector3d& leg_ang_vel);

  RobotDescription robot_;
  EstimatorConfig cfg_;
  ImuCalibration cal_;
  Kinematics kin_;
  int delay_steps_ = 10;
  int init_samples_ = 20;
  Estimate est_;

  // IMU state
  bool initialised_ = false;
  int init_n_ = 0;
  Eigen::Vector3d init_sum_ = Eigen::Vector3d::Zero();
  bool have_time_ = false;
  double last_time_ = 0.0;
  Eigen::Vector3d last_w_ = Eigen::Vector3d::Zero(), last_f_ = Eigen::Vector3d::Zero();
  Eigen::Vector3d imu_v_ = Eigen::Vector3d::Zero(), imu_g_ = Eigen::Vector3d::Zero();
  std::vector<Entry> hist_;  // ring, newest at hist_head_
  std::size_t hist_head_ = 0;
  int hist_n_ = 0;  // entries since initialisation (saturates at the ring size)

  std::vector<JointEntry> joints_;  // ring, newest at joints_head_
  std::size_t joints_head_ = 0;
  int joints_n_ = 0;
  int last_support_ = -1;
};

}  // namespace bipedlab
