// learn.tests_beside: the tests and re-tests walk a twin of the learning robot on a thread beside
// the learning. What a user relies on: every minute of learn.minutes is a learning episode's, the
// tests' minutes are the twin's, and the run is the same whatever the threads' timing (a slow
// twin, checkpoints that wait for the test in flight, none). A robot without simulator resets,
// or a host without a twin, is refused with the key named.
#include <gtest/gtest.h>

#include <atomic>
#include <chrono>
#include <thread>

#include "core/cli.h"
#include "core/gait.h"
#include "jobs/experiment.h"
#include "jobs/open_robot.h"

using namespace bipedlab;

namespace {

// a link that forwards everything, counts its steps, may take its time over each, and may say
// it is a robot a person stands up
class ForwardingLink : public ControlLink {
 public:
  explicit ForwardingLink(std::shared_ptr<ControlLink> inner) : inner_(std::move(inner)) {}
  bool send_mode(wire::ModeKind m, std::string* why) override { return inner_->send_mode(m, why); }
  bool sim_control(const wire::SimControl& c, std::string* why) override {
    return inner_->sim_control(c, why);
  }
  bool step(const JointVector* t, wire::StateFrame& out, std::string* why) override {
    ++steps;
    if (delay_us > 0) std::this_thread::sleep_for(std::chrono::microseconds(delay_us));
    return inner_->step(t, out, why);
  }
  bool lockstep() const override { return inner_->lockstep(); }
  bool has_truth() const override { return inner_->has_truth(); }
  bool sim_resets() const override { return resets && inner_->sim_resets(); }
  std::atomic<long long> steps{0};
  int delay_us = 0;
  bool resets = true;

 private:
  std::shared_ptr<ControlLink> inner_;
};

// a small run: episodes of 2 s, a 1 s test after each, two finalists and the initial policy
// re-tested twice on drawn robots
ExperimentConfig small(bool beside) {
  std::string text = R"({
    "seed": 5, "record": {"cycles": 2, "runs": 1}, "fit": {"augment": 0, "mse": 3},
    "check_s": 2,
    "learn": {"minutes": 0.3, "episode_s": 2, "action_repeat": 10, "actor_inputs": ["qdot"],
              "test_every": 1, "test_s": 1, "tests_beside": BESIDE,
              "retest": {"finalists": 2, "runs": 2, "s": 1, "initial": true},
              "randomize": {"strength": 0.2, "push_ns": 0.3, "push_every_s": 1},
              "learner": {"cap": 2, "ramp": 1, "actor_hidden": 0, "critic_hidden": 20}},
    "eval": {"short_s": 1, "long_s": 1}})";
  text.replace(text.find("BESIDE"), 6, beside ? "true" : "false");
  return ExperimentConfig::parse(text, "beside.json");
}

RobotSpec spec_of(const ExperimentConfig& cfg) {
  RobotSpec rs;
  rs.key = private_key();
  rs.seed = cfg.seed;
  rs.calibrate = true;
  return rs;
}

struct Outcome {
  ExperimentResult r;
  long long twin_steps = 0, robot_steps = 0;
};

// the run on a fresh robot; the twin's steps each take delay_us; checkpoints after every episode
// when `checkpoints`
Outcome run(const ExperimentConfig& cfg, int delay_us, bool checkpoints) {
  const RobotSpec rs = spec_of(cfg);
  RobotHandle h = open_robot(rs);
  ForwardingLink robot(std::shared_ptr<ControlLink>(std::move(h.link)));
  std::shared_ptr<ForwardingLink> twin;
  ExperimentHooks hooks;
  hooks.twin = [&] {
    twin = std::make_shared<ForwardingLink>(open_twin(rs));
    twin->delay_us = delay_us;
    return twin;
  };
  if (checkpoints)
    hooks.checkpoint = [](const ExperimentCheckpoint&, std::string*) { return true; };
  const Gait gait = Gait::load(Gait::default_path(), h.embedded->robot());
  Outcome out;
  out.r = run_experiment(robot, h.embedded->robot(), gait, cfg, hooks);
  out.robot_steps = robot.steps;
  out.twin_steps = twin ? twin->steps.load() : 0;
  return out;
}

}  // namespace

