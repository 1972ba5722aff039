// the initial gait: eq. 5.3 interpolation, the first cycle from standing, file validation
#include <gtest/gtest.h>

#include <fstream>
#include <nlohmann/json.hpp>

#include "core/config.h"
#include "core/gait.h"

using namespace bipedlab;

namespace {
const RobotDescription& robot() {
  static RobotDescription r = RobotDescription::load(RobotDescription::default_path());
  return r;
}

std::string load_error(const nlohmann::json& j, const std::string& name) {
  std::string path = testing::TempDir() + name;
  std::ofstream(path) << j.dump();
  try {
    Gait::load(path, robot());
  } catch (const ConfigError& e) {
    std::string m = e.what();
    EXPECT_EQ(m.rfind(path + ": ", 0), 0u) << m;
    return m.substr(path.size() + 2);
  }
  return "";
}

nlohmann::json shipped() {
  std::ifstream in(Gait::default_path());
  return nlohmann::json::parse(in);
}
}  // namespace

TEST(Gait, ShippedGaitLoadsWithinLimits) {
  Gait g = Gait::load(Gait::default_path(), robot());
  EXPECT_EQ(g.intervals, 20);  // thesis: N_i = 20
  for (const auto& p : g.postures) EXPECT_TRUE(robot().within_limits(p));
  EXPECT_NEAR(g.cycle_s(), 4 * 20 * g.interval_s, 1e-12);
}

TEST(Gait, InterpolationIsEquation53Exactly) {
  Gait g = Gait::load(Gait::default_path(), robot());
  const int n_i = g.intervals;
  // first cycle: p0 → p1 → p2 → p3 → p4
  for (int seg = 0; seg < 4; ++seg) {
    for (int j = 0; j < n_i; ++j) {
      JointVector want = ((n_i - j) * g.postures[static_cast<std::size_t>(seg)] +
                          j * g.postures[static_cast<std::size_t>(seg + 1)]) /
                         static_cast<double>(n_i);
      EXPECT_EQ(g.sample(seg * n_i + j), want) << "segment " << seg << " j " << j;
    }
  }
  // later cycles resume from p4: p4 → p1 → ... and never pass through p0 again
  for (int cycle = 1; cycle < 4; ++cycle) {
    long long base = 4LL * n_i * cycle;
    // at j = 0 eq. 5.3 is (N_i p4)/N_i: p4 up to rounding
    EXPECT_LT((g.sample(base) - g.postures[4]).cwiseAbs().maxCoeff(), 1e-15);
    for (int j = 0; j < n_i; ++j) {
      JointVector want = ((n_i - j) * g.postures[4] + j * g.postures[1]) / static_cast<double>(n_i);
      EXPECT_EQ(g.sample(base + j), want);
    }
    EXPECT_LT((g.sample(base + n_i) - g.postures[1]).cwiseAbs().maxCoeff(), 1e-15);
    EXPECT_LT((g.sample(base + 3 * n_i) - g.postures[3]).cwiseAbs().maxCoeff(), 1e-15);
  }
  EXPECT_LT((g.sample(0) - g.postures[0]).cwiseAbs().maxCoeff(), 1e-15);
  EXPECT_LT((g.sample(n_i) - g.postures[1]).cwiseAbs().maxCoeff(), 1e-15);
}

TEST(Gait, TimeIndexHoldsEachIntervalsSample) {
  Gait g = Gait::load(Gait::default_path(), robot());
  for (long long n = 0; n < 400; ++n) {
    double t0 = static_cast<double>(n) * g.interval_s;
    EXPECT_EQ(g.at_time(t0), g.sample(n)) << n;
    EXPECT_EQ(g.at_time(t0 + 0.5 * g.interval_s), g.sample(n)) << n;
  }
}

TEST(Gait, BadFilesAreRejectedNamingTheField) {
  auto j = shipped();
  j["postures_deg"]["p2"]["r_knee"] = 140;
  EXPECT_EQ(load_error(j, "gait_limit.json"),
            "postures_deg.p2.r_knee: 140° is outside the joint's limits [-5, 130]");
  j = shipped();
  j["postures_deg"]["p1"]["r_toe"] = 3;
  EXPECT_EQ(load_error(j, "gait_joint.json"), "postures_deg.p1.r_toe: unknown joint name");
  j = shipped();
  j["postures_deg"].erase("p4");
  EXPECT_EQ(load_error(j, "gait_p4.json"), "postures_deg.p4: missing field");
  j = shipped();
  j["intervals"] = 0;
  EXPECT_EQ(load_error(j, "gait_n.json"), "intervals: expected an integer in [1, 1000], got 0");
  j = shipped();
  j["postures_deg"]["p0"]["l_knee"] = "bent";
  EXPECT_EQ(load_error(j, "gait_str.json"),
            "postures_deg.p0.l_knee: expected a number, got string");
}
