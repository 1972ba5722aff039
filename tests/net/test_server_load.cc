// load: 8 observers + 1 controller for 30 s at 100 Hz, the controller loses at most 0.1 %
// of its frames (run serially: it measures the machine as much as the code)
#include <gtest/gtest.h>

#include <chrono>
#include <mutex>
#include <thread>

#include "jobs/embedded_robot.h"
#include "net/client.h"
#include "tests/net/support.h"

using namespace bipedlab;
using namespace bipedlab::net;
using namespace bipedlab::net::test;

TEST(ServerLoad, EightObserversAndAControllerFor30Seconds) {
  EmbeddedRobot robot(kKey, false);
  Client ctl(opts(robot.port(), true));
  ASSERT_TRUE(ctl.connect()) << ctl.error();
  std::vector<std::unique_ptr<Client>> obs;
  for (int i = 0; i < 8; ++i) {
    obs.push_back(std::make_unique<Client>(opts(robot.port())));
    ASSERT_TRUE(obs.back()->connect()) << obs.back()->error();
  }
  std::uint64_t first = 0, last = 0, got = 0;
  std::mutex mu;
  ctl.on_state([&](const wire::StateFrame& s, Clock::time_point) {
    std::lock_guard<std::mutex> lk(mu);
    if (!first) first = s.cycle();
    last = s.cycle();
    ++got;
  });
  std::this_thread::sleep_for(std::chrono::seconds(30));
  std::lock_guard<std::mutex> lk(mu);
  const std::uint64_t expected = last - first + 1;
  ASSERT_GT(expected, 2500u);
  const double lost = 1.0 - static_cast<double>(got) / static_cast<double>(expected);
  RecordProperty("controller_frames_lost", std::to_string(lost));
  EXPECT_LE(lost, 0.001) << got << " of " << expected;
  for (auto& o : obs) EXPECT_TRUE(o->connected());
}
