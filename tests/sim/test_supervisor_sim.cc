// the supervisor driving the simulated robot in lockstep: stand → gait walks, the external
// mode's watchdog stands the robot safely, relax collapses it and standing up never jumps
#include <gtest/gtest.h>

#include <cmath>
#include <memory>

#include "core/ax12.h"
#include "core/gait.h"
#include "core/supervisor.h"
#include "sim/sim_backend.h"
#include "tests/core/robot_fixture.h"

using namespace bipedlab;
using namespace bipedlab::sim;

using bipedlab::test::angles;
using bipedlab::test::gait;
using bipedlab::test::max_abs;
using bipedlab::test::robot;

namespace {
constexpr double kDeg = M_PI / 180.0;
constexpr double kUnit = ax12::kDegPerPositionUnit * kDeg;

std::shared_ptr<const RobotModel> model() {
  static auto m = RobotModel::load(RobotModel::default_path(), robot());
  return m;
}

// the simulated robot standing in p0, in lockstep, and the supervisor that drives it
struct SimRig {
  std::unique_ptr<SimBackend> backend;
  Supervisor sup;
  RawState state;
  ServoCommand last;
  explicit SimRig(SupervisorConfig cfg = {}, std::uint64_t seed = 1)
      : backend(std::make_unique<SimBackend>(
            robot(), model(), SimConfig::load(SimConfig::default_path()), seed, Clock::kLockstep)),
        sup(robot(), gait(), cfg) {
    EXPECT_EQ(backend->configure(), Result::kOk);
    backend->set_standing_posture(gait().postures[0]);
    backend->reset(seed);
    EXPECT_EQ(backend->activate(), Result::kOk);
    // the first reading: the robot as it stands
    EXPECT_EQ(backend->read(state), Result::kOk) << backend->last_error();
  }
  double t() const { return state.time; }
  JointVector measured() const { return joint_angles(robot(), state); }
  const GroundTruth& truth() const { return backend->ground_truth(); }
  // one control step: the supervisor's command from the latest reading, then the next tick
  bool step() {
    last = sup.update(state.time, measured());
    const bool ok = backend->write(last) == Result::kOk && backend->read(state) == Result::kOk;
    EXPECT_TRUE(ok) << backend->last_error();
    return ok;
  }
};
}  // namespace

TEST(SupervisorSim, StandThenGaitWalksForwardWithoutAFall) {
  SimRig r;
  r.sup.request_mode(Mode::kStand, r.t());
  for (int n = 0; n < 200; ++n) ASSERT_TRUE(r.step());
  ASSERT_EQ(r.sup.status(), "stand");
  const double x0 = r.truth().base_pos.x();
  r.sup.request_mode(Mode::kGait, r.t());
  const double t0 = r.t();
  bool fell = false;
  while (r.t() < t0 + 20.0) {
    ASSERT_TRUE(r.step());
    fell = fell || r.truth().fallen;
  }
  EXPECT_EQ(r.sup.status(), "gait");
  EXPECT_FALSE(fell);
  const double walked = r.truth().base_pos.x() - x0;
  RecordProperty("walked_m", std::to_string(walked));
  EXPECT_GT(walked, 0.20);
}

TEST(SupervisorSim, WatchdogHoldsThenStandsSlowlyWithoutAFall) {
  SimRig r;
  const JointVector p0 = gait().postures[0];
  r.sup.request_mode(Mode::kExternal, r.t());
  const double t0 = r.t();
  double last_sent = t0;
  while (r.t() < t0 + 1.0 - 1e-9) {
    last_sent = r.t();
    r.sup.external_targets(p0, last_sent + 0.05, last_sent);
    ASSERT_TRUE(r.step());
    ASSERT_FALSE(r.sup.watchdog_holding()) << "t = " << r.t();
  }
  ASSERT_EQ(r.sup.status(), "external");
  // silence: HOLD 0.1 s after the last target, the safe action 1 s after it (sim clock)
  double hold_t = -1.0, safe_t = -1.0;
  bool fell = false;
  while (r.t() < last_sent + 4.0) {
    const double t = r.t();
    ASSERT_TRUE(r.step());
    if (hold_t < 0 && r.sup.watchdog_holding()) {
      hold_t = t;
      EXPECT_EQ(r.sup.status(), "external: HOLD (watchdog)");
    }
    if (safe_t < 0 && r.sup.watchdog_safe_action()) {
      safe_t = t;
      EXPECT_EQ(r.sup.status(), "external: stand (watchdog)");
    }
    fell = fell || r.truth().fallen;
  }
  EXPECT_NEAR(hold_t - last_sent, 0.1, 0.01 + 1e-9);
  EXPECT_NEAR(safe_t - last_sent, 1.0, 0.01 + 1e-9);
  EXPECT_FALSE(fell);
  EXPECT_LT(max_abs(r.truth().q - p0), 3.0 * kDeg);
}

TEST(SupervisorSim, RelaxCollapsesAndStandingUpNeverJumps) {
  SimRig r;
  r.sup.request_mode(Mode::kRelax, r.t());
  for (int n = 0; n < 300; ++n) {
    ASSERT_TRUE(r.step());
    for (bool on : r.last.torque_enable) ASSERT_FALSE(on);
  }
  EXPECT_LT(r.truth().base_pos.z(), 0.15);
  // stand up from the collapsed robot: the first command is where it lies
  SupervisorConfig cfg;
  r.sup.request_mode(Mode::kStand, r.t());
  const JointVector lying = r.measured();
  ASSERT_TRUE(r.step());
  EXPECT_LE(max_abs(angles(r.last) - lying), kUnit + cfg.transition_speed_rad_s * 0.01 + 1e-9);
  // and every later command moves at most one capped step (plus a unit of rounding)
  JointVector prev = angles(r.last);
  for (int n = 0; n < 300; ++n) {
    ASSERT_TRUE(r.step());
    for (bool on : r.last.torque_enable) ASSERT_TRUE(on);
    const JointVector q = angles(r.last);
    ASSERT_LE(max_abs(q - prev), kUnit + cfg.transition_speed_rad_s * 0.01 + 1e-9);
    prev = q;
  }
}
