// the simulated robot at its interfaces: the AX-12+ servo model, the IMU, touch sensors,
// determinism, faults, falls and divergence
#include <gtest/gtest.h>

#include <chrono>
#include <cmath>
#include <cstring>
#include <fstream>
#include <functional>
#include <numeric>

#include "core/ax12.h"
#include "core/config.h"
#include "core/gait.h"
#include "sim/gait_run.h"
#include "sim/sim_backend.h"

using namespace bipedlab;
using namespace bipedlab::sim;

namespace {
constexpr double kDeg = M_PI / 180.0;

const RobotDescription& robot() {
  static RobotDescription r = RobotDescription::load(RobotDescription::default_path());
  return r;
}
std::shared_ptr<const RobotModel> model() {
  static auto m = RobotModel::load(RobotModel::default_path(), robot());
  return m;
}
SimConfig config() { return SimConfig::load(SimConfig::default_path()); }

// a configured, active backend standing in the zero posture
std::unique_ptr<SimBackend> make(std::uint64_t seed = 1, SimConfig cfg = config()) {
  auto b = std::make_unique<SimBackend>(robot(), model(), cfg, seed, Clock::kLockstep);
  EXPECT_EQ(b->configure(), Result::kOk);
  EXPECT_EQ(b->activate(), Result::kOk);
  return b;
}

// step with a command; fails the test on a non-OK result
RawState step(SimBackend& b, const ServoCommand& c) {
  RawState s;
  EXPECT_EQ(b.write(c), Result::kOk) << b.last_error();
  EXPECT_EQ(b.read(s), Result::kOk) << b.last_error();
  return s;
}
}  // namespace

TEST(SimServo, ThirtyDegreeStepTakesWhatA59RpmServoNeeds) {
  // torso held in the air; the elbow (light link) steps by 30°
  auto b = make();
  b->hold_body("torso", 1e9);
  ServoCommand c = ServoCommand::hold(robot(), JointVector::Zero());
  for (int k = 0; k < 50; ++k) step(*b, c);
  const double q0 = b->ground_truth().q[kLElbow];
  JointVector goal = JointVector::Zero();
  goal[kLElbow] = 30 * kDeg;
  c = ServoCommand::hold(robot(), goal);
  const double target = robot().joint(kLElbow).angle_from_position(c.goal_position[kLElbow]);
  const double t0 = b->sim_time();
  double reached = -1;
  for (int k = 0; k < 100 && reached < 0; ++k) {
    step(*b, c);
    // "reached": within the compliance slope's last 10 % of the step (3°)
    if (b->ground_truth().q[kLElbow] > target - 3 * kDeg) reached = b->sim_time() - t0;
  }
  const double ideal = (target - q0) / (59.0 * 2 * M_PI / 60.0);  // 30° at 59 rpm ≈ 85 ms
  RecordProperty("step_time_s", std::to_string(reached));
  ASSERT_GT(reached, 0);
  EXPECT_GT(reached, 0.75 * ideal) << "faster than a 59 rpm servo";
  EXPECT_LT(reached, 1.25 * ideal) << "slower than a 59 rpm servo";
  // and it settles onto the goal register's angle within the compliance margin + a unit
  for (int k = 0; k < 50; ++k) step(*b, c);
  EXPECT_NEAR(b->ground_truth().q[kLElbow], target, 3 * ax12::kDegPerPositionUnit * kDeg);
}

