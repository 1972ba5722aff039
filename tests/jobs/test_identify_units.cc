// identify's pure parts (docs/identify.md): the parameter list, the overlay, the routine's targets
#include <gtest/gtest.h>

#include "core/cli.h"
#include "jobs/identify_params.h"
#include "jobs/identify_routine.h"
#include "sim/sim_config.h"

using namespace bipedlab;

TEST(IdentifyParams, UnknownOrRepeatedNamesAreRefusedNamingThem) {
  EXPECT_EQ(parse_ident_params("strength_scale,mass_scale").size(), 2u);
  try {
    parse_ident_params("strength_scale,stiffness");
    FAIL();
  } catch (const UsageError& e) {
    EXPECT_NE(std::string(e.what()).find("unknown parameter 'stiffness'"), std::string::npos);
  }
  EXPECT_THROW(parse_ident_params("mass_scale,mass_scale"), UsageError);
  EXPECT_THROW(parse_ident_params(""), UsageError);
  // the overlay keeps an integer parameter an integer, so sim.json's validation takes it
  const nlohmann::json o =
      param_overlay(parse_ident_params("compliance_slope,friction_scale"), {39.6, 0.8});
  EXPECT_EQ(o["servo"]["compliance_slope"], 40);
  EXPECT_NO_THROW(sim::SimConfig::load(sim::SimConfig::default_path(), o));
}

TEST(IdentifyRoutine, TargetsStartAndEndAtP0AndStepTheArms) {
  const RobotDescription robot = RobotDescription::load(RobotDescription::default_path());
  const Routine r = Routine::load(Routine::default_path(), robot);
  const JointVector p0 = Gait::load(Gait::default_path(), robot).postures[0];
  for (const RoutineSegment& s : r.segments) {
    if (s.kind != RoutineSegment::Kind::kSweep) continue;
    EXPECT_LT((routine_targets(s, 0.0, p0) - p0).norm(), 1e-12) << s.name;
    EXPECT_LT((routine_targets(s, s.duration_s, p0) - p0).norm(), 1e-12) << s.name;
    double peak = 0.0;
    for (double t = 0.0; t < s.duration_s; t += 0.01)
      peak = std::max(peak, (routine_targets(s, t, p0) - p0).cwiseAbs().maxCoeff());
    EXPECT_NEAR(peak, s.amplitude.cwiseAbs().maxCoeff(), 0.02) << s.name;
  }
  const RoutineSegment& steps = r.segments[1];
  ASSERT_EQ(steps.kind, RoutineSegment::Kind::kSteps);
  EXPECT_EQ(routine_targets(steps, 0.1, p0), p0 + steps.amplitude);
  EXPECT_EQ(routine_targets(steps, 0.5, p0), p0);
}
