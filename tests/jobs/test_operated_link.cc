// episodes on a robot without simulator resets (jobs/operated_link.h): a hardware-like
// simulated robot in lockstep, a scripted operator whose hands are the embedded robot's
// operator_stand_up(). Each episode starts with the operator's continue and an upright, still
// robot; a fall the estimator saw is prompted first; an operator who does nothing is asked
// again; a stop ends the job; the upright gate's rules on hand-made frames
#include <gtest/gtest.h>

#include <functional>
#include <vector>

#include "jobs/control_link.h"
#include "jobs/embedded_robot.h"
#include "jobs/operated_link.h"
#include "jobs/policy_jobs.h"
#include "net/convert.h"

using namespace bipedlab;

namespace {

// the operator of a test: answers with `answer(prompt)`, records the prompts' kinds
class ScriptedOperator : public Operator {
 public:
  explicit ScriptedOperator(std::function<bool(const OperatorPrompt&)> answer)
      : answer_(std::move(answer)) {}
  bool ask(const OperatorPrompt& p, std::string* why) override {
    kinds->push_back(p.kind);
    if (answer_(p)) return true;
    *why = "stopped by the test's operator";
    return false;
  }
  std::shared_ptr<std::vector<OperatorPrompt::Kind>> kinds =
      std::make_shared<std::vector<OperatorPrompt::Kind>>();

 private:
  std::function<bool(const OperatorPrompt&)> answer_;
};

EmbeddedServing hardware_like() {
  EmbeddedServing s;
  s.as_hardware = true;
  return s;
}

struct Session {
  std::string key = "test-key-test-key-test-key-0123";
  EmbeddedRobot robot{key, true, 3, 0, "", nlohmann::json::object(), nullptr, hardware_like()};
  std::shared_ptr<std::vector<OperatorPrompt::Kind>> kinds;
  OperatedLink* link = nullptr;
  std::unique_ptr<ControlLink> owner;
  std::vector<std::string> notes;  // the link's notes (prompts, answers, getups)
  // the helpful operator: stands the robot up before each continue
  Session() : Session([this](const OperatorPrompt&) { return robot.operator_stand_up(); }) {}
  explicit Session(std::function<bool(const OperatorPrompt&)> answer, UprightConfig cfg = {}) {
    net::ClientOptions o;
    o.key = key;
    o.port = robot.port();
    auto op = std::make_unique<ScriptedOperator>(std::move(answer));
    kinds = op->kinds;
    auto ol = std::make_unique<OperatedLink>(connect_link(o, true), std::move(op), cfg,
                                             [this](const std::string& t) { notes.push_back(t); });
    link = ol.get();
    owner = std::move(ol);
  }
  // the robot pushed over by the test's own hand (not through the protocol: it has none)
  // forward, 2 N·s by default (the get-up motions' range: docs/falls.md)
  void push_over(double force_n = 20.0, double duration_s = 0.1) {
    robot.loop().post([this, force_n, duration_s](LoopContext&) {
      robot.backend().apply_force("torso", Eigen::Vector3d(force_n, 0, 0), duration_s);
    });
    wire::StateFrame f;
    std::string why;
    for (int k = 0; k < 300 && !f.estimate().falling(); ++k)
      ASSERT_TRUE(link->step(nullptr, f, &why)) << why;
    ASSERT_TRUE(f.estimate().falling());
  }
  // an episode starts, the robot is pushed over, the next episode starts; f: its first frame
  void start_fall_start(wire::StateFrame& f, double stand_s, double force_n = 20.0,
                        double duration_s = 0.1) {
    std::string why;
    ASSERT_TRUE(stand_up(*link, 1, stand_s, f, &why)) << why;
    push_over(force_n, duration_s);
    ASSERT_TRUE(stand_up(*link, 2, stand_s, f, &why)) << why;
  }
};

using K = OperatorPrompt::Kind;

}  // namespace

TEST(OperatedLink, EachEpisodeStartsUprightAfterTheOperatorsContinueAndAFallIsPromptedFirst) {
  Session s;
  EXPECT_FALSE(s.link->sim_resets());
  std::string why;
  wire::StateFrame f;
  ASSERT_TRUE(stand_up(*s.link, 1, 0.5, f, &why)) << why;
  EXPECT_LE(UprightGate::tilt_deg(f), 10.0);
  EXPECT_TRUE(f.touch_left() && f.touch_right());
  EXPECT_EQ(*s.kinds, std::vector<K>{K::kEpisodeStart});
  s.push_over();
  EXPECT_EQ(s.link->falls_seen(), 1);
  ASSERT_TRUE(stand_up(*s.link, 2, 0.5, f, &why)) << why;
  EXPECT_EQ(*s.kinds, (std::vector<K>{K::kEpisodeStart, K::kFall, K::kEpisodeStart}));
  EXPECT_FALSE(f.estimate().falling());
  EXPECT_LE(UprightGate::tilt_deg(f), 10.0);
  const OperatorCounts& c = s.link->counts();
  EXPECT_EQ(c.episode_starts, 2);
  EXPECT_EQ(c.fall_resets, 1);
  EXPECT_EQ(c.resets(), s.link->falls_seen() + c.episode_starts);
  EXPECT_EQ(c.retries, 0);
  EXPECT_LE(c.max_start_tilt_deg, 10.0);
  EXPECT_GE(c.upright_s, 2 * 1.0);  // each continue waited at least hold_s of robot time
}

