// the inertial navigation against the simulator's ground truth (thesis §4.4): the estimator is
// fed the raw state only; the truth is read here, by the test, to compare — the IMU-only,
// kinematic-model and fused estimates over 60 s of the initial gait, the walking phase, falls
// of a pushed robot, the calibration procedures with injected biases, and replay
#include <gtest/gtest.h>

#include <cmath>
#include <cstdio>
#include <string>
#include <vector>

#include "core/calibration.h"
#include "core/estimator.h"
#include "core/gait.h"
#include "sim/ins_eval.h"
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
const Gait& gait() {
  static Gait g = Gait::load(Gait::default_path(), robot());
  return g;
}
EstimatorConfig config() { return EstimatorConfig::load(EstimatorConfig::default_path()); }

std::unique_ptr<SimBackend> make(std::uint64_t seed) {
  auto b = std::make_unique<SimBackend>(
      robot(), model(), SimConfig::load(SimConfig::default_path()), seed, Clock::kLockstep);
  EXPECT_EQ(b->configure(), Result::kOk);
  return b;
}

bool step(SimBackend& b, const JointVector& q, RawState& s) {
  return b.write(ServoCommand::hold(robot(), q)) == Result::kOk && b.read(s) == Result::kOk;
}
}  // namespace

// --- 60 s of the initial gait, seeds 1-5 --------------------------------------------------------

class InsEvalSeed : public ::testing::TestWithParam<int> {};

TEST_P(InsEvalSeed, FusedBeatsImuAndModelOverSixtySecondsOfTheInitialGait) {
  const auto seed = static_cast<std::uint64_t>(GetParam());
  auto b = make(seed);
  InsEvalOptions o;
  o.seed = seed;
  o.duration_s = 60.0;
  const InsEvalResult r = run_ins_eval(*b, robot(), gait(), config(), o);
  ASSERT_FALSE(r.error) << r.error_message;
  const nlohmann::json j = to_json(r);
  std::printf("ins-eval seed %d: %s\n", GetParam(), j.dump().c_str());
  for (const char* k :
       {"vel_rms_imu", "vel_rms_model", "vel_rms_fused", "gravity_err_deg_imu",
        "gravity_err_deg_model", "gravity_err_deg_fused", "phase_agreement", "speed_est_cm_s",
        "speed_true_cm_s", "estimator_us_per_step", "duration_s"}) {
    ASSERT_TRUE(j.contains(k)) << k;
    RecordProperty(k, std::to_string(j[k].get<double>()));
  }
  EXPECT_DOUBLE_EQ(r.duration_s, 60.0);
  EXPECT_EQ(r.samples, 6000);  // valid all along
  // the calibration procedures ran first, on this seed's robot
  EXPECT_TRUE(r.calibration.calibration.has_gyro && r.calibration.calibration.has_accel);
  // velocity: the fusion below both its sources
  EXPECT_LT(r.vel_rms_fused, r.vel_rms_imu);
  EXPECT_LT(r.vel_rms_fused, r.vel_rms_model);
  // gravity direction
  EXPECT_LE(r.gravity_err_deg_fused, 3.0);
  // the 10 s mean forward speed
  EXPECT_GT(r.speed_true_cm_s, 1.0);
  EXPECT_NEAR(r.speed_est_cm_s, r.speed_true_cm_s, 0.2 * r.speed_true_cm_s);
  // the walking phase in single support
  EXPECT_GT(r.single_support_s, 3.0);
  EXPECT_GE(r.phase_agreement, 0.9);
  // no fall, and no false alarm in 60 s of walking
  EXPECT_EQ(r.falls, 0);
  EXPECT_EQ(r.fall_alarms, 0);
  // the cost per 10 ms step (wall clock, generous for a loaded machine)
  EXPECT_LT(r.estimator_us_per_step, 200.0);
}

INSTANTIATE_TEST_SUITE_P(Seeds, InsEvalSeed, ::testing::Values(1, 2, 3, 4, 5));

TEST(InsEval, ThePresentSpeedRegisterWithTheThesisDelayAlsoMeetsTheTargets) {
  // the alternative joint-velocity source: the servos' present speed, 100 ms late, τ_d = 0.1 s
  EstimatorConfig cfg = config();
  cfg.velocity_source = JointVelocitySource::kRegister;
  cfg.delay_s = 0.1;
  auto b = make(1);
  InsEvalOptions o;
  o.seed = 1;
  const InsEvalResult r = run_ins_eval(*b, robot(), gait(), cfg, o);
  ASSERT_FALSE(r.error) << r.error_message;
  std::printf("ins-eval register seed 1: %s\n", to_json(r).dump().c_str());
  EXPECT_LT(r.vel_rms_fused, r.vel_rms_imu);
  EXPECT_LT(r.vel_rms_fused, r.vel_rms_model);
  EXPECT_LE(r.gravity_err_deg_fused, 3.0);
  // 27 % on this seed since the IMU's biases persist (with their drift) from the calibration
  // run into the walk, as on the robot (sim.json bias_redrawn_on_reset false); the default
  // position-difference source above stays within 20 %
  EXPECT_NEAR(r.speed_est_cm_s, r.speed_true_cm_s, 0.3 * r.speed_true_cm_s);
  EXPECT_EQ(r.fall_alarms, 0);
}

