// domain randomisation through the protocol: a reset's physics changes the simulated robot it
// stands up (friction, masses, servo strength, battery), the next reset without it restores the
// sim config's, a variation out of range is refused with the field named; learn.randomize's
// draws (physics and pushes) stay in their ranges and depend on the seed only
#include <gtest/gtest.h>
#include <mujoco/mujoco.h>

#include "jobs/control_link.h"
#include "jobs/embedded_robot.h"
#include "jobs/experiment_config.h"
#include "jobs/robot_variation.h"

using namespace bipedlab;

namespace {

struct Robot {
  std::string key = "test-key-test-key-test-key-0123";
  EmbeddedRobot robot{key, true, 5};
  std::unique_ptr<ControlLink> link;
  Robot() {
    net::ClientOptions o;
    o.key = key;
    o.port = robot.port();
    link = connect_link(o, true);
  }
  // one step after a reset: the frame's battery voltage (V) as the servos report it
  double volts_after(const PhysicsVariation* p) {
    std::string why;
    EXPECT_TRUE(link->reset(7, &why, p)) << why;
    wire::StateFrame f;
    EXPECT_TRUE(link->step(nullptr, f, &why)) << why;
    return 0.1 * f.servos(0).voltage_dv();
  }
};

}  // namespace

TEST(RobotVariation, AResetsPhysicsChangesTheRobotUntilTheNextReset) {
  Robot r;
  const mjModel* m = r.robot.backend().mj_model();
  const double f0 = m->geom_friction[0], kg0 = r.robot.backend().total_mass_kg();
  PhysicsVariation p;
  p.friction_scale = 0.6;
  p.mass_scale = 1.1;
  p.voltage = 11.0;
  EXPECT_NEAR(r.volts_after(&p), 11.0, 0.1);
  EXPECT_DOUBLE_EQ(m->geom_friction[0], 0.6 * f0);
  EXPECT_NEAR(r.robot.backend().total_mass_kg(), 1.1 * kg0, 1e-9);
  // the next reset without physics: the sim config's robot again
  EXPECT_NEAR(r.volts_after(nullptr), 12.0, 0.1);
  EXPECT_DOUBLE_EQ(m->geom_friction[0], f0);
  EXPECT_NEAR(r.robot.backend().total_mass_kg(), kg0, 1e-9);
}

TEST(RobotVariation, AWeakerRobotSagsFurtherInTheSameStance) {
  // the same standing start with the servos at 0.6 of their strength: the compliant servos
  // (torque ∝ error up to a lower cap) let the torso sink further under the same weight
  Robot r;
  std::string why;
  auto sag = [&](const PhysicsVariation* p) {
    EXPECT_TRUE(r.link->reset(7, &why, p)) << why;
    wire::StateFrame f;
    for (int k = 0; k < 100; ++k) EXPECT_TRUE(r.link->step(nullptr, f, &why)) << why;
    return r.robot.backend().ground_truth().base_pos.z();
  };
  PhysicsVariation weak;
  weak.strength_scale = 0.6;
  const double z_nominal = sag(nullptr), z_weak = sag(&weak);
  EXPECT_LT(z_weak, z_nominal - 1e-4);
}

TEST(RobotVariation, AVariationOutOfItsRangeIsRefusedNamingTheField) {
  Robot r;
  PhysicsVariation p;
  p.strength_scale = 9.0;
  std::string why;
  EXPECT_FALSE(r.link->reset(7, &why, &p));
  EXPECT_NE(why.find("physics.strength_scale"), std::string::npos) << why;
  p = PhysicsVariation{};
  p.voltage = 3.0;
  EXPECT_FALSE(r.link->reset(7, &why, &p));
  EXPECT_NE(why.find("physics.voltage"), std::string::npos) << why;
  // the resident refuses it too (a client that does not check): the step after it says why
  wire::SimControl sc;
  sc.mutable_reset()->set_seed(7);
  sc.mutable_reset()->mutable_physics()->set_mass_scale(-1.0);
  ASSERT_TRUE(r.link->sim_control(sc, &why)) << why;
  wire::StateFrame f;
  EXPECT_FALSE(r.link->step(nullptr, f, &why));
  EXPECT_NE(why.find("SimReset: physics.mass_scale out of its range"), std::string::npos) << why;
  // the link still works
  EXPECT_TRUE(r.link->reset(7, &why, nullptr)) << why;
  EXPECT_TRUE(r.link->step(nullptr, f, &why)) << why;
}