TEST(SimServo, NoLoadSpeedIs59RpmAndTheMovingSpeedRegisterCapsIt) {
  auto b = make();
  b->hold_body("torso", 1e9);
  JointVector goal = JointVector::Zero();
  goal[kLShoulderPitch] = -100 * kDeg;
  ServoCommand c = ServoCommand::hold(robot(), goal);
  double peak = 0;
  for (int k = 0; k < 40; ++k) {
    step(*b, c);
    peak = std::max(peak, std::fabs(b->ground_truth().qdot[kLShoulderPitch]));
  }
  const double no_load = 59.0 * 2 * M_PI / 60.0;
  EXPECT_LT(peak, no_load * 1.02);
  EXPECT_GT(peak, no_load * 0.7);
  // moving speed 100 units = 11.1 rpm
  auto b2 = make();
  b2->hold_body("torso", 1e9);
  c.moving_speed[kLShoulderPitch] = 100;
  double peak2 = 0;
  for (int k = 0; k < 100; ++k) {
    step(*b2, c);
    peak2 = std::max(peak2, std::fabs(b2->ground_truth().qdot[kLShoulderPitch]));
  }
  EXPECT_NEAR(peak2, 100 * 0.111 * 2 * M_PI / 60.0, 0.25 * 100 * 0.111 * 2 * M_PI / 60.0);
}

TEST(SimServo, TorqueNeverExceedsTheCapOfTheTorqueLimitRegister) {
  auto b = make();
  Gait g = Gait::load(Gait::default_path(), robot());
  b->set_standing_posture(g.postures[0]);
  b->reset(3);
  for (int k = 0; k < 600; ++k) {
    ServoCommand c = ServoCommand::hold(robot(), g.at_time(k * 0.01));
    // half the torque limit on every servo, and an impossible goal on one knee
    c.torque_limit.fill(512);
    c.goal_position[kLKnee] = 1023;
    step(*b, c);
    for (int i = 0; i < kNumJoints; ++i)
      ASSERT_LE(std::fabs(b->joint_torque(i)), 1.5 * 512.0 / 1023.0 * 1.5 + 1e-9);
  }
  // with the full limit the cap is the stall torque (× this unit's strength, ≤ 1.5)
  ServoCommand full = ServoCommand::hold(robot(), g.postures[0]);
  for (int k = 0; k < 200; ++k) {
    step(*b, full);
    for (int i = 0; i < kNumJoints; ++i) ASSERT_LE(std::fabs(b->joint_torque(i)), 1.5 * 1.5);
  }
}

TEST(SimServo, GoalAndPresentPositionAreQuantised) {
  auto b = make();
  b->hold_body("torso", 1e9);
  ServoCommand c = ServoCommand::hold(robot(), JointVector::Zero());
  c.goal_position[kLElbow] = 600;  // 88 units = 25.8°
  RawState s;
  for (int k = 0; k < 100; ++k) s = step(*b, c);
  const Joint& j = robot().joint(kLElbow);
  // the joint settles at the register's angle (within the margin), and the present position is
  // the true angle rounded to a unit
  EXPECT_NEAR(b->ground_truth().q[kLElbow], j.angle_from_position(600),
              2 * ax12::kDegPerPositionUnit * kDeg);
  for (int i = 0; i < kNumJoints; ++i)
    EXPECT_EQ(s.servos[static_cast<std::size_t>(i)].present_position,
              robot().joint(i).position_from_angle(b->ground_truth().q[i]));
  EXPECT_EQ(s.servos[kLElbow].goal_position, 600);
}

TEST(SimServo, PresentSpeedLagsByAbout100Ms) {
  auto b = make();
  b->hold_body("torso", 1e9);
  std::vector<double> reported, truth;
  for (int k = 0; k < 400; ++k) {
    JointVector q = JointVector::Zero();
    q[kLElbow] = 40 * kDeg * std::sin(2 * M_PI * 0.8 * k * 0.01);
    RawState s = step(*b, ServoCommand::hold(robot(), q));
    reported.push_back(joint_velocities(robot(), s)[kLElbow]);
    truth.push_back(b->ground_truth().qdot[kLElbow]);
  }
  // the lag that best aligns the reported speed with the true speed
  int best = 0;
  double best_err = 1e18;
  for (int lag = 0; lag <= 30; ++lag) {
    double err = 0;
    for (std::size_t k = 100; k < reported.size(); ++k)
      err += std::pow(reported[k] - truth[k - static_cast<std::size_t>(lag)], 2);
    if (err < best_err) best_err = err, best = lag;
  }
  EXPECT_NEAR(best * 0.01, 0.1, 0.015);
}

