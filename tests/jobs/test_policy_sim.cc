// The inverse-prediction policy on the simulated robot, end to end through the protocol:
// record the initial gait, fit, walk on 5 seeds; time-independence under a held foot; the
// full-state ablation. Deterministic: lockstep sim, seeded training with no wall-clock limit.
#include <gtest/gtest.h>

#include <atomic>
#include <chrono>
#include <cmath>
#include <iostream>
#include <memory>
#include <set>
#include <thread>

#include "jobs/embedded_robot.h"
#include "jobs/learned_policy.h"
#include "jobs/policy_jobs.h"
#include "jobs/stoppable_link.h"
#include "net/auth.h"
#include "net/convert.h"

using namespace bipedlab;

namespace {

struct Sim {
  std::string key = "test-key-test-key-test-key-0123";
  std::unique_ptr<EmbeddedRobot> robot;
  std::unique_ptr<ControlLink> link;
  // calibrate false: as `bipedlab --headless experiment` with a config that calibrates itself
  explicit Sim(std::uint64_t seed, bool truth = true, bool calibrate = true) {
    robot = std::make_unique<EmbeddedRobot>(key, true, seed);
    net::ClientOptions o;
    o.key = key;
    o.port = robot->port();
    link = connect_link(o, truth);
    // each robot's IMU is calibrated first, as an operator would: its biases persist through
    // resets (sim.json), and the estimator's forces and phase feed the policy
    std::string text, why;
    if (calibrate) {
      EXPECT_TRUE(calibrate_imu(*link, seed, &text, &why)) << why;
    }
  }
};

FitConfig fit_config() {
  FitConfig fc;  // the product's defaults (horizon 3, 4 noisy copies, MSE < 1 servo unit²)
  fc.train.max_seconds = 1e9;  // no wall-clock limit: the result must not depend on the machine
  fc.train.max_epochs = 5000;
  return fc;
}

class IpSim : public ::testing::Test {
 protected:
  static void SetUpTestSuite() {
    Sim s(1);
    robot_ = std::make_unique<RobotDescription>(s.robot->robot());
    gait_ = std::make_unique<Gait>(Gait::load(Gait::default_path(), *robot_));
    RecordConfig rc;  // 3 runs of 3 cycles
    RecordResult rr = record_gait(*s.link, *robot_, *gait_, rc);
    ASSERT_TRUE(rr.ok) << rr.error;
    data_ = std::make_unique<InverseDataset>(rr.data);
    FitResult fr = fit_inverse_policy(*data_, *robot_, fit_config());
    ASSERT_TRUE(fr.ok) << fr.error;
    ASSERT_TRUE(fr.train.reached_target) << "MSE " << fr.train.mse;
    std::cout << "fit: " << data_->size() << " samples, MSE " << fr.train.mse << " after "
              << fr.train.epochs << " epochs, " << fr.train.seconds << " s" << std::endl;
    policy_ = std::make_unique<InversePolicy>(fr.policy);
  }
  static void TearDownTestSuite() {
    policy_.reset();
    data_.reset();
    gait_.reset();
    robot_.reset();
  }
  // the checks that share one fit (one process: the fit is the expensive part)
  static void check_recording();
  static void check_walks();
  static void check_held_feet();
  static void check_fall_advance();
  static std::unique_ptr<RobotDescription> robot_;
  static std::unique_ptr<Gait> gait_;
  static std::unique_ptr<InverseDataset> data_;
  static std::unique_ptr<InversePolicy> policy_;
};
std::unique_ptr<RobotDescription> IpSim::robot_;
std::unique_ptr<Gait> IpSim::gait_;
std::unique_ptr<InverseDataset> IpSim::data_;
std::unique_ptr<InversePolicy> IpSim::policy_;

}  // namespace

void IpSim::check_recording() {
  ASSERT_EQ(data_->x.rows(), 21);
  ASSERT_EQ(data_->u.rows(), 18);
  // 3 runs × 3 cycles of the gait, one sample per control step
  const double expected = 3 * 3 * gait_->cycle_s() / kControlPeriod;
  EXPECT_NEAR(double(data_->size()), expected, 3 * 2);
  EXPECT_TRUE(data_->x.allFinite());
  // the phase feature swings between the feet while walking (eq. 4.24)
  EXPECT_GT(data_->x.row(20).maxCoeff(), 0.5);
  EXPECT_LT(data_->x.row(20).minCoeff(), -0.5);
}

void IpSim::check_walks() {
  WalkConfig wc;
  wc.duration_s = 60;
  double gait_sum = 0, policy_sum = 0;
  int within = 0;
  for (std::uint64_t seed = 1; seed <= 5; ++seed) {
    wc.seed = seed;
    Sim s(seed);
    const WalkResult g = walk_gait(*s.link, *robot_, *gait_, wc);
    const WalkResult p = walk_policy(*s.link, *robot_, *gait_, *policy_, wc);
    ASSERT_TRUE(g.ok && p.ok) << g.error << p.error;
    std::cout << "seed " << seed << ": gait " << g.speed_cm_s << " cm/s, policy " << p.speed_cm_s
              << " cm/s, falls " << p.falls << ", heading change " << p.heading_change_deg
              << "° (estimate " << p.heading_change_estimate_deg << "°)" << std::endl;
    // the yaw rate integrated from the sensors (a start-heading reward's) follows the ground
    // truth's heading over the minute: the gyro's calibrated bias leaves a drift of a few degrees
    EXPECT_NEAR(p.heading_change_estimate_deg, p.heading_change_deg,
                8.0 + 0.15 * std::abs(p.heading_change_deg))
        << "seed " << seed;
    EXPECT_EQ(p.falls, 0) << "seed " << seed;
    EXPECT_EQ(p.speed_source, "ground_truth");
    gait_sum += g.speed_cm_s;
    policy_sum += p.speed_cm_s;
    if (std::abs(p.speed_cm_s - g.speed_cm_s) <= 0.3 * g.speed_cm_s) ++within;
  }
  std::cout << within << " of 5 seeds within 30 % of the gait's speed; mean policy "
            << policy_sum / 5 << " cm/s vs gait " << gait_sum / 5 << " cm/s" << std::endl;
  // the policy walks without the clock on every seed at a speed within 30 % of the gait's
  EXPECT_EQ(within, 5);
}

void IpSim::check_held_feet() {
  // thesis §3.2: under the time-indexed gait the command runs ahead of a blocked robot; the
  // inverse-prediction command stays near the robot's actual posture
  WalkConfig wc;
  wc.duration_s = 14;
  // the left leg blocked, as by an obstacle (its joints keep their angles)
  wc.hold_body = "l_foot";
  wc.hold_at_s = 10.0;
  wc.hold_s = 1.0;
  Sim s(3);
  const WalkResult g = walk_gait(*s.link, *robot_, *gait_, wc);
  const WalkResult p = walk_policy(*s.link, *robot_, *gait_, *policy_, wc);
  ASSERT_TRUE(g.ok && p.ok) << g.error << p.error;
  std::cout << "held foot: command-to-posture gap gait " << g.hold_gap_deg << "° (walking "
            << g.gap_deg << "°), policy " << p.hold_gap_deg << "° (walking " << p.gap_deg << "°)"
            << std::endl;
  // the clock runs the gait's command ahead of the blocked leg (measured 1.8° → 4.5°); the
  // policy's command follows the posture it sees (2.1° → 2.8°): the thesis's claim, §3.2
  EXPECT_GT(g.hold_gap_deg, g.gap_deg + 1.0);
  EXPECT_LT(p.hold_gap_deg, g.hold_gap_deg - 0.5);
  EXPECT_LT(p.hold_gap_deg - p.gap_deg, 0.5 * (g.hold_gap_deg - g.gap_deg));
}

void IpSim::check_fall_advance() {
  // a residual that bends every leg joint by 0.35 rad after 1.5 s of walking tips the robot
  // over: each fall event says how far the ground truth moved in the last second before it was
  // detected (or since its standing start), which the walk's own trace (every 0.1 s) shows too
  WalkConfig wc;
  wc.duration_s = 6;
  Sim s(4);
  const ResidualFactory tip = [] {
    return [calls = 0](const Observation&) mutable {
      JointVector d = JointVector::Zero();
      if (++calls > 150) d.tail(10).setConstant(0.35);  // the legs but their hip yaws
      return d;
    };
  };
  const WalkResult p = walk_policy(*s.link, *robot_, *gait_, *policy_, wc, {}, tip);
  ASSERT_TRUE(p.ok) << p.error;
  ASSERT_GE(p.falls, 1);
  ASSERT_EQ(p.fall_events.size(), std::size_t(p.falls));
  const WalkResult::Fall& e = p.fall_events.front();
  EXPECT_GT(e.advance_window_s, 0.0);
  EXPECT_LE(e.advance_window_s, 1.0 + 1e-9);
  EXPECT_GT(e.t, 1.5);
  EXPECT_NEAR(e.advance_window_s, 1.0, 1e-9);  // a whole second of walking before it
  // the trace's samples at and one window before the fall (0.1 s apart: within their motion)
  auto at = [&](double t) {
    std::size_t i = 0;
    while (i + 1 < p.trace_t.size() && p.trace_t[i + 1] <= t + 1e-9) ++i;
    return p.trace_x[i];
  };
  double step = 0.0;  // the most the trace moves in one sample
  for (std::size_t i = 1; i < p.trace_x.size(); ++i)
    step = std::max(step, std::abs(p.trace_x[i] - p.trace_x[i - 1]));
  EXPECT_NEAR(e.advance_last_s_m, at(e.t) - at(e.t - e.advance_window_s), 2.0 * step + 1e-6);
  EXPECT_GT(std::abs(e.advance_last_s_m), 1e-3) << "a fall moves the base";
  const nlohmann::json j = p.to_json();
  EXPECT_DOUBLE_EQ(j["fall_events"][0]["advance_last_s_m"].get<double>(), e.advance_last_s_m);
  std::cout << p.falls << " falls in " << wc.duration_s << " s; the first at " << e.t << " s moved "
            << e.advance_last_s_m << " m in its last " << e.advance_window_s << " s" << std::endl;
}

TEST_F(IpSim, RecordFitWalk5SeedsWithoutFallingAndMeasureHeldFeet) {
  check_recording();
  check_walks();
  check_held_feet();
  check_fall_advance();
}

