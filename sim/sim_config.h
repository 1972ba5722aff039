// sim_config: physical parameters of the simulated robot (resources/robot/sim.json), so that
// later work can randomise them.
#pragma once

#include <array>
#include <nlohmann/json.hpp>
#include <string>

namespace bipedlab::sim {

struct SimConfig {
  // physics
  double timestep_s = 0.0025;  // must divide the 10 ms control period
  double friction_scale = 1.0;
  double mass_scale = 1.0;
  // the MJCF joints' damping and dry friction (frictionloss: the gears' losses) against the
  // model's (physics.joint_damping_scale, physics.joint_friction_scale; optional)
  double joint_damping_scale = 1.0;
  double joint_friction_scale = 1.0;
  // AX-12+ servo model
  double strength_scale = 1.0;  // scales stall torque (and thereby the compliance gain)
  // each joint group's servos' strength on top of strength_scale (servo.group_strength: arms,
  // hips, knees, ankles; a robot whose leg servos wore more than its arms')
  std::array<double, 4> group_strength{1.0, 1.0, 1.0, 1.0};
  int compliance_margin = 1;  // servo units without torque around the goal
  int compliance_slope = 32;  // units over which the torque ramps to its cap
  int punch = 32;             // minimum torque outside the margin, units of 1/1023 of max
  double speed_lag_s = 0.1;   // present speed reports the speed of this long ago
  double voltage = 12.0;
  double ambient_c = 25.0;
  double thermal_resistance_c_per_w = 5.0;  // steady temperature rise per watt of copper loss
  double thermal_time_constant_s = 120.0;
  double overload_time_s = 1.0;          // continuous saturation that raises the overload error
  double unit_variation = 0.03;          // std of each servo's strength factor, drawn per seed
  double reset_posture_noise_deg = 0.3;  // std of the joint angles' deviation at a reset
  // each servo's horn calibration error, uniform in ± this, drawn per seed (0: none)
  double calibration_offset_deg = 0.0;
  // ADIS16360-like IMU
  double gyro_noise_deg_s = 0.8;               // white noise std per sample
  double gyro_bias_deg_s = 1.0;                // std of the start-up bias per axis
  double gyro_drift_deg_s_per_sqrt_s = 0.005;  // bias random walk
  double accel_noise_mg = 9.0;
  double accel_bias_mg = 30.0;
  // false: the start-up biases are drawn once, at the backend's first reset (power-up), and
  // kept through later resets; true: redrawn at every reset
  bool bias_redrawn_on_reset = false;
  double accel_drift_mg_per_sqrt_s = 0.05;
  // touch sensors and falls
  double touch_threshold_n = 1.0;
  double fall_tilt_deg = 45.0;

  // load and validate; throws ConfigError naming the file and field
  static SimConfig load(const std::string& path);
  // the file with an overlay (a JSON merge patch, RFC 7386: {"physics": {"friction_scale":
  // 0.6}}) applied before it is validated; errors name the file and the field
  static SimConfig load(const std::string& path, const nlohmann::json& overlay);
  static SimConfig parse(const std::string& text, const std::string& origin);
  static std::string default_path();
};

// the joint groups of SimConfig::group_strength, in its order
constexpr std::array<const char*, 4> kServoGroups = {"arms", "hips", "knees", "ankles"};
// the group of a joint by its name (shoulders and elbows: arms; hip_*; knee; ankle_*)
int servo_group(const std::string& joint_name);

}  // namespace bipedlab::sim
