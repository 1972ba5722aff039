// IMU calibration (thesis §4.4.1): eq 4.4's least squares, the gyro and accelerometer
// procedures with their stillness checks, the calibration postures and the calibration file
#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <fstream>
#include <functional>
#include <random>

#include "core/calibration.h"
#include "core/estimator.h"
#include "core/kinematics.h"

using namespace bipedlab;

namespace {
constexpr double kDeg = M_PI / 180.0;
constexpr double kG = 9.81;

const RobotDescription& robot() {
  static RobotDescription r = RobotDescription::load(RobotDescription::default_path());
  return r;
}

std::string error_of(const std::function<void()>& f) {
  try {
    f();
  } catch (const ConfigError& e) {
    return e.what();
  }
  return "";
}

// the specific force the accelerometer reads at rest when tilted by the rotation vector `tilt`
Eigen::Vector3d at_rest(const Eigen::Vector3d& tilt) {
  Eigen::Matrix3d r = Eigen::Matrix3d::Identity();
  if (tilt.norm() > 0) r = Eigen::AngleAxisd(tilt.norm(), tilt.normalized()).toRotationMatrix();
  return r.transpose() * Eigen::Vector3d(0, 0, kG);
}

// the thesis's five postures: standing, ±20° forward/backward, ±20° left/right
std::vector<Eigen::Vector3d> five_postures() {
  const double t = 20 * kDeg;
  return {Eigen::Vector3d::Zero(), Eigen::Vector3d(0, t, 0), Eigen::Vector3d(0, -t, 0),
          Eigen::Vector3d(t, 0, 0), Eigen::Vector3d(-t, 0, 0)};
}

RawState still_sample(std::mt19937& rng, const Eigen::Vector3d& gyro, const Eigen::Vector3d& accel,
                      double t) {
  std::normal_distribution<double> n01(0.0, 1.0);
  RawState s;
  s.time = t;
  for (int k = 0; k < 3; ++k) {
    s.gyro[k] = gyro[k] + 0.8 * kDeg * n01(rng);  // the ADIS16360-like white noise
    s.accel[k] = accel[k] + 0.09 * n01(rng);
  }
  return s;
}

CalibrationConfig config() {
  return EstimatorConfig::load(EstimatorConfig::default_path()).calibration;
}
}  // namespace

TEST(AccelBiasFit, RecoversASyntheticBiasExactlyWithoutNoise) {
  const Eigen::Vector3d bias(0.3, -0.2, 0.25);
  std::vector<Eigen::Vector3d> samples;
  for (const Eigen::Vector3d& tilt : five_postures()) samples.push_back(at_rest(tilt) + bias);
  AccelBiasFit fit = fit_accel_bias(samples, kG);
  ASSERT_TRUE(fit.ok) << fit.message;
  EXPECT_LT((fit.bias - bias).norm(), 1e-9) << fit.bias.transpose();
  EXPECT_LT(fit.residual_rms, 1e-9);
  EXPECT_GT(fit.min_singular, 0.3);
  EXPECT_LT(fit.iterations, 30);
}

TEST(AccelBiasFit, WithinToleranceWithNoise) {
  // each posture mean carries the noise of 2 s of samples (9 mg / √200 ≈ 6 mg) plus a little
  // sway: 10 mg per axis; 200 seeded trials
  std::mt19937 rng(7);
  std::normal_distribution<double> noise(0.0, 0.01);
  std::uniform_real_distribution<double> u(-0.3, 0.3);
  double sq = 0, worst = 0;
  for (int trial = 0; trial < 200; ++trial) {
    const Eigen::Vector3d bias(u(rng), u(rng), u(rng));
    std::vector<Eigen::Vector3d> samples;
    for (const Eigen::Vector3d& tilt : five_postures())
      samples.push_back(at_rest(tilt) + bias + Eigen::Vector3d(noise(rng), noise(rng), noise(rng)));
    AccelBiasFit fit = fit_accel_bias(samples, kG);
    ASSERT_TRUE(fit.ok) << fit.message;
    const double err = (fit.bias - bias).cwiseAbs().maxCoeff();
    sq += (fit.bias - bias).squaredNorm() / 3;
    worst = std::max(worst, err);
  }
  RecordProperty("rms_error_m_s2", std::to_string(std::sqrt(sq / 200)));
  // tilts of 20° observe the horizontal components through sin 20°: ~2.2× the noise
  EXPECT_LT(std::sqrt(sq / 200), 0.03);  // 10 % of the 0.3 m/s² bias of the issue
  EXPECT_LT(worst, 0.1);
}

