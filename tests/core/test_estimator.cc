// the inertial navigation estimator on synthetic raw streams (no simulator): its config file,
// the gyro integration (eqs 4.1-4.3), the kinematic model against finite differences of the DH
// head (eqs 4.14-4.17), the fusion loop closing on a tilted gravity (eqs 4.18-4.21), the force
// split (eqs 4.23-4.24), the fall flag, and bad input
#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <fstream>
#include <functional>
#include <iterator>
#include <limits>
#include <random>

#include "core/ax12.h"
#include "core/estimator.h"

using namespace bipedlab;

namespace {
constexpr double kDeg = M_PI / 180.0;
constexpr double kG = 9.81;

const RobotDescription& robot() {
  static RobotDescription r = RobotDescription::load(RobotDescription::default_path());
  return r;
}
EstimatorConfig config() { return EstimatorConfig::load(EstimatorConfig::default_path()); }

std::string error_of(const std::function<void()>& f) {
  try {
    f();
  } catch (const ConfigError& e) {
    return e.what();
  }
  return "";
}

Eigen::Matrix3d rot(const Eigen::Vector3d& phi) {
  if (phi.norm() < 1e-15) return Eigen::Matrix3d::Identity();
  return Eigen::AngleAxisd(phi.norm(), phi.normalized()).toRotationMatrix();
}

double angle_deg(const Eigen::Vector3d& a, const Eigen::Vector3d& b) {
  return std::acos(std::clamp(a.normalized().dot(b.normalized()), -1.0, 1.0)) / kDeg;
}

// a raw state with the joints at q (present positions) and the joint velocities qd in the
// present-speed registers
RawState raw_state(double t, const JointVector& q, const JointVector& qd) {
  RawState s;
  s.time = t;
  s.cycle = static_cast<std::uint64_t>(std::llround(t / kControlPeriod));
  for (int i = 0; i < kNumJoints; ++i) {
    const Joint& j = robot().joint(i);
    auto k = static_cast<std::size_t>(i);
    s.servos[k].present_position = static_cast<std::uint16_t>(j.position_from_angle(q[i]));
    s.servos[k].present_speed = ax12::raw_from_speed_rad_s(j.servo_velocity(qd[i]));
  }
  return s;
}

// a head frame at rest with orientation r (head → world): the accelerometer reads +g up
RawState at_rest(double t, const Eigen::Matrix3d& r, std::array<bool, 2> touch = {true, true}) {
  RawState s = raw_state(t, JointVector::Zero(), JointVector::Zero());
  s.accel = r.transpose() * Eigen::Vector3d(0, 0, kG);
  s.touch = touch;
  return s;
}

// feed the estimator n samples standing still and upright
void stand(Estimator& e, int n, double& t) {
  for (int k = 0; k < n; ++k, t += kControlPeriod)
    e.update(at_rest(t, Eigen::Matrix3d::Identity()));
}
}  // namespace

TEST(EstimatorConfig, DefaultFileLoads) {
  EstimatorConfig c = config();
  EXPECT_DOUBLE_EQ(c.beta_v, 0.2);
  EXPECT_EQ(c.velocity_source, JointVelocitySource::kPositionDifference);
  EXPECT_EQ(c.difference_steps, 4);
  EXPECT_DOUBLE_EQ(c.delay_s, 0.02);  // the differences' lag, k·dt/2
  EXPECT_DOUBLE_EQ(c.fall_tilt_deg, 45.0);
  EXPECT_EQ(c.force_split, ForceSplit::kLateral);
  EXPECT_LT(c.beta_g, c.beta_v);
  EXPECT_DOUBLE_EQ(c.calibration.gyro_duration_s, 30.0);
  EXPECT_EQ(c.calibration.min_postures, 5);
  EXPECT_EQ(c.contact, FootContact::kFlat);  // the thesis's model
  // the shipped alternative differs by the rolling contact alone
  const std::string dir =
      EstimatorConfig::default_path().substr(0, EstimatorConfig::default_path().rfind('/') + 1);
  const EstimatorConfig r = EstimatorConfig::load(dir + "estimator-rolling.json");
  EXPECT_EQ(r.contact, FootContact::kRolling);
  EXPECT_DOUBLE_EQ(r.sole_half_length_m, 0.05);
  EXPECT_DOUBLE_EQ(r.sole_half_width_m, 0.03);
  EXPECT_DOUBLE_EQ(r.beta_v, c.beta_v);
  EXPECT_DOUBLE_EQ(r.delay_s, c.delay_s);
}

