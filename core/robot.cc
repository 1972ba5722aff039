#include "core/robot.h"

#include <algorithm>
#include <cmath>
#include <cstdlib>
#include <fstream>
#include <set>
#include <sstream>

#include "core/ax12.h"
#include "core/config.h"

#ifndef BIPEDLAB_SOURCE_RESOURCES
#define BIPEDLAB_SOURCE_RESOURCES "resources"
#endif

namespace bipedlab {

namespace {
constexpr double kDegToRad = 3.14159265358979323846 / 180.0;
}

const std::array<const char*, kNumJoints> kJointNames = {
    "l_shoulder_pitch", "r_shoulder_pitch", "l_shoulder_roll", "r_shoulder_roll", "l_elbow",
    "r_elbow",          "l_hip_yaw",        "r_hip_yaw",       "l_hip_roll",      "r_hip_roll",
    "l_hip_pitch",      "r_hip_pitch",      "l_knee",          "r_knee",          "l_ankle_pitch",
    "r_ankle_pitch",    "l_ankle_roll",     "r_ankle_roll"};

const char* side_name(Side s) { return s == Side::kLeft ? "left" : "right"; }

JointVector mirror_joints(const JointVector& q) {
  JointVector m;
  for (int j = 0; j < kNumJoints; ++j) {
    const bool about_x_or_z = j == kLShoulderRoll || j == kRShoulderRoll || j == kLHipYaw ||
                              j == kRHipYaw || j == kLHipRoll || j == kRHipRoll ||
                              j == kLAnkleRoll || j == kRAnkleRoll;
    m[j] = (about_x_or_z ? -1.0 : 1.0) * q[j ^ 1];  // even left, odd right
  }
  return m;
}

int Joint::position_from_angle(double rad) const {
  double servo_deg = direction * rad / kDegToRad + zero_offset * ax12::kDegPerPositionUnit;
  return ax12::position_from_deg(servo_deg);
}

double Joint::angle_from_position(int position) const {
  double servo_deg = ax12::deg_from_position(position) - zero_offset * ax12::kDegPerPositionUnit;
  return direction * servo_deg * kDegToRad;
}

double Joint::clamp(double rad) const { return std::clamp(rad, min_rad, max_rad); }

std::string resource_path(const std::string& relative) {
  const char* env = std::getenv("BIPEDLAB_RESOURCES");
  std::string base = (env && *env) ? env : BIPEDLAB_SOURCE_RESOURCES;
  return base + "/" + relative;
}

std::string RobotDescription::default_path() { return resource_path("robot/bioloid.json"); }

int RobotDescription::find(const std::string& name) const {
  for (const Joint& j : joints_)
    if (j.name == name) return j.index;
  return -1;
}

JointVector RobotDescription::clamp(const JointVector& q) const {
  JointVector out;
  for (int i = 0; i < kNumJoints; ++i) out[i] = joints_[static_cast<std::size_t>(i)].clamp(q[i]);
  return out;
}

bool RobotDescription::within_limits(const JointVector& q, double tol_rad) const {
  for (int i = 0; i < kNumJoints; ++i) {
    const Joint& j = joints_[static_cast<std::size_t>(i)];
    if (!(q[i] >= j.min_rad - tol_rad && q[i] <= j.max_rad + tol_rad)) return false;
  }
  return true;
}

RobotDescription RobotDescription::load(const std::string& path) {
  ConfigNode root = ConfigNode::load_file(path);
  root.expect_keys({"format", "version", "name", "servo", "links_mm", "joints"});
  if (root.string("format") != "bipedlab-robot")
    root.at("format").fail("expected \"bipedlab-robot\"");
  root.integer("version", 1, 1);

  RobotDescription r;
  r.source_ = path;
  r.name_ = root.string("name");
  if (r.name_.empty()) root.at("name").fail("expected a non-empty string");

  ConfigNode servo = root.at("servo");
  servo.expect_keys({"model", "nominal_voltage", "temperature_limit_c"});
  if (servo.string("model") != "AX-12+") servo.at("model").fail("expected \"AX-12+\"");
  r.nominal_voltage_ = servo.number("nominal_voltage", 9.0, 12.6);
  r.temperature_limit_ = static_cast<int>(servo.integer("temperature_limit_c", 10, 99));

  ConfigNode links = root.at("links_mm");
  links.expect_keys({"L1", "L2", "L3", "L4", "L5", "L6", "L7", "L8"});
  auto length = [&](const char* key, double lo, double hi) {
    return links.number(key, lo, hi) / 1000.0;
  };
  r.links_.L1 = length("L1", 1, 200);
  r.links_.L2 = length("L2", 0, 100);
  r.links_.L3 = length("L3", 10, 300);
  r.links_.L4 = length("L4", 0, 100);
  r.links_.L5 = length("L5", 0, 200);
  r.links_.L6 = length("L6", 5, 200);
  r.links_.L7 = length("L7", -100, 100);
  r.links_.L8 = length("L8", 10, 400);

  ConfigNode joints = root.at("joints");
  joints.expect_array();
  if (joints.size() != kNumJoints)
    joints.fail("expected " + std::to_string(kNumJoints) + " joints, got " +
                std::to_string(joints.size()));
  r.joints_.resize(kNumJoints);
  std::vector<bool> seen(kNumJoints, false);
  std::set<int> ids;
  for (std::size_t k = 0; k < joints.size(); ++k) {
    ConfigNode jn = joints.at(k);
    jn.expect_keys({"index", "id", "name", "side", "bus", "limit_deg", "zero_offset", "direction"});
    Joint j;
    j.index = static_cast<int>(jn.integer("index", 0, kNumJoints - 1));
    if (seen[static_cast<std::size_t>(j.index)])
      jn.at("index").fail("index " + std::to_string(j.index) + " appears twice");
    seen[static_cast<std::size_t>(j.index)] = true;
    j.name = jn.string("name");
    if (j.name != kJointNames[static_cast<std::size_t>(j.index)])
      jn.at("name").fail("joint index " + std::to_string(j.index) + " must be named '" +
                         kJointNames[static_cast<std::size_t>(j.index)] + "', got '" + j.name +
                         "'");
    j.side = jn.choice("side", {"left", "right"}) == "left" ? Side::kLeft : Side::kRight;
    Side expected_side = (j.index % 2 == 0) ? Side::kLeft : Side::kRight;
    if (j.side != expected_side)
      jn.at("side").fail(std::string("joint '") + j.name + "' is on the " +
                         side_name(expected_side) + " side");
    j.bus = static_cast<int>(jn.integer("bus", 1, 2));
    int expected_bus = j.side == Side::kRight ? 1 : 2;
    if (j.bus != expected_bus)
      jn.at("bus").fail("expected " + std::to_string(expected_bus) + " (right half on bus 1, " +
                        "left half on bus 2), got " + std::to_string(j.bus));
    j.id = static_cast<int>(jn.integer("id", 0, 253));
    if (!ids.insert(j.id).second)
      jn.at("id").fail("Dynamixel ID " + std::to_string(j.id) + " is used twice");
    j.direction = static_cast<int>(jn.integer("direction", -1, 1));
    if (j.direction == 0) jn.at("direction").fail("expected 1 or -1, got 0");
    j.zero_offset = static_cast<int>(jn.integer("zero_offset", -100, 100));
    std::vector<double> lim = jn.at("limit_deg").as_numbers(2, -150.0, 150.0);
    if (!(lim[0] < lim[1])) jn.at("limit_deg").fail("expected [min, max] with min < max");
    j.min_rad = lim[0] * kDegToRad;
    j.max_rad = lim[1] * kDegToRad;
    // the limits must be reachable within the servo's 0..1023 range
    for (double rad : {j.min_rad, j.max_rad}) {
      double servo_deg = j.direction * rad / kDegToRad + j.zero_offset * ax12::kDegPerPositionUnit;
      if (servo_deg < ax12::deg_from_position(0) || servo_deg > ax12::deg_from_position(1023))
        jn.at("limit_deg").fail("limit outside the servo's 300° range after offset and direction");
    }
    r.joints_[static_cast<std::size_t>(j.index)] = j;
  }

  std::ifstream in(path, std::ios::binary);
  std::ostringstream bytes;
  bytes << in.rdbuf();
  r.hash_ = fnv1a_hex(bytes.str());
  return r;
}

}  // namespace bipedlab
