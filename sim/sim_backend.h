// sim_backend: the simulated robot behind the RobotBackend interface — MuJoCo physics, an
// AX-12+ servo model per joint, an ADIS16360-like IMU and threshold touch sensors — behaving
// like the real robot at its interfaces (register units, delays, noise, faults).
#pragma once

#include <Eigen/Geometry>
#include <array>
#include <chrono>
#include <cstdint>
#include <memory>
#include <random>
#include <string>
#include <vector>

#include "core/backend.h"
#include "core/robot.h"
#include "core/sim_controls.h"
#include "sim/mj_model.h"
#include "sim/sim_config.h"

namespace bipedlab::sim {

// real time paces read() at 100 Hz of wall clock; lockstep steps as fast as the caller asks
enum class Clock { kRealTime, kLockstep };

using bipedlab::GroundTruth;
using bipedlab::ServoFault;

class SimBackend final : public RobotBackend, public SimControls {
 public:
  SimBackend(const RobotDescription& robot, std::shared_ptr<const RobotModel> model,
             const SimConfig& config, std::uint64_t seed, Clock clock);
  ~SimBackend() override;

  // RobotBackend
  Result configure() override;
  Result activate() override;
  Result deactivate() override;
  Result read(RawState& state) override;
  Result write(const ServoCommand& cmd) override;
  std::string last_error() const override { return error_; }
  std::string name() const override { return "sim"; }
  SimControls* sim_controls() override { return this; }
  // the operator's recovery, as on the real robot: the torque limit a shutdown zeroed is
  // rewritten (the last commanded one) on `joint` (-1: all); the cause stays (an injected
  // fault is cleared with inject_fault(kNone)), so a servo still overheating shuts down again
  bool recover(int joint, std::string* why) override;

  // --- sim-only controls, for tests and experiments ---
  // the posture reset() stands the robot in (default: the zero posture)
  void set_standing_posture(const JointVector& q) override { standing_ = q; }
  // stand the robot on the floor in the standing posture, servos holding it, settled for
  // `settle_s` of sim time; re-seeds every random source; sim time restarts at 0
  void reset(std::uint64_t seed, double settle_s = 0.5,
             const PhysicsVariation& physics = {}) override;
  // apply a force (world frame, at the body's centre of mass) for a duration of sim time
  void apply_force(const std::string& body, const Eigen::Vector3d& force,
                   double duration_s) override;
  // hold a body for a duration: the torso is frozen in the world; any other body is blocked as a
  // limb against an obstacle — the joints between the torso and it keep their angles (the
  // servos push against the block, the rest of the robot moves on)
  void hold_body(const std::string& body, double duration_s) override;
  void inject_fault(int joint, const ServoFault& fault) override;
  void set_imu_bias(const Eigen::Vector3d& gyro_rad_s, const Eigen::Vector3d& accel_m_s2) override;
  Eigen::Vector3d gyro_bias() const { return gyro_bias_; }
  Eigen::Vector3d accel_bias() const { return accel_bias_; }

  // for tests and evaluation only (see GroundTruth)
  const GroundTruth& ground_truth() const override { return truth_; }
  const mjModel* mj_model() const { return model_.get(); }
  const mjData* mj_data() const { return data_.get(); }
  double sim_time() const { return time_; }
  std::uint64_t overruns() const { return overruns_; }
  const SimConfig& config() const { return cfg_; }
  // the model's mass (its bodies', mass_scale applied), kg
  double total_mass_kg() const;
  // motor torque applied to a joint in the last physics step (N·m)
  double joint_torque(int joint) const { return servos_[static_cast<std::size_t>(joint)].torque; }

 private:
  void draw_calibration_offsets(std::uint64_t seed);
  struct Servo {
    std::uint16_t goal = 512, moving_speed = 0, torque_limit = 1023;
    std::uint16_t last_written_limit = 1023;
    bool torque_enable = false;
    double motor_no_load =
        6.2;                // motor's ideal no-load speed (rad/s) so that the output's is 59 rpm
    double strength = 1.0;  // this unit's strength factor (unit-to-unit variation)
    // the horn's calibration error (rad): the servo drives and reports an angle this far from
    // the joint's (SimConfig::calibration_offset_deg)
    double offset = 0.0;
    double setpoint = 0.0;  // joint angle the servo's profile heads for (rad)
    double torque = 0.0;
    double temperature = 25.0;
    double power_acc = 0.0;  // copper loss integrated over the control step (J)
    double saturated_s = 0.0;
    std::uint8_t error = 0, forced_error = 0;
    bool range_error = false;
    bool silent = false;
    ServoState last_reported;
  };
  struct Push {
    int body;
    Eigen::Vector3d force;
    double until;
  };
  struct Hold {
    int body;
    double until;
    std::array<double, 7> qpos{};            // the torso: the free joint's pose
    std::vector<std::array<int, 2>> joints;  // a limb: the blocked joints' qpos and dof addresses
    std::vector<double> angles;              // and their angles at the start of the hold
  };

  // the model's friction, masses and inertias from the original model, scaled by cfg_
  void scale_model();
  void physics_step();
  void servo_torques(double dt);
  void sample_sensors(RawState& s);
  void update_truth();
  bool check_divergence();
  int body_id(const std::string& name) const;

  RobotDescription robot_;
  std::shared_ptr<const RobotModel> rm_;
  SimConfig nominal_;  // the sim config as given
  SimConfig cfg_;      // the robot's now: nominal_ with the last reset's PhysicsVariation
  ModelPtr model_;     // a private copy, scaled by the sim config
  DataPtr data_;
  Clock clock_;
  std::uint64_t seed_;
  std::mt19937_64 rng_;
  int substeps_ = 4;
  bool configured_ = false, active_ = false, diverged_ = false;
  std::string error_;
  double time_ = 0.0;
  std::uint64_t cycle_ = 0, overruns_ = 0;
  std::array<int, 3> warn_count_{};
  std::array<Servo, kNumJoints> servos_{};
  std::vector<std::array<double, kNumJoints>> speed_ring_;
  std::size_t ring_pos_ = 0;
  Eigen::Vector3d gyro_bias_ = Eigen::Vector3d::Zero(), accel_bias_ = Eigen::Vector3d::Zero();
  bool powered_up_ =
      false;  // the start-up biases have been drawn (SimConfig::bias_redrawn_on_reset)
  std::vector<Push> pushes_;
  std::vector<Hold> holds_;
  JointVector standing_ = JointVector::Zero();
  GroundTruth truth_;
  std::chrono::steady_clock::time_point next_tick_;
};

}  // namespace bipedlab::sim