TEST(EstimatorConfig, ErrorsNameTheFileAndField) {
  // the shipped file's text with one edit
  std::ifstream in(EstimatorConfig::default_path());
  std::string text((std::istreambuf_iterator<char>(in)), std::istreambuf_iterator<char>());
  auto edited = [&](const std::string& from, const std::string& to) {
    std::string t = text;
    const auto pos = t.find(from);
    EXPECT_NE(pos, std::string::npos) << from;
    if (pos != std::string::npos) t.replace(pos, from.size(), to);
    return error_of([&] { EstimatorConfig::parse(t, "est.json"); });
  };
  EXPECT_EQ(edited("\"beta_v\": 0.2", "\"beta_v\": 1.5"),
            "est.json: fusion.beta_v: expected a number in [0, 1], got 1.5");
  EXPECT_EQ(edited("\"beta_v\": 0.2", "\"beta_w\": 0.2"),
            "est.json: fusion.beta_w: unknown field (known: beta_v, beta_g, delay_s)");
  EXPECT_EQ(edited("\"delay_s\": 0.02", "\"delay_s\": 0.105"),
            "est.json: fusion.delay_s: must be a multiple of the 10 ms control period");
  EXPECT_EQ(edited("\"clear_deg\": 40.0", "\"clear_deg\": 50.0"),
            "est.json: fall.clear_deg: must not exceed tilt_deg");
  EXPECT_EQ(edited("\"force_split\": \"lateral\"", "\"force_split\": \"x\""),
            "est.json: model.force_split: expected one of 'lateral', 'foot_line', got 'x'");
  EXPECT_EQ(
      edited("\"support_hysteresis\": 0.1", "\"support_hysteresis\": 0.1, \"contact\": \"edge\""),
      "est.json: model.contact: expected one of 'flat', 'rolling', got 'edge'");
  EXPECT_EQ(edited("\"support_hysteresis\": 0.1",
                   "\"support_hysteresis\": 0.1, \"sole_half_length_m\": 0"),
            "est.json: model.sole_half_length_m: expected a number in [0.001, 0.5], got 0");
  EXPECT_EQ(edited("\"gyro_duration_s\": 30.0", "\"gyro_duration_s\": \"30\""),
            "est.json: calibration.gyro_duration_s: expected a number, got string");
  EXPECT_EQ(edited("\"min_postures\": 5,", ""),
            "est.json: calibration.min_postures: missing field");
  EXPECT_EQ(edited("\"version\": 1", "\"version\": 3"),
            "est.json: version: expected an integer in [1, 1], got 3");
  EXPECT_EQ(error_of([] { EstimatorConfig::load("/nonexistent/estimator.json"); }),
            "/nonexistent/estimator.json: cannot open file");
}

TEST(Estimator, InitialGravityIsTheAverageOfTheFirstSamples) {
  Estimator e(robot(), config());
  double t = 0;
  const Eigen::Matrix3d r = rot(Eigen::Vector3d(0.05, -0.03, 0));
  for (int k = 0; k < 19; ++k, t += 0.01) e.update(at_rest(t, r));
  EXPECT_FALSE(e.estimate().valid);
  EXPECT_STREQ(e.estimate().status, "initialising");
  e.update(at_rest(t, r));
  ASSERT_TRUE(e.estimate().valid);  // init_duration_s = 0.2 s: 20 samples
  EXPECT_TRUE(e.estimate().imu.gravity.isApprox(r.transpose() * Eigen::Vector3d(0, 0, -kG), 1e-12));
  EXPECT_TRUE(e.estimate().fused.lin_vel.isZero(1e-12));
}

