// the robot description: the shipped file loads, and every malformed case is rejected with a
// one-line message naming the file, the field and what was expected
#include <gtest/gtest.h>

#include <cstdio>
#include <fstream>
#include <functional>
#include <nlohmann/json.hpp>

#include "core/config.h"
#include "core/robot.h"

using namespace bipedlab;
using nlohmann::json;

namespace {
json good_json() {
  std::ifstream in(RobotDescription::default_path());
  return json::parse(in);
}

std::string write_temp(const std::string& text, const std::string& name) {
  std::string path = testing::TempDir() + name;
  std::ofstream(path) << text;
  return path;
}

// load a mutated copy of the shipped file; return the error message ("" if it loaded)
std::string load_error(const std::function<void(json&)>& mutate, const std::string& name) {
  json j = good_json();
  mutate(j);
  std::string path = write_temp(j.dump(2), name);
  try {
    RobotDescription::load(path);
  } catch (const ConfigError& e) {
    std::string msg = e.what();
    EXPECT_EQ(msg.find('\n'), std::string::npos) << "not one line: " << msg;
    EXPECT_EQ(msg.rfind(path + ": ", 0), 0u) << "does not name the file: " << msg;
    return msg.substr(path.size() + 2);
  }
  return "";
}
}  // namespace

TEST(RobotDescription, ShippedFileLoads) {
  RobotDescription r = RobotDescription::load(RobotDescription::default_path());
  ASSERT_EQ(r.joints().size(), 18u);
  for (int i = 0; i < kNumJoints; ++i) {
    const Joint& j = r.joint(i);
    EXPECT_EQ(j.index, i);
    EXPECT_EQ(j.name, kJointNames[static_cast<std::size_t>(i)]);
    EXPECT_EQ(j.side, i % 2 == 0 ? Side::kLeft : Side::kRight);
    EXPECT_EQ(j.bus, j.side == Side::kRight ? 1 : 2);
    EXPECT_LT(j.min_rad, j.max_rad);
  }
  // the thesis's numbering: hip yaw 6/7, hip roll 8/9, ankle roll 16 (left) / 17 (right)
  EXPECT_EQ(r.find("l_hip_yaw"), 6);
  EXPECT_EQ(r.find("r_hip_roll"), 9);
  EXPECT_EQ(r.find("l_ankle_roll"), 16);
  EXPECT_EQ(r.find("r_ankle_roll"), 17);
  EXPECT_EQ(r.find("nose"), -1);
  // stock Bioloid IDs: odd on the right (ID 17 = right ankle roll), even on the left
  EXPECT_EQ(r.joint(kRAnkleRoll).id, 17);
  EXPECT_EQ(r.joint(kLAnkleRoll).id, 18);
  EXPECT_NEAR(r.links().L3, 0.0749, 1e-12);
  EXPECT_EQ(r.hash().size(), 16u);
  JointVector q = JointVector::Zero();
  EXPECT_TRUE(r.within_limits(q));
  q[kLKnee] = 3.0;
  EXPECT_FALSE(r.within_limits(q));
  EXPECT_TRUE(r.within_limits(r.clamp(q)));
}

struct BadCase {
  const char* name;
  std::function<void(json&)> mutate;
  const char* expected;  // the message after "file: "
};

