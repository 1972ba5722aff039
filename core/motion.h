// motion: a scripted posture sequence (the get-up motions) — a list of postures, each reached
// by linear interpolation over its own duration from the one before; not cyclic. The file
// format is the gait's (joint names → degrees, validated against the joint limits).
#pragma once

#include <string>
#include <vector>

#include "core/robot.h"

namespace bipedlab {

struct Motion {
  struct Segment {
    JointVector q = JointVector::Zero();  // the posture this segment ends in (rad)
    double duration_s = 0.0;              // time to move there from the previous posture
    std::string comment;                  // the file's note on this posture (may be empty)
  };
  std::string name;
  std::string comment;  // the file's note on the motion (may be empty)
  std::string source;
  std::vector<Segment> segments;

  // load a motion file ("format": "bipedlab-motion"): a posture outside a joint's limits, an
  // unknown joint, an empty list or a bad duration is a one-line ConfigError naming it
  static Motion load(const std::string& path, const RobotDescription& robot);
  static Motion parse(const std::string& text, const std::string& origin,
                      const RobotDescription& robot);
  // the motion as a motion file's text that parse() reads back to the same segments: name and
  // comments kept, each posture listing the joints that differ from the one before (the first:
  // every joint), degrees rounded to 1e-6 unless that would leave the joint's limits
  std::string to_json(const RobotDescription& robot) const;
  // resources/motions/NAME.json
  static std::string resource(const std::string& name);

  bool empty() const { return segments.empty(); }
  double duration_s() const;
  // the posture at time t since the start, the first segment starting from `start`; after the
  // end, the last posture
  JointVector at(double t, const JointVector& start) const;
};

}  // namespace bipedlab