TEST(SimServo, TorqueOffGivesNoTorque) {
  auto b = make();
  ServoCommand off = ServoCommand::relaxed();
  RawState s;
  for (int k = 0; k < 100; ++k) s = step(*b, off);
  for (int i = 0; i < kNumJoints; ++i) {
    EXPECT_EQ(b->joint_torque(i), 0.0);
    EXPECT_FALSE(s.servos[static_cast<std::size_t>(i)].torque_enabled);
  }
  // a relaxed robot collapses
  EXPECT_LT(b->ground_truth().base_pos.z(), 0.15);
}

TEST(SimServo, TemperatureRisesWithLoadAndTripsOverheating) {
  SimConfig cfg = config();
  cfg.overload_time_s = 1e3;  // isolate the thermal model
  auto b = make(1, cfg);
  b->hold_body("torso", 1e9);
  // drive the knee into its joint limit: stalled at full duty
  ServoCommand c = ServoCommand::hold(robot(), JointVector::Zero());
  c.goal_position[kLKnee] = 1023;
  RawState s = step(*b, c);
  const int t_start = s.servos[kLKnee].temperature;
  const int t_idle = s.servos[kLElbow].temperature;
  double trip = -1;
  for (int k = 0; k < 30000 && trip < 0; ++k) {
    s = step(*b, c);
    if (s.servos[kLKnee].error & ax12::kErrOverheating) trip = b->sim_time();
  }
  ASSERT_GT(trip, 0) << "never overheated";
  EXPECT_GE(s.servos[kLKnee].temperature, robot().temperature_limit());
  EXPECT_GT(s.servos[kLKnee].temperature, t_start + 30);
  EXPECT_LT(std::abs(s.servos[kLElbow].temperature - t_idle), 3);  // unloaded servo stays cool
  // shutdown: the torque limit drops to 0 and the servo stops driving
  step(*b, c);
  RawState after = step(*b, c);
  EXPECT_EQ(after.servos[kLKnee].torque_limit, 0);
  EXPECT_EQ(b->joint_torque(kLKnee), 0.0);
}

TEST(SimServo, OverloadShutsDownUntilTheTorqueLimitIsRewritten) {
  auto b = make();
  b->hold_body("torso", 1e9);
  ServoCommand c = ServoCommand::hold(robot(), JointVector::Zero());
  c.goal_position[kLKnee] = 1023;
  RawState s;
  // the knee reaches its limit after ~0.6 s, then stalls for overload_time_s (1 s); the error
  // bit shows while the condition lasts, which the shutdown ends
  bool overload = false;
  double when = -1;
  for (int k = 0; k < 250; ++k) {
    s = step(*b, c);
    if (!overload && (s.servos[kLKnee].error & ax12::kErrOverload)) when = b->sim_time();
    overload = overload || (s.servos[kLKnee].error & ax12::kErrOverload);
  }
  EXPECT_TRUE(overload);
  EXPECT_GT(when, 1.0);
  EXPECT_EQ(s.servos[kLKnee].torque_limit, 0);
  // rewriting the same limit every cycle does not recover it (the register is unchanged)...
  c.goal_position[kLKnee] = 700;
  for (int k = 0; k < 20; ++k) s = step(*b, c);
  EXPECT_EQ(s.servos[kLKnee].torque_limit, 0);
  // ...writing a new value does, once the condition is gone
  c.torque_limit[kLKnee] = 1000;
  for (int k = 0; k < 50; ++k) s = step(*b, c);
  EXPECT_EQ(s.servos[kLKnee].torque_limit, 1000);
  EXPECT_FALSE(s.servos[kLKnee].error & ax12::kErrOverload);
}