TEST(RobotDescription, MalformedFilesAreRejectedWithTheirMessage) {
  const std::vector<BadCase> cases = {
      {"missing_joints", [](json& j) { j.erase("joints"); }, "joints: missing field"},
      {"wrong_format", [](json& j) { j["format"] = "urdf"; },
       "format: expected \"bipedlab-robot\""},
      {"future_version", [](json& j) { j["version"] = 2; },
       "version: expected an integer in [1, 1], got 2"},
      {"unknown_top", [](json& j) { j["colour"] = "red"; },
       "colour: unknown field (known: format, version, name, servo, links_mm, joints)"},
      {"missing_limit", [](json& j) { j["joints"][3].erase("limit_deg"); },
       "joints[3].limit_deg: missing field"},
      {"limit_type", [](json& j) { j["joints"][3]["limit_deg"] = "wide"; },
       "joints[3].limit_deg: expected an array of 2 numbers, got string"},
      {"limit_order",
       [](json& j) {
         j["joints"][4]["limit_deg"] = {30, -30};
       },
       "joints[4].limit_deg: expected [min, max] with min < max"},
      {"limit_range",
       [](json& j) {
         j["joints"][4]["limit_deg"] = {-30, 170};
       },
       "joints[4].limit_deg[1]: expected a number in [-150, 150], got 170"},
      {"id_type", [](json& j) { j["joints"][0]["id"] = "two"; },
       "joints[0].id: expected an integer, got string"},
      {"id_range", [](json& j) { j["joints"][0]["id"] = 254; },
       "joints[0].id: expected an integer in [0, 253], got 254"},
      {"id_twice", [](json& j) { j["joints"][5]["id"] = j["joints"][1]["id"]; },
       "joints[5].id: Dynamixel ID 1 is used twice"},
      {"index_twice", [](json& j) { j["joints"][5]["index"] = 4; },
       "joints[5].index: index 4 appears twice"},
      {"wrong_name", [](json& j) { j["joints"][6]["name"] = "l_hip_roll"; },
       "joints[6].name: joint index 6 must be named 'l_hip_yaw', got 'l_hip_roll'"},
      {"wrong_side", [](json& j) { j["joints"][7]["side"] = "left"; },
       "joints[7].side: joint 'r_hip_yaw' is on the right side"},
      {"bad_side", [](json& j) { j["joints"][7]["side"] = "middle"; },
       "joints[7].side: expected one of 'left', 'right', got 'middle'"},
      {"wrong_bus", [](json& j) { j["joints"][7]["bus"] = 2; },
       "joints[7].bus: expected 1 (right half on bus 1, left half on bus 2), got 2"},
      {"zero_direction", [](json& j) { j["joints"][2]["direction"] = 0; },
       "joints[2].direction: expected 1 or -1, got 0"},
      {"offset_range", [](json& j) { j["joints"][2]["zero_offset"] = 500; },
       "joints[2].zero_offset: expected an integer in [-100, 100], got 500"},
      {"unreachable_limit",
       [](json& j) {
         j["joints"][2]["limit_deg"] = {-90, 149};
         j["joints"][2]["zero_offset"] = 50;
       },
       "joints[2].limit_deg: limit outside the servo's 300° range after offset and direction"},
      {"joint_count", [](json& j) { j["joints"].erase(17); }, "joints: expected 18 joints, got 17"},
      {"unknown_joint_key", [](json& j) { j["joints"][1]["gain"] = 3; },
       "joints[1].gain: unknown field (known: index, id, name, side, bus, limit_deg, "
       "zero_offset, direction)"},
      {"missing_link", [](json& j) { j["links_mm"].erase("L3"); }, "links_mm.L3: missing field"},
      {"negative_link", [](json& j) { j["links_mm"]["L8"] = -100; },
       "links_mm.L8: expected a number in [10, 400], got -100"},
      {"servo_model", [](json& j) { j["servo"]["model"] = "MX-28"; },
       "servo.model: expected \"AX-12+\""},
      {"joints_not_array", [](json& j) { j["joints"] = json::object(); },
       "joints: expected an array, got object"},
  };
  for (const BadCase& c : cases)
    EXPECT_EQ(load_error(c.mutate, std::string("robot_") + c.name + ".json"), c.expected)
        << "case " << c.name;
}

TEST(RobotDescription, NotJsonAndMissingFile) {
  std::string path = write_temp("{\"format\": \"bipedlab-robot\",", "robot_truncated.json");
  try {
    RobotDescription::load(path);
    FAIL() << "a truncated file loaded";
  } catch (const ConfigError& e) {
    EXPECT_EQ(std::string(e.what()).rfind(path + ": invalid JSON", 0), 0u) << e.what();
  }
  EXPECT_THROW(RobotDescription::load("/nonexistent/robot.json"), ConfigError);
}