TEST(Estimator, GyroIntegrationOfAConstantRateGivesTheRightRotation) {
  // the head turns at a constant rate about an oblique axis, pivoting about the IMU; the
  // accelerometer reads the rotated gravity, no foot touches (nothing corrects)
  Estimator e(robot(), config());
  double t = 0;
  for (int k = 0; k < 20; ++k, t += 0.01)
    e.update(at_rest(t, Eigen::Matrix3d::Identity(), {false, false}));
  ASSERT_TRUE(e.estimate().valid);
  const Eigen::Vector3d w(0.3, -0.2, 0.5);  // rad/s, head frame
  // eq 4.1 integrates the rate linearly between samples: the onset from rest (0 → w) is a
  // ramp over the first step, worth half a step; afterwards the rate is constant
  for (int k = 1; k <= 200; ++k, t += 0.01) {
    const Eigen::Matrix3d r = rot(w * (k - 0.5) * 0.01);  // head → world after k steps
    RawState s = at_rest(t, r, {false, false});
    s.gyro = w;
    e.update(s);
  }
  const Eigen::Matrix3d r = rot(w * 1.995);
  const Eigen::Vector3d expected = r.transpose() * Eigen::Vector3d(0, 0, -kG);
  EXPECT_LT((e.estimate().imu.gravity - expected).norm(), 1e-9);
  EXPECT_LT((e.estimate().fused.gravity - expected).norm(), 1e-9);
  // a rotation of |w|·2 s = 1.23 rad: the gravity turned by the part of it across gravity
  EXPECT_GT(angle_deg(e.estimate().imu.gravity, Eigen::Vector3d(0, 0, -1)), 20.0);
  // the specific force is exactly −g all along: eq 4.3 integrates no velocity
  EXPECT_LT(e.estimate().imu.lin_vel.norm(), 1e-9);
  EXPECT_TRUE(e.estimate().imu.ang_vel.isApprox(w));
  EXPECT_FALSE(e.estimate().corrected);
}

TEST(Estimator, SubtractsTheCalibratedBiases) {
  ImuCalibration cal;
  cal.has_gyro = true;
  cal.gyro_bias = Eigen::Vector3d(0.02, -0.01, 0.01);
  cal.has_accel = true;
  cal.accel_bias = Eigen::Vector3d(0.3, -0.3, 0.2);
  Estimator e(robot(), config(), cal);
  double t = 0;
  for (int k = 0; k < 500; ++k, t += 0.01) {
    RawState s = at_rest(t, Eigen::Matrix3d::Identity(), {false, false});
    s.gyro += cal.gyro_bias;
    s.accel += cal.accel_bias;
    e.update(s);
  }
  EXPECT_LT(angle_deg(e.estimate().imu.gravity, Eigen::Vector3d(0, 0, -1)), 1e-9);
  EXPECT_LT(e.estimate().imu.lin_vel.norm(), 1e-9);
}

