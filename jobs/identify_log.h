// identify_log: a recorded identification routine read back for `identify` — the frames' raw
// states (servo registers, IMU, touch, as the robot reported them), where each segment of the
// routine starts, and the checks that make a log unfit for identification bad input: another
// robot (description hash), no routine in it, another routine, a reset in the middle, a segment
// missing or without its excitation.
#pragma once

#include <string>
#include <vector>

#include "core/backend.h"
#include "core/robot.h"
#include "jobs/identify_routine.h"
#include "rec/session_log.h"

namespace bipedlab {

struct IdentifyLog {
  std::string path;
  std::vector<RawState> frames;        // every state frame, in order
  std::vector<std::size_t> seg_start;  // first frame of each routine segment
  std::size_t routine_end = 0;         // one past the routine's last frame
  rec::LogStop stop;                   // where reading stopped (a crash's cut is used up to it)
  double voltage = 12.0;               // the servos' median supply voltage over the routine, V
};

// reads and checks the log; throws UsageError naming the log and what is wrong
IdentifyLog read_identify_log(const std::string& path, const RobotDescription& robot,
                              const Routine& routine);

// the joint that moved least against its commanded amplitude in frames [a, b) of a segment,
// and that share (moved / commanded peak-to-peak); share 1 when nothing is commanded
struct Excitation {
  int joint = -1;
  double share = 1.0;
};
Excitation excitation(const std::vector<RawState>& frames, std::size_t a, std::size_t b,
                      const RoutineSegment& s, const RobotDescription& robot);

}  // namespace bipedlab