TEST(TestsBeside, EveryLearningMinuteIsAnEpisodesAndTheTestsWalkTheTwin) {
  const Outcome b = run(small(true), 0, false);
  ASSERT_TRUE(b.r.ok) << b.r.error;
  const nlohmann::json& j = b.r.report;
  EXPECT_EQ(j["tests_walked"], "twin");
  // the learning time is the episodes' alone: 18 s of 2 s episodes
  EXPECT_NEAR(j["learning_sim_minutes"].get<double>(), 0.3, 1e-9);
  EXPECT_NEAR(j["learning_episodes_sim_minutes"].get<double>(), 0.3, 1e-9);
  EXPECT_EQ(b.r.episodes.size(), 9u);
  // the tests' minutes are the twin's steps: a test after each episode but the last (the
  // fresh actor's included) and 3 candidates × 2 re-tests, each a walk of 1 s or less
  ASSERT_EQ(b.r.tests.size(), 9u);
  EXPECT_EQ(j["retest"].size(), 3u);
  long long test_steps = 0;
  for (const TestRecord& t : b.r.tests) test_steps += t.steps;
  const long long walked = std::llround(j["tests_sim_minutes"].get<double>() * 6000.0);
  EXPECT_GT(walked, test_steps);
  EXPECT_LE(walked, test_steps + 6 * 100);
  // every step the twin took: its walks, each after a second of standing up (as on the
  // learning robot, not a test's time)
  EXPECT_EQ(b.twin_steps, walked + 100 * (9 + 6));
  // each test is stamped with the learning time at its launch: its episode's end (0: before
  // the first episode)
  for (const TestRecord& t : b.r.tests) {
    ASSERT_LE(t.episode, int(b.r.episodes.size()));
    EXPECT_EQ(t.sim_s, t.episode == 0 ? 0.0 : b.r.episodes[std::size_t(t.episode - 1)].sim_s)
        << "test " << t.episode;
  }
  // the same config with the tests on the learning robot: they take its time, and fewer
  // episodes fit in the same minutes
  const Outcome serial = run(small(false), 0, false);
  ASSERT_TRUE(serial.r.ok) << serial.r.error;
  EXPECT_EQ(serial.r.report["tests_walked"], "learning robot");
  EXPECT_EQ(serial.twin_steps, 0);
  EXPECT_LT(serial.r.episodes.size(), b.r.episodes.size());
  EXPECT_LT(serial.r.report["learning_episodes_sim_minutes"].get<double>(), 0.3 - 0.05);
}

TEST(TestsBeside, TheRunIsTheSameWhateverTheThreadsTiming) {
  // the learner ahead of a slow twin, a checkpoint after every episode (each waits for the
  // test in flight), neither: the same tests, episodes, selection and policy, to the bit
  const ExperimentConfig cfg = small(true);
  const Outcome a = run(cfg, 0, false), slow = run(cfg, 3000, false), ck = run(cfg, 0, true);
  for (const Outcome* o : {&a, &slow, &ck}) ASSERT_TRUE(o->r.ok) << o->r.error;
  for (const Outcome* o : {&slow, &ck}) {
    ASSERT_EQ(o->r.tests.size(), a.r.tests.size());
    for (std::size_t i = 0; i < a.r.tests.size(); ++i)
      EXPECT_EQ(o->r.tests[i].to_json(), a.r.tests[i].to_json()) << "test " << i;
    ASSERT_EQ(o->r.episodes.size(), a.r.episodes.size());
    for (std::size_t i = 0; i < a.r.episodes.size(); ++i)
      EXPECT_EQ(o->r.episodes[i].reward_sum, a.r.episodes[i].reward_sum) << "episode " << i;
    EXPECT_EQ(o->r.report["retest"], a.r.report["retest"]);
    EXPECT_EQ(o->r.report["selected_test_episode"], a.r.report["selected_test_episode"]);
    EXPECT_EQ(o->r.policy.actor["actor"], a.r.policy.actor["actor"]);
    EXPECT_EQ(o->twin_steps, a.twin_steps);
    EXPECT_EQ(o->robot_steps, a.robot_steps);
  }
}

