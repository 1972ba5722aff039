// The operator's fault recovery over the wire protocol (FaultRecovery, docs/hardware.md): the
// resident's loop and server on the real-robot backend, two emulated buses with the 18 servos,
// a controller client. An injected fault (overheating, a silent servo) → the safety action or
// the fault state → recovery refused while walking / standing or while the cause is still
// there, then accepted in relax or stop and the torque is back on the emulated servos.
// Everything waits on StateFrames (the robot's own state), never on fixed sleeps.
#include <gtest/gtest.h>

#include <chrono>
#include <cstdlib>
#include <functional>
#include <memory>
#include <thread>

#include "core/ax12.h"
#include "core/gait.h"
#include "core/resident_loop.h"
#include "hw/dynamixel_backend.h"
#include "net/client.h"
#include "net/server.h"
#include "support.h"

using namespace bipedlab;
using namespace bipedlab::hw;
using bipedlab::hw::test::Rig;

namespace {
const std::string kKey(32, '\x33');

// poll an emulated register until it reads `want` or 3 s have passed; the last value
int reg_when(const BusEmulator& emu, int id, int address, int want, bool word) {
  const auto end = std::chrono::steady_clock::now() + std::chrono::seconds(3);
  int v = word ? emu.reg16(id, address) : emu.reg8(id, address);
  while (v != want && std::chrono::steady_clock::now() < end) {
    std::this_thread::sleep_for(std::chrono::milliseconds(5));
    v = word ? emu.reg16(id, address) : emu.reg8(id, address);
  }
  return v;
}

// the resident on the emulated robot: backend, loop (real time), server, one controller
struct Resident {
  RobotDescription robot = RobotDescription::load(RobotDescription::default_path());
  Gait gait = Gait::load(Gait::default_path(), robot);
  std::unique_ptr<Rig> rig;
  std::unique_ptr<DynamixelBackend> be;
  std::unique_ptr<ResidentLoop> loop;
  std::unique_ptr<net::Server> server;
  std::unique_ptr<net::Client> client;

  explicit Resident(double margin_ms) {
    rig = std::make_unique<Rig>(margin_ms);
    be = std::make_unique<DynamixelBackend>(robot, rig->load());
    EXPECT_EQ(be->configure(), Result::kOk) << be->last_error();
    loop = std::make_unique<ResidentLoop>(*be, robot, gait, SupervisorConfig{}, false);
    net::ServerConfig sc;
    sc.port = 0;
    sc.key = kKey;
    sc.backend = "dynamixel";
    server = std::make_unique<net::Server>(sc, *loop, robot);
    loop->set_publisher([this](const LoopSnapshot& s) { server->publish(s); });
    server->start();
    EXPECT_EQ(loop->start(), Result::kOk) << be->last_error();
    net::ClientOptions o;
    o.port = server->port();
    o.key = kKey;
    o.controller = true;
    client = std::make_unique<net::Client>(o);
    EXPECT_TRUE(client->connect(5.0)) << client->error();
    EXPECT_TRUE(client->is_controller());
  }
  ~Resident() {
    client->close();
    server->stop();
    loop->stop();
  }

  // a command's reply: "" for an Ack, else the Error's text
  std::string reply(std::uint32_t seq) {
    std::string why;
    if (client->wait_reply(seq, 5.0, &why)) return "";
    return why.empty() ? "(error without text)" : why;
  }
  // StateFrames until `pred` holds (true) or 10 s of frames have passed (false)
  bool until(const std::function<bool(const wire::StateFrame&)>& pred, wire::StateFrame* last) {
    wire::StateFrame f;
    std::uint64_t after = 0;
    const auto end = std::chrono::steady_clock::now() + std::chrono::seconds(10);
    while (std::chrono::steady_clock::now() < end) {
      if (!client->wait_state(after, f, 1.0)) continue;
      after = f.cycle();
      if (pred(f)) {
        if (last) *last = f;
        return true;
      }
    }
    if (last) *last = f;
    return false;
  }
};

bool contains(const std::string& s, const std::string& part) {
  return s.find(part) != std::string::npos;
}
}  // namespace