TEST(SimServo, InjectedFaults) {
  auto b = make();
  ServoCommand c = ServoCommand::hold(robot(), JointVector::Zero());
  b->inject_fault(kRKnee, {ServoFault::Kind::kErrorBits, ax12::kErrInputVoltage});
  RawState s = step(*b, c);
  EXPECT_EQ(s.servos[kRKnee].error, ax12::kErrInputVoltage);
  EXPECT_EQ(s.servos[kLKnee].error, 0);
  b->inject_fault(kRKnee, {ServoFault::Kind::kSilence, 0});
  RawState before = s;
  for (int k = 0; k < 5; ++k) s = step(*b, c);
  EXPECT_FALSE(s.servos[kRKnee].responding);
  EXPECT_EQ(s.servos[kRKnee].present_position, before.servos[kRKnee].present_position);
  EXPECT_TRUE(s.servos[kLKnee].responding);
  b->inject_fault(kRKnee, {ServoFault::Kind::kOverheat, 0});
  s = step(*b, c);
  EXPECT_TRUE(s.servos[kRKnee].error & ax12::kErrOverheating);
  EXPECT_TRUE(s.servos[kRKnee].responding);
}

TEST(SimServo, OutOfRangeWriteSetsTheRangeError) {
  auto b = make();
  ServoCommand c = ServoCommand::hold(robot(), JointVector::Zero());
  c.goal_position[kLElbow] = 5000;
  RawState s = step(*b, c);
  EXPECT_TRUE(s.servos[kLElbow].error & ax12::kErrRange);
  EXPECT_NE(s.servos[kLElbow].goal_position, 5000);
}

TEST(SimImu, AtRestTheMeanIsGravityPlusBiasAndTheNoiseAsConfigured) {
  SimConfig cfg = config();
  cfg.gyro_drift_deg_s_per_sqrt_s = 0;
  cfg.accel_drift_mg_per_sqrt_s = 0;
  auto b = make(4, cfg);
  const Eigen::Vector3d gb(0.02, -0.01, 0.03), ab(0.2, -0.3, 0.1);
  b->set_imu_bias(gb, ab);
  ServoCommand c = ServoCommand::hold(robot(), JointVector::Zero());
  for (int k = 0; k < 100; ++k) step(*b, c);  // settle
  const int n = 4000;
  Eigen::Vector3d sg = Eigen::Vector3d::Zero(), sa = Eigen::Vector3d::Zero();
  Eigen::Vector3d sg2 = Eigen::Vector3d::Zero(), sa2 = Eigen::Vector3d::Zero();
  Eigen::Vector3d truth_sf = Eigen::Vector3d::Zero();
  for (int k = 0; k < n; ++k) {
    RawState s = step(*b, c);
    sg += s.gyro;
    sa += s.accel;
    // noise: the reading's deviation from the ideal sensor (the standing robot still sways)
    Eigen::Vector3d eg = s.gyro - b->ground_truth().gyro_true - gb;
    Eigen::Vector3d ea = s.accel - b->ground_truth().accel_true - ab;
    sg2 += eg.cwiseProduct(eg);
    sa2 += ea.cwiseProduct(ea);
    truth_sf += -b->ground_truth().gravity_imu;  // at rest the specific force is −g
  }
  Eigen::Vector3d mg = sg / n, ma = sa / n, sf = truth_sf / n;
  Eigen::Vector3d stdg = (sg2 / n).cwiseSqrt(), stda = (sa2 / n).cwiseSqrt();
  const double g_noise = cfg.gyro_noise_deg_s * kDeg, a_noise = cfg.accel_noise_mg * 1e-3 * 9.81;
  for (int k = 0; k < 3; ++k) {
    EXPECT_NEAR(mg[k], gb[k], 4 * g_noise / std::sqrt(n) + 0.05 * kDeg) << k;
    EXPECT_NEAR(ma[k], sf[k] + ab[k], 4 * a_noise / std::sqrt(n) + 0.01) << k;
    EXPECT_NEAR(stdg[k], g_noise, 0.1 * g_noise) << k;
    EXPECT_NEAR(stda[k], a_noise, 0.1 * a_noise) << k;
  }
  EXPECT_NEAR(sf.norm(), 9.81, 1e-3);
  EXPECT_GT(sf.z(), 9.0);  // standing upright: gravity along the head's z
}

