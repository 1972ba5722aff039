// replay: re-runs the estimator (core/estimator.h, thesis §4.4) over the raw sensor data of a
// session log and compares its output with the estimates the robot recorded, and with the
// simulator's ground truth when the log has it.
#pragma once

#include <functional>
#include <nlohmann/json.hpp>

#include "core/backend.h"
#include "core/calibration.h"
#include "core/estimator.h"
#include "core/robot.h"
#include "net/bipedlab.pb.h"
#include "rec/session_log.h"

namespace bipedlab::rec {

// the raw state of a StateFrame: registers, IMU, touch sensors, time and cycle
RawState raw_from_frame(const wire::StateFrame& f);
// the IMU calibration a StateFrame says the robot's estimator applies (none if absent)
ImuCalibration calibration_from_frame(const wire::StateFrame& f);
// the estimate of a StateFrame in the estimator's types (valid, imu/model/fused, force, phase)
Estimate estimate_from_frame(const wire::StateFrame& f);

struct ReplayResult {
  std::uint64_t frames = 0;    // state frames replayed
  std::uint64_t compared = 0;  // frames where both the recorded and the replayed estimate are valid
  std::uint64_t validity_mismatches = 0;  // one valid, the other not
  std::uint64_t gaps = 0;    // control steps missing between consecutive frames (cycle jumps)
  std::uint64_t resets = 0;  // estimator resets replayed (a sim reset sent, or time going back)
  std::uint64_t calibrations = 0;  // calibration changes applied
  double max_abs_diff = 0.0;       // the largest difference of any estimate component
  // the log's first frame already had a valid estimate: the robot's estimator started before
  // the recording, so the replay's integrated (IMU) estimates start from another state and are
  // not expected to match; the kinematic model's (memoryless but for τ_d) are
  bool started_mid_run = false;
  nlohmann::json report;  // the full comparison (docs/session-log.md)
  LogStop stop;
};

// called for every state frame replayed, in log order, with the replayed estimate after it
using ReplayFrameFn = std::function<void(const wire::StateFrame& frame, const Estimate& replayed)>;

// reads the log to its end (or first bad record). Throws nothing on the log's contents.
ReplayResult replay_estimator(LogReader& log, const RobotDescription& robot,
                              const EstimatorConfig& config, const ReplayFrameFn& on_frame = {});

}  // namespace bipedlab::rec