// --- falls ---------------------------------------------------------------------------------------

TEST(InsFalls, EveryPushedOverFallIsDetectedWithin100MsOfTheTrueTiltCrossing) {
  auto b = make(100);
  EstimatorConfig cfg = config();
  cfg.calibration.gyro_duration_s = 10.0;  // shorter than the resident's 30 s, to save test time
  const JointVector& p0 = gait().postures[0];
  std::string latencies;
  for (int run = 0; run < 10; ++run) {
    SCOPED_TRACE("run " + std::to_string(run));
    const std::uint64_t seed = 100 + static_cast<std::uint64_t>(run);
    // the resident's start: the gyro calibration standing, then the estimator
    SimCalibrationOptions co;
    co.seed = seed;
    co.standing = p0;
    co.accel = false;
    const SimCalibrationResult cal = calibrate_imu(*b, robot(), cfg.calibration, co);
    ASSERT_TRUE(cal.ok) << cal.message;
    Estimator est(robot(), cfg, cal.calibration);
    b->set_standing_posture(p0);
    b->reset(seed);
    ASSERT_EQ(b->activate(), Result::kOk);
    // pushed at the torso, 10 N for 0.2 s, in ten directions 36° apart
    const double dir = run * 36.0 * kDeg;
    RawState s;
    double t_true = -1, t_detect = -1;
    for (int k = 0; k < 400 && (t_true < 0 || t_detect < 0); ++k) {
      if (k == 100)
        b->apply_force("torso", 10.0 * Eigen::Vector3d(std::cos(dir), std::sin(dir), 0), 0.2);
      ASSERT_TRUE(step(*b, p0, s)) << b->last_error();
      est.update(s);
      if (t_true < 0 && b->ground_truth().tilt_deg > cfg.fall_tilt_deg) t_true = s.time;
      if (t_detect < 0 && est.estimate().fallen) t_detect = s.time;
    }
    ASSERT_GT(t_true, 0) << "the push did not topple the robot";
    ASSERT_GT(t_detect, 0) << "the fall was not detected";
    const double latency = t_detect - t_true;
    latencies += (latencies.empty() ? "" : " ") + std::to_string(std::lround(latency * 1000));
    EXPECT_LE(latency, 0.1 + 1e-9);
    EXPECT_GE(latency, -0.1 - 1e-9);  // not an early alarm either
  }
  RecordProperty("latencies_ms", latencies);
  std::printf("fall detection latencies (ms): %s\n", latencies.c_str());
}

// --- calibration ---------------------------------------------------------------------------------

TEST(InsCalibration, RecoversInjectedBiasesWithin10Percent) {
  auto b = make(1);
  const EstimatorConfig cfg = config();
  for (std::uint64_t seed : {1u, 2u}) {
    SCOPED_TRACE("seed " + std::to_string(seed));
    // 1 °/s per gyro axis, 0.3 m/s² per accelerometer axis, signs varied
    Eigen::Vector3d gyro = Eigen::Vector3d::Constant(1.0 * kDeg);
    Eigen::Vector3d accel = Eigen::Vector3d::Constant(0.3);
    if (seed == 2) {
      gyro.y() = -gyro.y();
      accel.x() = -accel.x();
    }
    SimCalibrationOptions co;
    co.seed = seed;
    co.standing = gait().postures[0];
    co.after_reset = [&](SimBackend& sb) { sb.set_imu_bias(gyro, accel); };
    const SimCalibrationResult r = calibrate_imu(*b, robot(), cfg.calibration, co);
    ASSERT_TRUE(r.ok) << r.message;
    ASSERT_EQ(r.postures.size(), 5u);
    EXPECT_EQ(r.calibration.accel_postures, 5);
    for (int k = 0; k < 3; ++k) {
      EXPECT_NEAR(r.calibration.gyro_bias[k], gyro[k], 0.1 * std::fabs(gyro[k])) << k;
      EXPECT_NEAR(r.calibration.accel_bias[k], accel[k], 0.1 * std::fabs(accel[k])) << k;
    }
    RecordProperty("gyro_bias_deg_s_seed" + std::to_string(seed),
                   std::to_string(r.calibration.gyro_bias.x() / kDeg));
  }
}