TEST(OperatedLink, AnOperatorWhoDoesNotStandTheRobotUpIsAskedAgain) {
  Session* sp = nullptr;
  int asked = 0;
  UprightConfig cfg;
  cfg.timeout_s = 3.0;
  Session s(
      [&](const OperatorPrompt& p) {
        // the first fall prompt is answered without lifting a finger
        if (p.kind != K::kFall || asked++ > 0) sp->robot.operator_stand_up();
        return true;
      },
      cfg);
  sp = &s;
  wire::StateFrame f;
  s.start_fall_start(f, 0.2);
  EXPECT_EQ(*s.kinds,
            (std::vector<K>{K::kEpisodeStart, K::kFall, K::kNotUpright, K::kEpisodeStart}));
  EXPECT_EQ(s.link->counts().retries, 1);
  EXPECT_EQ(s.link->counts().resets(), 3);
}

TEST(OperatedLink, TheOperatorsStopEndsTheJobAndPhysicsVariationsAreRefused) {
  Session s([](const OperatorPrompt&) { return false; });
  std::string why;
  wire::StateFrame f;
  EXPECT_FALSE(stand_up(*s.link, 1, 0.2, f, &why));
  EXPECT_EQ(why, "stopped by the test's operator");
  EXPECT_EQ(s.link->counts().resets(), 0);
  PhysicsVariation p;
  p.friction_scale = 0.8;
  EXPECT_FALSE(s.link->start_episode(1, &p, &why));
  EXPECT_NE(why.find("only vary on a simulated robot with resets"), std::string::npos) << why;
}

namespace {
wire::StateFrame frame(double t, const Eigen::Vector3d& g, double w_deg_s, bool left, bool right) {
  wire::StateFrame f;
  f.set_time(t);
  f.mutable_estimate()->set_valid(true);
  net::set_vec(f.mutable_estimate()->mutable_gravity(), g);
  net::set_vec(f.mutable_estimate()->mutable_angular_velocity(),
               Eigen::Vector3d(0, 0, w_deg_s * M_PI / 180.0));
  f.set_touch_left(left);
  f.set_touch_right(right);
  return f;
}
}  // namespace

TEST(UprightGate, HoldsForASecondOfUprightStillFramesOnBothFeet) {
  UprightConfig cfg;  // 10°, 15°/s, 1 s
  UprightGate gate(cfg);
  const Eigen::Vector3d up(0, 0, -9.81);
  const Eigen::Vector3d tilted12 =
      9.81 * Eigen::Vector3d(std::sin(12 * M_PI / 180), 0, -std::cos(12 * M_PI / 180));
  EXPECT_NEAR(UprightGate::tilt_deg(frame(0, tilted12, 0, true, true)), 12.0, 1e-9);
  int k = 0;
  for (; k < 99; ++k) EXPECT_FALSE(gate.update(frame(0.01 * k, up, 0, true, true))) << k;
  EXPECT_TRUE(gate.update(frame(0.01 * k, up, 0, true, true)));  // the 100th frame: 1 s
  // each broken condition restarts the second
  for (const wire::StateFrame& bad :
       {frame(1.0, tilted12, 0, true, true), frame(1.0, up, 20, true, true),
        frame(1.0, up, 0, true, false), frame(1.0, Eigen::Vector3d::Zero(), 0, true, true)}) {
    gate.restart();
    for (int j = 0; j < 50; ++j) gate.update(frame(0.01 * j, up, 0, true, true));
    EXPECT_FALSE(gate.update(bad));
    EXPECT_FALSE(gate.update(frame(1.01, up, 0, true, true)));
  }
  wire::StateFrame invalid = frame(0, up, 0, true, true);
  invalid.mutable_estimate()->set_valid(false);
  EXPECT_EQ(UprightGate::tilt_deg(invalid), 180.0);
}

TEST(OperatedLink, WithGetupAFallIsAnsweredByTheRobotItselfAndTheOperatorOnlyStartsEpisodes) {
  Session s;
  s.link->set_getup(true);
  wire::StateFrame f;
  s.start_fall_start(f, 0.5);
  // the robot got up by itself: no fall prompt
  EXPECT_EQ(*s.kinds, (std::vector<K>{K::kEpisodeStart, K::kEpisodeStart}));
  const OperatorCounts& c = s.link->counts();
  EXPECT_EQ(c.getups, 1);
  EXPECT_EQ(c.getup_failures, 0);
  EXPECT_EQ(c.fall_resets, 0);
  EXPECT_EQ(s.link->falls_seen(), c.getups + c.fall_resets);
  EXPECT_LE(UprightGate::tilt_deg(f), 10.0);
}

TEST(OperatedLink, WhenTheGetupFailsTheOperatorIsAskedToStandTheRobotUp) {
  Session s;
  s.link->set_getup(true);
  wire::StateFrame f;
  s.start_fall_start(f, 0.5, 30.0,
                     0.3);  // 9 N·s: thrown beyond the poses the motions were made for
  EXPECT_EQ(*s.kinds, (std::vector<K>{K::kEpisodeStart, K::kFall, K::kEpisodeStart}));
  EXPECT_EQ(s.link->counts().getup_failures, 1);
  EXPECT_EQ(s.link->counts().getups, 0);
  EXPECT_EQ(s.link->counts().fall_resets, 1);
  bool said = false;
  for (const std::string& n : s.notes) said = said || n.find("getup: it did not stand up") == 0;
  EXPECT_TRUE(said);
}
