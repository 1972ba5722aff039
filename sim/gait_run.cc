#include "sim/gait_run.h"

#include <cmath>

namespace bipedlab::sim {

namespace {
double yaw_of(const Eigen::Quaterniond& q) {
  Eigen::Vector3d x = q.toRotationMatrix().col(0);
  return std::atan2(x.y(), x.x());
}
}  // namespace

GaitRunResult run_gait(SimBackend& backend, const RobotDescription& robot, const Gait& gait,
                       double duration_s, std::uint64_t seed, const GaitProgress& progress) {
  GaitRunResult r;
  backend.set_standing_posture(gait.postures[0]);
  backend.reset(seed);
  if (backend.activate() != Result::kOk) {
    r.error = true;
    r.error_message = backend.last_error();
    return r;
  }
  const auto total = static_cast<std::uint64_t>(std::llround(duration_s / kControlPeriod));
  Eigen::Vector3d start = backend.ground_truth().base_pos;
  double yaw0 = yaw_of(backend.ground_truth().base_quat);
  double episode_t0 = 0.0;  // gait time restarts with each episode
  RawState state;
  for (std::uint64_t c = 0; c < total; ++c) {
    const double t = static_cast<double>(c) * kControlPeriod;
    ServoCommand cmd = ServoCommand::hold(robot, gait.at_time(t - episode_t0));
    if (backend.write(cmd) != Result::kOk || backend.read(state) != Result::kOk) {
      r.error = true;
      r.error_message = backend.last_error();
      break;
    }
    const GroundTruth& g = backend.ground_truth();
    r.cycles = c + 1;
    r.max_tilt_deg = std::max(r.max_tilt_deg, g.tilt_deg);
    for (int i = 0; i < kNumJoints; ++i)
      r.max_joint_torque_nm = std::max(r.max_joint_torque_nm, std::fabs(backend.joint_torque(i)));
    Eigen::Vector3d moved = g.base_pos - start;
    r.duration_s = t + kControlPeriod;
    if (g.fallen) {
      // the episode ends: count its progress, stand the robot up again, restart the gait
      ++r.falls;
      r.distance_m += moved.x();
      r.lateral_m += moved.y();
      backend.reset(seed + static_cast<std::uint64_t>(r.falls));
      start = backend.ground_truth().base_pos;
      yaw0 = yaw_of(backend.ground_truth().base_quat);
      episode_t0 = t + kControlPeriod;
      continue;
    }
    r.heading_change_deg = (yaw_of(g.base_quat) - yaw0) * 180.0 / M_PI;
    if (progress && (c + 1) % 100 == 0) {
      GaitRunResult partial = r;
      partial.distance_m += moved.x();
      partial.speed_cm_s = 100.0 * partial.distance_m / partial.duration_s;
      progress(partial);
    }
    if (c + 1 == total) {
      r.distance_m += moved.x();
      r.lateral_m += moved.y();
    }
  }
  r.speed_cm_s = r.duration_s > 0 ? 100.0 * r.distance_m / r.duration_s : 0.0;
  backend.deactivate();
  return r;
}

nlohmann::json to_json(const GaitRunResult& r) {
  return {{"duration_s", r.duration_s},
          {"distance_m", r.distance_m},
          {"lateral_m", r.lateral_m},
          {"speed_cm_s", r.speed_cm_s},
          {"falls", r.falls},
          {"heading_change_deg", r.heading_change_deg},
          {"max_tilt_deg", r.max_tilt_deg},
          {"max_joint_torque_nm", r.max_joint_torque_nm},
          {"control_cycles", r.cycles}};
}

}  // namespace bipedlab::sim
