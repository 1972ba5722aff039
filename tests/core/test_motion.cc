// motion files (the get-up motions): validation against the joint limits with one-line errors,
// interpolation from the start posture, the shipped motions
#include <gtest/gtest.h>

#include <cmath>
#include <fstream>
#include <iterator>

#include "core/config.h"
#include "core/motion.h"
#include "tests/core/robot_fixture.h"

using namespace bipedlab;

using bipedlab::test::max_abs;
using bipedlab::test::robot;

namespace {
constexpr double kDeg = M_PI / 180.0;

const char* kGood = R"({"format": "bipedlab-motion", "version": 1, "name": "t",
  "postures": [{"duration_s": 0.5, "joints_deg": {"l_knee": 60}},
               {"duration_s": 1.0, "joints_deg": {"r_knee": 30}}]})";

// the one-line error of a motion text with `from` replaced by `to`
std::string error_of(const std::string& from, const std::string& to) {
  std::string text = kGood;
  const std::size_t at = text.find(from);
  EXPECT_NE(at, std::string::npos) << from;
  text.replace(at, from.size(), to);
  try {
    Motion::parse(text, "m.json", robot());
  } catch (const ConfigError& e) {
    const std::string m = e.what();
    EXPECT_EQ(m.find('\n'), std::string::npos) << m;
    EXPECT_EQ(m.rfind("m.json", 0), 0u) << m;
    return m;
  }
  return "";
}
}  // namespace

TEST(Motion, ParsesPosturesKeepingUnlistedJointsFromThePreviousOne) {
  const Motion m = Motion::parse(kGood, "m.json", robot());
  ASSERT_EQ(m.segments.size(), 2u);
  EXPECT_NEAR(m.segments[0].q[kLKnee], 60 * kDeg, 1e-12);
  EXPECT_NEAR(m.segments[1].q[kLKnee], 60 * kDeg, 1e-12);  // kept
  EXPECT_NEAR(m.segments[1].q[kRKnee], 30 * kDeg, 1e-12);
  EXPECT_EQ(m.segments[0].q[kLHipPitch], 0.0);  // the first posture's unlisted joints: 0°
  EXPECT_NEAR(m.duration_s(), 1.5, 1e-12);
}

TEST(Motion, InterpolatesLinearlyFromTheStartPostureAndHoldsTheLast) {
  const Motion m = Motion::parse(kGood, "m.json", robot());
  const JointVector start = JointVector::Constant(0.1);
  EXPECT_NEAR(m.at(0.0, start)[kLKnee], 0.1, 1e-12);
  EXPECT_NEAR(m.at(0.25, start)[kLKnee], 0.5 * (0.1 + 60 * kDeg), 1e-12);
  EXPECT_NEAR(m.at(1.0, start)[kRKnee], 0.5 * (0.0 + 30 * kDeg), 1e-12);
  EXPECT_NEAR(m.at(9.0, start)[kRKnee], 30 * kDeg, 1e-12);
}

TEST(Motion, BadFilesAreOneLineErrorsNamingWhatIsWrong) {
  std::string e = error_of("\"l_knee\"", "\"l_kneee\"");
  EXPECT_NE(e.find("l_kneee"), std::string::npos) << e;
  EXPECT_NE(e.find("unknown joint name"), std::string::npos) << e;
  e = error_of("\"l_knee\": 60", "\"l_knee\": 150");
  EXPECT_NE(e.find("l_knee"), std::string::npos) << e;
  EXPECT_NE(e.find("outside the joint's limits"), std::string::npos) << e;
  e = error_of("\"duration_s\": 1.0", "\"duration_s\": -1");
  EXPECT_NE(e.find("duration_s"), std::string::npos) << e;
  e = error_of("bipedlab-motion", "bipedlab-gait");
  EXPECT_NE(e.find("format"), std::string::npos) << e;
  try {
    Motion::parse(R"({"format": "bipedlab-motion", "version": 1, "name": "t", "postures": []})",
                  "m.json", robot());
    FAIL() << "an empty list was accepted";
  } catch (const ConfigError& ex) {
    EXPECT_NE(std::string(ex.what()).find("at least one posture"), std::string::npos) << ex.what();
  }
}