TEST_F(IpSim, TheSteeringHoldsTheHeadingTheIntegratedAttitudeMeasures) {
  // the fitted policy with a residual that makes it turn (the hip pitches 0.6° apart, as a learned
  // residual may be) walks 60 s on three robots, with and without the hip yaws' steering on the
  // attitude's heading (learn.steer, learn.heading_estimate "attitude"): the attitude reads the
  // simulator's heading change within a few degrees, and the steering keeps the heading nearer
  // the start without slowing the walk
  WalkConfig wc;
  wc.duration_s = 60;
  SteerConfig steer;
  steer.gain = 1.0;
  JointVector turning = JointVector::Zero();
  turning[10] = 0.3 * M_PI / 180.0;  // l_hip_pitch
  turning[11] = -0.3 * M_PI / 180.0;
  auto with = [&](const SteerConfig& c) -> ResidualFactory {
    return [&turning, c] {
      return Residual(
          [turning, r = make_residual({nullptr, 1, false, HeadingMethod::kAttitude, c, {}})](
              const Observation& o) -> JointVector { return turning + r(o); });
    };
  };
  double free_turn = 0, steered_turn = 0, free_v = 0, steered_v = 0;
  for (std::uint64_t seed = 1; seed <= 3; ++seed) {
    wc.seed = seed;
    Sim s(seed);
    const WalkResult f = walk_policy(*s.link, *robot_, *gait_, *policy_, wc, {}, with({}));
    const WalkResult h = walk_policy(*s.link, *robot_, *gait_, *policy_, wc, {}, with(steer));
    ASSERT_TRUE(f.ok && h.ok) << f.error << h.error;
    std::cout << "seed " << seed << ": heading change " << f.heading_change_deg << "° free, "
              << h.heading_change_deg << "° steered (attitude " << h.heading_change_attitude_deg
              << "°, rate " << h.heading_change_estimate_deg << "°); " << f.speed_cm_s << " and "
              << h.speed_cm_s << " cm/s, falls " << f.falls << " and " << h.falls << std::endl;
    EXPECT_NEAR(f.heading_change_attitude_deg, f.heading_change_deg, 5.0);
    EXPECT_NEAR(h.heading_change_attitude_deg, h.heading_change_deg, 5.0);
    free_turn += std::abs(f.heading_change_deg) / 3.0;
    steered_turn += std::abs(h.heading_change_deg) / 3.0;
    free_v += f.speed_cm_s / 3.0;
    steered_v += h.speed_cm_s / 3.0;
  }
  EXPECT_LT(steered_turn, 0.5 * free_turn);
  EXPECT_GT(steered_v, 0.9 * free_v);
}

TEST_F(IpSim, FullStateAblationIsReported) {
  // the thesis saw a policy on the full 47-dim state collapse to standing; here both are fitted
  // on the same walk and walked: the reduced policy must walk, the full one is reported
  Sim s(2);
  RecordConfig rc;
  rc.state = StateSet::kFull;
  RecordResult rr = record_gait(*s.link, *robot_, *gait_, rc);
  ASSERT_TRUE(rr.ok) << rr.error;
  ASSERT_EQ(rr.data.x.rows(), 47);
  FitResult fr = fit_inverse_policy(rr.data, *robot_, fit_config());
  ASSERT_TRUE(fr.ok) << fr.error;
  WalkConfig wc;
  wc.duration_s = 30;
  wc.seed = 2;
  const WalkResult full = walk_policy(*s.link, *robot_, *gait_, fr.policy, wc);
  const WalkResult reduced = walk_policy(*s.link, *robot_, *gait_, *policy_, wc);
  ASSERT_TRUE(full.ok && reduced.ok);
  std::cout << "ablation (30 s): reduced 21-dim " << reduced.speed_cm_s << " cm/s, "
            << reduced.falls << " falls; full 47-dim " << full.speed_cm_s << " cm/s, " << full.falls
            << " falls (fit MSE " << fr.train.mse << ")" << std::endl;
  EXPECT_GT(reduced.speed_cm_s, 1.0);
  EXPECT_EQ(reduced.falls, 0);
  EXPECT_TRUE(std::isfinite(full.speed_cm_s));
}

namespace {
// a link that pushes the robot hard sideways once, `at` steps after the gait starts
class PushingLink : public ControlLink {
 public:
  PushingLink(ControlLink& inner, int at) : in_(inner), at_(at) {}
  bool send_mode(wire::ModeKind m, std::string* why) override {
    walking_ = m == wire::MODE_GAIT;
    return in_.send_mode(m, why);
  }
  bool sim_control(const wire::SimControl& c, std::string* why) override {
    return in_.sim_control(c, why);
  }
  bool step(const JointVector* targets, wire::StateFrame& out, std::string* why) override {
    if (walking_ && ++steps_ == at_) {
      wire::SimControl push;
      push.mutable_force()->set_body("torso");
      push.mutable_force()->mutable_force()->set_y(40.0);
      push.mutable_force()->set_duration_s(0.3);
      if (!in_.sim_control(push, why)) return false;
    }
    return in_.step(targets, out, why);
  }
  bool lockstep() const override { return in_.lockstep(); }
  bool has_truth() const override { return in_.has_truth(); }

 private:
  ControlLink& in_;
  int at_, steps_ = 0;
  bool walking_ = false;
};
}  // namespace

TEST(IpJobs, AFallDuringRecordingStopsWithAMessageAndNoData) {
  Sim s(4);
  const RobotDescription robot = s.robot->robot();
  const Gait gait = Gait::load(Gait::default_path(), robot);
  PushingLink pushed(*s.link, 150);
  RecordConfig rc;
  rc.runs = 1;
  rc.cycles = 2;
  RecordResult rr = record_gait(pushed, robot, gait, rc);
  EXPECT_FALSE(rr.ok);
  EXPECT_NE(rr.error.find("fell"), std::string::npos) << rr.error;
  EXPECT_EQ(rr.data.size(), 0);
}

#include "jobs/experiment.h"
#include "jobs/experiment_store.h"
#include "jobs/learned_policy.h"

namespace {
// a light experiment for the suite: a quick fit, half a simulated minute of learning
ExperimentConfig light_experiment() {
  ExperimentConfig c = ExperimentConfig::parse(R"({
    "seed": 3,
    "record": {"cycles": 2, "runs": 1},
    "fit": {"augment": 0, "mse": 3},
    "check_s": 3,
    "learn": {"minutes": 0.5, "episode_s": 10, "learner": {"cap": 1, "actor_hidden": 40,
              "critic_hidden": 80}},
    "eval": {"short_s": 3, "long_s": 3}})",
                                               "light.json");
  return c;
}
}  // namespace

TEST(Experiment, RunsEveryStageAndNothingOnTheLearnersPathReadsTheGroundTruth) {
  // (and eval.runs: each policy walks each length several times, run 0 the one-walk evaluation)
  ExperimentConfig cfg = light_experiment();
  cfg.eval_runs = 3;  // each policy walks each length three times (eval.runs)
  std::vector<ExperimentResult> runs;
  for (bool truth : {true, false, true}) {
    if (runs.size() == 2) cfg.eval_runs = 1;  // the same run evaluated with one walk of each
    Sim s(cfg.seed, truth);
    ControlLink* link = s.link.get();
    ASSERT_EQ(link->has_truth(), truth);
    const RobotDescription robot = s.robot->robot();
    const Gait gait = Gait::load(Gait::default_path(), robot);
    runs.push_back(run_experiment(*link, robot, gait, cfg));
    ASSERT_TRUE(runs.back().ok) << runs.back().error;
    if (runs.size() != 1) continue;
    // the evaluation's walks: the report's speed is their mean, the runs are different walks, and
    // the falls are every walk's
    const nlohmann::json& j = runs.back().report;
    ASSERT_EQ(j["eval_runs"], 3);
    const nlohmann::json& walks = j["eval_walks"]["initial_short"];
    ASSERT_EQ(walks.size(), 3u);
    double mean = 0.0;
    for (const nlohmann::json& w : walks) mean += w["speed_cm_s"].get<double>() / 3.0;
    EXPECT_NEAR(j["speed_initial_cm_s"].get<double>(), mean, 1e-12);
    EXPECT_GT(j["speed_initial_sd_cm_s"].get<double>(), 0.0);
    EXPECT_EQ(j["eval"]["initial_short"].dump(), [&] {
      nlohmann::json first = walks[0];
      first.erase("seed");
      return first.dump();
    }());
    EXPECT_NE(walks[0]["speed_cm_s"], walks[1]["speed_cm_s"]);
    EXPECT_NE(walks[1]["speed_cm_s"], walks[2]["speed_cm_s"]);
    for (std::uint64_t k = 0; k < 3; ++k)
      EXPECT_EQ(walks[k]["seed"].get<std::uint64_t>(), cfg.seed + 100 + (k << 32));
    // each kind's spread is its walks' sample standard deviation
    for (const auto& [kind, key] : std::vector<std::pair<std::string, std::string>>{
             {"initial_short", "speed_initial_sd_cm_s"},
             {"optimized_short", "speed_optimized_sd_cm_s"},
             {"initial_long", "speed_initial_60s_sd_cm_s"},
             {"optimized_long", "speed_optimized_60s_sd_cm_s"}}) {
      std::vector<double> v;
      for (const nlohmann::json& w : j["eval_walks"][kind]) v.push_back(w["speed_cm_s"]);
      const double m = (v[0] + v[1] + v[2]) / 3.0;
      const double sd = std::sqrt(
          ((v[0] - m) * (v[0] - m) + (v[1] - m) * (v[1] - m) + (v[2] - m) * (v[2] - m)) / 2.0);
      EXPECT_NEAR(j[key].get<double>(), sd, 1e-12) << key;
    }
    // the default check: one walk, one fit, passed
    EXPECT_EQ(j["check_fits_made"], 1);
    EXPECT_EQ(j["check_fit"], 1);
    EXPECT_TRUE(j["check_passed"].get<bool>());
    EXPECT_EQ(j["check_speeds_cm_s"].size(), 1u);
    int falls = 0;
    for (const char* kind :
         {"initial_short", "optimized_short", "initial_long", "optimized_long"}) {
      ASSERT_EQ(j["eval_walks"][kind].size(), 3u) << kind;
      for (const nlohmann::json& w : j["eval_walks"][kind]) falls += w["falls"].get<int>();
    }
    EXPECT_EQ(j["falls_eval"].get<int>(), falls);
  }
  // run 0 of each kind is the walk a one-walk evaluation makes, to the digit
  const nlohmann::json& one = runs[2].report;
  EXPECT_EQ(one["eval_runs"], 1);
  EXPECT_EQ(one["speed_initial_sd_cm_s"], 0.0);
  for (const char* kind : {"initial_short", "optimized_short", "initial_long", "optimized_long"}) {
    nlohmann::json first = runs[0].report["eval_walks"][kind][0];
    EXPECT_EQ(first["seed"].get<std::uint64_t>(), cfg.seed + 100) << kind;
    first.erase("seed");
    EXPECT_EQ(first.dump(), one["eval"][kind].dump()) << kind;
    EXPECT_EQ(runs[0].report["eval"][kind].dump(), one["eval"][kind].dump()) << kind;
  }
  EXPECT_EQ(runs[2].policy.actor.dump(), runs[0].policy.actor.dump());
  const ExperimentResult& a = runs[0];
  const ExperimentResult& b = runs[1];
  for (const char* key :
       {"speed_initial_cm_s", "speed_optimized_cm_s", "improvement_pct", "speed_initial_60s_cm_s",
        "speed_optimized_60s_cm_s", "improvement_60s_pct", "falls_eval", "episodes",
        "learning_sim_minutes", "wall_seconds", "seed"})
    EXPECT_TRUE(a.report.contains(key)) << key;
  EXPECT_NEAR(a.report["learning_sim_minutes"].get<double>(), 0.5, 0.01);
  EXPECT_GT(a.report["replay_steps"].get<long long>(), 1000);
  EXPECT_EQ(a.report["speed_source"], "ground_truth");
  EXPECT_EQ(b.report["speed_source"], "estimate");
  // the same learning, step for step, whether or not the ground truth is reachable
  ASSERT_EQ(a.episodes.size(), b.episodes.size());
  for (std::size_t i = 0; i < a.episodes.size(); ++i) {
    EXPECT_EQ(a.episodes[i].steps, b.episodes[i].steps) << "episode " << i;
    EXPECT_EQ(a.episodes[i].reward_sum, b.episodes[i].reward_sum) << "episode " << i;
  }
  EXPECT_EQ(a.report["replay_steps"], b.report["replay_steps"]);
  EXPECT_EQ(a.policy.actor.dump(), b.policy.actor.dump());
}

