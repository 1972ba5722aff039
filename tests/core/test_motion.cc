// motion files (the get-up motions): validation against the joint limits with one-line errors,
// interpolation from the start posture, the shipped motions
#include <gtest/gtest.h>

#include <cmath>

#include "core/config.h"
#include "core/motion.h"
#include "tests/core/robot_fixture.h"

using namespace bipedlab;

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