TEST(AccelBiasFit, RejectsPosturesThatDoNotSpanTheAxes) {
  std::vector<Eigen::Vector3d> samples;
  for (int i = 0; i < 5; ++i) samples.push_back(at_rest(Eigen::Vector3d(0, i * 0.01, 0)));
  AccelBiasFit fit = fit_accel_bias(samples, kG);
  EXPECT_FALSE(fit.ok);
  EXPECT_NE(fit.message.find("do not span"), std::string::npos) << fit.message;
  EXPECT_FALSE(fit_accel_bias({at_rest(Eigen::Vector3d::Zero())}, kG).ok);
}

TEST(GyroBiasCalibration, AveragesThirtySecondsAtRest) {
  CalibrationConfig c = config();
  ASSERT_DOUBLE_EQ(c.gyro_duration_s, 30.0);
  GyroBiasCalibration cal(c);
  std::mt19937 rng(3);
  const Eigen::Vector3d bias(1 * kDeg, -1 * kDeg, 0.5 * kDeg);
  int k = 0;
  while (cal.add(still_sample(rng, bias, at_rest(Eigen::Vector3d::Zero()), k * 0.01)) ==
         GyroBiasCalibration::Status::kCollecting)
    ++k;
  ASSERT_EQ(cal.status(), GyroBiasCalibration::Status::kDone) << cal.message();
  EXPECT_EQ(cal.samples(), 3000);
  EXPECT_DOUBLE_EQ(cal.progress(), 1.0);
  // 0.8 °/s noise over 3000 samples: 0.015 °/s
  EXPECT_LT((cal.bias() - bias).cwiseAbs().maxCoeff(), 0.06 * kDeg);
}

TEST(GyroBiasCalibration, RejectsARobotThatIsNotStatic) {
  CalibrationConfig c = config();
  std::mt19937 rng(4);
  // a servo moving
  {
    GyroBiasCalibration cal(c);
    for (int k = 0; k < 300; ++k) {
      RawState s = still_sample(rng, Eigen::Vector3d::Zero(), at_rest({0, 0, 0}), k * 0.01);
      s.servos[kLKnee].present_position = static_cast<std::uint16_t>(512 + k / 20);
      cal.add(s);
    }
    EXPECT_EQ(cal.status(), GyroBiasCalibration::Status::kRejected);
    EXPECT_NE(cal.message().find("joint l_knee moved 4 servo units"), std::string::npos)
        << cal.message();
  }
  // the body rocking (joints still): the gyro spread
  {
    GyroBiasCalibration cal(c);
    for (int k = 0; k < 300; ++k) {
      const Eigen::Vector3d w(0.3 * std::sin(k * 0.1), 0, 0);
      cal.add(still_sample(rng, w, at_rest({0, 0, 0}), k * 0.01));
    }
    EXPECT_EQ(cal.status(), GyroBiasCalibration::Status::kRejected);
    EXPECT_NE(cal.message().find("gyro std"), std::string::npos) << cal.message();
    EXPECT_NE(cal.message().find("not static"), std::string::npos) << cal.message();
  }
  // a slow turn: the accelerometer's mean moves
  {
    GyroBiasCalibration cal(c);
    for (int k = 0; k < 300; ++k)
      cal.add(still_sample(rng, Eigen::Vector3d(0, 2 * kDeg, 0), at_rest({0, k * 0.02 * kDeg, 0}),
                           k * 0.01));
    EXPECT_EQ(cal.status(), GyroBiasCalibration::Status::kRejected);
    EXPECT_NE(cal.message().find("turning"), std::string::npos) << cal.message();
  }
  // a non-finite sample
  {
    GyroBiasCalibration cal(c);
    RawState s = still_sample(rng, Eigen::Vector3d::Zero(), at_rest({0, 0, 0}), 0);
    s.gyro.x() = std::nan("");
    EXPECT_EQ(cal.add(s), GyroBiasCalibration::Status::kRejected);
    EXPECT_NE(cal.message().find("non-finite"), std::string::npos) << cal.message();
    cal.restart();
    EXPECT_EQ(cal.status(), GyroBiasCalibration::Status::kCollecting);
    EXPECT_EQ(cal.message(), "");
  }
}