TEST(Experiment, AFitThatFailsTheCheckIsFittedAgainAndTheBestOneIsKept) {
  // check_runs walks from different standing starts, each at check_min_speed_cm_s or more; a fit
  // that fails is fitted again with the next fit seed, up to check_fits fits
  ExperimentConfig cfg = light_experiment();
  cfg.learn_minutes = 0.1;
  cfg.check_runs = 2;
  cfg.check_fits = 3;
  auto run = [&](double min_speed) {
    cfg.check_min_speed_cm_s = min_speed;
    Sim s(cfg.seed, true);
    const RobotDescription robot = s.robot->robot();
    const Gait gait = Gait::load(Gait::default_path(), robot);
    return run_experiment(*s.link, robot, gait, cfg);
  };
  // no walk is 100 cm/s fast: all three fits are made, none passes, and the run goes on with the
  // one whose slowest walk is the fastest
  const ExperimentResult r = run(100.0);
  ASSERT_TRUE(r.ok) << r.error;
  const nlohmann::json& j = r.report;
  EXPECT_EQ(j["check_fits_made"], 3);
  EXPECT_FALSE(j["check_passed"].get<bool>());
  const nlohmann::json& at = j["check_attempts"];
  ASSERT_EQ(at.size(), 3u);
  int want = 0;
  double best = -1e9;
  std::set<double> first_walks;
  for (int a = 0; a < 3; ++a) {
    EXPECT_EQ(at[a]["fit_seed"].get<std::uint64_t>(), cfg.seed + std::uint64_t(a));
    ASSERT_EQ(at[a]["speeds_cm_s"].size(), 2u);
    EXPECT_FALSE(at[a]["passed"].get<bool>());
    const auto v = at[a]["speeds_cm_s"].get<std::vector<double>>();
    EXPECT_NE(v[0], v[1]) << "fit " << a + 1 << ": the check walks start differently";
    first_walks.insert(v[0]);
    if (at[a]["falls"].get<int>() == 0 && std::min(v[0], v[1]) > best)
      best = std::min(v[0], v[1]), want = a + 1;
  }
  EXPECT_EQ(first_walks.size(), 3u) << "each fit is another policy: " << at.dump();
  ASSERT_GT(want, 0) << "a fit that did not fall";
  EXPECT_EQ(j["check_fit"], want);
  EXPECT_EQ(j["check_speeds_cm_s"], at[want - 1]["speeds_cm_s"]);
  EXPECT_EQ(j["fit_mse"], at[want - 1]["fit_mse"]);
  const auto chosen = j["check_speeds_cm_s"].get<std::vector<double>>();
  EXPECT_DOUBLE_EQ(j["speed_check_cm_s"].get<double>(), 0.5 * (chosen[0] + chosen[1]));
  // no threshold (0: off): the first fit that does not fall passes
  const ExperimentResult p = run(0.0);
  ASSERT_TRUE(p.ok) << p.error;
  EXPECT_EQ(p.report["check_fits_made"], 1);
  EXPECT_EQ(p.report["check_fit"], 1);
  EXPECT_TRUE(p.report["check_passed"].get<bool>());
  EXPECT_EQ(p.report["check_attempts"][0]["speeds_cm_s"], at[0]["speeds_cm_s"]);
}

TEST(Experiment, TheHeadingFeatureIsTheEstimatesAndItsPolicyFileWalksWithIt) {
  // the learner's state with the heading feature (learn.state_heading): learned the same step
  // for step whether or not the ground truth is reachable (ψ is the fused yaw rate's), and the
  // saved policy walks with the actor reading it
  const ExperimentConfig cfg = ExperimentConfig::parse(R"({
    "seed": 3,
    "record": {"cycles": 2, "runs": 1},
    "fit": {"augment": 0, "mse": 3},
    "check_s": 3,
    "learn": {"minutes": 0.3, "episode_s": 6, "action_repeat": 10, "state_heading": true,
              "actor_inputs": ["qdot", "heading"], "actor_structure": "own_joints",
              "reward": {"heading": "start", "a_heading": 1},
              "learner": {"cap": 1, "actor_hidden": 0, "critic_hidden": 60,
                          "actor_warmup": 0, "actor_output_gain": 0}},
    "eval": {"short_s": 3, "long_s": 3}})",
                                                       "heading.json");
  std::vector<ExperimentResult> runs;
  for (bool truth : {true, false}) {
    Sim s(cfg.seed, truth);
    const RobotDescription robot = s.robot->robot();
    const Gait gait = Gait::load(Gait::default_path(), robot);
    runs.push_back(run_experiment(*s.link, robot, gait, cfg));
    ASSERT_TRUE(runs.back().ok) << runs.back().error;
  }
  ASSERT_EQ(runs[0].episodes.size(), runs[1].episodes.size());
  for (std::size_t i = 0; i < runs[0].episodes.size(); ++i)
    EXPECT_EQ(runs[0].episodes[i].reward_sum, runs[1].episodes[i].reward_sum) << "episode " << i;
  EXPECT_EQ(runs[0].policy.actor.dump(), runs[1].policy.actor.dump());
  // the file: the actor reads 48 features, the heading's standardised by the fixed scale; its
  // weights start at 0 (actor_output_gain 0), so the heading's moved only if ψ reached the
  // gradient (ψ ≡ 0 or the feature masked out would leave them at 0); the loader takes it
  const std::string path = ::testing::TempDir() + "/heading-policy.json";
  runs[0].policy.save(path);
  const LearnedPolicy lp = LearnedPolicy::load(path);
  ASSERT_TRUE(lp.actor);
  EXPECT_TRUE(lp.state_heading);
  EXPECT_EQ(lp.actor->state_dim(), 48);
  EXPECT_EQ(lp.actor->scaler().mean[47], 0.0);
  EXPECT_EQ(lp.actor->scaler().scale[47], kHeadingScale);
  EXPECT_EQ(lp.actor->input_mask()[47], 1.0);
  EXPECT_GT(lp.actor->net().weights(0).col(47).norm(), 1e-6);
  // each standing start gets a fresh residual: after another walk's turning, ψ = 0 again
  Observation turning;
  turning.gravity = Eigen::Vector3d(0, 0, -9.81);
  turning.ang_vel = Eigen::Vector3d(0, 0, 0.5);
  const ResidualFactory make = lp.residuals();
  const Residual first = make();
  for (int k = 0; k < 300; ++k) first(turning);
  const HeadingTracker none;
  EXPECT_EQ(make()(turning), expand_action(lp.actor->mean(learner_state(turning, &none))));
  EXPECT_NE(first(turning), make()(turning));
  Sim s(cfg.seed, true);
  const RobotDescription robot = s.robot->robot();
  WalkConfig wc;
  wc.duration_s = 3.0;
  wc.seed = 7;
  const WalkResult w = walk_policy(*s.link, robot, Gait::load(Gait::default_path(), robot),
                                   lp.policy, wc, {}, lp.residuals());
  ASSERT_TRUE(w.ok) << w.error;
  EXPECT_GT(w.duration_s, 2.9);
  // a walk makes a fresh residual at each standing start: its first, and each after a fall (a
  // residual that bends the knees 1 rad further brings the robot down)
  int made = 0;
  wc.duration_s = 6.0;
  const WalkResult down =
      walk_policy(*s.link, robot, Gait::load(Gait::default_path(), robot), lp.policy, wc, {}, [&] {
        ++made;
        return Residual([](const Observation&) {
          JointVector d = JointVector::Zero();
          d[12] = d[13] = 1.0;  // the knees
          return d;
        });
      });
  ASSERT_TRUE(down.ok) << down.error;
  EXPECT_GE(down.falls, 1);
  EXPECT_EQ(made, down.falls + 1);
}

TEST(Experiment, TheQuickConfigsLearningMakesTheRobotWalkFasterAndFallNoMore) {
  // quick.json (the linear actor on the joint velocities, docs/learning.md) with 2 simulated
  // minutes of learning and 10 s walks: the optimized policy is faster than the initial one by a
  // margin in the 10 s walks (ground truth), and falls no more. Seeded: one fixed outcome, the
  // command line's (`experiment` with this config and --seed 1: +44 %); after one more IMU
  // calibration first the same config measured −2 % (docs/learning.md: not every run improves)
  ExperimentConfig cfg =
      ExperimentConfig::load(std::string(BIPEDLAB_SOURCE_RESOURCES) + "/experiments/quick.json");
  cfg.learn_minutes = 2.0;
  cfg.eval_long_s = 10.0;
  Sim s(cfg.seed, true, !cfg.calibrate);
  const RobotDescription robot = s.robot->robot();
  const Gait gait = Gait::load(Gait::default_path(), robot);
  const ExperimentResult r = run_experiment(*s.link, robot, gait, cfg);
  ASSERT_TRUE(r.ok) << r.error;
  const nlohmann::json& e = r.report["eval"];
  const double v0 = r.report["speed_initial_cm_s"].get<double>();
  const double v1 = r.report["speed_optimized_cm_s"].get<double>();
  EXPECT_GT(v0, 1.0) << "the initial policy walks";
  EXPECT_GT(v1, 1.15 * v0) << "initial " << v0 << " cm/s, optimized " << v1 << " cm/s";
  EXPECT_GT(r.report["selected_test_episode"].get<int>(), 0) << "a learned actor was selected";
  for (const char* walk : {"short", "long"})
    EXPECT_LE(e[std::string("optimized_") + walk]["falls"].get<int>(),
              e[std::string("initial_") + walk]["falls"].get<int>())
        << walk;
}