TEST(SimImu, StartUpBiasComesFromTheSeed) {
  auto a = make(10), a2 = make(10), b = make(11);
  EXPECT_EQ(a->gyro_bias(), a2->gyro_bias());
  EXPECT_NE(a->gyro_bias(), b->gyro_bias());
  EXPECT_LT(a->gyro_bias().norm(), 6 * config().gyro_bias_deg_s * kDeg);
}

TEST(SimTouch, BothFeetTouchWhenStandingAndNoneInTheAir) {
  auto b = make();
  ServoCommand c = ServoCommand::hold(robot(), JointVector::Zero());
  RawState s;
  for (int k = 0; k < 50; ++k) s = step(*b, c);
  EXPECT_TRUE(s.touch[0]);
  EXPECT_TRUE(s.touch[1]);
  const GroundTruth& g = b->ground_truth();
  // the feet carry the robot's weight
  EXPECT_NEAR(g.foot_force[0] + g.foot_force[1], b->mj_model()->body_subtreemass[1] * 9.81, 1.0);
  // lift the robot: no touch
  b->apply_force("torso", Eigen::Vector3d(0, 0, 40), 0.3);
  for (int k = 0; k < 20; ++k) s = step(*b, c);
  EXPECT_FALSE(s.touch[0]);
  EXPECT_FALSE(s.touch[1]);
  EXPECT_EQ(b->ground_truth().support, -1);
}

TEST(SimDeterminism, SameSeedBitIdenticalOver1000Steps) {
  Gait g = Gait::load(Gait::default_path(), robot());
  auto run = [&](std::uint64_t seed) {
    auto b = make(seed);
    b->set_standing_posture(g.postures[0]);
    b->reset(seed);
    std::vector<double> trace;
    for (int k = 0; k < 1000; ++k) {
      RawState s = step(*b, ServoCommand::hold(robot(), g.at_time(k * 0.01)));
      const mjData* d = b->mj_data();
      trace.insert(trace.end(), d->qpos, d->qpos + b->mj_model()->nq);
      trace.insert(trace.end(), s.gyro.data(), s.gyro.data() + 3);
      trace.insert(trace.end(), s.accel.data(), s.accel.data() + 3);
      for (const auto& sv : s.servos) trace.push_back(sv.present_speed);
    }
    return trace;
  };
  auto a = run(7), b = run(7), c = run(8);
  ASSERT_EQ(a.size(), b.size());
  EXPECT_EQ(0, std::memcmp(a.data(), b.data(), a.size() * sizeof(double)));
  EXPECT_NE(a, c);
}

TEST(SimGait, InitialGaitWalksOnFiveSeeds) {
  Gait g = Gait::load(Gait::default_path(), robot());
  for (std::uint64_t seed = 1; seed <= 5; ++seed) {
    SimBackend b(robot(), model(), config(), seed, Clock::kLockstep);
    ASSERT_EQ(b.configure(), Result::kOk);
    GaitRunResult r = run_gait(b, robot(), g, 60.0, seed);
    ASSERT_FALSE(r.error) << r.error_message;
    EXPECT_EQ(r.falls, 0) << "seed " << seed;
    EXPECT_GE(r.speed_cm_s, 1.5) << "seed " << seed;  // the thesis's robot: 1.79 cm/s
    EXPECT_NEAR(r.duration_s, 60.0, 1e-6);
    RecordProperty("speed_cm_s_seed_" + std::to_string(seed), std::to_string(r.speed_cm_s));
  }
}