TEST(RobotVariation, DrawsStayInTheirRangesAndDependOnTheSeedOnly) {
  RobotVariation v;
  v.friction = 0.4;
  v.mass = 0.1;
  v.strength = 0.15;
  v.voltage_min = 11.0;
  v.voltage_max = 12.6;
  double lo = 9, hi = 0;
  for (std::uint64_t s = 0; s < 2000; ++s) {
    const PhysicsVariation p = draw_physics(v, s);
    EXPECT_EQ(p.invalid(), "");
    EXPECT_GE(p.friction_scale, 0.6);
    EXPECT_LE(p.friction_scale, 1.4);
    EXPECT_GE(p.mass_scale, 0.9);
    EXPECT_LE(p.mass_scale, 1.1);
    EXPECT_GE(p.strength_scale, 0.85);
    EXPECT_LE(p.strength_scale, 1.15);
    EXPECT_GE(p.voltage, 11.0);
    EXPECT_LE(p.voltage, 12.6);
    lo = std::min(lo, p.friction_scale), hi = std::max(hi, p.friction_scale);
  }
  EXPECT_LT(lo, 0.62);  // the range is covered
  EXPECT_GT(hi, 1.38);
  const PhysicsVariation a = draw_physics(v, 42), b = draw_physics(v, 42);
  EXPECT_EQ(a.friction_scale, b.friction_scale);
  EXPECT_EQ(a.voltage, b.voltage);
  // a range of 0 fixes its factor without changing the others' draws
  RobotVariation w = v;
  w.mass = 0.0;
  const PhysicsVariation c = draw_physics(w, 42);
  EXPECT_EQ(c.mass_scale, 1.0);
  EXPECT_EQ(c.friction_scale, a.friction_scale);
  EXPECT_EQ(c.strength_scale, a.strength_scale);
}

TEST(RobotVariation, PushesFallOncePerIntervalWithDrawnSizesAndDirections) {
  RobotVariation v;
  v.push_ns = 0.4;
  v.push_every_s = 10.0;
  EXPECT_TRUE(v.pushes());
  EXPECT_FALSE(v.any());  // the physics stays the config's
  double smallest = 1e9, largest = 0.0, sx = 0.0, sy = 0.0;
  int n = 0;
  for (std::uint64_t s = 0; s < 500; ++s) {
    const std::vector<TorsoPush> p = draw_pushes(v, 20.0, s);
    ASSERT_LE(p.size(), 2u);  // one in [1, 11), one in [11, 21) if before the walk's end
    for (std::size_t i = 0; i < p.size(); ++i) {
      const double lo = 1.0 + 10.0 * double(i);
      EXPECT_GE(p[i].t_s, lo);
      EXPECT_LT(p[i].t_s, std::min(lo + 10.0, 20.0));
      EXPECT_DOUBLE_EQ(p[i].duration_s, 0.1);
      EXPECT_EQ(p[i].force.z(), 0.0);
      const double impulse = p[i].force.norm() * p[i].duration_s;
      EXPECT_LE(impulse, 0.4 + 1e-12);
      smallest = std::min(smallest, impulse), largest = std::max(largest, impulse);
      sx += p[i].force.x() / p[i].force.norm(), sy += p[i].force.y() / p[i].force.norm();
      ++n;
    }
  }
  EXPECT_GT(n, 900);          // the second push falls inside the walk about 9 times in 10
  EXPECT_LT(smallest, 0.02);  // sizes cover [0, push_ns]
  EXPECT_GT(largest, 0.38);
  EXPECT_LT(std::hypot(sx, sy) / n, 0.1);  // no direction preferred
  // the same seed, the same pushes; another seed, others
  const std::vector<TorsoPush> a = draw_pushes(v, 20.0, 42), b = draw_pushes(v, 20.0, 42);
  ASSERT_EQ(a.size(), b.size());
  EXPECT_EQ(a[0].t_s, b[0].t_s);
  EXPECT_EQ(a[0].force, b[0].force);
  EXPECT_NE(draw_pushes(v, 20.0, 43)[0].t_s, a[0].t_s);
  // without push_ns: none; the evaluation's fixed-size schedule: every push of the full size
  EXPECT_TRUE(draw_pushes(RobotVariation{}, 20.0, 42).empty());
  for (const TorsoPush& p : draw_pushes(0.3, 5.0, 0.1, 60.0, 42, false))
    EXPECT_NEAR(p.force.norm() * p.duration_s, 0.3, 1e-12);
}

TEST(RobotVariation, BadRandomizeKeysAreRefusedNamingTheKey) {
  auto refused = [](const std::string& learn, const std::string& what) {
    try {
      ExperimentConfig::parse(R"({"learn": {"randomize": )" + learn + "}}", "t.json");
      ADD_FAILURE() << learn << " was accepted";
    } catch (const ConfigError& e) {
      EXPECT_NE(std::string(e.what()).find(what), std::string::npos) << e.what();
    }
  };
  refused(R"({"friction": 0.9})", "learn.randomize.friction");
  refused(R"({"gravity": 0.1})", "gravity");
  refused(R"({"voltage_min": 4, "voltage_max": 12})", "voltage_min");
  refused(R"({"voltage_min": 12, "voltage_max": 11})", "voltage_max");
  refused(R"({"push_ns": -0.1})", "learn.randomize.push_ns");
  refused(R"({"push_ns": 0.3, "push_every_s": 0})", "learn.randomize.push_every_s");
  const ExperimentConfig c = ExperimentConfig::parse(
      R"({"learn": {"randomize": {"strength": 0.15, "voltage_min": 11, "voltage_max": 12.6}}})",
      "t.json");
  EXPECT_TRUE(c.randomize.any());
  EXPECT_DOUBLE_EQ(c.randomize.strength, 0.15);
  EXPECT_FALSE(ExperimentConfig().randomize.any());  // off by default: the thesis's one robot
}