TEST(AccelBiasCalibration, FivePosturesStepByStep) {
  CalibrationConfig c = config();
  AccelBiasCalibration cal(c);
  std::mt19937 rng(5);
  const Eigen::Vector3d bias(-0.3, 0.3, 0.3);
  const char* names[] = {"standing", "forward", "backward", "left", "right"};
  int i = 0;
  for (const Eigen::Vector3d& tilt : five_postures()) {
    cal.begin_posture(names[i]);
    EXPECT_FALSE(cal.solve());  // too few postures until the fifth
    int k = 0;
    while (cal.add(still_sample(rng, Eigen::Vector3d::Zero(), at_rest(tilt) + bias, k * 0.01)) ==
           AccelBiasCalibration::Status::kCollecting)
      ++k;
    ASSERT_EQ(cal.status(), AccelBiasCalibration::Status::kPostureDone) << cal.message();
    EXPECT_EQ(k + 1, 200);  // posture_duration_s = 2 s
    ++i;
  }
  EXPECT_EQ(cal.postures(), 5);
  ASSERT_TRUE(cal.solve()) << cal.message();
  EXPECT_LT((cal.fit().bias - bias).cwiseAbs().maxCoeff(), 0.03) << cal.fit().bias.transpose();
}

TEST(AccelBiasCalibration, RejectsRepeatedPosturesAndTooFew) {
  CalibrationConfig c = config();
  AccelBiasCalibration cal(c);
  std::mt19937 rng(6);
  auto collect = [&](const std::string& name, const Eigen::Vector3d& tilt) {
    cal.begin_posture(name);
    int k = 0;
    while (cal.add(still_sample(rng, Eigen::Vector3d::Zero(), at_rest(tilt), k * 0.01)) ==
           AccelBiasCalibration::Status::kCollecting)
      ++k;
    return cal.status();
  };
  EXPECT_EQ(collect("standing", {0, 0, 0}), AccelBiasCalibration::Status::kPostureDone);
  EXPECT_EQ(collect("forward", {0, 3 * kDeg, 0}), AccelBiasCalibration::Status::kRejected);
  EXPECT_NE(cal.message().find("forward is only 3.0 deg from standing"), std::string::npos)
      << cal.message();
  // the rejected posture can be collected again
  EXPECT_EQ(collect("forward", {0, 20 * kDeg, 0}), AccelBiasCalibration::Status::kPostureDone);
  EXPECT_EQ(cal.postures(), 2);
  EXPECT_FALSE(cal.solve());
  EXPECT_EQ(cal.message(), "accelerometer calibration needs 5 postures, got 2");
}

TEST(CalibrationPostures, TiltTheHeadWithBothSolesFlatAndInPlace) {
  const Kinematics kin(robot());
  JointVector p0 = JointVector::Zero();
  p0[kLHipPitch] = p0[kRHipPitch] = -15 * kDeg;
  p0[kLKnee] = p0[kRKnee] = 30 * kDeg;
  p0[kLAnklePitch] = p0[kRAnklePitch] = -15 * kDeg;
  auto postures = accel_calibration_postures(robot(), p0, 20.0);
  ASSERT_EQ(postures.size(), 5u);
  const Eigen::Isometry3d foot0 = kin.swing_foot_in_foot(p0, Side::kLeft);
  const Eigen::Vector3d up0 = kin.head_in_foot(p0, Side::kLeft).linear().col(2);
  for (const CalibrationPosture& p : postures) {
    SCOPED_TRACE(p.name);
    EXPECT_TRUE(robot().within_limits(p.q));
    const Eigen::Isometry3d foot = kin.swing_foot_in_foot(p.q, Side::kLeft);
    EXPECT_TRUE(foot.isApprox(foot0, 1e-6));  // the right sole flat, where it was
    const Eigen::Vector3d up = kin.head_in_foot(p.q, Side::kLeft).linear().col(2);
    const double tilt = std::acos(std::clamp(up.dot(up0), -1.0, 1.0)) / kDeg;
    EXPECT_NEAR(tilt, p.name == "standing" ? 0.0 : 20.0, 1e-6);
    // arms untouched
    for (int i = 0; i < kLHipYaw; ++i) EXPECT_EQ(p.q[i], p0[i]);
  }
  EXPECT_GT(kin.head_in_foot(postures[1].q, Side::kLeft).linear().col(2).x(), 0.3);  // forward
  EXPECT_GT(kin.head_in_foot(postures[3].q, Side::kLeft).linear().col(2).y(), 0.3);  // left
}