namespace {
// two runs of a config, each on a fresh simulated robot of its seed (a determinism check's pair)
void run_twice(const ExperimentConfig& parsed, std::vector<ExperimentResult>& runs) {
  for (int run = 0; run < 2; ++run) {
    Sim s(parsed.seed);
    const RobotDescription robot = s.robot->robot();
    const Gait gait = Gait::load(Gait::default_path(), robot);
    runs.push_back(run_experiment(*s.link, robot, gait, parsed));
    ASSERT_TRUE(runs.back().ok) << runs.back().error;
  }
}
}  // namespace

TEST(Experiment, LockstepWithOverlapReplaysBesideTheWalkingAndIsDeterministic) {
  // learn.learner.overlap: each learner step's replay steps run on the learner's worker while
  // the robot walks the next one. Two runs of the seed must walk the same episodes bit for bit
  // (the worker's timing changes nothing), and every replay step the ramp added is done
  const ExperimentConfig parsed = ExperimentConfig::parse(R"({
    "seed": 3,
    "record": {"cycles": 2, "runs": 1},
    "fit": {"augment": 0, "mse": 3},
    "check_s": 3,
    "learn": {"minutes": 0.5, "episode_s": 5, "action_repeat": 10, "actor_inputs": ["qdot"],
              "test_every": 0,
              "learner": {"cap": 5, "ramp": 1, "actor_hidden": 0, "critic_hidden": 80,
                          "overlap": true}},
    "eval": {"short_s": 3, "long_s": 3}})",
                                                          "overlap.json");
  std::vector<ExperimentResult> runs;
  ASSERT_NO_FATAL_FAILURE(run_twice(parsed, runs));
  const nlohmann::json& j = runs[0].report;
  EXPECT_EQ(j["learner_mode"], "lockstep_overlap");
  ASSERT_GT(runs[0].episodes.size(), 3u);
  ASSERT_EQ(runs[0].episodes.size(), runs[1].episodes.size());
  long long samples = 0;  // learner steps of 10 control steps
  for (std::size_t e = 0; e < runs[0].episodes.size(); ++e) {
    const EpisodeRecord &a = runs[0].episodes[e], &b = runs[1].episodes[e];
    EXPECT_EQ(a.steps, b.steps) << e;
    EXPECT_EQ(a.reward_sum, b.reward_sum) << e;
    EXPECT_EQ(a.speed_cm_s, b.speed_cm_s) << e;
    EXPECT_EQ(a.mean_abs_D, b.mean_abs_D) << e;
    samples += (a.steps + 9) / 10;
  }
  EXPECT_EQ(j["speed_optimized_cm_s"], runs[1].report["speed_optimized_cm_s"]);
  EXPECT_EQ(j["replay_steps"], runs[1].report["replay_steps"]);
  // ramp 1 per learner step, cap 5: 1 + 2 + 3 + 4, then five a step, and none left over
  EXPECT_EQ(j["replay_steps"].get<long long>(), 5 * samples - 10) << samples << " samples";
}

TEST(Experiment, TheTd3LearnerRunsTheExperimentBesideTheWalkingWithTheSameBitsTwice) {
  // learn.learner.algorithm "td3" (learn/td3.h) with its cost critic, overlapped: two runs of
  // the seed walk the same episodes, one minibatch per learner step once the database holds
  // min_replay_size samples, and the policy file's actor is the learner's
  const ExperimentConfig parsed = ExperimentConfig::parse(R"({
    "seed": 4,
    "record": {"cycles": 2, "runs": 1},
    "fit": {"augment": 0, "mse": 3},
    "check_s": 3,
    "learn": {"minutes": 0.5, "episode_s": 5, "action_repeat": 10, "actor_inputs": ["qdot"],
              "test_every": 0,
              "learner": {"algorithm": "td3", "cap": 1, "ramp": 1, "min_replay_size": 20,
                          "actor_hidden": 0, "overlap": true,
                          "actor_step": {"method": "adam", "rate": 0.001},
                          "critic_step": {"method": "adam", "rate": 0.001},
                          "td3": {"batch": 16, "hidden": 32},
                          "risk": {"gamma": 0.9, "target": 0.001}}},
    "eval": {"short_s": 3, "long_s": 3}})",
                                                          "td3.json");
  std::vector<ExperimentResult> runs;
  ASSERT_NO_FATAL_FAILURE(run_twice(parsed, runs));
  const nlohmann::json& j = runs[0].report;
  EXPECT_EQ(j["learner_algorithm"], "td3");
  ASSERT_EQ(runs[0].episodes.size(), runs[1].episodes.size());
  long long samples = 0;
  for (std::size_t e = 0; e < runs[0].episodes.size(); ++e) {
    EXPECT_EQ(runs[0].episodes[e].reward_sum, runs[1].episodes[e].reward_sum) << e;
    EXPECT_EQ(runs[0].episodes[e].mean_abs_D, runs[1].episodes[e].mean_abs_D) << e;
    samples += (runs[0].episodes[e].steps + 9) / 10;
  }
  EXPECT_EQ(j["speed_optimized_cm_s"], runs[1].report["speed_optimized_cm_s"]);
  EXPECT_EQ(j["replay_steps"].get<long long>(), samples - 19) << samples << " samples";
  // the optimized policy carries the actor the learner's steps moved (its test episodes chose it)
  EXPECT_FALSE(runs[0].policy.actor.is_null());
  EXPECT_EQ(runs[0].policy.actor.dump(), runs[1].policy.actor.dump());
}

TEST(Experiment, TheTestsWalkThePolyakAverageOfTheActorsAtTheEpisodeEnds) {
  // learn.average_episodes 3: after each episode the learning actor's weights (the checkpoint's
  // learner) join an average, the mean of the first three then an exponential average of weight
  // 1/3, recomputed here from the checkpoints alone; every test walks that average, so the
  // finalists' actors are the average at their test's episode, not the learning actor's weights
  const ExperimentConfig cfg = ExperimentConfig::parse(R"({
    "seed": 3,
    "record": {"cycles": 2, "runs": 1},
    "fit": {"augment": 0, "mse": 3},
    "check_s": 3,
    "learn": {"minutes": 0.5, "episode_s": 3, "action_repeat": 10, "actor_inputs": ["qdot"],
              "test_every": 1, "test_s": 0.5, "average_episodes": 3,
              "retest": {"finalists": 3, "runs": 1, "s": 0.5},
              "learner": {"cap": 5, "ramp": 1, "actor_hidden": 0, "critic_hidden": 40}},
    "eval": {"short_s": 1, "long_s": 1}})",
                                                       "average.json");
  Sim s(cfg.seed);
  const RobotDescription robot = s.robot->robot();
  const Gait gait = Gait::load(Gait::default_path(), robot);
  std::vector<Eigen::VectorXd> learning;  // the learning actor's weights after each episode
  std::vector<Eigen::VectorXd> averaged;  // the average the checkpoint stored
  std::vector<long long> counts;
  std::vector<std::pair<int, Eigen::VectorXd>> finalists;  // the last checkpoint's
  ExperimentHooks hooks;
  hooks.checkpoint = [&](const ExperimentCheckpoint& ck, std::string*) {
    EXPECT_EQ(ck.episode, int(learning.size()));  // after the check (0), then every episode
    const ConfigNode l = ConfigNode::parse(ck.learner.dump(), "learner");
    learning.push_back(GaussianActor::from_config(l.at("actor"), cfg.state_dim(), 8).params());
    const ParameterAverage a = ParameterAverage::from_config(
        ConfigNode::parse(ck.average.dump(), "average"), 3, learning.back().size());
    averaged.push_back(a.mean());
    counts.push_back(a.count());
    finalists.clear();
    for (const auto& [t, actor] : ck.finalists)
      finalists.emplace_back(t.episode,
                             GaussianActor::from_config(ConfigNode::parse(actor.dump(), "finalist"),
                                                        cfg.state_dim(), 8)
                                 .params());
    return true;
  };
  const ExperimentResult r = run_experiment(*s.link, robot, gait, cfg, hooks);
  ASSERT_TRUE(r.ok) << r.error;
  ASSERT_GE(learning.size(), 6u);
  ASSERT_EQ(learning.size(), r.episodes.size() + 1);
  ParameterAverage ref(3);
  double moved = 0.0;  // how far the average trails the learning actor
  for (std::size_t k = 0; k < learning.size(); ++k) {
    ref.add(learning[k]);
    EXPECT_EQ(counts[k], long(k) + 1);
    EXPECT_LE((averaged[k] - ref.mean()).lpNorm<Eigen::Infinity>(), 1e-12) << "episode " << k;
    moved = std::max(moved, (averaged[k] - learning[k]).lpNorm<Eigen::Infinity>());
  }
  EXPECT_GT(moved, 1e-6) << "the actor learned nothing, so the test shows nothing";
  // each tested actor is the average at its episode (the same for the 0.5 s tests of the
  // finalists, best first, as the report lists them)
  ASSERT_EQ(finalists.size(), 3u);
  for (const auto& [episode, params] : finalists) {
    ASSERT_LT(std::size_t(episode), averaged.size());
    EXPECT_LE((params - averaged[std::size_t(episode)]).lpNorm<Eigen::Infinity>(), 1e-12)
        << "the finalist of episode " << episode;
  }
  ASSERT_EQ(r.report["retest"].size(), 3u);
  for (std::size_t i = 0; i < 3; ++i)
    EXPECT_EQ(r.report["retest"][i]["episode"].get<int>(), finalists[i].first);
}

namespace {
// the checkpoint tests' run: half a simulated minute of 3 s episodes, a checkpoint after each
ExperimentConfig checkpointed_experiment(const std::string& name) {
  return ExperimentConfig::parse(R"({
    "seed": 3,
    "record": {"cycles": 2, "runs": 1},
    "fit": {"augment": 0, "mse": 3},
    "check_s": 3,
    "learn": {"minutes": 0.5, "episode_s": 3, "action_repeat": 10, "actor_inputs": ["qdot"],
              "learner": {"cap": 5, "ramp": 1, "actor_hidden": 0, "critic_hidden": 40}},
    "eval": {"short_s": 1, "long_s": 1}})",
                                 name);
}
}  // namespace