namespace {
// the left leg moves smoothly on the floor (left touch only)
JointVector leg_q(double t) {
  JointVector q = JointVector::Zero();
  const int legs[6] = {kLAnkleRoll, kLAnklePitch, kLKnee, kLHipPitch, kLHipRoll, kLHipYaw};
  const double base[6] = {0.05, -0.2, 0.4, -0.2, -0.05, 0.0};
  for (int i = 0; i < 6; ++i) q[legs[i]] = base[i] + 0.15 * std::sin(2.0 * t + i);
  return q;
}
JointVector leg_qd(double t) { return (leg_q(t + 1e-6) - leg_q(t - 1e-6)) / 2e-6; }

// finite differences of the DH head pose (eq 4.6): (v, ω) of the head frame in its own frame
Vector6 fd_head_twist(const Kinematics& kin, double t) {
  const double h = 1e-6;
  const Eigen::Isometry3d a = kin.head_in_foot(leg_q(t - h), Side::kLeft);
  const Eigen::Isometry3d b = kin.head_in_foot(leg_q(t + h), Side::kLeft);
  const Eigen::Isometry3d m = kin.head_in_foot(leg_q(t), Side::kLeft);
  Vector6 tw;
  tw.head<3>() = m.linear().transpose() * (b.translation() - a.translation()) / (2 * h);
  const Eigen::AngleAxisd d(a.linear().transpose() * b.linear());
  tw.tail<3>() = d.axis() * d.angle() / (2 * h);
  return tw;
}

struct ModelErrors {
  double rms_v = 0, worst_v = 0, worst_w = 0, unaligned_rms = 0, peak = 0;
  Eigen::Vector3d mean_v = Eigen::Vector3d::Zero();  // the error's mean (a bias)
};

// feed the moving leg through the registers (positions now; speeds of `speed_lag` ago, as the
// AX-12+ reports them) and compare the model with the DH head's finite difference at t − τ_d
ModelErrors model_errors(const EstimatorConfig& cfg, double speed_lag) {
  const Kinematics kin(robot());
  Estimator e(robot(), cfg);
  ModelErrors m;
  double sq = 0, sq_un = 0;
  int n = 0;
  for (int k = 0; k < 400; ++k) {
    const double t = k * kControlPeriod;
    RawState s = raw_state(t, leg_q(t), leg_qd(t - speed_lag));
    s.accel = Eigen::Vector3d(0, 0, kG);
    s.touch = {true, false};
    e.update(s);
    if (k < 20) continue;
    EXPECT_TRUE(e.estimate().model_valid);
    EXPECT_EQ(e.estimate().support, 0);
    const Vector6 ref = fd_head_twist(kin, t - cfg.delay_s);
    const double err = (e.estimate().model.lin_vel - ref.head<3>()).norm();
    m.mean_v += e.estimate().model.lin_vel - ref.head<3>();
    sq += err * err;
    sq_un += (e.estimate().model.lin_vel - fd_head_twist(kin, t).head<3>()).squaredNorm();
    ++n;
    m.worst_v = std::max(m.worst_v, err);
    m.worst_w = std::max(m.worst_w, (e.estimate().model.ang_vel - ref.tail<3>()).norm());
    m.peak = std::max(m.peak, ref.head<3>().norm());
  }
  m.rms_v = std::sqrt(sq / n);
  m.mean_v /= n;
  m.unaligned_rms = std::sqrt(sq_un / n);
  return m;
}
}  // namespace

TEST(Estimator, ModelVelocityMatchesTheFiniteDifferenceOfTheDhHead) {
  const Kinematics kin(robot());
  // Kinematics::head_twist itself (eqs 4.15-4.17), unquantised
  for (double t : {0.3, 1.1, 2.7})
    EXPECT_LT((kin.head_twist(leg_q(t), leg_qd(t), Side::kLeft) - fd_head_twist(kin, t)).norm(),
              1e-6);
  // through the estimator with the present-speed registers (lag 100 ms, τ_d = 0.1 s): the
  // registers' units, 0.29° positions and 0.67 °/s speeds, are the only error
  EstimatorConfig reg = config();
  reg.velocity_source = JointVelocitySource::kRegister;
  reg.delay_s = 0.1;
  const ModelErrors r = model_errors(reg, 0.1);
  RecordProperty("register_worst_lin_vel_error_m_s", std::to_string(r.worst_v));
  EXPECT_GT(r.peak, 0.05);
  EXPECT_LT(r.worst_v, 0.006);
  EXPECT_LT(r.worst_w, 0.03);
  EXPECT_GT(r.unaligned_rms, 5 * r.rms_v);  // the lag matters
  // through the estimator with differences of the present positions (the default: k = 4,
  // τ_d = 20 ms): 0.29° positions differenced over 40 ms, ≈ 0.05 rad/s of zero-mean noise per
  // joint, a few cm/s at the head; no bias
  const ModelErrors d = model_errors(config(), 0.1);
  RecordProperty("difference_rms_lin_vel_error_m_s", std::to_string(d.rms_v));
  EXPECT_LT(d.rms_v, 0.04);
  EXPECT_LT(d.worst_v, 0.1);
  EXPECT_LT(d.mean_v.norm(), 0.005);
  EXPECT_LT(d.mean_v.norm(), 0.05 * d.peak);
}