TEST(CalibrationFile, SavesAndLoadsBack) {
  ImuCalibration c;
  c.has_gyro = true;
  c.gyro_bias = Eigen::Vector3d(0.01, -0.02, 0.003);
  c.gyro_duration_s = 30;
  c.has_accel = true;
  c.accel_bias = Eigen::Vector3d(0.3, -0.25, 0.1);
  c.accel_postures = 5;
  c.accel_residual_m_s2 = 0.004;
  const std::string path = std::string(BIPEDLAB_BINARY_DIR) + "/test_imu_calibration.json";
  c.save(path);
  ImuCalibration back = ImuCalibration::load(path);
  EXPECT_TRUE(back.has_gyro && back.has_accel);
  EXPECT_EQ(back.gyro_bias, c.gyro_bias);
  EXPECT_EQ(back.accel_bias, c.accel_bias);
  EXPECT_EQ(back.accel_postures, 5);
  std::remove(path.c_str());
  // a gyro-only calibration
  ImuCalibration g = ImuCalibration::parse(
      R"({"format": "bipedlab-imu-calibration", "version": 1,
          "gyro": {"bias_rad_s": [0, 0, 0.01], "duration_s": 30}})",
      "g.json");
  EXPECT_TRUE(g.has_gyro);
  EXPECT_FALSE(g.has_accel);
  EXPECT_EQ(error_of([] { ImuCalibration().save("/nonexistent/dir/c.json"); }),
            "/nonexistent/dir/c.json: cannot open file for writing");
}

TEST(CalibrationFile, WrongFieldsOrDimensionsNameTheFileAndField) {
  auto parse = [](const std::string& body) {
    return error_of([&] {
      ImuCalibration::parse(R"({"format": "bipedlab-imu-calibration", "version": 1)" + body + "}",
                            "cal.json");
    });
  };
  EXPECT_EQ(parse(R"(, "gyro": {"bias_rad_s": [0, 0], "duration_s": 30})"),
            "cal.json: gyro.bias_rad_s: expected an array of 3 numbers, got an array of 2");
  EXPECT_EQ(parse(R"(, "accel": {"bias_m_s2": [0, "x", 0], "postures": 5, "residual_m_s2": 0})"),
            "cal.json: accel.bias_m_s2[1]: expected a number, got string");
  EXPECT_EQ(parse(R"(, "accel": {"bias_m_s2": [0, 0, 0], "residual_m_s2": 0})"),
            "cal.json: accel.postures: missing field");
  EXPECT_EQ(parse(R"(, "gyro": {"bias_rad_s": [0, 0, 0], "duration_s": 30, "temp": 3})"),
            "cal.json: gyro.temp: unknown field (known: bias_rad_s, duration_s)");
  EXPECT_EQ(parse(R"(, "gyro": {"bias_rad_s": [0, 0, 7], "duration_s": 30})"),
            "cal.json: gyro.bias_rad_s[2]: expected a number in [-1, 1], got 7");
  EXPECT_EQ(error_of([] {
              ImuCalibration::parse(R"({"format": "bipedlab-imu-calibration", "version": 2})",
                                    "v.json");
            }),
            "v.json: version: expected an integer in [1, 1], got 2");
  EXPECT_EQ(error_of([] { ImuCalibration::parse(R"({"format": "x", "version": 1})", "f.json"); }),
            "f.json: format: expected \"bipedlab-imu-calibration\"");
  EXPECT_EQ(error_of([] { ImuCalibration::load("/nonexistent/cal.json"); }),
            "/nonexistent/cal.json: cannot open file");
}
