// the evaluation suite (jobs/evaluate.h): its figures against a direct `walk` of the same seeds,
// the same on one core and two, a condition's overlay in the simulated robot, a push at its time
// with its impulse
#include <gtest/gtest.h>

#include <array>
#include <cstdio>
#include <memory>

#include "core/config.h"
#include "core/estimator.h"
#include "jobs/embedded_robot.h"
#include "jobs/evaluate.h"
#include "jobs/open_robot.h"
#include "net/convert.h"

using namespace bipedlab;

namespace {
// the last stdout line of a command (its --json report)
nlohmann::json run_json(const std::string& cmd) {
  std::unique_ptr<FILE, int (*)(FILE*)> p(popen(cmd.c_str(), "r"), pclose);
  std::string out, line;
  std::array<char, 4096> buf{};
  while (p && fgets(buf.data(), int(buf.size()), p.get())) out += buf.data();
  const std::size_t end = out.find_last_not_of('\n');
  const std::size_t start = out.rfind('\n', end);
  return nlohmann::json::parse(out.substr(start == std::string::npos ? 0 : start + 1));
}

EvalSuite tiny_suite() {
  return EvalSuite::parse(R"({"robots": 2, "seed": 5, "conditions": [
      {"name": "nominal", "durations_s": [3, 2]},
      {"name": "slippery", "sim": {"physics": {"friction_scale": 0.6}}, "durations_s": [2],
       "push": {"impulse_ns": 0.2, "every_s": 1}}]})",
                          "tiny.json");
}
}  // namespace

TEST(Evaluate, TheInitialGaitsFiguresAreADirectWalksOfTheSameSeedsOnOneCoreOrTwo) {
  const EvalSuite suite = tiny_suite();
  EvalSubject gait;
  gait.gait_mode = true;
  EvalOptions two;
  two.robots = 2;
  two.seed = 5;
  const nlohmann::json r = evaluate(gait, suite, two);
  ASSERT_EQ(r["walks"].size(), 2u * 3u);
  // robot 1's first nominal walk is `walk --gait-mode --seed 6 --duration 3`
  const nlohmann::json direct = run_json(std::string(BIPEDLAB_BIN) +
                                         " --headless walk --gait-mode --seed 6 --duration 3 "
                                         "--quiet --json");
  const nlohmann::json* w = nullptr;
  for (const nlohmann::json& x : r["walks"])
    if (x["condition"] == "nominal" && x["robot"] == 1 && x["walk_length_s"] == 3.0) w = &x;
  ASSERT_NE(w, nullptr);
  for (const char* k : {"speed_cm_s", "distance_m", "falls", "heading_change_deg", "duration_s"})
    EXPECT_EQ((*w)[k], direct[k]) << k;
  // the walks are independent: one thread gives the same figures as two
  EvalOptions one = two;
  one.threads = 1;
  nlohmann::json r1 = evaluate(gait, suite, one);
  for (nlohmann::json* x : {&r1, const_cast<nlohmann::json*>(&r)}) {
    x->erase("wall_seconds");
    x->erase("threads");
  }
  EXPECT_EQ(r1.dump(), r.dump());
  // the figures are the walks': the nominal condition's speed is its walks' mean
  double sum = 0.0;
  for (const nlohmann::json& x : r["walks"])
    if (x["condition"] == "nominal") sum += x["speed_cm_s"].get<double>();
  EXPECT_NEAR(r["conditions"][0]["speed_cm_s"].get<double>(), sum / 4.0, 1e-12);
  EXPECT_EQ(r["conditions"][0]["lengths"].size(), 2u);
  EXPECT_GT(r["conditions"][1]["walks"].get<int>(), 0);
  for (const nlohmann::json& x : r["walks"])
    if (x["condition"] == "slippery") {
      EXPECT_EQ(x["pushes"], 1);  // one in [1, 2) s
    }
}

TEST(Evaluate, AConditionsOverlayChangesTheSimulatedRobot) {
  EmbeddedRobot nominal("k", true, 1);
  EmbeddedRobot changed("k", true, 1, 0, "",
                        {{"physics", {{"friction_scale", 0.6}, {"mass_scale", 1.1}}}});
  const mjModel* a = nominal.backend().mj_model();
  const mjModel* b = changed.backend().mj_model();
  ASSERT_EQ(a->ngeom, b->ngeom);
  for (int g = 0; g < a->ngeom; ++g)
    EXPECT_DOUBLE_EQ(b->geom_friction[3 * g], 0.6 * a->geom_friction[3 * g]) << g;
  EXPECT_NEAR(changed.backend().total_mass_kg(), 1.1 * nominal.backend().total_mass_kg(), 1e-9);
  // an overlay the sim config refuses names the field
  try {
    EmbeddedRobot bad("k", true, 1, 0, "", {{"physics", {{"friction_scale", -1}}}});
    FAIL() << "a negative friction scale was accepted";
  } catch (const ConfigError& e) {
    EXPECT_NE(std::string(e.what()).find("physics.friction_scale"), std::string::npos);
  }
}