namespace {
// the robot, its joints still, rolls rigidly over the left sole's toe edge (x = +half length in
// the sole frame, the heel lifting by θ(t) = θ0 (1 − cos 2πft)/2); the gyro reads the rotation.
// Returns the RMS of the model's velocity error against the head's true velocity of t − τ_d,
// and the RMS of that true velocity.
struct RollingErrors {
  double rms = 0, truth_rms = 0;
};
RollingErrors rolling_errors(const EstimatorConfig& cfg) {
  const Kinematics kin(robot());
  Estimator e(robot(), cfg);
  JointVector q = JointVector::Zero();
  for (Side s : {Side::kLeft, Side::kRight}) {
    const bool l = s == Side::kLeft;
    q[l ? kLAnklePitch : kRAnklePitch] = -0.2;
    q[l ? kLKnee : kRKnee] = 0.4;
    q[l ? kLHipPitch : kRHipPitch] = -0.2;
  }
  const Eigen::Isometry3d head = kin.head_in_foot(q, Side::kLeft);  // head in the sole frame
  const Eigen::Vector3d toe(cfg.sole_half_length_m, 0.0, 0.0);
  const double theta0 = 12.0 * kDeg, f = 0.8, start = 0.5;
  auto theta = [&](double t) {
    return t < start ? 0.0 : 0.5 * theta0 * (1.0 - std::cos(2 * M_PI * f * (t - start)));
  };
  auto rate = [&](double t) {
    return t < start ? 0.0 : 0.5 * theta0 * 2 * M_PI * f * std::sin(2 * M_PI * f * (t - start));
  };
  // the head's pose in the world (the sole frame at rest) and its velocity in the head frame
  auto pose = [&](double t) {
    Eigen::Isometry3d roll = Eigen::Isometry3d::Identity();
    roll.translate(toe);
    roll.rotate(Eigen::AngleAxisd(theta(t), Eigen::Vector3d::UnitY()));
    roll.translate(-toe);
    return roll * head;
  };
  auto velocity = [&](double t) {
    const Eigen::Isometry3d p = pose(t);
    const Eigen::Vector3d w(0.0, rate(t), 0.0);
    return Eigen::Vector3d(p.linear().transpose() * w.cross(p.translation() - toe));
  };
  RollingErrors r;
  double sq = 0, sq_truth = 0;
  int n = 0;
  for (int k = 0; k < 400; ++k) {
    const double t = k * kControlPeriod;
    RawState s = raw_state(t, q, JointVector::Zero());
    const Eigen::Isometry3d p = pose(t);
    // the gyro over the step just ended (its midpoint rate), the accelerometer gravity only
    s.gyro = p.linear().transpose() * Eigen::Vector3d(0.0, rate(t - 0.5 * kControlPeriod), 0.0);
    s.accel = p.linear().transpose() * Eigen::Vector3d(0, 0, kG);
    s.touch = {true, false};
    e.update(s);
    if (t < start + 0.1) continue;
    const Eigen::Vector3d truth = velocity(t - cfg.delay_s);
    sq += (e.estimate().model.lin_vel - truth).squaredNorm();
    sq_truth += truth.squaredNorm();
    ++n;
  }
  r.rms = std::sqrt(sq / n);
  r.truth_rms = std::sqrt(sq_truth / n);
  return r;
}
}  // namespace

TEST(Estimator, TheRollingContactModelFollowsAFootRollingOverItsToe) {
  // the thesis's flat foot cannot see the roll (its joints are still: it reads 0); the rolling
  // contact takes the foot's rotation from the gyro and the pivot from the lowest sole corner
  EstimatorConfig flat = config();
  flat.contact = FootContact::kFlat;
  EstimatorConfig rolling = flat;
  rolling.contact = FootContact::kRolling;
  const RollingErrors f = rolling_errors(flat), r = rolling_errors(rolling);
  RecordProperty("flat_rms_m_s", std::to_string(f.rms));
  RecordProperty("rolling_rms_m_s", std::to_string(r.rms));
  EXPECT_GT(f.truth_rms, 0.05);  // a 12° roll at 0.8 Hz moves the head by ~10 cm/s
  EXPECT_NEAR(f.rms, f.truth_rms, 1e-3);
  EXPECT_LT(r.rms, 0.1 * f.truth_rms);
}