TEST(Experiment, ACheckpointWriteThatFailsEndsTheRunAtTheNextCheckpoint) {
  // the checkpoints are written on the writer thread (jobs/checkpoint_writer.h), in order: the
  // write after episode 1 fails (a full disk), episode 2 runs meanwhile, and its checkpoint
  // ends the run with the writer's reason; no checkpoint is written after the failed one
  const ExperimentConfig cfg = checkpointed_experiment("failing.json");
  Sim s(cfg.seed);
  const RobotDescription robot = s.robot->robot();
  const Gait gait = Gait::load(Gait::default_path(), robot);
  std::vector<int> written;  // the checkpoints' episodes, in the order the hook saw them
  ExperimentHooks hooks;
  hooks.checkpoint = [&](const ExperimentCheckpoint& ck, std::string* why) {
    written.push_back(ck.episode);
    EXPECT_FALSE(ck.replay.empty());  // serialized by the writer before the hook
    EXPECT_GT(ck.dataset.size(), 0);
    if (ck.episode < 1) return true;
    *why = "database or disk is full";
    return false;
  };
  const ExperimentResult r = run_experiment(*s.link, robot, gait, cfg, hooks);
  EXPECT_FALSE(r.ok);
  EXPECT_EQ(r.error, "checkpoint: database or disk is full");
  EXPECT_EQ(written, (std::vector<int>{0, 1}));
  EXPECT_EQ(r.episodes.size(), 2u);
  EXPECT_GE(r.report.value("checkpoint_wall_seconds", -1.0), 0.0);
  EXPECT_GT(r.report.value("checkpoint_writer_seconds", -1.0), 0.0);
}

TEST(Experiment, AStoppedRunReturnsOnlyOnceItsLastCheckpointIsWritten) {
  // the operator stops the run while the writer is still writing the checkpoint after episode
  // 1 (the hook sets the stop flag, then takes its time): run_experiment waits for that write
  const ExperimentConfig cfg = checkpointed_experiment("stopped.json");
  Sim s(cfg.seed);
  const RobotDescription robot = s.robot->robot();
  const Gait gait = Gait::load(Gait::default_path(), robot);
  std::atomic<bool> stop{false};
  std::vector<int> written;
  ExperimentHooks hooks;
  hooks.stop = &stop;
  hooks.checkpoint = [&](const ExperimentCheckpoint& ck, std::string*) {
    if (ck.episode == 1) {
      stop = true;
      std::this_thread::sleep_for(std::chrono::milliseconds(300));
    }
    written.push_back(ck.episode);
    return true;
  };
  const ExperimentResult r = run_experiment(*s.link, robot, gait, cfg, hooks);
  EXPECT_FALSE(r.ok);
  EXPECT_NE(r.error.find(kStoppedByOperator), std::string::npos) << r.error;
  EXPECT_EQ(written, (std::vector<int>{0, 1}));
}

TEST(Experiment, TheInitialPolicyIsReTestedOnDrawnRobotsBesideTheFinalists) {
  // learn.retest.initial and scales with learn.randomize: the re-test walks the finalists, the
  // best one's residual × 0.5 and the initial policy (u_θ ≡ 0), each on the same drawn robots,
  // ranked by the same rule
  // (better_test) so the initial one is chosen when it beats every finalist; the learning's
  // episodes stood up robots of other physics (their speeds differ from a fixed robot's run)
  const std::string base = R"({
    "seed": 4,
    "record": {"cycles": 2, "runs": 1},
    "fit": {"augment": 0, "mse": 3},
    "check_s": 3,
    "learn": {"minutes": 0.4, "episode_s": 3, "action_repeat": 10, "actor_inputs": ["qdot"],
              "test_every": 1, "test_s": 0.5,
              "retest": {"finalists": 2, "runs": 2, "s": 1.5, "initial": true, "scales": [0.5]},
              "learner": {"cap": 5, "ramp": 1, "actor_hidden": 0, "critic_hidden": 40}RANDOMIZE},
    "eval": {"short_s": 1, "long_s": 1}})";
  std::vector<Eigen::VectorXd> finalists;  // the last checkpoint's, best first
  int state_dim = 0;
  auto run = [&](const std::string& randomize) {
    std::string text = base;
    text.replace(text.find("RANDOMIZE"), 9, randomize);
    const ExperimentConfig cfg = ExperimentConfig::parse(text, "initial.json");
    state_dim = cfg.state_dim();
    Sim s(cfg.seed);
    const RobotDescription robot = s.robot->robot();
    const Gait gait = Gait::load(Gait::default_path(), robot);
    ExperimentHooks hooks;
    hooks.checkpoint = [&](const ExperimentCheckpoint& ck, std::string*) {
      finalists.clear();
      for (const auto& f : ck.finalists)
        finalists.push_back(
            GaussianActor::from_config(ConfigNode::parse(f.second.dump(), "finalist"), state_dim, 8)
                .params());
      return true;
    };
    ExperimentResult r = run_experiment(*s.link, robot, gait, cfg, hooks);
    EXPECT_TRUE(r.ok) << r.error;
    return r;
  };
  const ExperimentResult r = run(
      R"(, "randomize": {"friction": 0.4, "mass": 0.1, "strength": 0.3, "voltage_min": 11,
                          "voltage_max": 12.6})");
  // the finalists, the best one's residual × 0.5, the initial policy
  const nlohmann::json& rt = r.report["retest"];
  ASSERT_EQ(rt.size(), 4u);
  EXPECT_FALSE(rt[0]["initial"].get<bool>());
  EXPECT_EQ(rt[2]["scale"], 0.5);
  EXPECT_EQ(rt[2]["episode"], rt[0]["episode"]);
  EXPECT_TRUE(rt[3]["initial"].get<bool>());
  EXPECT_EQ(rt[3]["episode"], -1);
  ASSERT_EQ(rt[3]["speeds_cm_s"].size(), 2u);
  // two drawn robots: the same policy walks them at different speeds
  EXPECT_NE(rt[3]["speeds_cm_s"][0].get<double>(), rt[3]["speeds_cm_s"][1].get<double>());
  // the selection by better_test over the re-tests' means, as the report lists them
  std::size_t best = 0;
  auto mean_of = [&](std::size_t i) {
    TestRecord t;
    t.fell = rt[i]["fell"].get<bool>();
    t.score = rt[i]["mean_score"].get<double>();
    return t;
  };
  for (std::size_t i = 1; i < rt.size(); ++i)
    if (better_test(mean_of(i), mean_of(best))) best = i;
  EXPECT_EQ(r.report["selected_initial"].get<bool>(), best == 3);
  EXPECT_EQ(r.report["selected_scale"].get<double>(), best == 3 ? 0.0 : best == 2 ? 0.5 : 1.0);
  if (r.report["selected_initial"].get<bool>()) {  // the optimized walks are the initial's
    EXPECT_EQ(r.report["selected_test_episode"], -1);
    EXPECT_EQ(r.report["speed_optimized_cm_s"], r.report["speed_initial_cm_s"]);
  }
  // whichever won, the saved optimized policy is that candidate: the finalist itself, the best
  // finalist's weights × 0.5, or every weight 0
  ASSERT_EQ(finalists.size(), 2u);
  const Eigen::VectorXd want = best < 2    ? finalists[best]
                               : best == 2 ? Eigen::VectorXd(0.5 * finalists[0])
                                           : Eigen::VectorXd::Zero(finalists[0].size());
  const Eigen::VectorXd saved =
      GaussianActor::from_config(
          ConfigNode::parse(r.policy.actor["actor"].dump(), "policy_optimized"), state_dim, 8)
          .params();
  ASSERT_EQ(saved.size(), want.size());
  EXPECT_LE((saved - want).lpNorm<Eigen::Infinity>(), 1e-12) << "the candidate " << best;
  // the same run on the fixed robot: the learning episodes walked other robots
  const ExperimentResult fixed = run("");
  ASSERT_FALSE(r.episodes.empty());
  ASSERT_FALSE(fixed.episodes.empty());
  EXPECT_NE(r.episodes[0].speed_cm_s, fixed.episodes[0].speed_cm_s);
}

// a link that forwards everything and keeps the pushes it passes on
class PushCountingLink : public ControlLink {
 public:
  explicit PushCountingLink(ControlLink& inner) : inner_(inner) {}
  bool send_mode(wire::ModeKind m, std::string* why) override { return inner_.send_mode(m, why); }
  bool sim_control(const wire::SimControl& c, std::string* why) override {
    if (c.has_force()) forces.push_back(net::from_vec(c.force().force()) * c.force().duration_s());
    return inner_.sim_control(c, why);
  }
  bool step(const JointVector* t, wire::StateFrame& out, std::string* why) override {
    return inner_.step(t, out, why);
  }
  bool lockstep() const override { return inner_.lockstep(); }
  bool has_truth() const override { return inner_.has_truth(); }
  // false: the link says it is a robot a person stands up (as a hardware-like resident does)
  bool sim_resets() const override { return resets && inner_.sim_resets(); }
  std::vector<Eigen::Vector3d> forces;  // each push's impulse (N·s)
  bool resets = true;

 private:
  ControlLink& inner_;
};

TEST(Experiment, LearningEpisodesArePushedWithinTheDrawnSizes) {
  // learn.randomize.push_ns alone: every learning episode of 3 s is pushed once in each second
  // after its first (push_every_s 1: at most two), horizontally, up to 0.5 N·s; the tests after
  // episodes walk the config's robot unpushed (randomize.tests false)
  const ExperimentConfig cfg = ExperimentConfig::parse(R"({
    "seed": 4,
    "record": {"cycles": 2, "runs": 1},
    "fit": {"augment": 0, "mse": 3},
    "check_s": 3,
    "learn": {"minutes": 0.3, "episode_s": 3, "action_repeat": 10, "actor_inputs": ["qdot"],
              "test_every": 1, "test_s": 2,
              "randomize": {"push_ns": 0.5, "push_every_s": 1},
              "learner": {"cap": 5, "ramp": 1, "actor_hidden": 0, "critic_hidden": 40}},
    "eval": {"short_s": 1, "long_s": 1}})",
                                                       "pushed.json");
  EXPECT_FALSE(cfg.randomize.any());
  Sim s(cfg.seed);
  PushCountingLink link(*s.link);
  const RobotDescription robot = s.robot->robot();
  const Gait gait = Gait::load(Gait::default_path(), robot);
  const ExperimentResult r = run_experiment(link, robot, gait, cfg, ExperimentHooks{});
  ASSERT_TRUE(r.ok) << r.error;
  ASSERT_GE(r.episodes.size(), 3u);
  // a push is due at most once in [1, 2) and once in [2, 3) of each episode's walk
  std::size_t most = 0;
  for (const EpisodeRecord& e : r.episodes) most += e.steps > 200 ? 2 : e.steps > 100 ? 1 : 0;
  EXPECT_GT(link.forces.size(), r.episodes.size() / 2);
  EXPECT_LE(link.forces.size(), most);
  double largest = 0.0;
  for (const Eigen::Vector3d& j : link.forces) {
    EXPECT_EQ(j.z(), 0.0);
    EXPECT_LE(j.norm(), 0.5 + 1e-12);
    largest = std::max(largest, j.norm());
  }
  EXPECT_GT(largest, 0.1);  // drawn sizes, not all tiny
}