TEST(Evaluate, APushIsAppliedAtItsTimeWithItsImpulse) {
  // the schedule: one push in each interval after the first second, horizontal, F·Δt = J
  EvalCondition c;
  c.push_impulse_ns = 0.2;
  c.push_every_s = 5.0;
  c.push_s = 0.05;
  const std::vector<WalkConfig::Push> p = push_schedule(c, 21.0, 7);
  ASSERT_EQ(p.size(), 4u);
  for (std::size_t i = 0; i < p.size(); ++i) {
    EXPECT_GE(p[i].t_s, 1.0 + 5.0 * double(i));
    EXPECT_LT(p[i].t_s, 1.0 + 5.0 * double(i + 1));
    EXPECT_EQ(p[i].force.z(), 0.0);
    EXPECT_NEAR(p[i].force.norm() * p[i].duration_s, 0.2, 1e-12);
  }
  EXPECT_EQ(push_schedule(c, 21.0, 7)[2].t_s, p[2].t_s);  // seeded
  // on the robot: a standing robot pushed sideways at 1 s moves only after it, by about J/m
  RobotSpec spec;
  spec.key = "k";
  RobotHandle h = open_robot(spec);
  wire::StateFrame f;
  std::string why;
  ASSERT_TRUE(stand_up(*h.link, 3, 1.0, f, &why)) << why;
  const double y0 = f.truth().base_pos().y();
  for (int k = 0; k < 100; ++k) ASSERT_TRUE(h.link->step(nullptr, f, &why)) << why;
  EXPECT_NEAR(f.truth().base_pos().y(), y0, 1e-3);  // still before the push
  const double mass = h.embedded->backend().total_mass_kg();
  ASSERT_TRUE(h.link->push("torso", {0.0, 0.2 / 0.05, 0.0}, 0.05, &why)) << why;
  for (int k = 0; k < 5; ++k) ASSERT_TRUE(h.link->step(nullptr, f, &why)) << why;
  const double y1 = f.truth().base_pos().y();
  for (int k = 0; k < 2; ++k) ASSERT_TRUE(h.link->step(nullptr, f, &why)) << why;
  const double v = (f.truth().base_pos().y() - y1) / 0.02;  // just after the push
  EXPECT_GT(v, 0.3 * 0.2 / mass) << "J/m " << 0.2 / mass;
  EXPECT_LT(v, 3.0 * 0.2 / mass) << "J/m " << 0.2 / mass;
}

TEST(Evaluate, TheSpeedUntilTheFirstFallCountsOnlyTheWalkBeforeIt) {
  // shoves the initial gait cannot take: its walks fall, are stood up and walk on
  const char* shoved = R"({"robots": 1, "seed": 3, "conditions": [
      {"name": "shoved", "durations_s": [%s], "push": {"impulse_ns": 2.5, "every_s": 1.5}}]})";
  auto suite = [&](const std::string& d) {
    std::string text(shoved);
    text.replace(text.find("%s"), 2, d);
    return EvalSuite::parse(text, "shoved.json");
  };
  EvalSubject gait;
  gait.gait_mode = true;
  EvalOptions o;
  o.robots = 1;
  o.seed = 3;
  const nlohmann::json r = evaluate(gait, suite("6"), o);
  const nlohmann::json& w = r["walks"][0];
  ASSERT_GT(w["falls"].get<int>(), 0) << "the shoves did not make the gait fall";
  const double t1 = w["fall_events"][0]["t_s"].get<double>();
  const double before = w["distance_before_fall_m"].get<double>();
  EXPECT_NEAR(w["speed_until_fall_cm_s"].get<double>(),
              100.0 * before / w["duration_s"].get<double>(), 1e-9);
  EXPECT_NE(before, w["distance_m"].get<double>());  // it walked on after the fall
  // the same robot and shoves walked only up to the fall time cover that distance
  char d[32];
  std::snprintf(d, sizeof d, "%.2f", t1);
  const nlohmann::json cut = evaluate(gait, suite(d), o)["walks"][0];
  EXPECT_NEAR(cut["distance_m"].get<double>(), before, 1e-9);
  // the condition's figure is the walks' mean; a walk without a fall counts all of its distance
  EXPECT_EQ(r["conditions"][0]["speed_until_fall_cm_s"], w["speed_until_fall_cm_s"]);
  const nlohmann::json calm = evaluate(gait, tiny_suite(), o);
  for (const nlohmann::json& x : calm["walks"])
    if (x["falls"] == 0) {
      EXPECT_EQ(x["speed_until_fall_cm_s"], x["speed_cm_s"]);
    }
}

TEST(Evaluate, ARobotWalksWithThePolicysOwnEstimatorConfigEvenWhenItsFileIsGone) {
  // a policy carries its estimator's config beside the file it was read from: the robot a walk
  // or an evaluation opens takes the config, so a policy moved to another machine (or whose file
  // changed since) walks with the estimator it learned with
  RobotSpec spec;
  spec.key = private_key();
  spec.estimator = "/nonexistent/estimator.json";
  spec.estimator_json = ConfigNode::load_file(EstimatorConfig::default_path()).json();
  EXPECT_NO_THROW(open_robot(spec));
  spec.estimator_json = nullptr;  // the file alone: it is not there
  EXPECT_THROW(open_robot(spec), ConfigError);
}