TEST(Estimator, TheRollingContactModelAddsNothingWhileTheSupportFootStaysFlat) {
  // the leg moves on a fixed foot and the gyro reads the head's true rotation: the foot's
  // rotation, gyro − ω_KM, is ≈ 0, so the rolling model reads what the flat one reads (a sign
  // error in the subtraction would add 2·ω_KM × p_c, ~0.1 m/s here). Through the present-speed
  // registers (their lag is τ_d, the units the only error)
  const Kinematics kin(robot());
  EstimatorConfig flat = config();
  flat.velocity_source = JointVelocitySource::kRegister;
  flat.delay_s = 0.1;
  flat.contact = FootContact::kFlat;
  EstimatorConfig rolling = flat;
  rolling.contact = FootContact::kRolling;
  Estimator ef(robot(), flat), er(robot(), rolling);
  double sq = 0, lever_sq = 0;
  int n = 0;
  for (int k = 0; k < 400; ++k) {
    const double t = k * kControlPeriod;
    RawState s = raw_state(t, leg_q(t), leg_qd(t - 0.1));
    s.gyro = fd_head_twist(kin, t).tail<3>();
    s.accel =
        kin.head_in_foot(leg_q(t), Side::kLeft).linear().transpose() * Eigen::Vector3d(0, 0, kG);
    s.touch = {true, false};
    ef.update(s);
    er.update(s);
    if (k < 20) continue;
    sq += (er.estimate().model.lin_vel - ef.estimate().model.lin_vel).squaredNorm();
    // what the subtraction's sign error would add: 2 ω_KM × (the sole centre, in the head frame)
    const Eigen::Vector3d p =
        kin.head_in_foot(leg_q(t - 0.1), Side::kLeft).inverse() * Eigen::Vector3d::Zero();
    lever_sq += (2.0 * ef.estimate().model.ang_vel.cross(p)).squaredNorm();
    ++n;
  }
  const double rms = std::sqrt(sq / n), sign_error = std::sqrt(lever_sq / n);
  RecordProperty("rolling_minus_flat_rms_m_s", std::to_string(rms));
  EXPECT_GT(sign_error, 0.05);
  EXPECT_LT(rms, 0.1 * sign_error);
}

TEST(Estimator, TheRollingContactModelReadsAStillFlatFootAsStill) {
  // standing still, flat, with the gyro's noise: the rolling term is the noise × the lever
  EstimatorConfig rolling = config();
  rolling.contact = FootContact::kRolling;
  Estimator e(robot(), rolling);
  std::mt19937 rng(7);
  std::normal_distribution<double> noise(0.0, 0.8 * kDeg);  // the ADIS16360's white noise
  JointVector q = JointVector::Zero();
  double worst = 0;
  for (int k = 0; k < 300; ++k) {
    RawState s = raw_state(k * kControlPeriod, q, JointVector::Zero());
    s.gyro = Eigen::Vector3d(noise(rng), noise(rng), noise(rng));
    s.accel = Eigen::Vector3d(0, 0, kG);
    s.touch = {true, true};
    e.update(s);
    if (k > 30) worst = std::max(worst, e.estimate().model.lin_vel.norm());
  }
  EXPECT_LT(worst, 0.01);  // < 1 cm/s from 0.8 °/s of gyro noise (the lever ≈ 0.3 m)
}

