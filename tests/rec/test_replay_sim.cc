// a session of the embedded simulated robot recorded through the RecordingLink, replayed
// through the estimator: the replay reproduces the robot's estimates exactly (the same code on
// the same raw data), also across a sim reset, and differs when the estimator's parameters do
#include <gtest/gtest.h>

#include <cstdio>

#include "core/estimator.h"
#include "jobs/control_link.h"
#include "jobs/embedded_robot.h"
#include "jobs/recording_link.h"
#include "rec/replay.h"
#include "rec/session_recorder.h"
#include "test_util.h"

namespace bipedlab {
namespace {

struct Recorded {
  rec::test::TempDir dir;
  std::string path;
  std::uint64_t frames = 0;
  Recorded() : path(dir.file("gait.blog")) { record(); }
  void record() {
    const std::string key = "test-key-test-key-test-key-0123";
    EmbeddedRobot robot(key, true, 3);
    net::ClientOptions o;
    o.key = key;
    o.port = robot.port();
    rec::SessionRecorder recorder(path, rec::SessionInfo::for_robot(robot.robot(), "test"));
    RecordingLink link(connect_link(o, true), recorder);
    std::string why;
    EXPECT_TRUE(link.send_mode(wire::MODE_GAIT, &why)) << why;
    wire::StateFrame f;
    for (int k = 0; k < 400; ++k) {
      if (k == 250) {
        EXPECT_TRUE(link.reset(5, &why)) << why;  // stood up again: the estimator resets
      }
      if (k == 252) {
        EXPECT_TRUE(link.send_mode(wire::MODE_GAIT, &why)) << why;
      }
      ASSERT_TRUE(link.step(nullptr, f, &why)) << why;
    }
    frames = recorder.frames();
    EXPECT_TRUE(recorder.close()) << recorder.error();
  }
};

Recorded& recorded() {
  static Recorded r;
  return r;
}

TEST(ReplayEstimator, ReproducesTheRecordedEstimatesExactly) {
  const RobotDescription robot = RobotDescription::load(RobotDescription::default_path());
  rec::LogReader log(recorded().path);
  const auto cfg = EstimatorConfig::load(EstimatorConfig::default_path());
  const rec::ReplayResult r = rec::replay_estimator(log, robot, cfg);
  EXPECT_TRUE(r.stop.clean);
  EXPECT_EQ(r.frames, 400u);
  EXPECT_EQ(recorded().frames, 400u);
  EXPECT_GT(r.compared, 300u);
  EXPECT_EQ(r.resets, 1u);
  EXPECT_FALSE(r.started_mid_run);  // recorded from the first step
  EXPECT_EQ(r.validity_mismatches, 0u);
  EXPECT_LE(r.max_abs_diff, 1e-9);
  EXPECT_TRUE(r.report["identical"].get<bool>()) << r.report.dump(1);
  ASSERT_TRUE(r.report.contains("truth"));
  const auto& t = r.report["truth"];
  EXPECT_DOUBLE_EQ(t["recorded"]["vel_rms_fused"].get<double>(),
                   t["replayed"]["vel_rms_fused"].get<double>());
  EXPECT_LT(t["replayed"]["vel_rms_fused"].get<double>(), 0.2);
}

TEST(ReplayEstimator, TheRollingContactModelReadsTheWalkCloserToTheTruth) {
  // the same walk re-estimated with the thesis's flat foot and with the rolling contact
  // (docs/estimator.md): over the walking frames the rolling model's velocity is nearer the
  // ground truth, and the walking section's speeds are the forward speeds of a walk
  const RobotDescription robot = RobotDescription::load(RobotDescription::default_path());
  auto flat = EstimatorConfig::load(EstimatorConfig::default_path());
  flat.contact = FootContact::kFlat;
  auto rolling = flat;
  rolling.contact = FootContact::kRolling;
  rec::LogReader log_a(recorded().path), log_b(recorded().path);
  const auto a = rec::replay_estimator(log_a, robot, flat).report["truth"]["replayed"]["walking"];
  const auto b =
      rec::replay_estimator(log_b, robot, rolling).report["truth"]["replayed"]["walking"];
  std::printf("walking flat %s\nwalking rolling %s\n", a.dump().c_str(), b.dump().c_str());
  EXPECT_GT(a["frames"].get<int>(), 300);
  EXPECT_EQ(a["frames"], b["frames"]);
  EXPECT_LT(b["vel_rms_km"].get<double>(), 0.8 * a["vel_rms_km"].get<double>());
  EXPECT_LT(b["vel_rms_fused"].get<double>(), 0.8 * a["vel_rms_fused"].get<double>());
  EXPECT_DOUBLE_EQ(a["speed_true_cm_s"].get<double>(), b["speed_true_cm_s"].get<double>());
  EXPECT_GT(a["speed_true_cm_s"].get<double>(), 0.5);  // it walked forward
}

TEST(ReplayEstimator, OtherParametersGiveOtherEstimates) {
  const RobotDescription robot = RobotDescription::load(RobotDescription::default_path());
  rec::LogReader log(recorded().path);
  auto cfg = EstimatorConfig::load(EstimatorConfig::default_path());
  cfg.beta_v = 0.05;
  const rec::ReplayResult r = rec::replay_estimator(log, robot, cfg);
  EXPECT_GT(r.compared, 300u);
  EXPECT_GT(r.max_abs_diff, 1e-4);
  EXPECT_FALSE(r.report["identical"].get<bool>());
}

}  // namespace
}  // namespace bipedlab