TEST(Experiment, PushesOnARobotWithoutResetsAreRefusedBeforeTheFirstEpisodeWalks) {
  // a robot a person stands up has no simulator controls: the run ends at its first learning
  // episode with the key named, and no push was sent
  const ExperimentConfig cfg = ExperimentConfig::parse(R"({
    "seed": 4, "record": {"cycles": 2, "runs": 1}, "fit": {"augment": 0, "mse": 3},
    "check_s": 0, "learn": {"minutes": 0.1, "episode_s": 3, "actor_inputs": ["qdot"],
                            "randomize": {"push_ns": 0.5, "push_every_s": 1}}})",
                                                       "pushed.json");
  Sim s(cfg.seed);
  PushCountingLink link(*s.link);
  link.resets = false;
  const RobotDescription robot = s.robot->robot();
  const Gait gait = Gait::load(Gait::default_path(), robot);
  const ExperimentResult r = run_experiment(link, robot, gait, cfg, ExperimentHooks{});
  EXPECT_FALSE(r.ok);
  EXPECT_NE(r.error.find("learn.randomize.push_ns: pushes need a simulated robot"),
            std::string::npos)
      << r.error;
  EXPECT_TRUE(link.forces.empty());
  EXPECT_TRUE(r.episodes.empty());
}

TEST(Experiment, AGateClosedEverywhereLeavesTheLearningsWalksToTheInitialPolicy) {
  // learn.gate closed at every tilt (from 0, to 1e-9): whatever the actor draws, the robot walks
  // the fitted policy alone, so two runs exploring with different noise walk the same episodes;
  // with the gate open they do not. The policy file carries the gate.
  auto run = [](double sigma_deg, bool gated) {
    const ExperimentConfig cfg = ExperimentConfig::parse(
        std::string(R"({"seed": 4, "record": {"cycles": 2, "runs": 1},
                        "fit": {"augment": 0, "mse": 3}, "check_s": 3,
                        "learn": {"minutes": 0.15, "episode_s": 3, "action_repeat": 10,
                                  "actor_inputs": ["qdot"], "test_every": 0, "sigma_deg": )") +
            std::to_string(sigma_deg) + (gated ? R"(, "gate": {"from": 0, "to": 1e-9})" : "") +
            R"(, "learner": {"cap": 5, "ramp": 1, "actor_hidden": 0, "critic_hidden": 40,
                             "actor_warmup": 0}},
               "eval": {"short_s": 1, "long_s": 1}})",
        "gated.json");
    Sim s(cfg.seed);
    const RobotDescription robot = s.robot->robot();
    const Gait gait = Gait::load(Gait::default_path(), robot);
    ExperimentResult r = run_experiment(*s.link, robot, gait, cfg, ExperimentHooks{});
    EXPECT_TRUE(r.ok) << r.error;
    EXPECT_GE(r.episodes.size(), 2u);
    return r;
  };
  const ExperimentResult a = run(1.0, true), b = run(3.0, true), open = run(3.0, false);
  ASSERT_EQ(a.episodes.size(), b.episodes.size());
  for (std::size_t i = 0; i < a.episodes.size(); ++i) {
    EXPECT_EQ(a.episodes[i].speed_cm_s, b.episodes[i].speed_cm_s) << "episode " << i;
    EXPECT_EQ(a.episodes[i].steps, b.episodes[i].steps) << "episode " << i;
  }
  ASSERT_FALSE(open.episodes.empty());
  EXPECT_NE(open.episodes[0].speed_cm_s, b.episodes[0].speed_cm_s);
  const std::string path = ::testing::TempDir() + "/gated-policy.json";
  a.policy.save(path);
  const LearnedPolicy lp = LearnedPolicy::load(path);
  EXPECT_EQ(lp.gate.from, 0.0);
  EXPECT_EQ(lp.gate.to, 1e-9);
}

TEST(Experiment, RealTimeModeOptimisesInItsOwnThreadBesideTheControlLoop) {
  // a real-time embedded robot (100 Hz on its own clock): the learner's optimisation thread
  // performs the replay steps while the control loop only registers samples (Algorithm 1); the
  // report gives the steps achieved per learner step. Wall-clock bound by nature: it asserts
  // what holds at any load (steps done, none dropped at this size, the learning's robot time)
  const ExperimentConfig cfg = ExperimentConfig::parse(R"({
    "seed": 2, "calibrate": false,
    "record": {"cycles": 2, "runs": 1},
    "fit": {"augment": 0, "mse": 5, "hidden": 30},
    "check_s": 2,
    "learn": {"minutes": 0.2, "episode_s": 6, "action_repeat": 10, "actor_inputs": ["qdot"],
              "learner": {"actor_hidden": 0, "critic_hidden": 60, "cap": 5}},
    "eval": {"short_s": 2, "long_s": 2}})",
                                                       "realtime.json");
  const std::string key = "test-key-test-key-test-key-0123";
  EmbeddedRobot robot(key, /*lockstep=*/false, cfg.seed);
  net::ClientOptions o;
  o.key = key;
  o.port = robot.port();
  std::unique_ptr<ControlLink> link = connect_link(o, true);
  ASSERT_FALSE(link->lockstep());
  const RobotDescription desc = robot.robot();
  const Gait gait = Gait::load(Gait::default_path(), desc);
  const ExperimentResult r = run_experiment(*link, desc, gait, cfg);
  ASSERT_TRUE(r.ok) << r.error;
  EXPECT_EQ(r.report["learner_mode"], "real_time");
  EXPECT_NEAR(r.report["learning_sim_minutes"].get<double>(), 0.2, 0.01);
  EXPECT_GT(r.report["replay_steps"].get<long long>(), 0);
  EXPECT_GT(r.report["replay_steps_per_control_step"].get<double>(), 0.0);
  EXPECT_LE(r.report["replay_steps_per_control_step"].get<double>(),
            r.report["replay_steps_target_per_control_step"].get<double>() + 1e-9);
  EXPECT_EQ(r.report["replay_steps_dropped"].get<double>(), 0.0);
}