TEST(FaultRecovery, OverheatingServoRecoversOnlyWhenStoppedAndCool) {
  Resident r(100.0);
  BusEmulator& bus1 = *r.rig->bus1;  // r_knee is ID 13 on bus 1
  EXPECT_TRUE(contains(r.client->server_info().DebugString(), "fault_recovery"));
  ASSERT_EQ(r.reply(r.client->send_mode(wire::MODE_GAIT)), "");
  wire::StateFrame f;
  ASSERT_TRUE(r.until([](const wire::StateFrame& s) { return s.time() > 1.0; }, &f));
  // walking: r_knee overheats → its torque off (error_action torque_off_servo), limit 0
  bus1.set_temperature(13, 85);
  ASSERT_TRUE(r.until(
      [](const wire::StateFrame& s) {
        const auto& k = s.servos(kRKnee);
        return (k.error() & ax12::kErrOverheating) && !k.torque_enabled() && k.torque_limit() == 0;
      },
      &f))
      << f.servos(kRKnee).DebugString();
  EXPECT_GE(f.counters().bus_device_errors(), 1u);
  EXPECT_TRUE(f.servos(kLKnee).torque_enabled());  // the others keep driving
  // refused while walking, with the reason
  const std::string walking = r.reply(r.client->send_fault_recovery(kRKnee));
  EXPECT_TRUE(contains(walking, "gait mode")) << walking;
  EXPECT_TRUE(contains(walking, "relax or stop")) << walking;
  // stopped, but still hot: refused, naming the servo and the error
  ASSERT_EQ(r.reply(r.client->send_mode(wire::MODE_STOP)), "");
  const std::string hot = r.reply(r.client->send_fault_recovery(kRKnee));
  EXPECT_TRUE(contains(hot, "servo ID 13 (r_knee) still reports")) << hot;
  EXPECT_TRUE(contains(hot, "overheating")) << hot;
  EXPECT_TRUE(contains(hot, "85 °C")) << hot;
  // cooled down: the torque limit stays 0 until the operator asks
  bus1.set_temperature(13, 40);
  ASSERT_TRUE(r.until([](const wire::StateFrame& s) { return s.servos(kRKnee).error() == 0; }, &f));
  EXPECT_EQ(f.servos(kRKnee).torque_limit(), 0u);
  EXPECT_EQ(bus1.reg16(13, ax12::kTorqueLimit), 0);
  // the recovery: accepted, the torque comes back where the knee is (no jump)
  ASSERT_EQ(r.reply(r.client->send_fault_recovery(kRKnee)), "");
  ASSERT_TRUE(r.until(
      [](const wire::StateFrame& s) {
        const auto& k = s.servos(kRKnee);
        return k.torque_enabled() && k.torque_limit() == 1023;
      },
      &f))
      << f.servos(kRKnee).DebugString();
  EXPECT_EQ(f.mode(), wire::MODE_STOP);
  EXPECT_NEAR(static_cast<int>(f.servos(kRKnee).goal_position()),
              static_cast<int>(f.servos(kRKnee).present_position()), 3);
  EXPECT_EQ(reg_when(bus1, 13, ax12::kTorqueLimit, 1023, true), 1023);
  EXPECT_EQ(reg_when(bus1, 13, ax12::kTorqueEnable, 1, false), 1);
  EXPECT_TRUE(r.be->torque_off_servos().empty());
}

TEST(FaultRecovery, TimeoutFaultLeftOnlyInASafeModeOnceTheServoAnswers) {
  Resident r(50.0);
  BusEmulator& bus1 = *r.rig->bus1;  // r_hip_yaw is ID 7 on bus 1
  ASSERT_EQ(r.reply(r.client->send_mode(wire::MODE_STAND)), "");
  wire::StateFrame f;
  ASSERT_TRUE(r.until([](const wire::StateFrame& s) { return s.time() > 0.5; }, &f));
  // ID 7 goes silent: three failed exchanges → the fault state, streamed in the Counters
  bus1.set_silent(7, true);
  ASSERT_TRUE(
      r.until([](const wire::StateFrame& s) { return !s.counters().backend_fault().empty(); }, &f));
  EXPECT_TRUE(contains(f.counters().backend_fault(), "servo ID 7 (r_hip_yaw)"))
      << f.counters().backend_fault();
  // standing is not a safe mode for it
  const std::string standing = r.reply(r.client->send_fault_recovery(-1));
  EXPECT_TRUE(contains(standing, "stand mode")) << standing;
  // relaxed, but the servo still does not answer
  ASSERT_EQ(r.reply(r.client->send_mode(wire::MODE_RELAX)), "");
  const std::string silent = r.reply(r.client->send_fault_recovery(-1));
  EXPECT_TRUE(contains(silent, "servo ID 7 (r_hip_yaw) on bus 1 (")) << silent;
  EXPECT_TRUE(contains(silent, "still does not answer")) << silent;
  EXPECT_TRUE(r.be->faulted());
  // it answers again: the fault stays until the operator asks
  bus1.set_silent(7, false);
  ASSERT_TRUE(
      r.until([](const wire::StateFrame& s) { return s.servos(kRHipYaw).responding(); }, &f));
  EXPECT_FALSE(f.counters().backend_fault().empty());
  ASSERT_EQ(r.reply(r.client->send_fault_recovery(-1)), "");
  ASSERT_TRUE(
      r.until([](const wire::StateFrame& s) { return s.counters().backend_fault().empty(); }, &f));
  EXPECT_FALSE(r.be->faulted());
  // relax stays relax after the recovery: no servo driven
  for (const auto& s : f.servos()) EXPECT_FALSE(s.torque_enabled());
  // and the robot can stand again: torque on every servo, ID 7 included
  ASSERT_EQ(r.reply(r.client->send_mode(wire::MODE_STAND)), "");
  ASSERT_TRUE(r.until(
      [](const wire::StateFrame& s) {
        for (const auto& v : s.servos())
          if (!v.torque_enabled() || v.torque_limit() != 1023) return false;
        return true;
      },
      &f));
  EXPECT_EQ(reg_when(bus1, 7, ax12::kTorqueEnable, 1, false), 1);
  EXPECT_EQ(reg_when(bus1, 7, ax12::kTorqueLimit, 1023, true), 1023);
}