TEST(TestsBeside, AResumedRunTestsEachEpisodeOnceAndCountsTheTestsBeforeIt) {
  // a run stopped after a checkpoint and resumed on fresh robots: each test in the report once,
  // in order, and the twin's minutes count the tests of both processes
  const ExperimentConfig cfg = small(true);
  const RobotSpec rs = spec_of(cfg);
  std::vector<ExperimentCheckpoint> kept;
  auto hooks_for = [&](const ExperimentCheckpoint* resume) {
    ExperimentHooks h;
    h.twin = [&] { return open_twin(rs); };
    h.checkpoint = [&](const ExperimentCheckpoint& c, std::string*) {
      kept.push_back(c);
      return true;
    };
    h.resume = resume;
    return h;
  };
  auto run_on_fresh = [&](const ExperimentHooks& h) {
    RobotHandle r = open_robot(rs);
    const Gait gait = Gait::load(Gait::default_path(), r.embedded->robot());
    return run_experiment(*r.link, r.embedded->robot(), gait, cfg, h);
  };
  const ExperimentResult full = run_on_fresh(hooks_for(nullptr));
  ASSERT_TRUE(full.ok) << full.error;
  ASSERT_GE(kept.size(), 6u);
  const ExperimentCheckpoint middle = kept[4];  // after episode 4 and its test
  ASSERT_EQ(middle.episode, 4);
  ASSERT_EQ(middle.tests.size(), 5u);  // every test launched before it, settled
  const ExperimentResult resumed = run_on_fresh(hooks_for(&middle));
  ASSERT_TRUE(resumed.ok) << resumed.error;
  ASSERT_EQ(resumed.tests.size(), full.tests.size());
  long long steps = 0;
  for (std::size_t i = 0; i < resumed.tests.size(); ++i) {
    EXPECT_EQ(resumed.tests[i].episode, int(i));
    steps += resumed.tests[i].steps;
  }
  for (std::size_t i = 0; i < middle.tests.size(); ++i)  // the first process's, as it left them
    EXPECT_EQ(resumed.tests[i].to_json(), middle.tests[i].to_json());
  // the twin's minutes: every test's steps, and the re-tests' walking (the last re-test's clock)
  const double retests_s = resumed.report["retest"].back()["sim_s"].get<double>();
  EXPECT_GT(retests_s, 0.0);
  EXPECT_NEAR(resumed.report["tests_sim_minutes"].get<double>() * 60.0,
              0.01 * double(steps) + retests_s, 1e-6);
}

TEST(TestsBeside, ARobotWithoutResetsOrAHostWithoutATwinIsRefusedBeforeLearning) {
  const ExperimentConfig cfg = small(true);
  const RobotSpec rs = spec_of(cfg);
  const Gait gait =
      Gait::load(Gait::default_path(), RobotDescription::load(RobotDescription::default_path()));
  {  // no twin hook
    RobotHandle h = open_robot(rs);
    const ExperimentResult r =
        run_experiment(*h.link, h.embedded->robot(), gait, cfg, ExperimentHooks{});
    EXPECT_FALSE(r.ok);
    EXPECT_NE(r.error.find("learn.tests_beside: this host has no twin robot"), std::string::npos)
        << r.error;
    EXPECT_TRUE(r.episodes.empty());
  }
  {  // a robot a person stands up: never a twin opened
    RobotHandle h = open_robot(rs);
    ForwardingLink robot(std::shared_ptr<ControlLink>(std::move(h.link)));
    robot.resets = false;
    bool opened = false;
    ExperimentHooks hooks;
    hooks.twin = [&] {
      opened = true;
      return open_twin(rs);
    };
    const ExperimentResult r = run_experiment(robot, h.embedded->robot(), gait, cfg, hooks);
    EXPECT_FALSE(r.ok);
    EXPECT_NE(r.error.find("learn.tests_beside: the tests walk a simulated twin"),
              std::string::npos)
        << r.error;
    EXPECT_FALSE(opened);
    EXPECT_TRUE(r.episodes.empty());
  }
  // and a resident's spec has no twin
  RobotSpec resident = rs;
  resident.connect = "127.0.0.1:9";
  EXPECT_THROW(open_twin(resident), UsageError);
}
