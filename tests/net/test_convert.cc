#include <gtest/gtest.h>

#include "net/convert.h"

using namespace bipedlab;

TEST(Convert, BusHealthReachesTheStateFramesCounters) {
  const RobotDescription robot =
      RobotDescription::load(std::string(BIPEDLAB_SOURCE_RESOURCES) + "/robot/bioloid.json");
  LoopSnapshot s;
  s.bus.timeouts = 3;
  s.bus.checksum_errors = 2;
  s.bus.device_errors = 1;
  s.bus.cycle_ms_max = 4.5;
  s.bus.fault = "servo ID 12 (l_hip_pitch): 3 consecutive timeouts";
  wire::StateFrame f;
  net::fill_state(s, robot, false, &f);
  EXPECT_EQ(f.counters().bus_timeouts(), 3u);
  EXPECT_EQ(f.counters().bus_checksum_errors(), 2u);
  EXPECT_EQ(f.counters().bus_device_errors(), 1u);
  EXPECT_DOUBLE_EQ(f.counters().bus_cycle_ms_max(), 4.5);
  EXPECT_EQ(f.counters().backend_fault(), s.bus.fault);
  // a simulator's snapshot: no bus, no fault
  wire::StateFrame g;
  net::fill_state(LoopSnapshot{}, robot, false, &g);
  EXPECT_EQ(g.counters().bus_timeouts(), 0u);
  EXPECT_TRUE(g.counters().backend_fault().empty());
}