TEST(Experiment, ConfigErrorsNameTheKey) {
  auto refused = [](const std::string& text, const std::string& key) {
    try {
      ExperimentConfig::parse(text, "exp.json");
      ADD_FAILURE() << "accepted: " << text;
    } catch (const ConfigError& e) {
      EXPECT_NE(std::string(e.what()).find(key), std::string::npos) << e.what();
      EXPECT_NE(std::string(e.what()).find("exp.json"), std::string::npos) << e.what();
    }
  };
  refused(R"({"sede": 1})", "sede");
  refused(R"({"learn": {"learner": {"gamma": 1.0}}})", "gamma");
  refused(R"({"learn": {"learner": {"b": 1.0}}})", "b");
  refused(R"({"learn": {"learner": {"replay_capacity": 0}}})", "replay_capacity");
  refused(R"({"learn": {"minutes": "long"}})", "minutes");
  refused(R"({"fit": {"hidden": -3}})", "hidden");
  refused(R"({"learn": {"actor_inputs": ["qdot", "elbows"]}})", "actor_inputs[1]");
  refused(R"({"learn": {"actor_inputs": ["qdot", "qdot"]}})", "actor_inputs[1]");
  refused(R"({"learn": {"actor_inputs": []}})", "actor_inputs");
  refused(R"({"learn": {"actor_inputs": "qdot"}})", "actor_inputs");
  refused(R"({"learn": {"critic_inputs": ["gravity", "phase"]}})", "critic_inputs[1]");
  refused(R"({"learn": {"critic_inputs": []}})", "critic_inputs");
  // the heading feature's group only in a state that has it
  refused(R"({"learn": {"actor_inputs": ["qdot", "heading"]}})",
          "actor_inputs[1]: 'heading' is not in the state (learn.state_heading true adds it)");
  refused(R"({"learn": {"critic_inputs": ["heading"]}})", "critic_inputs[0]");
  refused(R"({"learn": {"state_heading": 1}})", "state_heading");
  refused(R"({"learn": {"tests_beside": true}})",
          "learn.tests_beside: tests beside the learning need tests (learn.test_every > 0)");
  refused(R"({"learn": {"learner": {"sde_period": 5, "noise_correlation": 0.5}}})", "sde_period");
  refused(R"({"learn": {"learner": {"sde_period": -1}}})", "sde_period");
  refused(R"({"learn": {"reward": {"heading": "north"}}})", "heading");
  refused(R"({"learn": {"retest": {"finalists": 2}}})", "finalists");  // no tests to choose from
  refused(R"({"learn": {"rollback_after": 2}})", "rollback_after");    // no tests to go back to
  refused(R"({"learn": {"test_every": 2, "rollback_after": -1}})", "rollback_after");
  refused(R"({"learn": {"average_episodes": 10}})",
          "learn.average_episodes: an averaged actor needs tests");
  refused(R"({"learn": {"test_every": 2, "average_episodes": -1}})", "average_episodes");
  refused(R"({"learn": {"test_every": 2, "average_episodes": 1.5}})", "average_episodes");
  refused(R"({"learn": {"minutes": 0.5, "test_every": 1, "retest": {"finalists": 3, "runs": 1}}})",
          "retest");  // 30 s of re-tests leave nothing of 30 s
  refused(R"({"learn": {"minutes": 2, "test_every": 1, "retest": {"finalists": 2, "s": 60}}})",
          "leave no time");  // 2 × 2 re-tests of 60 s leave nothing of 120 s
  refused(R"({"learn": {"test_every": 1, "retest": {"finalists": 2, "s": 0.2}}})",
          "retest.s: expected 0 (the tests' test_s) or at least 0.5 s");
  refused(R"({"learn": {"test_every": 1, "retest": {"finalists": 2, "s": -1}}})",
          "retest.s: expected a number in [0, 3600]");
  refused(R"({"learn": {"test_every": 1, "retest": {"s": 30}}})",
          "retest.s: a re-test length needs finalists");
  refused(R"({"learn": {"learner": {"actor_hidden": -1}}})", "actor_hidden");
  refused(R"({"learn": {"test_every": 1, "retest": {"finalists": 2, "scales": [1.0]}}})",
          "retest.scales[0]: expected a factor in (0, 1)");
  refused(R"({"learn": {"test_every": 1, "retest": {"finalists": 2, "scales": 0.5}}})",
          "retest.scales");
  refused(R"({"learn": {"test_every": 1, "learner": {"actor_hidden": 10},
                        "retest": {"finalists": 2, "scales": [0.5]}}})",
          "a scaled residual needs a linear actor");
  refused(R"({"learn": {"gate": {"from": 2, "to": 1}}})", "learn.gate.to: must be greater");
  refused(R"({"learn": {"gate": {"to": -1}}})", "learn.gate.to");
  refused(R"({"learn": {"gate": {"to": 2, "hold_s": -1}}})", "learn.gate.hold_s");
  refused(R"({"learn": {"gate": {"to": 2, "ramp_s": "slow"}}})", "learn.gate.ramp_s");
  {
    const ExperimentConfig g =
        ExperimentConfig::parse(R"({"learn": {"gate": {"from": 1, "to": 2}}})", "exp.json");
    EXPECT_EQ(g.gate.to, 2.0);
    EXPECT_EQ(g.to_json()["learn"]["gate"]["from"], 1.0);  // stored with the run
    EXPECT_FALSE(ExperimentConfig().to_json()["learn"].contains("gate"));
  }
  refused(R"({"check_runs": 0})", "check_runs");
  refused(R"({"check_fits": 21})", "check_fits");
  refused(R"({"check_min_speed_cm_s": -1})", "check_min_speed_cm_s");
  {
    const ExperimentConfig c = ExperimentConfig::parse(
        R"({"check_runs": 8, "check_min_speed_cm_s": 1.5, "check_fits": 4})", "exp.json");
    EXPECT_EQ(c.check_runs, 8);
    EXPECT_EQ(c.check_fits, 4);
    EXPECT_DOUBLE_EQ(c.to_json()["check_min_speed_cm_s"].get<double>(), 1.5);
    const ExperimentConfig d;  // one check walk, one fit: the thesis's pipeline
    EXPECT_EQ(d.check_runs, 1);
    EXPECT_EQ(d.check_fits, 1);
    EXPECT_EQ(d.check_min_speed_cm_s, 0.0);
  }
  refused(R"({"eval": {"runs": 0}})", "eval.runs");
  refused(R"({"eval": {"runs": 101}})", "eval.runs");
  refused(R"({"eval": {"runs": 2.5}})", "eval.runs");
  refused(R"({"eval": {"runs": "3"}})", "eval.runs");
  refused(R"({"eval": {"walks": 3}})", "eval.walks");
  {
    const ExperimentConfig e = ExperimentConfig::parse(R"({"eval": {"runs": 5}})", "exp.json");
    EXPECT_EQ(e.eval_runs, 5);
    EXPECT_EQ(e.to_json()["eval"]["runs"], 5);   // stored with the run
    EXPECT_EQ(ExperimentConfig().eval_runs, 1);  // the thesis's one walk per policy
  }
  refused(R"({"learn": {"actor_structure": "own_joints"}})", "actor_structure");  // an MLP actor
  refused(R"({"learn": {"actor_structure": "diagonal", "learner": {"actor_hidden": 0}}})",
          "actor_structure");
  {
    const ExperimentConfig c =
        ExperimentConfig::parse(R"({"learn": {"actor_inputs": ["qdot", "touch"]}})", "exp.json");
    const Eigen::VectorXd m = full_state_mask(c.actor_inputs);
    EXPECT_EQ(m.sum(), 18 + 2);
    EXPECT_EQ(m.segment(27, 18).sum(), 18);  // q̇ follows gravity, velocities and q
    EXPECT_EQ(m.tail(2).sum(), 2);
    EXPECT_EQ(full_state_mask(ExperimentConfig().actor_inputs).sum(), 47);  // default: all
  }
  {
    // with the heading feature: a list left at its default sees it, a given list if it names it
    const ExperimentConfig h = ExperimentConfig::parse(
        R"({"learn": {"state_heading": true, "actor_inputs": ["qdot", "heading"]}})", "exp.json");
    EXPECT_EQ(h.state_dim(), 48);
    EXPECT_EQ(full_state_mask(h.actor_inputs, true).sum(), 19);
    EXPECT_EQ(full_state_mask(h.critic_inputs, true).sum(), 48);
    const ExperimentConfig g = ExperimentConfig::parse(
        R"({"learn": {"state_heading": true, "actor_inputs": ["qdot"]}})", "exp.json");
    EXPECT_EQ(full_state_mask(g.actor_inputs, true)[47], 0.0);
    // stored with the run, so a resume without it is refused
    EXPECT_TRUE(h.to_json()["learn"]["state_heading"].get<bool>());
    EXPECT_FALSE(ExperimentConfig().to_json()["learn"]["state_heading"].get<bool>());
    EXPECT_EQ(ExperimentConfig().state_dim(), 47);
  }
  {
    // the re-test's walks are test_s long unless retest.s says otherwise, and are reserved
    const ExperimentConfig t = ExperimentConfig::parse(
        R"({"learn": {"minutes": 45, "test_every": 2, "test_s": 10,
                      "retest": {"finalists": 3, "runs": 2}}})",
        "exp.json");
    EXPECT_DOUBLE_EQ(t.retest_walk_s(), 10.0);
    EXPECT_DOUBLE_EQ(t.retest_reserve_s(), 60.0);
    const ExperimentConfig l = ExperimentConfig::parse(
        R"({"learn": {"minutes": 45, "test_every": 2, "test_s": 10,
                      "retest": {"finalists": 3, "runs": 2, "s": 30}}})",
        "exp.json");
    EXPECT_DOUBLE_EQ(l.retest_walk_s(), 30.0);
    EXPECT_DOUBLE_EQ(l.retest_reserve_s(), 180.0);
    // stored with the run, so a resume with another length is refused
    EXPECT_DOUBLE_EQ(l.to_json()["learn"]["retest"]["s"].get<double>(), 30.0);
  }
  EXPECT_NO_THROW(
      ExperimentConfig::load(std::string(BIPEDLAB_SOURCE_RESOURCES) + "/experiments/quick.json"));
  EXPECT_NO_THROW(
      ExperimentConfig::load(std::string(BIPEDLAB_SOURCE_RESOURCES) + "/experiments/thesis.json"));
  const ExperimentConfig sde = ExperimentConfig::load(std::string(BIPEDLAB_SOURCE_RESOURCES) +
                                                      "/experiments/archive/quick-sde.json");
  // its estimator, relative to the config file, made absolute
  EXPECT_EQ(sde.estimator.front(), '/');
  EXPECT_NE(sde.estimator.find("/robot/estimator-rolling.json"), std::string::npos);
  EXPECT_EQ(EstimatorConfig::load(sde.estimator).contact, FootContact::kRolling);
  // walk45.json: quick-sde.json (the same estimator) but for 45 minutes, a fall costing 30, the
  // heading term and the re-test {3, 2} — and nothing else
  const ExperimentConfig w = ExperimentConfig::load(std::string(BIPEDLAB_SOURCE_RESOURCES) +
                                                    "/experiments/archive/walk45.json");
  ExperimentConfig want = sde;
  want.learn_minutes = 45.0;
  want.reward.fall_penalty = 30.0;
  want.reward.a_heading = 1.0;
  want.finalists = 3;
  want.retest_runs = 2;
  EXPECT_EQ(w.to_json().dump(), want.to_json().dump());
  EXPECT_DOUBLE_EQ(w.retest_walk_s(), 10.0);
  // walk45-heading.json: walk45.json with the heading feature for the actor and the critic — and
  // nothing else
  const ExperimentConfig h = ExperimentConfig::load(std::string(BIPEDLAB_SOURCE_RESOURCES) +
                                                    "/experiments/archive/walk45-heading.json");
  want.state_heading = true;
  want.actor_inputs = {"qdot", "heading"};
  want.critic_inputs.push_back("heading");
  want.learner.state_dim = 48;
  EXPECT_EQ(h.to_json().dump(), want.to_json().dump());
  // walk45-check.json: walk45-heading.json with the check of eight standing starts at 1.5 cm/s
  // (up to four fits) and five evaluation walks — and nothing else
  const ExperimentConfig k = ExperimentConfig::load(std::string(BIPEDLAB_SOURCE_RESOURCES) +
                                                    "/experiments/archive/walk45-check.json");
  want.check_runs = 8;
  want.check_min_speed_cm_s = 1.5;
  want.check_fits = 4;
  want.eval_runs = 5;
  EXPECT_EQ(k.to_json().dump(), want.to_json().dump());
  // walk45-starts.json: walk45-heading.json with six recording runs of 1.5 cycles (the same nine
  // cycles, twice the standing starts) and five evaluation walks — and nothing else
  const ExperimentConfig st = ExperimentConfig::load(std::string(BIPEDLAB_SOURCE_RESOURCES) +
                                                     "/experiments/archive/walk45-starts.json");
  ExperimentConfig starts = h;
  starts.record.runs = 6;
  starts.record.cycles = 1.5;
  starts.eval_runs = 5;
  EXPECT_EQ(st.to_json().dump(), starts.to_json().dump());
  EXPECT_DOUBLE_EQ(st.record.runs * st.record.cycles, h.record.runs * h.record.cycles);
  // walk45-starts-cap20.json: walk45-starts.json with twice the replay steps per learner step
  const ExperimentConfig c20 = ExperimentConfig::load(
      std::string(BIPEDLAB_SOURCE_RESOURCES) + "/experiments/archive/walk45-starts-cap20.json");
  starts.learner.cap = 20.0;
  EXPECT_EQ(c20.to_json().dump(), starts.to_json().dump());
  // walk45-test6.json (default.json of the eleventh to the thirteenth round):
  // walk45-starts-cap20.json, a test every six episodes instead of two, and the replay steps
  // beside the robot's (overlap) — and nothing else
  const ExperimentConfig t6 = ExperimentConfig::load(std::string(BIPEDLAB_SOURCE_RESOURCES) +
                                                     "/experiments/archive/walk45-test6.json");
  starts.test_every = 6;
  starts.learner.overlap = true;
  EXPECT_EQ(t6.to_json().dump(), starts.to_json().dump());
  // the thirteenth round (docs/results/gaits-that-hold.md): each variant is the one it names plus
  // what its description says — and nothing else
  auto archived = [](const char* name) {
    return ExperimentConfig::load(std::string(BIPEDLAB_SOURCE_RESOURCES) + "/experiments/archive/" +
                                  name);
  };
  ExperimentConfig b = t6;  // + randomisation and four finalists' 45 s re-tests on drawn robots
  b.randomize.friction = 0.4;
  b.randomize.mass = 0.1;
  b.randomize.strength = 0.15;
  b.randomize.voltage_min = 11.0;
  b.randomize.voltage_max = 12.6;
  b.finalists = 4;
  b.retest_s = 45.0;
  EXPECT_EQ(archived("randomized-b.json").to_json().dump(), b.to_json().dump());
  ExperimentConfig c = b;  // + γ 0.97
  c.learner.acer.gamma = 0.97;
  EXPECT_EQ(archived("randomized-c.json").to_json().dump(), c.to_json().dump());
  ExperimentConfig d = b;  // + the speed paid up to 7 cm/s, the initial policy re-tested
  d.reward.v_clip_cm_s = 7.0;
  d.retest_initial = true;
  EXPECT_EQ(archived("randomized-d.json").to_json().dump(), d.to_json().dump());
  ExperimentConfig e = c;  // the round's E (its robust.json): + the initial policy re-tested
  e.retest_initial = true;
  EXPECT_EQ(archived("randomized-e.json").to_json().dump(), e.to_json().dump());
  ExperimentConfig f = e;  // + the best actor's residual × 0.75 and × 0.5, three finalists
  f.finalists = 3;
  f.retest_scales = {0.75, 0.5};
  EXPECT_EQ(archived("randomized-f.json").to_json().dump(), f.to_json().dump());
  // the fourteenth round (docs/results/fall-risk.md): E + the fall-risk critic, and its variants
  ExperimentConfig g1 = e;
  g1.learner.risk.gamma = 0.99;
  g1.learner.risk.target = 0.0005;
  g1.learner.risk.multiplier_rate = 2.0;
  EXPECT_EQ(archived("fall-risk-g1.json").to_json().dump(), g1.to_json().dump());
  ExperimentConfig g2 = g1;  // + the fused gravity and the angular velocity to the actor
  g2.actor_inputs = {"qdot", "heading", "gravity", "ang_vel"};
  EXPECT_EQ(archived("fall-risk-g2.json").to_json().dump(), g2.to_json().dump());
  ExperimentConfig g3 = g1;  // + F's horizon doubled
  g3.learner.risk.gamma = 0.995;
  EXPECT_EQ(archived("fall-risk-g3.json").to_json().dump(), g3.to_json().dump());
  // the fifteenth round (docs/results/steering.md): G3 with the attitude's heading, + the
  // steering, + an actor on q̇ alone
  ExperimentConfig h1 = g3;
  h1.heading_method = HeadingMethod::kAttitude;
  EXPECT_EQ(archived("heading-h1.json").to_json().dump(), h1.to_json().dump());
  ExperimentConfig h2 = h1;
  h2.steer.gain = 1.0;
  h2.steer.max_deg = 2.0;
  EXPECT_EQ(archived("heading-h2.json").to_json().dump(), h2.to_json().dump());
  ExperimentConfig h3 = h2;
  h3.actor_inputs = {"qdot"};
  EXPECT_EQ(archived("heading-h3.json").to_json().dump(), h3.to_json().dump());
  // the sixteenth round (docs/results/td3.md): H1 with TD3 as the replay step, and its variants
  ExperimentConfig td1 = h1;
  td1.learner.algorithm = "td3";
  td1.learner.cap = 2.0;
  td1.learner.replay_capacity = 30000;
  td1.learner.critic_step.rate = 0.0003;
  td1.learner.td3.batch = 64;
  td1.learner.td3.hidden = 256;
  EXPECT_EQ(archived("td3-t1.json").to_json().dump(), td1.to_json().dump());
  ExperimentConfig td2 = td1;  // without the fall-risk constraint
  td2.learner.risk = FallRiskConfig();
  EXPECT_EQ(archived("td3-t2.json").to_json().dump(), td2.to_json().dump());
  ExperimentConfig td3 = td2;
  td3.reward.fall_penalty = 100.0;
  EXPECT_EQ(archived("td3-t3.json").to_json().dump(), td3.to_json().dump());
  ExperimentConfig td4 = td1;
  td4.learner.risk.multiplier_max = 30.0;
  EXPECT_EQ(archived("td3-t4.json").to_json().dump(), td4.to_json().dump());
  ExperimentConfig td5 = td2;
  td5.learner.acer.gamma = 0.99;
  EXPECT_EQ(archived("td3-t5.json").to_json().dump(), td5.to_json().dump());
  ExperimentConfig td6 = td5;  // the actor's mean bounded by tanh, a tenth of its rate
  td6.learner.actor_output = "tanh";
  td6.learner.actor_step.rate = 0.00003;
  EXPECT_EQ(archived("td3-t6.json").to_json().dump(), td6.to_json().dump());
  ExperimentConfig td7 = td6;  // + the fall-risk constraint with its multiplier bounded to 30
  td7.learner.risk = td1.learner.risk;
  td7.learner.risk.multiplier_max = 30.0;
  EXPECT_EQ(archived("td3-t7.json").to_json().dump(), td7.to_json().dump());
  ExperimentConfig td8 = td6;
  td8.learner.actor_step.rate = 0.0001;
  EXPECT_EQ(archived("td3-t8.json").to_json().dump(), td8.to_json().dump());
  // the eighteenth to twenty-first rounds (docs/results/steer-td3.md, long-retest.md,
  // steer-bound.md, pushed-learning.md): T7 + the heading loop, S2 with the actor's rate 1e-4,
  // R1 with the longer re-tests, R2 with the loop's wider bound, R3 with pushes in learning, R4
  // with pushed tests
  ExperimentConfig s1 = td7;
  s1.steer.gain = 1.0;
  s1.steer.max_deg = 2.0;
  EXPECT_EQ(archived("td3-s1.json").to_json().dump(), s1.to_json().dump());
  ExperimentConfig s2 = s1;
  s2.learner.actor_step.rate = 0.0001;
  EXPECT_EQ(archived("td3-s2.json").to_json().dump(), s2.to_json().dump());
  ExperimentConfig r1 = s2;
  r1.finalists = 3;
  r1.retest_s = 90.0;
  EXPECT_EQ(archived("td3-r1.json").to_json().dump(), r1.to_json().dump());
  ExperimentConfig r2 = r1;
  r2.steer.max_deg = 4.0;
  EXPECT_EQ(archived("td3-r2.json").to_json().dump(), r2.to_json().dump());
  ExperimentConfig r3 = r2;
  r3.randomize.push_ns = 0.4;
  r3.randomize.push_every_s = 10.0;
  EXPECT_EQ(archived("td3-r3.json").to_json().dump(), r3.to_json().dump());
  ExperimentConfig r4 = r3;
  r4.randomize.tests = true;
  EXPECT_EQ(archived("td3-r4.json").to_json().dump(), r4.to_json().dump());
  ExperimentConfig r5 = r4;
  r5.gate.from = 1.0;
  r5.gate.to = 2.0;
  EXPECT_EQ(archived("td3-r5.json").to_json().dump(), r5.to_json().dump());
  ExperimentConfig r6 = r4;
  r6.gate.from = 2.0;
  r6.gate.to = 4.0;
  EXPECT_EQ(archived("td3-r6.json").to_json().dump(), r6.to_json().dump());
  ExperimentConfig b1 = r6;
  b1.actor_inputs = {"qdot", "heading", "gravity", "ang_vel"};
  EXPECT_EQ(archived("td3-b1.json").to_json().dump(), b1.to_json().dump());
  ExperimentConfig b2 = b1;
  b2.gate = ResidualGate{};
  EXPECT_EQ(archived("td3-b2.json").to_json().dump(), b2.to_json().dump());
  EXPECT_EQ(archived("td3-r7.json").to_json().dump(), b2.to_json().dump());  // R7 = B2
  ExperimentConfig b3 = b2;
  b3.retest_runs = 6;
  b3.retest_s = 30.0;
  EXPECT_EQ(archived("td3-b3.json").to_json().dump(), b3.to_json().dump());
  // the twenty-fourth round (tests-beside.md): R7 with the tests on a twin beside the learning
  // and the fit checked from three starts; D1 with ten 60 s re-tests per candidate
  ExperimentConfig d1 = b2;
  d1.tests_beside = true;
  d1.check_runs = 3;
  d1.check_min_speed_cm_s = 2.0;
  d1.check_fits = 3;
  EXPECT_EQ(archived("td3-d1.json").to_json().dump(), d1.to_json().dump());
  ExperimentConfig d2 = d1;
  d2.retest_runs = 10;
  d2.retest_s = 60.0;
  EXPECT_EQ(archived("td3-d2.json").to_json().dump(), d2.to_json().dump());
  EXPECT_EQ(archived("td3-r8.json").to_json().dump(), d2.to_json().dump());  // R8 = D2
  // R8 is the shipped default.json since the twenty-fourth round (T7 from the sixteenth)
  EXPECT_EQ(
      ExperimentConfig::load(std::string(BIPEDLAB_SOURCE_RESOURCES) + "/experiments/default.json")
          .to_json()
          .dump(),
      d2.to_json().dump());
}

TEST(Experiment, ARunStoredBeforeANewKeyResumesWhereTheKeyHoldsItsDefault) {
  // a run's stored config lacks the keys added after it started; they ran with their defaults
  const nlohmann::json defaults = ExperimentConfig().to_json();
  nlohmann::json stored = defaults;
  stored["learn"].erase("actor_structure");
  stored["learn"]["learner"].erase("sde_period");
  stored["learn"]["retest"].erase("s");
  EXPECT_EQ(json_difference(stored, defaults, "", &defaults), "");
  // without the defaults, or with a value other than the default, it is a difference
  EXPECT_EQ(json_difference(stored, defaults),
            "learn.actor_structure: stored (absent), given \"full\"");
  const nlohmann::json other =
      ExperimentConfig::parse(R"({"learn": {"learner": {"sde_period": 20}}})", "x.json").to_json();
  EXPECT_EQ(json_difference(stored, other, "", &defaults).rfind("learn.learner.sde_period: ", 0),
            0u);
  // a key the given config lacks is still a difference
  EXPECT_NE(json_difference(defaults, stored, "", &defaults), "");
}
