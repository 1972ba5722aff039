// gait_run: play a time-indexed gait on the simulated robot and measure it by ground truth
// (evaluation only: the gait itself reads nothing).
#pragma once

#include <functional>
#include <nlohmann/json.hpp>

#include "core/gait.h"
#include "sim/sim_backend.h"

namespace bipedlab::sim {

struct GaitRunResult {
  double duration_s = 0.0;  // simulated time run
  double distance_m = 0.0;  // forward (world x) displacement of the torso, summed over episodes
  double lateral_m = 0.0;   // sideways displacement, summed over episodes
  double speed_cm_s = 0.0;  // distance / duration
  int falls = 0;            // falls (each ends an episode; the robot is reset to standing)
  double heading_change_deg = 0.0;  // yaw change over the last episode
  double max_tilt_deg = 0.0;
  double max_joint_torque_nm = 0.0;
  std::uint64_t cycles = 0;
  bool error = false;
  std::string error_message;
};

// progress: called once per simulated second with the partial result
using GaitProgress = std::function<void(const GaitRunResult&)>;

// the backend must be configured; it is reset to the gait's p0 with `seed`, activated, and run
// for `duration_s` of sim time; on a fall the robot is reset and the gait restarts
GaitRunResult run_gait(SimBackend& backend, const RobotDescription& robot, const Gait& gait,
                       double duration_s, std::uint64_t seed, const GaitProgress& progress = {});

// the report keys shared by every gait run
nlohmann::json to_json(const GaitRunResult& r);

}  // namespace bipedlab::sim
