// identify (jobs/identify.h, docs/identify.md) on the simulator: the routine recorded on a robot
// whose sim.json the test changed (hidden from the fit) is identified back within stated
// tolerances; a parameter the routine does not excite is reported as poorly determined; logs
// unfit for identification are refused naming why
#include <gtest/gtest.h>
#include <unistd.h>

#include <cmath>
#include <cstdio>
#include <filesystem>

#include "core/cli.h"
#include "jobs/identify.h"
#include "jobs/open_robot.h"
#include "jobs/recording_link.h"
#include "sim/gait_run.h"

using namespace bipedlab;

namespace {

struct Recorded {
  RobotDescription robot = RobotDescription::load(RobotDescription::default_path());
  Routine routine = Routine::load(Routine::default_path(), robot);
  std::string path;
};

// records the routine on an embedded lockstep robot with the hidden overlay; `held` is a body
// held in place throughout (a robot whose arm is blocked); `hash` overrides the log's robot hash
Recorded record(const std::string& name, const nlohmann::json& hidden, std::uint64_t seed,
                const std::string& held = "", const std::string& hash = "",
                bool with_routine = true) {
  Recorded r;
  r.path =
      (std::filesystem::temp_directory_path() / (name + "-" + std::to_string(::getpid()) + ".blog"))
          .string();
  RobotSpec spec;
  spec.key = private_key();
  spec.seed = seed;
  spec.sim_overlay = hidden;
  RobotHandle h = open_robot(spec);
  rec::SessionInfo si = rec::SessionInfo::for_robot(r.robot, "test_identify");
  if (!hash.empty()) si.robot_hash = hash;
  if (with_routine) si.meta = {{"identify_routine", routine_meta(r.routine)}};
  rec::SessionRecorder recorder(r.path, si);
  RecordingLink link(std::move(h.link), recorder);
  std::string why;
  if (!held.empty()) {
    EXPECT_TRUE(link.hold(held, 100.0, &why)) << why;
  }
  const Gait gait = Gait::load(Gait::default_path(), r.robot);
  EXPECT_TRUE(run_routine(link, recorder, r.routine, gait, {}, &why)) << why;
  EXPECT_TRUE(recorder.close());
  return r;
}

std::string refusal(const Recorded& r) {
  try {
    read_identify_log(r.path, r.robot, r.routine);
  } catch (const UsageError& e) {
    return e.what();
  }
  return "";
}

// the initial gait's speed over 30 s on a simulated robot with this overlay (seed 5)
double gait_speed(const Recorded& r, const nlohmann::json& overlay) {
  const auto model = sim::RobotModel::load(sim::RobotModel::default_path(), r.robot);
  sim::SimBackend sim(r.robot, model, sim::SimConfig::load(sim::SimConfig::default_path(), overlay),
                      5, sim::Clock::kLockstep);
  EXPECT_EQ(sim.configure(), Result::kOk);
  const sim::GaitRunResult g =
      sim::run_gait(sim, r.robot, Gait::load(Gait::default_path(), r.robot), 30.0, 5);
  EXPECT_EQ(g.falls, 0);
  return g.speed_cm_s;
}

// a copy of a routine log without every n-th frame (a stream that dropped them)
std::string drop_frames(const Recorded& r, int every) {
  const std::string out = r.path + ".dropped.blog";
  rec::LogReader in(r.path);
  rec::SessionInfo si = rec::SessionInfo::for_robot(r.robot, "test_identify");
  si.meta = {{"identify_routine", routine_meta(r.routine)}};
  rec::SessionRecorder copy(out, si);
  rec::LogRecord rec;
  wire::StateFrame f;
  int k = 0;
  while (in.next(rec)) {
    if (rec.kind() == rec::RecordType::kNote)
      copy.note(nlohmann::json::parse(rec.payload)["text"].get<std::string>());
    if (rec.kind() == rec::RecordType::kState && f.ParseFromString(rec.payload) && ++k % every)
      copy.state(f);
  }
  EXPECT_TRUE(copy.close());
  return out;
}

// identify's fit of these parameters to the recorded routine, from the nominal sim.json, with
// at most this many simulations
IdentifyResult fit(const Recorded& r, const std::string& params, int evaluations) {
  const IdentifyLog log = read_identify_log(r.path, r.robot, r.routine);
  IdentifyOptions o;
  o.params = parse_ident_params(params);
  o.max_evaluations = evaluations;
  const auto model = sim::RobotModel::load(sim::RobotModel::default_path(), r.robot);
  return identify(log, sim::SimConfig::load(sim::SimConfig::default_path()), r.robot, model, o);
}

const FittedParam& param(const IdentifyResult& r, const std::string& name) {
  for (const FittedParam& p : r.params)
    if (name == p.param.name) return p;
  throw std::runtime_error("no " + name);
}

}  // namespace