TEST(Estimator, FusionTurnsATiltedGravityBackThroughTheVelocityError) {
  // the initial samples are taken 5° tilted, then the robot stands upright, still, on both feet:
  // the IMU alone keeps the 5° error and integrates a growing velocity; the fusion's velocity
  // error (the model says 0) must rotate the gravity back (eq 4.21's sign closes the loop)
  Estimator e(robot(), config());
  double t = 0;
  const Eigen::Matrix3d tilted = rot(Eigen::Vector3d(5 * kDeg, 0, 0));
  for (int k = 0; k < 20; ++k, t += 0.01) e.update(at_rest(t, tilted));
  ASSERT_TRUE(e.estimate().valid);
  const Eigen::Vector3d down(0, 0, -1);
  std::vector<double> err;
  for (int k = 0; k < 3000; ++k, t += 0.01) {
    e.update(at_rest(t, Eigen::Matrix3d::Identity()));
    // corrected once the history reaches back τ_d (the initial sample counts)
    ASSERT_EQ(e.estimate().corrected, k + 1 >= e.delay_steps()) << k;
    if (k % 100 == 99) err.push_back(angle_deg(e.estimate().fused.gravity, down));
  }
  EXPECT_NEAR(angle_deg(e.estimate().imu.gravity, down), 5.0, 1e-6);
  EXPECT_GT(e.estimate().imu.lin_vel.norm(), 20.0);  // 0.85 m/s² for 30 s
  for (std::size_t i = 1; i < err.size(); ++i) EXPECT_LT(err[i], err[i - 1] + 1e-9);
  EXPECT_LT(err.back(), 0.01);
  EXPECT_LT(e.estimate().fused.lin_vel.norm(), 0.001);
}

TEST(Estimator, ForceSplitFollowsTheCoMBetweenTheFeet) {
  const double fg = config().mass_kg * kG;
  auto phase_of = [&](const JointVector& q, std::array<bool, 2> touch) {
    Estimator e(robot(), config());
    double t = 0;
    for (int k = 0; k < 30; ++k, t += 0.01) {
      RawState s = raw_state(t, q, JointVector::Zero());
      s.accel = Eigen::Vector3d(0, 0, kG);
      s.touch = touch;
      e.update(s);
    }
    return e.estimate();
  };
  Estimate even = phase_of(JointVector::Zero(), {true, true});
  EXPECT_NEAR(even.phase, 0.0, 1e-9);
  EXPECT_NEAR(even.force[0], fg / 2, 1e-9);
  // p1 of the initial gait's lean (hip roll −16°, ankle roll +16°) shifts the pelvis over the
  // left foot
  JointVector lean = JointVector::Zero();
  lean[kLHipRoll] = lean[kRHipRoll] = -16 * kDeg;
  lean[kLAnkleRoll] = lean[kRAnkleRoll] = 16 * kDeg;
  Estimate left = phase_of(lean, {true, true});
  EXPECT_GT(left.phase, 0.3);
  EXPECT_EQ(left.support, 0);
  EXPECT_NEAR(left.force[0] + left.force[1], fg, 1e-9);  // eq 4.23
  EXPECT_GT(left.force[0], left.force[1]);
  Estimate right = phase_of(-lean, {true, true});
  EXPECT_NEAR(right.phase, -left.phase, 1e-9);
  EXPECT_EQ(right.support, 1);
  // the touch sensors: a foot in the air carries nothing
  Estimate only_right = phase_of(lean, {false, true});
  EXPECT_EQ(only_right.support, 1);
  EXPECT_DOUBLE_EQ(only_right.phase, -1.0);
  EXPECT_DOUBLE_EQ(only_right.force[1], fg);
  Estimate none = phase_of(lean, {false, false});
  EXPECT_EQ(none.support, -1);
  EXPECT_FALSE(none.model_valid);
  EXPECT_DOUBLE_EQ(none.force[0] + none.force[1], 0.0);
}

TEST(Estimator, FallFlagAtTheTiltThresholdWithHysteresis) {
  Estimator e(robot(), config());
  double t = 0;
  for (int k = 0; k < 20; ++k, t += 0.01)
    e.update(at_rest(t, Eigen::Matrix3d::Identity(), {false, false}));
  const double rate = 90 * kDeg;  // tipping over about x at 90 °/s
  double angle = 0, fell_at = -1, cleared_at = -1, w_prev = 0;
  for (int k = 1; k <= 140; ++k, t += 0.01) {
    const double w = k <= 70 ? rate : -rate;
    angle += 0.5 * (w + w_prev) * 0.01;  // eq 4.1: the rate linear between samples
    w_prev = w;
    RawState s = at_rest(t, rot(Eigen::Vector3d(angle, 0, 0)), {false, false});
    s.gyro = Eigen::Vector3d(w, 0, 0);
    e.update(s);
    EXPECT_NEAR(e.estimate().tilt_deg, angle / kDeg, 1e-6);
    if (fell_at < 0 && e.estimate().fallen) fell_at = angle / kDeg;
    if (fell_at > 0 && cleared_at < 0 && !e.estimate().fallen) cleared_at = angle / kDeg;
  }
  EXPECT_NEAR(fell_at, 45.45, 0.01);     // the first step beyond 45°
  EXPECT_NEAR(cleared_at, 39.15, 0.01);  // the first step below 40°
}

