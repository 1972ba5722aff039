// physics.joint_damping_scale and physics.joint_friction_scale (sim/sim_config.h): the MJCF
// joints' damping and dry friction, the gears' losses — parsed and checked like every sim.json
// key, bit-identical to no key at 1, and a lossier gear moves an elbow stepping in the air less
// far in the same time
#include <gtest/gtest.h>

#include <cstdlib>

#include "core/config.h"
#include "sim/sim_backend.h"
#include "tests/core/robot_fixture.h"

using namespace bipedlab;
using namespace bipedlab::sim;

using bipedlab::test::gait;
using bipedlab::test::robot;

namespace {

SimConfig with(const nlohmann::json& physics) {
  return SimConfig::load(SimConfig::default_path(), {{"physics", physics}});
}

// standing in p0, the left elbow's goal steps by 60° at 0.3 s: every step's raw state to 0.5 s
std::vector<RawState> elbow_step(const SimConfig& cfg) {
  static auto model = RobotModel::load(RobotModel::default_path(), robot());
  const JointVector p0 = gait().postures[0];
  JointVector stepped = p0;
  stepped[robot().find("l_elbow")] += 60.0 * 3.14159265358979323846 / 180.0;
  SimBackend b(robot(), model, cfg, 3, Clock::kLockstep);
  b.set_standing_posture(p0);
  EXPECT_EQ(b.configure(), Result::kOk);
  EXPECT_EQ(b.activate(), Result::kOk);
  std::vector<RawState> out(50);
  for (std::size_t k = 0; k < out.size(); ++k) {
    b.write(ServoCommand::hold(robot(), k < 30 ? p0 : stepped));
    EXPECT_EQ(b.read(out[k]), Result::kOk);
  }
  return out;
}

// how far the left elbow moved in the first 0.1 s of its step, servo units
int elbow_travel(const std::vector<RawState>& run) {
  const auto i = static_cast<std::size_t>(robot().find("l_elbow"));
  return std::abs(int(run[40].servos[i].present_position) -
                  int(run[30].servos[i].present_position));
}

}  // namespace

TEST(JointLosses, AreParsedAndCheckedLikeEveryKey) {
  const SimConfig plain = with(nlohmann::json::object());
  EXPECT_EQ(plain.joint_damping_scale, 1.0);
  EXPECT_EQ(plain.joint_friction_scale, 1.0);
  const SimConfig c = with({{"joint_damping_scale", 2.0}, {"joint_friction_scale", 0.5}});
  EXPECT_EQ(c.joint_damping_scale, 2.0);
  EXPECT_EQ(c.joint_friction_scale, 0.5);
  EXPECT_THROW(with({{"joint_damping_scale", 0.0}}), ConfigError);
  EXPECT_THROW(with({{"joint_friction_scale", 20.0}}), ConfigError);
}

TEST(JointLosses, AtOneAreTheRobotWithoutThemAndLossierGearsMoveLessFar) {
  const std::vector<RawState> plain = elbow_step(with(nlohmann::json::object()));
  const std::vector<RawState> ones =
      elbow_step(with({{"joint_damping_scale", 1.0}, {"joint_friction_scale", 1.0}}));
  for (std::size_t k = 0; k < plain.size(); ++k)
    for (std::size_t i = 0; i < static_cast<std::size_t>(kNumJoints); ++i) {
      ASSERT_EQ(plain[k].servos[i].present_position, ones[k].servos[i].present_position);
      ASSERT_EQ(plain[k].servos[i].present_load, ones[k].servos[i].present_load);
    }
  const int travel = elbow_travel(plain);
  EXPECT_GT(travel, 50);  // the step is under way
  EXPECT_LT(elbow_travel(elbow_step(with({{"joint_damping_scale", 3.0}}))), travel);
  EXPECT_LT(elbow_travel(elbow_step(with({{"joint_friction_scale", 3.0}}))), travel);
}