TEST(IdentifyLog, RefusesLogsUnfitForIdentification) {
  const Recorded other = record("other-robot", nlohmann::json::object(), 1, "", "0123456789abcdef");
  EXPECT_NE(refusal(other).find("recorded with robot description 0123456789abcdef"),
            std::string::npos)
      << refusal(other);
  const Recorded plain = record("no-routine", nlohmann::json::object(), 1, "", "", false);
  EXPECT_NE(refusal(plain).find("no identification routine"), std::string::npos) << refusal(plain);
  // the left forearm held: the arm cannot follow its steps
  const Recorded held = record("held-arm", nlohmann::json::object(), 1, "l_forearm");
  EXPECT_NE(refusal(held).find("segment arm-steps lacks its excitation"), std::string::npos)
      << refusal(held);
  const Recorded ok = record("fine", nlohmann::json::object(), 1);
  EXPECT_EQ(refusal(ok), "");
  for (const auto* r : {&other, &plain, &held, &ok}) std::remove(r->path.c_str());
}

TEST(IdentifyReplay, ALogWithDroppedFramesIsReplayedOnItsOwnClock) {
  // every 25th frame missing: the replay steps through their ticks, so the residuals stay
  // those of the whole log (a replay one tick behind after each gap would drift away)
  const Recorded r = record("dropped", nlohmann::json::object(), 1);
  Recorded d = r;
  d.path = drop_frames(r, 25);
  const auto model = sim::RobotModel::load(sim::RobotModel::default_path(), r.robot);
  const sim::SimConfig cfg =
      model_config(sim::SimConfig::load(sim::SimConfig::default_path()), 12.0);
  std::array<double, kSignals> rms{};
  std::size_t whole = 0;
  for (const Recorded* x : std::array<const Recorded*, 2>{&r, &d}) {
    const IdentifyLog log = read_identify_log(x->path, x->robot, x->routine);
    const SimRun run = replay_commands(log, cfg, x->robot, model);
    ASSERT_EQ(run.error, "");
    ASSERT_EQ(run.frames.size(), log.frames.size());
    const Residuals res = residuals(log, run.frames, x->robot, 10);
    if (x == &r) {
      rms = res.rms;
      whole = log.frames.size();
    } else {
      EXPECT_NEAR(static_cast<double>(log.frames.size()), static_cast<double>(whole) * 24.0 / 25.0,
                  1.0);
      EXPECT_LT(res.rms[kPosition], 1.1 * rms[kPosition]);
      EXPECT_LT(res.rms[kLoad], 1.1 * rms[kLoad]);
    }
  }
  std::remove(r.path.c_str());
  std::remove(d.path.c_str());
}

TEST(Identify, AParameterTheRoutineDoesNotExciteIsPoorlyDetermined) {
  // no servo saturates for a second in the routine: the overload time moves no residual
  const Recorded r = record("unexcited", {{"servo", {{"overload_time_s", 2.0}}}}, 3);
  const IdentifyResult res = fit(r, "overload_time_s", 12);
  EXPECT_FALSE(param(res, "overload_time_s").determined);
  EXPECT_FALSE(std::isfinite(param(res, "overload_time_s").halfwidth));
  std::remove(r.path.c_str());
}