TEST(Motion, ShippedGetupMotionsLoadWithinLimits) {
  for (const char* name : {"getup_front", "getup_back"}) {
    const Motion m = Motion::load(Motion::resource(name), robot());
    ASSERT_FALSE(m.empty()) << name;
    for (const Motion::Segment& s : m.segments) EXPECT_TRUE(robot().within_limits(s.q)) << name;
  }
}

namespace {
void expect_same_motion(const Motion& a, const Motion& b) {
  EXPECT_EQ(a.name, b.name);
  EXPECT_EQ(a.comment, b.comment);
  ASSERT_EQ(a.segments.size(), b.segments.size());
  for (std::size_t k = 0; k < a.segments.size(); ++k) {
    EXPECT_EQ(a.segments[k].duration_s, b.segments[k].duration_s) << k;
    EXPECT_EQ(a.segments[k].comment, b.segments[k].comment) << k;
    for (int i = 0; i < kNumJoints; ++i) EXPECT_EQ(a.segments[k].q[i], b.segments[k].q[i]) << k;
  }
}
}  // namespace

TEST(Motion, ToJsonParsesBackToTheSameSegmentsNameAndComments) {
  for (const char* name : {"getup_front", "getup_back"}) {
    const Motion m = Motion::load(Motion::resource(name), robot());
    ASSERT_FALSE(m.comment.empty()) << name;
    ASSERT_FALSE(m.segments[0].comment.empty()) << name;
    const std::string text = m.to_json(robot());
    const Motion back = Motion::parse(text, "written.json", robot());
    expect_same_motion(m, back);  // the files' angles have few decimals: exactly the same
    EXPECT_EQ(back.to_json(robot()), text) << name;
  }
}

// the shipped robot with the left knee's limits 6e-7° beyond [-5, 130]: an angle at them rounded
// to 1e-6° would leave them
RobotDescription robot_with_odd_knee_limits() {
  std::ifstream in(RobotDescription::default_path());
  std::string text((std::istreambuf_iterator<char>(in)), std::istreambuf_iterator<char>());
  const std::size_t at = text.find("[-5, 130]");
  EXPECT_NE(at, std::string::npos);
  text.replace(at, 9, "[-5.0000006, 130.0000006]");
  const std::string path = testing::TempDir() + "odd_knee_limits.json";
  std::ofstream(path) << text;
  return RobotDescription::load(path);
}

TEST(Motion, ToJsonKeepsAnyPostureWithinTheLimitsLoadable) {
  const RobotDescription odd = robot_with_odd_knee_limits();
  ASSERT_NEAR(odd.joint(kLKnee).max_rad, 130.0000006 * kDeg, 1e-15);
  Motion m;
  m.name = "limits";
  Motion::Segment at_max, inside, at_min;
  for (int i = 0; i < kNumJoints; ++i) {
    const Joint& j = odd.joint(i);
    at_max.q[i] = j.max_rad;
    at_min.q[i] = j.min_rad;
    inside.q[i] = 0.5 * (j.min_rad + j.max_rad) + 1.23456789e-4;
  }
  at_max.duration_s = 0.01;
  inside.duration_s = 60.0;
  at_min.duration_s = 1.0 / 3.0;
  m.segments = {at_max, inside, at_min};
  const Motion back = Motion::parse(m.to_json(odd), "written.json", odd);
  ASSERT_EQ(back.segments.size(), 3u);
  EXPECT_TRUE(back.comment.empty());
  for (std::size_t k = 0; k < 3; ++k) {
    EXPECT_EQ(back.segments[k].duration_s, m.segments[k].duration_s);
    EXPECT_LT(max_abs(back.segments[k].q - m.segments[k].q), 1e-6 * kDeg) << k;
  }
}

TEST(Motion, WrittenTextEditedBadlyIsStillAOneLineError) {
  Motion m = Motion::load(Motion::resource("getup_front"), robot());
  m.segments[2].q[kLKnee] = 200 * kDeg;  // outside the knee's limits
  try {
    Motion::parse(m.to_json(robot()), "m.json", robot());
    FAIL() << "a knee at 200° was accepted";
  } catch (const ConfigError& e) {
    const std::string s = e.what();
    EXPECT_EQ(s.find('\n'), std::string::npos) << s;
    EXPECT_NE(s.find("postures[2].joints_deg.l_knee"), std::string::npos) << s;
    EXPECT_NE(s.find("outside the joint's limits"), std::string::npos) << s;
  }
}
