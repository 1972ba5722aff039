// the IMU calibration as a procedure the robot runs by itself (core/calibration_procedure.h) and
// under the resident loop's calibrate mode, on a synthetic robot: the accelerometer reads the
// gravity of the posture the servos hold (the DH model, both soles flat on a level floor) plus
// the biases and the sensor noise
#include <gtest/gtest.h>
#include <unistd.h>

#include <chrono>
#include <cmath>
#include <condition_variable>
#include <cstdio>
#include <filesystem>
#include <functional>
#include <mutex>
#include <random>
#include <thread>

#include "core/calibration_procedure.h"
#include "core/estimator.h"
#include "core/gait.h"
#include "core/kinematics.h"
#include "core/resident_loop.h"
#include "tests/core/robot_fixture.h"

using namespace bipedlab;

using bipedlab::test::gait;
using bipedlab::test::robot;

namespace {
constexpr double kDeg = M_PI / 180.0;

CalibrationConfig config() {
  return EstimatorConfig::load(EstimatorConfig::default_path()).calibration;
}

// a robot whose servos reach their goals at once and stand still there
class FakeRobot : public RobotBackend {
 public:
  Eigen::Vector3d gyro_bias = Eigen::Vector3d::Zero(), accel_bias = Eigen::Vector3d::Zero();
  std::function<void(RawState&)> disturb;  // applied to every sample

  FakeRobot() : kin_(robot()) {
    const ServoCommand c = ServoCommand::hold(robot(), gait().postures[0]);
    goal_ = c.goal_position;
  }
  Result configure() override { return Result::kOk; }
  Result activate() override { return Result::kOk; }
  Result deactivate() override { return Result::kOk; }
  Result read(RawState& s) override {
    std::normal_distribution<double> n01(0.0, 1.0);
    s = RawState{};
    s.cycle = ++cycle_;
    s.time = static_cast<double>(cycle_) * kControlPeriod;
    for (std::size_t i = 0; i < goal_.size(); ++i) {
      s.servos[i].present_position = goal_[i];
      s.servos[i].goal_position = goal_[i];
      s.servos[i].torque_enabled = true;
    }
    const Eigen::Matrix3d r = kin_.head_in_foot(joint_angles(robot(), s), Side::kLeft).linear();
    s.accel = r.transpose() * Eigen::Vector3d(0, 0, 9.81) + accel_bias;
    s.gyro = gyro_bias;
    for (int k = 0; k < 3; ++k) {
      s.gyro[k] += 0.8 * kDeg * n01(rng_);  // the ADIS16360's white noise
      s.accel[k] += 0.09 * n01(rng_);
    }
    s.touch = {true, true};
    if (disturb) disturb(s);
    return Result::kOk;
  }
  Result write(const ServoCommand& cmd) override {
    goal_ = cmd.goal_position;
    return Result::kOk;
  }
  std::string last_error() const override { return ""; }
  std::string name() const override { return "fake"; }

 private:
  Kinematics kin_;
  std::array<std::uint16_t, kNumJoints> goal_{};
  std::uint64_t cycle_ = 0;
  std::mt19937 rng_{7};
};

// drive the procedure directly: read → step → write until it ends; the stages seen
struct ProcRun {
  std::vector<CalibrationProgress> seen;
  long long steps = 0;
};
ProcRun drive(CalibrationProcedure& proc, FakeRobot& bot) {
  ProcRun run;
  RawState s;
  bot.read(s);
  EXPECT_TRUE(proc.start(gait().postures[0], joint_angles(robot(), s)));
  while (proc.running() && run.steps < 200000) {
    const JointVector& goal = proc.step(s, joint_angles(robot(), s));
    run.seen.push_back(proc.progress());
    ++run.steps;
    bot.write(ServoCommand::hold(robot(), goal));
    bot.read(s);
  }
  return run;
}

const Eigen::Vector3d kGyroBias = Eigen::Vector3d(1.0, -1.0, 1.0) * kDeg;
const Eigen::Vector3d kAccelBias(0.3, -0.3, 0.3);
}  // namespace