// the recovery table of one hidden robot (seed 2: its servos' own ±3 % strengths, IMU biases and
// noise are not modelled by the fit)
TEST(Identify, RecoversAHiddenRobotsServoAndContactParameters) {
  const nlohmann::json hidden = {
      {"servo", {{"strength_scale", 0.85}, {"compliance_slope", 40}, {"speed_lag_s", 0.08}}},
      {"physics", {{"friction_scale", 0.8}, {"mass_scale", 1.1}}}};
  const Recorded r = record("hidden", hidden, 2);
  const IdentifyResult res =
      fit(r, "strength_scale,compliance_slope,friction_scale,mass_scale,speed_lag_s", 240);
  const auto rel = [&](const char* n, double truth) {
    return std::fabs(param(res, n).fitted - truth) / truth;
  };
  EXPECT_LT(rel("strength_scale", 0.85), 0.05);
  EXPECT_LT(rel("mass_scale", 1.1), 0.05);
  EXPECT_LT(rel("friction_scale", 0.8), 0.10);
  EXPECT_NEAR(param(res, "compliance_slope").fitted, 40, 2);
  EXPECT_NEAR(param(res, "speed_lag_s").fitted, 0.08, 1e-9);
  for (const FittedParam& p : res.params) EXPECT_TRUE(p.determined) << p.param.name;
  // the residuals drop to about the sensors' own level: position quantisation (0.29° units),
  // the gyro's noise and bias drift (0.8 °/s white)
  EXPECT_LT(res.after.rms[kPosition], 0.2);
  EXPECT_LT(res.after.rms[kPosition], 0.3 * res.before.rms[kPosition]);
  EXPECT_LT(res.after.rms[kGyro], 1.5);
  EXPECT_LT(res.after.rms[kLoad], 0.5 * res.before.rms[kLoad]);
  EXPECT_LT(res.after.cost, res.before.cost);
  // the gait walks on the identified robot as on the hidden one (within 10 %), where the
  // nominal sim.json is off by more than that
  const double hidden_v = gait_speed(r, hidden), fitted_v = gait_speed(r, res.overlay),
               nominal_v = gait_speed(r, nlohmann::json::object());
  EXPECT_LT(std::fabs(fitted_v - hidden_v) / hidden_v, 0.10) << fitted_v << " vs " << hidden_v;
  EXPECT_GT(std::fabs(nominal_v - hidden_v) / hidden_v, 0.10) << nominal_v << " vs " << hidden_v;
  std::remove(r.path.c_str());
}

// the gears' losses of a hidden robot (seed 3): its joints' viscous damping and dry friction,
// the rest of its sim.json nominal
TEST(Identify, RecoversAHiddenRobotsJointDampingAndFriction) {
  const nlohmann::json hidden = {
      {"physics", {{"joint_damping_scale", 0.6}, {"joint_friction_scale", 1.7}}}};
  const Recorded r = record("gears", hidden, 3);
  const IdentifyResult res = fit(r, "joint_damping_scale,joint_friction_scale", 120);
  EXPECT_NEAR(param(res, "joint_damping_scale").fitted, 0.6, 0.6 * 0.15);
  EXPECT_NEAR(param(res, "joint_friction_scale").fitted, 1.7, 1.7 * 0.15);
  for (const FittedParam& p : res.params) EXPECT_TRUE(p.determined) << p.param.name;
  EXPECT_LT(res.after.rms[kSpeed], 0.6 * res.before.rms[kSpeed]);
  EXPECT_EQ(res.overlay["physics"]["joint_damping_scale"].get<double>(),
            param(res, "joint_damping_scale").fitted);
  std::remove(r.path.c_str());
}