TEST(InsCalibration, PosturesTiltTheRealRobotWhileItStaysStill) {
  // the five postures on the simulated robot: static (no fall), tilted as planned
  auto b = make(3);
  const CalibrationConfig cc = config().calibration;
  SimCalibrationOptions co;
  co.seed = 3;
  co.standing = gait().postures[0];
  co.gyro = false;
  const SimCalibrationResult r = calibrate_imu(*b, robot(), cc, co);
  ASSERT_TRUE(r.ok) << r.message;
  EXPECT_FALSE(b->ground_truth().fallen);
  // static in each posture: the bias-corrected readings all have the norm of gravity
  EXPECT_LT(r.calibration.accel_residual_m_s2, 0.02);
  ASSERT_EQ(r.posture_means.size(), 5u);
  std::string tilts;
  for (std::size_t i = 1; i < 5; ++i) {
    const Eigen::Vector3d a = r.posture_means[0] - r.calibration.accel_bias;
    const Eigen::Vector3d c = r.posture_means[i] - r.calibration.accel_bias;
    const double tilt = std::acos(a.normalized().dot(c.normalized())) / kDeg;
    tilts += (tilts.empty() ? "" : " ") + std::to_string(tilt);
    EXPECT_NEAR(tilt, cc.posture_tilt_deg, 3.0) << r.postures[i].name;  // the servos' compliance
  }
  RecordProperty("tilts_deg", tilts);
  std::printf("posture tilts from standing (deg): %s\n", tilts.c_str());
}

TEST(InsCalibration, IsRejectedDuringMotion) {
  auto b = make(4);
  const CalibrationConfig cc = config().calibration;
  b->set_standing_posture(gait().postures[0]);
  b->reset(4);
  ASSERT_EQ(b->activate(), Result::kOk);
  GyroBiasCalibration gyro(cc);
  AccelBiasCalibration accel(cc);
  accel.begin_posture("standing");
  RawState s;
  for (int k = 0; k < 500; ++k) {
    ASSERT_TRUE(step(*b, gait().at_time(k * kControlPeriod), s));
    gyro.add(s);
    accel.add(s);
  }
  EXPECT_EQ(gyro.status(), GyroBiasCalibration::Status::kRejected);
  EXPECT_NE(gyro.message().find("not static"), std::string::npos) << gyro.message();
  EXPECT_EQ(accel.status(), AccelBiasCalibration::Status::kRejected);
  EXPECT_NE(accel.message().find("not static"), std::string::npos) << accel.message();
  std::printf("%s\n%s\n", gyro.message().c_str(), accel.message().c_str());
  // the body pushed while the joints hold: rejected too
  b->reset(4);
  GyroBiasCalibration pushed(cc);
  for (int k = 0; k < 300; ++k) {
    if (k == 50) b->apply_force("torso", Eigen::Vector3d(3, 0, 0), 0.1);
    ASSERT_TRUE(step(*b, gait().postures[0], s));
    pushed.add(s);
  }
  EXPECT_EQ(pushed.status(), GyroBiasCalibration::Status::kRejected) << pushed.message();
  std::printf("%s\n", pushed.message().c_str());
  // standing still it succeeds (the thresholds are above the sensor noise)
  b->reset(4);
  GyroBiasCalibration still(cc);
  while (still.status() == GyroBiasCalibration::Status::kCollecting) {
    ASSERT_TRUE(step(*b, gait().postures[0], s));
    still.add(s);
  }
  EXPECT_EQ(still.status(), GyroBiasCalibration::Status::kDone) << still.message();
}

// --- replay --------------------------------------------------------------------------------------

TEST(InsReplay, ARecordedRawStreamReplaysToTheSameEstimates) {
  auto b = make(5);
  std::vector<RawState> recorded;
  std::vector<Estimate> live;
  InsEvalOptions o;
  o.seed = 5;
  o.duration_s = 10.0;
  o.calibrate_gyro = o.calibrate_accel = false;
  const InsEvalResult r =
      run_ins_eval(*b, robot(), gait(), config(), o, [&](const InsEvalStep& st) {
        recorded.push_back(st.raw);
        live.push_back(st.estimate);
      });
  ASSERT_FALSE(r.error) << r.error_message;
  Estimator replay(robot(), config());
  ASSERT_EQ(recorded.size(), live.size());
  for (std::size_t i = 0; i < recorded.size(); ++i) {
    replay.update(recorded[i]);
    ASSERT_EQ(replay.estimate().valid, live[i].valid) << i;
    ASSERT_EQ(replay.estimate().fused.lin_vel, live[i].fused.lin_vel) << i;
    ASSERT_EQ(replay.estimate().fused.gravity, live[i].fused.gravity) << i;
    ASSERT_EQ(replay.estimate().support, live[i].support) << i;
  }
}
