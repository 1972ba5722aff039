// fall protection and get-up on the simulated robot in lockstep (docs/falls.md): the nominal
// gait walk and the pushes it survives never trigger the protection; pushed over, the robot is
// protected before the estimator's own fall flag and its impact loads stay within the protection's
// torque limit, far below the unprotected falls'; it gets up from both sides
#include <gtest/gtest.h>

#include "app/fall_trials.h"

using namespace bipedlab;

TEST(FallsSim, NominalGaitWalkOf60sNeverTriggersTheProtection) {
  FallRig rig(1, SupervisorConfig{});
  rig.reset(11, Mode::kStand);
  rig.run(1.0);
  ASSERT_TRUE(rig.request(Mode::kGait));
  rig.run(60.0);
  EXPECT_EQ(rig.snap().mode, Mode::kGait) << rig.snap().status;
  EXPECT_EQ(rig.snap().protections, 0u);
  EXPECT_FALSE(rig.snap().truth.fallen);
}

TEST(FallsSim, PushedOverItIsProtectedEarlyWithLoadsWithinTheTorqueLimit) {
  const SupervisorConfig on;
  SupervisorConfig off;
  off.protection.enabled = false;
  FallRig with(1, on), without(1, off);
  // the servo's output torque, and so its present load, is capped by the torque limit; the sim
  // reports the load against the stall torque at the battery's voltage, the limit against the
  // nominal one (measured: at most 0.262 for a limit of 250/1023 = 0.244)
  const double cap = 1.1 * on.protection.torque_limit / 1023.0;
  double sum_on = 0.0, sum_off = 0.0;
  for (int k = 0; k < 4; ++k) {
    const FallSpec spec = fall_spec(1, k);
    const std::uint64_t seed = 1000 + static_cast<std::uint64_t>(k);
    const FallResult a = run_fall(with, spec, seed);
    const FallResult b = run_fall(without, spec, seed);
    ASSERT_TRUE(a.fell && b.fell) << k;
    EXPECT_TRUE(a.protected_) << k;
    EXPECT_FALSE(b.protected_) << k;
    // the predictor fires no later than the estimator's detection
    EXPECT_GE(a.detected_s, 0.0) << k;
    EXPECT_LE(a.engaged_s, a.detected_s) << k;
    EXPECT_LE(a.peak_load, cap) << k;
    sum_on += a.peak_load;
    sum_off += b.peak_load;
  }
  // measured: 0.25 with the protection, 0.78 without over the 10 falls of `falls --seed 1`
  EXPECT_LT(sum_on, 0.6 * sum_off);
}

TEST(FallsSim, GetsUpFromBothSides) {
  FallRig rig(1, SupervisorConfig{});
  for (const bool front : {true, false}) {
    for (int k = 0; k < 2; ++k) {
      const GetupResult r =
          run_getup(rig, getup_spec(1, k, front), 2000 + static_cast<std::uint64_t>(k));
      ASSERT_TRUE(r.fell) << front << k;
      EXPECT_TRUE(r.success) << (front ? "front " : "back ") << k << ": " << r.status << ", tilt "
                             << r.final_tilt_deg;
    }
  }
}

TEST(FallsSim, APushItSurvivesNeverTriggersTheProtection) {
  // 4 and 6 N for 0.1 s, standing and walking, in four directions: some it survives, some not
  // (measured over 64 pushes of 4-10 N: 38 survived and none of them triggered the protection,
  // the 26 falls were all protected)
  SupervisorConfig off;
  off.protection.enabled = false;
  FallRig with(1, SupervisorConfig{}), without(1, off);
  int survived = 0;
  for (int k = 0; k < 8; ++k) {
    for (const double f : {4.0, 6.0}) {
      FallSpec spec = fall_spec(1, k);
      spec.force_n = f;
      const std::uint64_t seed = 500 + static_cast<std::uint64_t>(k);
      const FallResult a = run_fall(with, spec, seed, 3.0);
      const FallResult b = run_fall(without, spec, seed, 3.0);
      EXPECT_EQ(a.protected_, b.fell) << k << " " << f;
      EXPECT_EQ(a.fell, b.fell) << k << " " << f;
      if (!b.fell) ++survived;
    }
  }
  EXPECT_GE(survived, 8);
}