TEST(Estimator, NonFiniteSamplesNeverPropagateAndTheEstimateRecovers) {
  Estimator e(robot(), config());
  double t = 0;
  stand(e, 50, t);
  ASSERT_TRUE(e.estimate().valid);
  const Estimate before = e.estimate();
  for (double bad : {std::nan(""), std::numeric_limits<double>::infinity()}) {
    RawState s = at_rest(t, Eigen::Matrix3d::Identity());
    s.accel.y() = bad;
    e.update(s);
    t += 0.01;
    EXPECT_FALSE(e.estimate().valid);
    EXPECT_STREQ(e.estimate().status, "non-finite IMU sample");
    EXPECT_TRUE(e.estimate().fused.gravity.allFinite());
    EXPECT_TRUE(e.estimate().fused.gravity.isApprox(before.fused.gravity));
  }
  RawState s = at_rest(t, Eigen::Matrix3d::Identity());
  s.gyro.z() = std::nan("");
  e.update(s);
  t += 0.01;
  s = at_rest(t, Eigen::Matrix3d::Identity());
  s.time = std::nan("");
  e.update(s);
  EXPECT_STREQ(e.estimate().status, "non-finite time");
  t += 0.01;
  // good data again: re-initialised after init_duration_s
  for (int k = 0; k < 19; ++k, t += 0.01) {
    e.update(at_rest(t, Eigen::Matrix3d::Identity()));
    EXPECT_FALSE(e.estimate().valid);
  }
  e.update(at_rest(t, Eigen::Matrix3d::Identity()));
  EXPECT_TRUE(e.estimate().valid);
  EXPECT_STREQ(e.estimate().status, "ok");
  EXPECT_TRUE(e.estimate().fused.gravity.isApprox(Eigen::Vector3d(0, 0, -kG)));
  EXPECT_TRUE(e.estimate().fused.lin_vel.allFinite());
}

TEST(Estimator, ATimeJumpReinitialises) {
  Estimator e(robot(), config());
  double t = 5.0;
  stand(e, 50, t);
  ASSERT_TRUE(e.estimate().valid);
  t = 0.01;  // the backend was reset: its clock restarts
  e.update(at_rest(t, Eigen::Matrix3d::Identity()));
  EXPECT_FALSE(e.estimate().valid);
  stand(e, 30, t);
  EXPECT_TRUE(e.estimate().valid);
}

TEST(Estimator, ReplayingARecordedStreamGivesTheSameEstimates) {
  std::mt19937 rng(11);
  std::normal_distribution<double> n01(0.0, 1.0);
  std::vector<RawState> stream;
  for (int k = 0; k < 500; ++k) {
    const double t = k * 0.01;
    JointVector q = JointVector::Zero();
    q[kLHipRoll] = q[kRHipRoll] = -0.2 * std::sin(t);
    q[kLAnkleRoll] = q[kRAnkleRoll] = 0.2 * std::sin(t);
    RawState s = raw_state(t, q, JointVector::Zero());
    s.accel = Eigen::Vector3d(0.1 * n01(rng), 0.1 * n01(rng), kG + 0.1 * n01(rng));
    s.gyro = Eigen::Vector3d(0.01 * n01(rng), 0.01 * n01(rng), 0.01 * n01(rng));
    s.touch = {true, k % 100 < 70};
    stream.push_back(s);
  }
  Estimator a(robot(), config()), b(robot(), config());
  for (const RawState& s : stream) a.update(s);
  for (const RawState& s : stream) b.update(s);
  EXPECT_EQ(a.estimate().fused.gravity, b.estimate().fused.gravity);
  EXPECT_EQ(a.estimate().fused.lin_vel, b.estimate().fused.lin_vel);
  EXPECT_EQ(a.estimate().phase, b.estimate().phase);
}