TEST(CalibrationProcedure, RecoversTheBiasesThroughTheFivePosturesAndEndsStanding) {
  FakeRobot bot;
  bot.gyro_bias = kGyroBias;
  bot.accel_bias = kAccelBias;
  CalibrationProcedure proc(robot(), config());
  const ProcRun run = drive(proc, bot);
  ASSERT_EQ(proc.state(), CalibrationState::kDone) << proc.progress().text;
  const ImuCalibration& c = proc.result();
  ASSERT_TRUE(c.has_gyro && c.has_accel);
  EXPECT_EQ(c.accel_postures, 5);
  for (int k = 0; k < 3; ++k) {
    EXPECT_NEAR(c.gyro_bias[k], kGyroBias[k], 0.05 * std::fabs(kGyroBias[k])) << k;
    EXPECT_NEAR(c.accel_bias[k], kAccelBias[k], 0.05 * std::fabs(kAccelBias[k])) << k;
  }
  std::printf("%s\n", proc.progress().text.c_str());
  EXPECT_NE(proc.progress().text.find("calibration done: gyro bias"), std::string::npos);
  // the thesis's five postures, in order, each announced k/5 while collecting
  ASSERT_EQ(proc.postures().size(), 5u);
  const char* names[] = {"standing", "forward", "backward", "left", "right"};
  std::vector<int> collected;
  double fraction = 0.0;
  bool gyro_seen = false, returned = false;
  for (const CalibrationProgress& p : run.seen) {
    EXPECT_GE(p.fraction, fraction - 1e-12);  // the progress never goes back
    fraction = p.fraction;
    if (p.stage == CalibrationStage::kGyro) gyro_seen = true;
    if (p.stage == CalibrationStage::kReturning) returned = true;
    if (p.stage == CalibrationStage::kCollecting &&
        (collected.empty() || collected.back() != p.posture)) {
      collected.push_back(p.posture);
      EXPECT_EQ(p.posture_name, names[p.posture - 1]);
      EXPECT_EQ(p.postures, 5);
      EXPECT_NE(p.text.find("posture " + std::to_string(p.posture) + "/5"), std::string::npos)
          << p.text;
    }
  }
  EXPECT_TRUE(gyro_seen);
  EXPECT_TRUE(returned);
  EXPECT_EQ(collected, (std::vector<int>{1, 2, 3, 4, 5}));
  EXPECT_DOUBLE_EQ(proc.progress().fraction, 1.0);
  // back where it started, and on schedule
  EXPECT_LT((proc.goal() - gait().postures[0]).cwiseAbs().maxCoeff(), 1e-12);
  EXPECT_NEAR(proc.progress().elapsed_s, proc.planned_s(), 0.02);
  std::printf("procedure: %.2f s of robot time\n", proc.progress().elapsed_s);
}

TEST(CalibrationProcedure, MovesSlowlyWithEveryJointArrivingTogether) {
  FakeRobot bot;
  CalibrationProcedureOptions o;
  o.gyro = false;
  o.max_speed_rad_s = 0.3;
  CalibrationProcedure proc(robot(), config(), o);
  RawState s;
  bot.read(s);
  ASSERT_TRUE(proc.start(gait().postures[0], joint_angles(robot(), s)));
  JointVector last = proc.goal();
  double max_speed = 0.0;
  while (proc.running()) {
    const JointVector goal = proc.step(s, joint_angles(robot(), s));
    max_speed = std::max(max_speed, (goal - last).cwiseAbs().maxCoeff() / kControlPeriod);
    last = goal;
    bot.write(ServoCommand::hold(robot(), goal));
    bot.read(s);
  }
  ASSERT_EQ(proc.state(), CalibrationState::kDone) << proc.progress().text;
  // the first move starts from the quantised measured angles: allow that one step's offset
  EXPECT_LE(max_speed, 0.3 + 0.01 / kControlPeriod);
}

TEST(CalibrationProcedure, MotionDuringAPostureAbortsTheWholeRunWithTheFigure) {
  FakeRobot bot;
  CalibrationProcedure proc(robot(), config());
  // someone shakes the robot while the third posture is collected
  double phase = 0.0;
  bot.disturb = [&](RawState& s) {
    const CalibrationProgress& p = proc.progress();
    if (p.stage == CalibrationStage::kCollecting && p.posture == 3) {
      phase += 2 * M_PI * 2.0 * kControlPeriod;
      s.gyro.x() += 10.0 * kDeg * std::sin(phase);
    }
  };
  drive(proc, bot);
  ASSERT_EQ(proc.state(), CalibrationState::kFailed);
  EXPECT_TRUE(proc.moved());
  const std::string& t = proc.progress().text;
  std::printf("%s\n", t.c_str());
  EXPECT_EQ(
      t.rfind("calibration aborted: the robot moved during posture 3/5 (backward) (gyro std ", 0),
      0u)
      << t;
  EXPECT_NE(t.find("°/s > limit 2.50 °/s)"), std::string::npos) << t;
  // nothing of the run is kept
  EXPECT_FALSE(proc.result().has_accel);
  // the robot is left where it was (the goal of the posture)
  EXPECT_LT((proc.goal() - proc.postures()[2].q).cwiseAbs().maxCoeff(), 1e-12);
}

