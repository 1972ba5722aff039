#include "core/motion.h"

#include <algorithm>
#include <cmath>
#include <nlohmann/json.hpp>

#include "core/config.h"

namespace bipedlab {

namespace {
constexpr double kDegToRad = 3.14159265358979323846 / 180.0;

bool within_limits(double deg, const Joint& j) {
  return deg * kDegToRad >= j.min_rad - 1e-9 && deg * kDegToRad <= j.max_rad + 1e-9;
}

// one posture: joints it does not list keep the previous posture's value
JointVector read_posture(const ConfigNode& p, const JointVector& previous,
                         const RobotDescription& robot) {
  p.expect_object();
  JointVector q = previous;
  for (auto it = p.json().begin(); it != p.json().end(); ++it) {
    ConfigNode v = p.at(it.key());
    const int idx = robot.find(it.key());
    if (idx < 0) v.fail("unknown joint name");
    const double deg = v.as_number(-360.0, 360.0);
    const Joint& j = robot.joint(idx);
    if (!within_limits(deg, j))
      v.fail(format_number(deg) + "° is outside the joint's limits [" +
             format_number(j.min_rad / kDegToRad) + ", " + format_number(j.max_rad / kDegToRad) +
             "]");
    q[idx] = deg * kDegToRad;
  }
  return q;
}

Motion from_config(const ConfigNode& root, const std::string& origin,
                   const RobotDescription& robot) {
  root.expect_keys({"format", "version", "name", "comment", "postures"});
  if (root.string("format") != "bipedlab-motion")
    root.at("format").fail("expected \"bipedlab-motion\"");
  root.integer("version", 1, 1);
  Motion m;
  m.source = origin;
  m.name = root.string("name");
  if (root.has("comment")) m.comment = root.string("comment");
  const ConfigNode list = root.at("postures");
  list.expect_array();
  if (list.size() == 0) list.fail("expected at least one posture");
  // the first posture's unlisted joints are 0°
  JointVector prev = JointVector::Zero();
  for (std::size_t i = 0; i < list.size(); ++i) {
    const ConfigNode seg = list.at(i);
    seg.expect_keys({"duration_s", "joints_deg", "comment"});
    Motion::Segment s;
    s.duration_s = seg.number("duration_s", 0.01, 60.0);
    if (seg.has("comment")) s.comment = seg.string("comment");
    s.q = read_posture(seg.at("joints_deg"), prev, robot);
    prev = s.q;
    m.segments.push_back(s);
  }
  return m;
}
// a joint's angle as written: degrees to 1e-6 (99.3° stays 99.3), unrounded where rounding
// would leave the joint's limits as read back
double written_deg(double rad, const Joint& j) {
  const double deg = std::round(rad / kDegToRad * 1e6) / 1e6;
  return within_limits(deg, j) ? deg : rad / kDegToRad;
}

// the joints of `q` whose written angle differs from `previous`'s (null: every joint)
nlohmann::ordered_json posture_json(const JointVector& q, const JointVector* previous,
                                    const RobotDescription& robot) {
  nlohmann::ordered_json p = nlohmann::ordered_json::object();
  for (int i = 0; i < kNumJoints; ++i) {
    const Joint& j = robot.joint(i);
    const double deg = written_deg(q[i], j);
    if (!previous || deg != written_deg((*previous)[i], j)) p[j.name] = deg;
  }
  return p;
}
}  // namespace

std::string Motion::to_json(const RobotDescription& robot) const {
  nlohmann::ordered_json root;
  root["format"] = "bipedlab-motion";
  root["version"] = 1;
  root["name"] = name;
  if (!comment.empty()) root["comment"] = comment;
  nlohmann::ordered_json list = nlohmann::ordered_json::array();
  const JointVector* previous = nullptr;
  for (const Segment& s : segments) {
    nlohmann::ordered_json seg;
    seg["duration_s"] = s.duration_s;
    if (!s.comment.empty()) seg["comment"] = s.comment;
    seg["joints_deg"] = posture_json(s.q, previous, robot);
    list.push_back(seg);
    previous = &s.q;
  }
  root["postures"] = list;
  return root.dump(2) + "\n";
}

Motion Motion::load(const std::string& path, const RobotDescription& robot) {
  return from_config(ConfigNode::load_file(path), path, robot);
}

Motion Motion::parse(const std::string& text, const std::string& origin,
                     const RobotDescription& robot) {
  return from_config(ConfigNode::parse(text, origin), origin, robot);
}

std::string Motion::resource(const std::string& name) {
  return resource_path("motions/" + name + ".json");
}

double Motion::duration_s() const {
  double d = 0.0;
  for (const Segment& s : segments) d += s.duration_s;
  return d;
}

JointVector Motion::at(double t, const JointVector& start) const {
  JointVector from = start;
  for (const Segment& s : segments) {
    if (t < s.duration_s) {
      const double a = std::clamp(t / s.duration_s, 0.0, 1.0);
      return (1.0 - a) * from + a * s.q;
    }
    t -= s.duration_s;
    from = s.q;
  }
  return segments.empty() ? start : segments.back().q;
}

}  // namespace bipedlab