TEST(SimFall, PushedOverIsFallenAndTheBackendKeepsRunning) {
  auto b = make();
  ServoCommand c = ServoCommand::hold(robot(), JointVector::Zero());
  for (int k = 0; k < 50; ++k) step(*b, c);
  EXPECT_FALSE(b->ground_truth().fallen);
  b->apply_force("torso", Eigen::Vector3d(25, 0, 0), 0.2);
  bool fell = false;
  for (int k = 0; k < 300; ++k) {
    step(*b, c);
    fell = fell || b->ground_truth().fallen;
  }
  EXPECT_TRUE(fell);
  EXPECT_TRUE(b->ground_truth().fallen);
  EXPECT_GT(b->ground_truth().tilt_deg, 45.0);
  // still running: reads go on, and a reset stands it up again
  for (int k = 0; k < 100; ++k) step(*b, c);
  b->reset(2);
  step(*b, c);
  EXPECT_FALSE(b->ground_truth().fallen);
}

TEST(SimDivergence, ABadStateIsAnErrorNotACrash) {
  auto b = make();
  ServoCommand c = ServoCommand::hold(robot(), JointVector::Zero());
  step(*b, c);
  b->apply_force("l_foot", Eigen::Vector3d(1e30, -1e30, 1e30), 1.0);
  RawState s;
  Result r = Result::kOk;
  for (int k = 0; k < 50 && r == Result::kOk; ++k) {
    b->write(c);
    r = b->read(s);
  }
  EXPECT_EQ(r, Result::kError);
  EXPECT_NE(b->last_error().find("diverged"), std::string::npos) << b->last_error();
  // it stays an error until reset, then runs again
  EXPECT_EQ(b->read(s), Result::kError);
  b->reset(1);
  EXPECT_EQ(b->read(s), Result::kOk);
}

TEST(SimClock, RealTimePacesAt100Hz) {
  SimBackend b(robot(), model(), config(), 1, Clock::kRealTime);
  ASSERT_EQ(b.configure(), Result::kOk);
  ASSERT_EQ(b.activate(), Result::kOk);
  ServoCommand c = ServoCommand::hold(robot(), JointVector::Zero());
  auto t0 = std::chrono::steady_clock::now();
  RawState s;
  for (int k = 0; k < 30; ++k) {
    b.write(c);
    ASSERT_EQ(b.read(s), Result::kOk);
  }
  double wall = std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
  EXPECT_GE(wall, 0.28);  // 30 ticks of 10 ms: never faster than real time
  EXPECT_NEAR(s.time, 0.30, 1e-9);
}

TEST(SimLifecycle, ReadBeforeActivateIsAnError) {
  SimBackend b(robot(), model(), config(), 1, Clock::kLockstep);
  RawState s;
  EXPECT_EQ(b.activate(), Result::kError);
  ASSERT_EQ(b.configure(), Result::kOk);
  EXPECT_EQ(b.read(s), Result::kError);
  EXPECT_EQ(b.activate(), Result::kOk);
  EXPECT_EQ(b.read(s), Result::kOk);
  EXPECT_EQ(b.deactivate(), Result::kOk);
  EXPECT_EQ(b.write(ServoCommand::relaxed()), Result::kError);
}

TEST(SimConfigFile, BadFieldsAreRejected) {
  auto err = [](const std::string& text) {
    std::string path = testing::TempDir() + "sim_bad.json";
    std::ofstream(path) << text;
    try {
      SimConfig::load(path);
    } catch (const ConfigError& e) {
      return std::string(e.what()).substr(path.size() + 2);
    }
    return std::string();
  };
  std::ifstream in(SimConfig::default_path());
  nlohmann::json j = nlohmann::json::parse(in);
  auto with = [&](const std::function<void(nlohmann::json&)>& f) {
    nlohmann::json k = j;
    f(k);
    return k.dump();
  };
  EXPECT_EQ(err(with([](auto& k) { k["physics"]["timestep_s"] = 0.003; })),
            "physics.timestep_s: must divide the 10 ms control period (e.g. 0.002, 0.0025, 0.005)");
  EXPECT_EQ(err(with([](auto& k) { k["imu"].erase("accel_noise_mg"); })),
            "imu.accel_noise_mg: missing field");
  EXPECT_EQ(err(with([](auto& k) { k["servo"]["punch"] = -1; })),
            "servo.punch: expected an integer in [0, 1023], got -1");
}
