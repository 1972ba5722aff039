#include "sim/sim_config.h"

#include <cmath>

#include "core/config.h"
#include "core/robot.h"

namespace bipedlab::sim {

std::string SimConfig::default_path() { return resource_path("robot/sim.json"); }

int servo_group(const std::string& joint_name) {
  if (joint_name.find("hip") != std::string::npos) return 1;
  if (joint_name.find("knee") != std::string::npos) return 2;
  if (joint_name.find("ankle") != std::string::npos) return 3;
  return 0;  // shoulders and elbows
}

SimConfig SimConfig::load(const std::string& path) { return load(path, nlohmann::json::object()); }

SimConfig SimConfig::load(const std::string& path, const nlohmann::json& overlay) {
  nlohmann::json j = ConfigNode::load_file(path).json();
  if (!overlay.is_object()) throw ConfigError(path + ": the overlay must be an object");
  j.merge_patch(overlay);
  return parse(j.dump(), overlay.empty() ? path : path + " (with an overlay)");
}

SimConfig SimConfig::parse(const std::string& text, const std::string& origin) {
  ConfigNode root = ConfigNode::parse(text, origin);
  root.expect_keys({"format", "version", "physics", "servo", "imu", "touch", "fall", "comment"});
  if (root.string("format") != "bipedlab-sim") root.at("format").fail("expected \"bipedlab-sim\"");
  root.integer("version", 1, 1);
  SimConfig c;
  ConfigNode p = root.at("physics");
  p.expect_keys({"timestep_s", "friction_scale", "mass_scale", "joint_damping_scale",
                 "joint_friction_scale"});
  c.timestep_s = p.number("timestep_s", 0.0005, 0.005);
  double ratio = 0.01 / c.timestep_s;
  if (std::fabs(ratio - std::round(ratio)) > 1e-6)
    p.at("timestep_s").fail("must divide the 10 ms control period (e.g. 0.002, 0.0025, 0.005)");
  c.friction_scale = p.number("friction_scale", 0.05, 5.0);
  c.mass_scale = p.number("mass_scale", 0.2, 5.0);
  c.joint_damping_scale = p.number_or("joint_damping_scale", 0.05, 10.0, 1.0);
  c.joint_friction_scale = p.number_or("joint_friction_scale", 0.05, 10.0, 1.0);
  ConfigNode s = root.at("servo");
  s.expect_keys({"strength_scale", "compliance_margin", "compliance_slope", "punch", "speed_lag_s",
                 "voltage", "ambient_c", "thermal_resistance_c_per_w", "thermal_time_constant_s",
                 "overload_time_s", "unit_variation", "reset_posture_noise_deg",
                 "calibration_offset_deg", "group_strength"});
  c.strength_scale = s.number("strength_scale", 0.1, 5.0);
  if (s.has("group_strength")) {
    const ConfigNode g = s.at("group_strength");
    g.expect_keys({kServoGroups[0], kServoGroups[1], kServoGroups[2], kServoGroups[3]});
    for (std::size_t k = 0; k < kServoGroups.size(); ++k)
      c.group_strength[k] = g.number_or(kServoGroups[k], 0.2, 5.0, 1.0);
  }
  c.compliance_margin = static_cast<int>(s.integer("compliance_margin", 0, 255));
  c.compliance_slope = static_cast<int>(s.integer("compliance_slope", 1, 254));
  c.punch = static_cast<int>(s.integer("punch", 0, 1023));
  c.speed_lag_s = s.number("speed_lag_s", 0.0, 1.0);
  c.voltage = s.number("voltage", 9.0, 12.6);
  c.ambient_c = s.number("ambient_c", -10.0, 50.0);
  c.thermal_resistance_c_per_w = s.number("thermal_resistance_c_per_w", 0.1, 100.0);
  c.thermal_time_constant_s = s.number("thermal_time_constant_s", 1.0, 10000.0);
  c.overload_time_s = s.number("overload_time_s", 0.01, 100.0);
  c.unit_variation = s.number("unit_variation", 0.0, 0.3);
  c.reset_posture_noise_deg = s.number("reset_posture_noise_deg", 0.0, 5.0);
  c.calibration_offset_deg = s.number_or("calibration_offset_deg", 0.0, 10.0, 0.0);
  ConfigNode i = root.at("imu");
  i.expect_keys({"gyro_noise_deg_s", "gyro_bias_deg_s", "gyro_drift_deg_s_per_sqrt_s",
                 "accel_noise_mg", "accel_bias_mg", "accel_drift_mg_per_sqrt_s",
                 "bias_redrawn_on_reset"});
  c.bias_redrawn_on_reset = i.boolean_or("bias_redrawn_on_reset", false);
  c.gyro_noise_deg_s = i.number("gyro_noise_deg_s", 0.0, 100.0);
  c.gyro_bias_deg_s = i.number("gyro_bias_deg_s", 0.0, 100.0);
  c.gyro_drift_deg_s_per_sqrt_s = i.number("gyro_drift_deg_s_per_sqrt_s", 0.0, 10.0);
  c.accel_noise_mg = i.number("accel_noise_mg", 0.0, 1000.0);
  c.accel_bias_mg = i.number("accel_bias_mg", 0.0, 1000.0);
  c.accel_drift_mg_per_sqrt_s = i.number("accel_drift_mg_per_sqrt_s", 0.0, 100.0);
  ConfigNode t = root.at("touch");
  t.expect_keys({"threshold_n"});
  c.touch_threshold_n = t.number("threshold_n", 0.01, 100.0);
  ConfigNode f = root.at("fall");
  f.expect_keys({"tilt_deg"});
  c.fall_tilt_deg = f.number("tilt_deg", 5.0, 90.0);
  return c;
}

}  // namespace bipedlab::sim
