// identify_replay: a recorded session's servo commands replayed on the simulated robot, and the
// residuals between what was recorded and what the simulator reports (docs/identify.md). The
// commands are the register echoes each frame carries (goal position, torque enable, torque
// limit: what the servo held during the tick that ended in that frame), so any session replays
// open loop, whatever mode or controller produced it.
#pragma once

#include <array>
#include <memory>
#include <string>
#include <vector>

#include "core/backend.h"
#include "core/robot.h"
#include "jobs/identify_log.h"
#include "sim/mj_model.h"
#include "sim/sim_config.h"

namespace bipedlab {

// the simulator identify models the robot with: `base` without random variation (no unit
// variation, posture noise, IMU noise, bias or drift, calibration offsets), its present speed
// unlagged (the lag is profiled by shifting), at the voltage the log's servos reported
sim::SimConfig model_config(const sim::SimConfig& base, double voltage);

struct SimRun {
  std::vector<RawState> frames;  // one per recorded frame
  std::string error;             // "" when the replay ran to the end
};

// replays the log's commands on a simulated robot with `cfg`, from the standing posture of its
// first frame's goals; the ticks of frames missing from the log (a gap in the frames' cycles,
// ≤ 50) are stepped through holding the next frame's goals
SimRun replay_commands(const IdentifyLog& log, const sim::SimConfig& cfg,
                       const RobotDescription& robot, std::shared_ptr<const sim::RobotModel> model);

enum Signal { kPosition, kLoad, kSpeed, kGyro, kAccel, kTouch, kSignals };
const char* signal_name(int s);
const char* signal_unit(int s);

// recorded − simulated over the routine's frames, per signal
struct Residuals {
  std::array<std::vector<double>, kSignals> r;  // normalised by the signal's scale
  std::array<double, kSignals> rms{};           // in the signal's unit
  int lag_cycles = 0;                           // the present speed's lag used (10 ms cycles)
  double cost = 0.0;                            // mean over the signals of mean(r²)
};

// the present speed's lag is fitted over 0..30 cycles when lag_cycles < 0; the IMU's start-up
// biases are removed as the mean residual per axis (a constant the model cannot know)
Residuals residuals(const IdentifyLog& log, const std::vector<RawState>& sim,
                    const RobotDescription& robot, int lag_cycles);

}  // namespace bipedlab
