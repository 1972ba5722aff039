// servo.group_strength (sim/sim_config.h): each joint group's servos' strength on top of
// strength_scale — parsed and checked like every sim.json key, bit-identical to no key at 1,
// and a weaker group sags further under the same weight while holding the same goals
#include <gtest/gtest.h>

#include <cmath>

#include "core/config.h"
#include "core/gait.h"
#include "sim/sim_backend.h"

using namespace bipedlab;
using namespace bipedlab::sim;

namespace {

const RobotDescription& robot() {
  static RobotDescription r = RobotDescription::load(RobotDescription::default_path());
  return r;
}

SimConfig with(const nlohmann::json& overlay) {
  return SimConfig::load(SimConfig::default_path(), overlay);
}

// 1.5 s holding the gait's p0 from a reset in it: every step's raw state
std::vector<RawState> stand(const SimConfig& cfg) {
  static auto model = RobotModel::load(RobotModel::default_path(), robot());
  const JointVector p0 = Gait::load(Gait::default_path(), robot()).postures[0];
  SimBackend b(robot(), model, cfg, 3, Clock::kLockstep);
  b.set_standing_posture(p0);
  EXPECT_EQ(b.configure(), Result::kOk);
  EXPECT_EQ(b.activate(), Result::kOk);
  std::vector<RawState> out(150);
  for (RawState& s : out) {
    b.write(ServoCommand::hold(robot(), p0));
    EXPECT_EQ(b.read(s), Result::kOk);
  }
  return out;
}

// mean |goal − present| of the joints of one group over the last 0.5 s, in servo units
double sag(const std::vector<RawState>& run, int group) {
  double s = 0.0;
  int n = 0;
  for (std::size_t k = 100; k < run.size(); ++k)
    for (int i = 0; i < kNumJoints; ++i) {
      if (servo_group(robot().joint(i).name) != group) continue;
      const ServoState& v = run[k].servos[static_cast<std::size_t>(i)];
      s += std::abs(int(v.goal_position) - int(v.present_position));
      ++n;
    }
  return s / n;
}

}  // namespace

TEST(GroupStrength, JointsFallIntoTheirGroups) {
  EXPECT_EQ(servo_group("l_shoulder_pitch"), 0);
  EXPECT_EQ(servo_group("r_elbow"), 0);
  EXPECT_EQ(servo_group("l_hip_roll"), 1);
  EXPECT_EQ(servo_group("r_knee"), 2);
  EXPECT_EQ(servo_group("l_ankle_pitch"), 3);
}

TEST(GroupStrength, IsParsedAndCheckedLikeEveryKey) {
  EXPECT_EQ(with(nlohmann::json::object()).group_strength, (std::array<double, 4>{1, 1, 1, 1}));
  const SimConfig c = with({{"servo", {{"group_strength", {{"knees", 0.8}}}}}});
  EXPECT_EQ(c.group_strength, (std::array<double, 4>{1, 1, 0.8, 1}));
  EXPECT_THROW(with({{"servo", {{"group_strength", {{"neck", 0.8}}}}}}), ConfigError);
  EXPECT_THROW(with({{"servo", {{"group_strength", {{"hips", 9.0}}}}}}), ConfigError);
}

TEST(GroupStrength, AtOneIsTheRobotWithoutItAndAWeakGroupSagsFurther) {
  const std::vector<RawState> plain = stand(with(nlohmann::json::object()));
  const std::vector<RawState> ones = stand(with(
      {{"servo",
        {{"group_strength", {{"arms", 1.0}, {"hips", 1.0}, {"knees", 1.0}, {"ankles", 1.0}}}}}}));
  ASSERT_EQ(plain.size(), ones.size());
  for (std::size_t k = 0; k < plain.size(); ++k)
    for (std::size_t i = 0; i < static_cast<std::size_t>(kNumJoints); ++i) {
      ASSERT_EQ(plain[k].servos[i].present_position, ones[k].servos[i].present_position);
      ASSERT_EQ(plain[k].servos[i].present_load, ones[k].servos[i].present_load);
    }
  const std::vector<RawState> weak_knees =
      stand(with({{"servo", {{"group_strength", {{"knees", 0.6}}}}}}));
  EXPECT_GT(sag(weak_knees, 2), 1.3 * sag(plain, 2));
}
