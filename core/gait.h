// gait: the thesis's initial gait (§5.2) — a standing posture p0 and postures p1..p4,
// linearly interpolated over N_i intervals each (eq. 5.3).
#pragma once

#include <array>
#include <string>

#include "core/robot.h"

namespace bipedlab {

struct Gait {
  std::string name;
  std::string source;
  std::array<JointVector, 5> postures{};  // p0 (standing) .. p4, joint angles in radians
  int intervals = 20;                     // N_i, intervals between consecutive postures
  double interval_s = 0.05;               // duration of one interval

  static constexpr int kPostures = 4;  // N_p

  // load a gait file and validate it against the robot (a posture outside a joint's limits is
  // rejected naming the joint); throws ConfigError
  static Gait load(const std::string& path, const RobotDescription& robot);
  // the same from a gait file's text; `origin` names it in errors
  static Gait parse(const std::string& text, const std::string& origin,
                    const RobotDescription& robot);
  static std::string default_path();

  // eq. 5.3: the desired input at interval instant n = 0, 1, 2, ...; the first cycle starts
  // from p0 (standing), later cycles resume from p4
  JointVector sample(long long n) const;
  // the desired input at time t (s) since the gait started: the sample of the current interval
  JointVector at_time(double t) const;
  // one walking cycle (N_p postures × N_i intervals)
  double cycle_s() const { return kPostures * intervals * interval_s; }
};

}  // namespace bipedlab
