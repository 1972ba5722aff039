#include "jobs/identify_recording.h"

#include "jobs/recording_link.h"
#include "jobs/stoppable_link.h"
#include "rec/session_recorder.h"

namespace bipedlab {

RoutineRecording record_routine(std::unique_ptr<ControlLink> link, const std::string& source,
                                const std::string& out, const RobotDescription& robot,
                                const Routine& routine, const Gait& gait,
                                const RoutineProgress& progress, const std::atomic<bool>* stop) {
  rec::SessionInfo si = rec::SessionInfo::for_robot(robot, "bipedlab identify-routine");
  si.source = source;
  si.meta = {{"identify_routine", routine_meta(routine)}, {"gait", gait.source}};
  rec::SessionRecorder recorder(out, si);  // throws rec::LogError
  RecordingLink recorded(std::move(link), recorder);
  // the robot leaving the routine's mode (another client's STOP, the fall protection) ends it
  const std::atomic<bool> never{false};
  StoppableLink l(recorded, stop ? *stop : never, nullptr, StoppableLink::Follow::kSentMode);
  RoutineRecording r;
  r.ran = run_routine(l, recorder, routine, gait, progress, &r.why);
  r.stopped = !r.ran && stop && stop->load();
  if (r.stopped) {
    recorder.note("identify-routine stopped by the operator");
    recorded.send_mode(wire::MODE_STOP, nullptr);  // hold where it is
    wire::StateFrame f;
    recorded.step(nullptr, f, nullptr);  // applied (and recorded) before the link goes
  }
  r.closed = recorder.close();
  r.frames = recorder.frames();
  if (!r.closed) r.error = recorder.error();
  return r;
}

}  // namespace bipedlab