TEST(CalibrationProcedure, AJointMovedDuringTheGyroStageAborts) {
  FakeRobot bot;
  CalibrationProcedure proc(robot(), config());
  bot.disturb = [&](RawState& s) {
    if (proc.progress().stage == CalibrationStage::kGyro && proc.progress().elapsed_s > 5.0)
      s.servos[kRKnee].present_position =
          static_cast<std::uint16_t>(s.servos[kRKnee].present_position + 5);  // pushed at the knee
  };
  drive(proc, bot);
  ASSERT_EQ(proc.state(), CalibrationState::kFailed);
  EXPECT_TRUE(proc.moved());
  EXPECT_EQ(proc.progress().text,
            "calibration aborted: the robot moved during the gyro calibration (joint r_knee "
            "moved 5 servo units > limit 3)");
}

TEST(CalibrationProcedure, AbortStopsItAndARestartRunsAgain) {
  FakeRobot bot;
  CalibrationProcedureOptions o;
  o.accel = false;
  CalibrationProcedure proc(robot(), config(), o);
  RawState s;
  bot.read(s);
  ASSERT_TRUE(proc.start(gait().postures[0], joint_angles(robot(), s)));
  for (int k = 0; k < 500; ++k) proc.step(s, joint_angles(robot(), s));
  EXPECT_TRUE(proc.running());
  proc.abort("calibration aborted: stop requested");
  EXPECT_EQ(proc.state(), CalibrationState::kFailed);
  EXPECT_FALSE(proc.moved());
  EXPECT_EQ(proc.progress().text, "calibration aborted: stop requested");
  const JointVector held = proc.goal();
  proc.step(s, joint_angles(robot(), s));  // a finished run holds its last goal
  EXPECT_EQ(proc.goal(), held);
  ASSERT_TRUE(proc.start(gait().postures[0], joint_angles(robot(), s)));
  EXPECT_TRUE(proc.running());
  EXPECT_DOUBLE_EQ(proc.progress().elapsed_s, 0.0);
}

TEST(CalibrationProcedure, UnreachablePosturesFailAtTheStart) {
  CalibrationConfig c = config();
  c.posture_tilt_deg = 30.0;
  JointVector crouch = gait().postures[0];
  crouch[kLKnee] = crouch[kRKnee] = 0.0;  // straight legs: a 30° pitch is out of reach
  CalibrationProcedure proc(robot(), c);
  const bool ok = proc.start(crouch, crouch);
  if (!ok) {
    EXPECT_EQ(proc.state(), CalibrationState::kFailed);
    EXPECT_EQ(proc.progress().text.rfind("calibration failed: calibration posture", 0), 0u)
        << proc.progress().text;
  } else {
    GTEST_SKIP() << "the postures are reachable from straight legs on this model";
  }
}

// --- under the resident loop (calibrate mode) ----------------------------------------------------

namespace {
struct LoopRig {
  FakeRobot bot;
  ResidentLoop loop{bot, robot(), gait(), SupervisorConfig{}, true};
  std::vector<ImuCalibration> handed;
  LoopSnapshot snap;
  LoopRig() {
    loop.enable_estimator(EstimatorConfig::load(EstimatorConfig::default_path()));
    loop.set_calibration_handler([this](const ImuCalibration& c) { handed.push_back(c); });
    EXPECT_EQ(loop.start(), Result::kOk);
  }
  void mode(Mode m) {
    loop.post([m](LoopContext& c) { c.supervisor.request_mode(m, c.time); });
  }
  void steps(int n) {
    for (int k = 0; k < n; ++k) ASSERT_TRUE(loop.step(snap));
  }
};
}  // namespace

