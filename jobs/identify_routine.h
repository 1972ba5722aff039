// identify_routine: the identification routine (resources/identify/routine.json,
// docs/identify.md) — a short scripted session that excites the servo and contact parameters
// `identify` fits: a hold, arm steps and sweeps in the air, squats and sways on the floor, some
// steps of the gait — and its run on any robot through a ControlLink, recorded to a session
// log whose header and notes name the routine and its segments.
#pragma once

#include <functional>
#include <string>
#include <vector>

#include "core/gait.h"
#include "core/robot.h"
#include "jobs/control_link.h"
#include "rec/session_recorder.h"

namespace bipedlab {

struct RoutineSegment {
  enum class Kind { kHold, kSweep, kSteps, kGait };
  std::string name;
  Kind kind = Kind::kHold;
  double duration_s = 1.0;
  double f0_hz = 0.5, f1_hz = 1.0;              // sweep: the chirp's start and end frequencies
  double period_s = 1.0;                        // steps: the square wave's period
  JointVector amplitude = JointVector::Zero();  // rad, per joint (sweep, steps)
};

struct Routine {
  std::string name, path, hash;  // hash: FNV-1a 64 of the file's bytes (hex)
  std::vector<RoutineSegment> segments;
  double duration_s() const;
  static Routine load(const std::string& path, const RobotDescription& robot);  // ConfigError
  static std::string default_path();
};

// the external targets of a sweep or steps segment `t` s into it: p0 + offsets (a hold: p0)
JointVector routine_targets(const RoutineSegment& s, double t, const JointVector& p0);

// the header meta a routine log carries ("identify_routine": name, hash, segments) and the
// note that opens each segment ("identify-routine segment NAME")
nlohmann::json routine_meta(const Routine& r);
std::string segment_note(const RoutineSegment& s);

using RoutineProgress = std::function<void(const std::string& segment, double t)>;
// runs the routine on the link from the robot standing in p0 (stand mode first); each segment
// is opened by its note in the recorder. False with the reason when the link fails
bool run_routine(ControlLink& link, rec::SessionRecorder& recorder, const Routine& r,
                 const Gait& gait, const RoutineProgress& progress, std::string* why);

}  // namespace bipedlab
