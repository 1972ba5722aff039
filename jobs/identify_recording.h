// identify_recording: the identification routine (jobs/identify_routine.h) recorded to a session
// log as `identify` expects it (docs/identify.md) — the header names the routine (its hash, its
// segments) and the gait, every frame, command and segment note goes in. One function for the
// headless `identify-routine` and the desktop app's "Identification routine…".
#pragma once

#include <atomic>
#include <cstdint>
#include <memory>
#include <string>

#include "core/gait.h"
#include "core/robot.h"
#include "jobs/control_link.h"
#include "jobs/identify_routine.h"

namespace bipedlab {

struct RoutineRecording {
  bool ran = false;          // the routine ran to its end
  bool closed = false;       // the log was closed cleanly
  bool stopped = false;      // the operator stopped it (then the robot was sent MODE_STOP)
  std::string why;           // why it did not run to its end
  std::string error;         // the log's error, when it did not close cleanly
  std::uint64_t frames = 0;  // state frames recorded
  bool ok() const { return ran && closed; }
};

// runs `routine` on `link` (the robot `source` names, e.g. "embedded sim (lockstep, seed 1)")
// and records it into `out`. Throws rec::LogError when `out` cannot be created. The robot
// leaving the mode the routine sent (another client's STOP, the fall protection) ends it. With
// `stop`: once it is set the routine ends between two control steps and the robot is sent
// MODE_STOP (it holds where it is)
RoutineRecording record_routine(std::unique_ptr<ControlLink> link, const std::string& source,
                                const std::string& out, const RobotDescription& robot,
                                const Routine& routine, const Gait& gait,
                                const RoutineProgress& progress,
                                const std::atomic<bool>* stop = nullptr);

}  // namespace bipedlab