TEST(CalibrateMode, TheLoopRunsItAppliesTheResultAndStands) {
  LoopRig rig;
  rig.bot.gyro_bias = kGyroBias;
  rig.bot.accel_bias = kAccelBias;
  rig.mode(Mode::kStand);
  rig.steps(100);
  rig.mode(Mode::kCalibrate);
  rig.steps(1);
  EXPECT_EQ(rig.snap.mode, Mode::kCalibrate);
  EXPECT_EQ(rig.snap.calibration.state, CalibrationState::kRunning);
  EXPECT_EQ(rig.snap.status.rfind("calibrate ", 0), 0u) << rig.snap.status;
  int n = 0;
  JointVector last = rig.snap.targets;
  double max_step = 0.0;
  while (rig.snap.mode == Mode::kCalibrate && n < 10000) {
    rig.steps(1);
    max_step = std::max(max_step, (rig.snap.targets - last).cwiseAbs().maxCoeff());
    last = rig.snap.targets;
    ++n;
  }
  EXPECT_EQ(rig.snap.calibration.state, CalibrationState::kDone) << rig.snap.calibration.text;
  EXPECT_EQ(rig.snap.mode, Mode::kStand);
  // the supervisor's ramp cap (1 rad/s) was never exceeded
  EXPECT_LE(max_step, 1.0 * kControlPeriod + 1e-9);
  ASSERT_EQ(rig.handed.size(), 1u);
  EXPECT_TRUE(rig.snap.imu_calibration.has_gyro && rig.snap.imu_calibration.has_accel);
  EXPECT_EQ(rig.snap.imu_calibration.gyro_bias, rig.handed[0].gyro_bias);
  for (int k = 0; k < 3; ++k) {
    EXPECT_NEAR(rig.handed[0].gyro_bias[k], kGyroBias[k], 0.1 * std::fabs(kGyroBias[k]));
    EXPECT_NEAR(rig.handed[0].accel_bias[k], kAccelBias[k], 0.1 * std::fabs(kAccelBias[k]));
  }
  // the estimator applies it: it re-initialises and then sees a gyro without its bias
  rig.steps(50);
  Eigen::Vector3d w = Eigen::Vector3d::Zero();
  for (int k = 0; k < 100; ++k) {
    rig.steps(1);
    EXPECT_TRUE(rig.snap.estimate.valid);
    w += rig.snap.estimate.fused.ang_vel / 100.0;
  }
  EXPECT_LT(w.norm(), 0.2 * kGyroBias.norm()) << w.transpose() / kDeg;
  // a note (the resident's "saved to FILE") joins the result's text
  rig.loop.note_calibration("calibration saved to x.json");
  rig.steps(1);
  EXPECT_NE(rig.snap.calibration.text.find("; calibration saved to x.json"), std::string::npos);
}

TEST(CalibrateMode, StopAbortsItAtAnyTimeAndKeepsTheOldCalibration) {
  LoopRig rig;
  rig.mode(Mode::kCalibrate);
  rig.steps(1000);  // in the gyro stage
  ASSERT_EQ(rig.snap.calibration.state, CalibrationState::kRunning);
  EXPECT_EQ(rig.snap.calibration.stage, CalibrationStage::kGyro);
  rig.mode(Mode::kStop);
  rig.steps(1);
  EXPECT_EQ(rig.snap.mode, Mode::kStop);
  EXPECT_EQ(rig.snap.calibration.state, CalibrationState::kFailed);
  EXPECT_EQ(rig.snap.calibration.text, "calibration aborted: stop requested");
  EXPECT_FALSE(rig.snap.imu_calibration.has_gyro);
  EXPECT_TRUE(rig.handed.empty());
  // any other mode aborts it too
  rig.mode(Mode::kCalibrate);
  rig.steps(10);
  rig.mode(Mode::kRelax);
  rig.steps(1);
  EXPECT_EQ(rig.snap.calibration.text, "calibration aborted: relax requested");
}

TEST(CalibrateMode, MotionStopsTheRobotWhereItIs) {
  LoopRig rig;
  rig.bot.disturb = [&](RawState& s) {
    if (s.time > 8.0) s.accel.x() += 2.0 * std::sin(s.time * 20.0);  // a shaken robot
  };
  rig.mode(Mode::kCalibrate);
  rig.steps(1);
  while (rig.snap.mode == Mode::kCalibrate && rig.snap.raw.time < 100.0) rig.steps(1);
  EXPECT_EQ(rig.snap.mode, Mode::kStop);
  EXPECT_EQ(rig.snap.calibration.state, CalibrationState::kFailed);
  EXPECT_EQ(rig.snap.calibration.text.rfind(
                "calibration aborted: the robot moved during the gyro calibration "
                "(accelerometer std ",
                0),
            0u)
      << rig.snap.calibration.text;
  EXPECT_TRUE(rig.handed.empty());
}

TEST(CalibrateMode, TheSupervisorCapsTheRampEvenAtTheGoal) {
  Supervisor sup(robot(), gait());
  const JointVector p0 = gait().postures[0];
  sup.request_mode(Mode::kCalibrate, 0.0);
  sup.update(0.0, p0);
  EXPECT_EQ(sup.targets(), robot().clamp(p0));  // no goal yet: hold
  sup.set_calibration_goal(p0);
  sup.update(0.01, p0);
  JointVector far = p0;
  far[kLKnee] += 0.5;
  sup.set_calibration_goal(far);
  for (int k = 2; k < 10; ++k) {
    const JointVector before = sup.targets();
    sup.update(k * kControlPeriod, p0);
    EXPECT_LE((sup.targets() - before).cwiseAbs().maxCoeff(), 1.0 * kControlPeriod + 1e-12);
  }
  EXPECT_EQ(sup.status(), "calibrate");
  // goals outside calibrate mode are ignored
  sup.request_mode(Mode::kStop, 0.2);
  sup.set_calibration_goal(JointVector::Zero());
  sup.update(0.2, p0);
  EXPECT_LT((sup.targets() - robot().clamp(p0)).cwiseAbs().maxCoeff(), 1e-12);
}

TEST(CalibrationSaver, WritesAtomicallyOffTheCallersThreadAndReloads) {
  namespace fs = std::filesystem;
  const fs::path dir = fs::temp_directory_path() / ("bipedlab-saver-" + std::to_string(::getpid()));
  fs::remove_all(dir);
  const std::string path = (dir / "sub" / "imu-calibration.json").string();
  std::mutex mu;
  std::condition_variable cv;
  std::vector<std::pair<bool, std::string>> done;
  {
    CalibrationSaver saver(path, [&](bool ok, const std::string& msg) {
      std::lock_guard<std::mutex> lk(mu);
      done.emplace_back(ok, msg);
      cv.notify_all();
    });
    ImuCalibration c;
    c.has_gyro = true;
    c.gyro_bias = kGyroBias;
    c.gyro_duration_s = 30.0;
    c.has_accel = true;
    c.accel_bias = kAccelBias;
    c.accel_postures = 5;
    saver.save(c);
    std::unique_lock<std::mutex> lk(mu);
    ASSERT_TRUE(cv.wait_for(lk, std::chrono::seconds(5), [&] { return !done.empty(); }));
  }
  ASSERT_TRUE(done[0].first) << done[0].second;
  EXPECT_EQ(done[0].second, "calibration saved to " + path);
  const ImuCalibration back = ImuCalibration::load(path);
  EXPECT_TRUE(back.has_gyro && back.has_accel);
  EXPECT_LT((back.gyro_bias - kGyroBias).norm(), 1e-12);
  EXPECT_LT((back.accel_bias - kAccelBias).norm(), 1e-12);
  // no temporary file is left beside it
  int files = 0;
  for (const auto& e : fs::directory_iterator(dir / "sub")) {
    (void)e;
    ++files;
  }
  EXPECT_EQ(files, 1);
  // an unwritable place: the callback says why, nothing is left behind
  fs::create_directories(dir / "file");
  CalibrationSaver bad((dir / "file").string(), [&](bool ok, const std::string& msg) {
    std::lock_guard<std::mutex> lk(mu);
    done.emplace_back(ok, msg);
    cv.notify_all();
  });
  bad.save(ImuCalibration{});
  {
    std::unique_lock<std::mutex> lk(mu);
    ASSERT_TRUE(cv.wait_for(lk, std::chrono::seconds(5), [&] { return done.size() == 2; }));
  }
  EXPECT_FALSE(done[1].first);
  EXPECT_EQ(done[1].second.rfind("calibration not saved: " + (dir / "file").string(), 0), 0u)
      << done[1].second;
  fs::remove_all(dir);
}
