// the resident over loopback with the simulated robot: authentication, bad input, the lease,
// mode commands, the watchdog (on the sim clock), lockstep and many observers
#include <gtest/gtest.h>

#include <boost/asio.hpp>
#include <chrono>
#include <fstream>
#include <thread>

#include "jobs/embedded_robot.h"
#include "net/auth.h"
#include "net/client.h"
#include "net/convert.h"
#include "net/frame.h"
#include "net/lockstep_client.h"
#include "tests/net/raw_peer.h"
#include "tests/net/support.h"

using namespace bipedlab;
using namespace bipedlab::net;
using namespace bipedlab::net::test;

TEST(Server, ConnectAuthenticateAndStream) {
  EmbeddedRobot robot(kKey, false);
  Client c(opts(robot.port()));
  ASSERT_TRUE(c.connect()) << c.error();
  EXPECT_EQ(c.server_info().robot_hash(), robot.robot().hash());
  wire::StateFrame s;
  ASSERT_TRUE(c.wait_state(0, s, 2.0));
  ASSERT_TRUE(c.wait_state(s.cycle() + 5, s, 2.0));
  EXPECT_EQ(s.servos_size(), 18);
  EXPECT_FALSE(s.has_truth());  // not asked for
  EXPECT_FALSE(c.is_controller());
}

TEST(Server, GroundTruthOnlyWhenAskedFor) {
  EmbeddedRobot robot(kKey, false);
  ClientOptions o = opts(robot.port());
  o.ground_truth = true;
  Client c(o);
  ASSERT_TRUE(c.connect()) << c.error();
  wire::StateFrame s;
  ASSERT_TRUE(c.wait_state(0, s, 2.0));
  EXPECT_TRUE(s.has_truth());
  EXPECT_GT(s.truth().base_pos().z(), 0.15);
}

TEST(Server, WrongKeyIsRefusedAndDisconnected) {
  EmbeddedRobot robot(kKey, false);
  ClientOptions o = opts(robot.port());
  o.key = std::string(32, 'x');
  Client c(o);
  EXPECT_FALSE(c.connect(3.0));
  EXPECT_NE(c.error().find("authentication failed"), std::string::npos) << c.error();
  EXPECT_TRUE(eventually([&] { return robot.server().stats().auth_failures == 1; }, 1.0));
  // raw: the Error, then the close
  Raw r(robot.port());
  EXPECT_FALSE(r.authenticate(std::string(32, 'y')));
  EXPECT_TRUE(eventually([&] { return robot.server().clients() == 0; }, 2.0));
}

TEST(Server, UnauthenticatedConnectionIsClosedAfterTwoSeconds) {
  EmbeddedRobot robot(kKey, false);
  Raw r(robot.port());
  auto t0 = std::chrono::steady_clock::now();
  auto errs = r.until_closed(5.0);
  double waited = std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
  EXPECT_TRUE(has_code(errs, wire::ERR_AUTH_TIMEOUT));
  EXPECT_GT(waited, 1.8);
  EXPECT_LT(waited, 4.0);
}

TEST(Server, CommandBeforeAuthenticationIsRefused) {
  EmbeddedRobot robot(kKey, false);
  Raw r(robot.port());
  wire::ModeCommand m;
  m.set_mode(wire::MODE_RELAX);
  r.send(MsgType::kModeCommand, m);
  EXPECT_TRUE(has_code(r.until_closed(), wire::ERR_NOT_AUTHENTICATED));
  // after Hello, still no command before the AuthResponse
  Raw r2(robot.port());
  wire::Hello h;
  h.set_protocol_version(1);
  r2.send(MsgType::kHello, h);
  r2.send(MsgType::kModeCommand, m, 2);
  EXPECT_TRUE(has_code(r2.until_closed(), wire::ERR_NOT_AUTHENTICATED));
}

TEST(Server, BadFramesGetAnErrorAndADisconnectAndHarmNobodyElse) {
  EmbeddedRobot robot(kKey, false);
  Client watcher(opts(robot.port()));
  ASSERT_TRUE(watcher.connect()) << watcher.error();
  const std::string good = encode_frame(MsgType::kHeartbeat, 3, "");
  struct Case {
    const char* name;
    std::string bytes;
    wire::ErrorCode code;
  };
  std::string magic = good, crc = encode_frame(MsgType::kHeartbeat, 3, "abc"), version = good,
              type = good, length = good;
  magic[0] = 'X';
  crc[17] = 'Z';
  version[2] = 7;
  type[3] = 99;
  put_u32(reinterpret_cast<std::uint8_t*>(length.data()) + 8, 70000);
  std::vector<Case> cases = {{"bad magic", magic, wire::ERR_BAD_FRAME},
                             {"bad crc", crc, wire::ERR_BAD_FRAME},
                             {"wrong version", version, wire::ERR_BAD_FRAME},
                             {"unknown type", type, wire::ERR_UNKNOWN_TYPE},
                             {"length over the limit", length, wire::ERR_BAD_FRAME}};
  std::uint64_t bad0 = robot.server().stats().bad_frames;
  for (const Case& c : cases) {
    Raw r(robot.port());
    ASSERT_TRUE(r.authenticate()) << c.name;
    r.send_bytes(c.bytes);
    EXPECT_TRUE(has_code(r.until_closed(), c.code)) << c.name;
  }
  // a frame cut short, then the peer leaves
  {
    Raw r(robot.port());
    ASSERT_TRUE(r.authenticate());
    r.send_bytes(good.substr(0, 10));
    r.sock.close();
  }
  // a payload that does not parse as its type
  {
    Raw r(robot.port());
    ASSERT_TRUE(r.authenticate());
    r.send_bytes(encode_frame(MsgType::kSubscribe, 3, std::string("\xff\xff\xff", 3)));
    EXPECT_TRUE(has_code(r.until_closed(), wire::ERR_BAD_MESSAGE));
  }
  EXPECT_TRUE(eventually(
      [&] { return robot.server().stats().bad_frames >= bad0 + cases.size() + 1; }, 2.0));
  // the loop kept its pace and the watcher kept receiving
  // (its first state may not be in yet on a loaded machine: the cases take ~50 ms)
  wire::StateFrame s;
  ASSERT_TRUE(eventually([&] { return watcher.latest_state(s); }, 2.0));
  wire::StateFrame later;
  EXPECT_TRUE(watcher.wait_state(s.cycle() + 10, later, 2.0));
  EXPECT_TRUE(watcher.connected());
  EXPECT_EQ(robot.loop().failure(), "");
}

TEST(Server, AnObserverCannotCommand) {
  EmbeddedRobot robot(kKey, false);
  Client other(opts(robot.port()));
  ASSERT_TRUE(other.connect());
  Raw r(robot.port());
  ASSERT_TRUE(r.authenticate());
  wire::Subscribe s;
  s.set_role(wire::ROLE_OBSERVER);
  r.send(MsgType::kSubscribe, s, 3);
  wire::ModeCommand m;
  m.set_mode(wire::MODE_RELAX);
  r.send(MsgType::kModeCommand, m, 4);
  EXPECT_TRUE(has_code(r.until_closed(), wire::ERR_NOT_CONTROLLER));
  // the command was not applied
  wire::StateFrame st;
  ASSERT_TRUE(other.wait_state(0, st, 1.0));
  ASSERT_TRUE(other.wait_state(st.cycle() + 10, st, 1.0));
  EXPECT_NE(st.mode(), wire::MODE_RELAX);
  EXPECT_TRUE(other.connected());
}

TEST(Server, OneControllerAtATimeAndForcedTakeOver) {
  EmbeddedRobot robot(kKey, false);
  Client a(opts(robot.port(), true));
  ASSERT_TRUE(a.connect());
  EXPECT_TRUE(a.is_controller());
  // a second controller without force is refused, naming the lease
  Client b(opts(robot.port(), true));
  EXPECT_FALSE(b.connect());
  EXPECT_NE(b.error().find("lease"), std::string::npos) << b.error();
  EXPECT_TRUE(a.is_controller());
  ClientOptions fo = opts(robot.port(), true);
  fo.force = true;
  Client c(fo);
  ASSERT_TRUE(c.connect());
  EXPECT_TRUE(c.is_controller());
  EXPECT_TRUE(eventually([&] { return !a.is_controller(); }, 2.0));
  std::string why;
  EXPECT_TRUE(c.wait_reply(c.send_mode(wire::MODE_STAND), 2.0, &why)) << why;
}

TEST(Server, ModeCommandsChangeTheRobotsBehaviour) {
  EmbeddedRobot robot(kKey, true);  // lockstep: the sim clock only moves when stepped
  ClientOptions o = opts(robot.port(), true);
  o.ground_truth = true;
  LockstepClient c(o);
  ASSERT_TRUE(c.connect()) << c.error();
  std::string why;
  wire::StateFrame s;
  ASSERT_TRUE(c.step(nullptr, 0, s));
  const double x0 = s.truth().base_pos().x();
  std::uint32_t q = c.send_mode(wire::MODE_GAIT);
  ASSERT_TRUE(c.step(nullptr, 0, s));
  EXPECT_TRUE(c.reply(q, &why)) << why;
  for (int k = 0; k < 1500; ++k) ASSERT_TRUE(c.step(nullptr, 0, s)) << c.error();
  EXPECT_EQ(s.mode(), wire::MODE_GAIT);
  EXPECT_GT(s.truth().base_pos().x() - x0, 0.15) << "the gait walks forward";
  EXPECT_FALSE(s.truth().fallen());
  q = c.send_mode(wire::MODE_RELAX);
  for (int k = 0; k < 200; ++k) ASSERT_TRUE(c.step(nullptr, 0, s));
  EXPECT_TRUE(c.reply(q, &why)) << why;
  EXPECT_LT(s.truth().base_pos().z(), 0.15) << "relaxed, the robot collapses";
  for (const auto& sv : s.servos()) EXPECT_FALSE(sv.torque_enabled());
}

TEST(Server, WatchdogHoldsThenActsOnTheSimClock) {
  EmbeddedRobot robot(kKey, true);
  ClientOptions o = opts(robot.port(), true);
  o.heartbeat_s = 0;  // no heartbeats: only the targets keep the controller alive
  LockstepClient c(o);
  ASSERT_TRUE(c.connect()) << c.error();
  wire::StateFrame s;
  ASSERT_TRUE(c.step(nullptr, 0, s));
  c.send_mode(wire::MODE_EXTERNAL);
  JointVector q = JointVector::Zero();
  for (int i = 0; i < kNumJoints; ++i) q[i] = s.servos(i).angle_rad();
  for (int k = 0; k < 50; ++k) ASSERT_TRUE(c.step(&q, s.time() + 0.05, s));
  ASSERT_EQ(s.mode(), wire::MODE_EXTERNAL);
  const double t_last = s.time();
  double t_hold = -1, t_safe = -1;
  for (int k = 0; k < 150; ++k) {
    ASSERT_TRUE(c.step(nullptr, 0, s));
    if (t_hold < 0 && s.status().find("HOLD") != std::string::npos) t_hold = s.time();
    if (t_safe < 0 && s.status().find("stand") != std::string::npos) t_safe = s.time();
  }
  // the last targets expire at t_last + 0.05; the watchdog counts from the last valid input
  EXPECT_NEAR(t_hold - t_last, 0.1, 0.02) << s.status();
  EXPECT_NEAR(t_safe - t_last, 1.0, 0.02) << s.status();
  // expired targets are never applied: targets whose expiry has passed change nothing
  JointVector bent = q;
  bent[kLElbow] += 0.5;
  ASSERT_TRUE(c.step(&bent, s.time() - 0.01, s));
  ASSERT_TRUE(c.step(nullptr, 0, s));
  EXPECT_LT(std::fabs(s.targets_rad(kLElbow) - bent[kLElbow]), 10.0);  // sanity
  EXPECT_GT(std::fabs(s.targets_rad(kLElbow) - bent[kLElbow]), 0.2);
}

TEST(Server, ControllerDisconnectTriggersTheWatchdog) {
  EmbeddedRobot robot(kKey, false);
  Client watcher(opts(robot.port()));
  ASSERT_TRUE(watcher.connect());
  {
    Client c(opts(robot.port(), true));
    ASSERT_TRUE(c.connect());
    std::string why;
    ASSERT_TRUE(c.wait_reply(c.send_mode(wire::MODE_EXTERNAL), 2.0, &why)) << why;
    wire::StateFrame s;
    ASSERT_TRUE(c.latest_state(s) || c.wait_state(0, s, 1.0));
    JointVector q = JointVector::Zero();
    for (int i = 0; i < kNumJoints; ++i) q[i] = s.servos(i).angle_rad();
    for (int k = 0; k < 20; ++k) {
      c.send_targets(q, s.time() + 0.2);
      std::this_thread::sleep_for(std::chrono::milliseconds(10));
    }
  }  // the controller leaves
  wire::StateFrame s;
  ASSERT_TRUE(watcher.latest_state(s));
  const double t_gone = s.time();
  double t_hold = -1;
  EXPECT_TRUE(eventually(
      [&] {
        watcher.latest_state(s);
        if (t_hold < 0 && s.status().find("HOLD") != std::string::npos) t_hold = s.time();
        return t_hold > 0;
      },
      2.0))
      << s.status();
  EXPECT_LT(t_hold - t_gone, 0.15);
  EXPECT_TRUE(eventually(
      [&] {
        watcher.latest_state(s);
        return s.status().find("stand") != std::string::npos;
      },
      3.0))
      << s.status();
}

TEST(Server, LockstepStepsAreConsecutiveControlSteps) {
  EmbeddedRobot robot(kKey, true);
  LockstepClient c(opts(robot.port(), true));
  ASSERT_TRUE(c.connect()) << c.error();
  EXPECT_TRUE(c.server_info().lockstep());
  wire::StateFrame s;
  ASSERT_TRUE(c.step(nullptr, 0, s));
  std::uint64_t cyc = s.cycle();
  for (int k = 0; k < 100; ++k) {
    ASSERT_TRUE(c.step(nullptr, 0, s));
    EXPECT_EQ(s.cycle(), ++cyc);
    EXPECT_NEAR(s.time(), static_cast<double>(cyc) * 0.01, 1e-9);
  }
}

TEST(Server, SimControlsOverTheWire) {
  EmbeddedRobot robot(kKey, true);
  ClientOptions o = opts(robot.port(), true);
  o.ground_truth = true;
  LockstepClient c(o);
  ASSERT_TRUE(c.connect()) << c.error();
  wire::StateFrame s;
  ASSERT_TRUE(c.step(nullptr, 0, s));
  wire::SimControl push;
  push.mutable_force()->set_body("torso");
  push.mutable_force()->mutable_force()->set_x(25);
  push.mutable_force()->set_duration_s(0.2);
  std::uint32_t seq = c.send_sim_control(push);
  bool fell = false;
  for (int k = 0; k < 300; ++k) {
    ASSERT_TRUE(c.step(nullptr, 0, s));
    fell = fell || s.truth().fallen();
  }
  std::string why;
  EXPECT_TRUE(c.reply(seq, &why)) << why;
  EXPECT_TRUE(fell);
  wire::SimControl bad;
  bad.mutable_force()->set_body("tail");
  seq = c.send_sim_control(bad);
  ASSERT_TRUE(c.step(nullptr, 0, s));
  EXPECT_FALSE(c.reply(seq, &why));
  EXPECT_NE(why.find("tail"), std::string::npos) << why;
  wire::SimControl reset;
  reset.mutable_reset()->set_seed(3);
  seq = c.send_sim_control(reset);
  ASSERT_TRUE(c.step(nullptr, 0, s));
  EXPECT_TRUE(c.reply(seq, &why)) << why;
  EXPECT_FALSE(s.truth().fallen());
}

TEST(Server, LockstepClientStepsWithOneRoundTripAndCollectsReplies) {
  EmbeddedRobot robot(kKey, true);
  ClientOptions o = opts(robot.port(), true);
  o.ground_truth = true;
  LockstepClient c(o);
  ASSERT_TRUE(c.connect()) << c.error();
  wire::StateFrame s;
  ASSERT_TRUE(c.step(nullptr, 0, s)) << c.error();
  std::uint64_t cyc = s.cycle();
  std::uint32_t q = c.send_mode(wire::MODE_EXTERNAL);
  ASSERT_TRUE(c.step(nullptr, 0, s));
  std::string why;
  EXPECT_TRUE(c.reply(q, &why)) << why;
  EXPECT_EQ(s.mode(), wire::MODE_EXTERNAL);
  // 2 s of steps without targets: its heartbeats keep the watchdog from the safe action, the
  // missing targets do not make it jump
  for (int k = 0; k < 200; ++k) {
    ASSERT_TRUE(c.step(nullptr, 0, s));
    EXPECT_EQ(s.cycle(), cyc + 2 + static_cast<std::uint64_t>(k));
  }
  EXPECT_EQ(s.status().find("stand"), std::string::npos) << s.status();
  EXPECT_TRUE(s.has_truth());
  EXPECT_FALSE(s.truth().fallen());
  // an unknown body is refused, the session goes on
  wire::SimControl bad;
  bad.mutable_hold()->set_body("wing");
  q = c.send_sim_control(bad);
  ASSERT_TRUE(c.step(nullptr, 0, s));
  EXPECT_FALSE(c.reply(q, &why));
  EXPECT_NE(why.find("wing"), std::string::npos) << why;
  ASSERT_TRUE(c.step(nullptr, 0, s));
}

TEST(Server, LockstepClientRefusesARealTimeResident) {
  EmbeddedRobot robot(kKey, false);
  LockstepClient c(opts(robot.port(), true));
  EXPECT_FALSE(c.connect());
  EXPECT_NE(c.error().find("lockstep"), std::string::npos) << c.error();
}

TEST(Server, ClientReconnectsWithBackoffWhenTheResidentRestarts) {
  std::uint16_t port;
  ClientOptions o;
  o.key = kKey;
  o.reconnect = true;
  std::unique_ptr<Client> c;
  {
    EmbeddedRobot first(kKey, false);
    port = first.port();
    o.port = port;
    c = std::make_unique<Client>(o);
    ASSERT_TRUE(c->connect()) << c->error();
  }  // the resident goes away
  EXPECT_TRUE(eventually([&] { return !c->connected(); }, 2.0));
  EmbeddedRobot second(kKey, false, 1, port);
  EXPECT_TRUE(eventually([&] { return c->connected(); }, 8.0)) << c->error();
  EXPECT_GE(c->reconnects(), 1u);
  wire::StateFrame s;
  EXPECT_TRUE(c->wait_state(0, s, 2.0));
}

TEST(Server, StateFramesCarryTheEstimatorsOutputs) {
  EmbeddedRobot robot(kKey, true);
  ClientOptions o = opts(robot.port(), true);
  o.ground_truth = true;
  LockstepClient c(o);
  ASSERT_TRUE(c.connect()) << c.error();
  wire::StateFrame s;
  for (int k = 0; k < 100; ++k) ASSERT_TRUE(c.step(nullptr, 0, s)) << c.error();
  ASSERT_TRUE(s.estimate().valid());
  // standing: the three gravity estimates point where the truth does (no calibration: the
  // sim's start-up biases allow a few degrees)
  Eigen::Vector3d truth = from_vec(s.truth().gravity_imu());
  for (const auto* g :
       {&s.estimate().gravity_imu(), &s.estimate().gravity_km(), &s.estimate().gravity()}) {
    Eigen::Vector3d e = from_vec(*g);
    double deg = std::acos(std::clamp(e.normalized().dot(truth.normalized()), -1.0, 1.0)) * 57.3;
    EXPECT_LT(deg, 6.0);
  }
  EXPECT_GT(s.estimate().force_left() + s.estimate().force_right(), 10.0);
  EXPECT_FALSE(s.estimate().falling());
}

TEST(Server, PostureGaitAndServoWritesOverTheWire) {
  EmbeddedRobot robot(kKey, true);
  LockstepClient c(opts(robot.port(), true));
  ASSERT_TRUE(c.connect()) << c.error();
  wire::StateFrame s;
  ASSERT_TRUE(c.step(nullptr, 0, s));
  std::string why;
  // a posture: both elbows bent 40°, reached smoothly in posture mode
  JointVector p = JointVector::Zero();
  for (int i = 0; i < kNumJoints; ++i) p[i] = s.servos(i).angle_rad();
  p[kLElbow] = p[kRElbow] = 40 * M_PI / 180;
  std::uint32_t q1 = c.send_posture(p), q2 = c.send_mode(wire::MODE_POSTURE);
  for (int k = 0; k < 150; ++k) ASSERT_TRUE(c.step(nullptr, 0, s));
  EXPECT_TRUE(c.reply(q1, &why)) << why;
  EXPECT_TRUE(c.reply(q2, &why)) << why;
  EXPECT_NEAR(s.servos(kLElbow).angle_rad(), p[kLElbow], 2 * M_PI / 180);
  EXPECT_NEAR(s.servos(kRElbow).angle_rad(), p[kRElbow], 2 * M_PI / 180);
  // a gait with a posture outside a joint's limits is refused, naming the joint
  std::ifstream in(Gait::default_path());
  std::string text((std::istreambuf_iterator<char>(in)), std::istreambuf_iterator<char>());
  std::string bad = text;
  bad.replace(bad.find("\"r_knee\": 60"), 12, "\"r_knee\": 160");
  std::uint32_t q3 = c.send_gait(bad);
  ASSERT_TRUE(c.step(nullptr, 0, s));
  EXPECT_FALSE(c.reply(q3, &why));
  EXPECT_NE(why.find("r_knee"), std::string::npos) << why;
  std::uint32_t q4 = c.send_gait(text);
  ASSERT_TRUE(c.step(nullptr, 0, s));
  EXPECT_TRUE(c.reply(q4, &why)) << why;
  // an operator's torque-off on one servo holds across modes
  wire::ServoWrite w;
  w.set_joint(kLElbow);
  w.set_set_torque_enable(true);
  w.set_torque_enable(false);
  std::uint32_t q5 = c.send_servo_write(w);
  c.send_mode(wire::MODE_STAND);
  for (int k = 0; k < 5; ++k) ASSERT_TRUE(c.step(nullptr, 0, s));
  EXPECT_TRUE(c.reply(q5, &why)) << why;
  EXPECT_FALSE(s.servos(kLElbow).torque_enabled());
  EXPECT_TRUE(s.servos(kRElbow).torque_enabled());
  // a malformed ServoWrite is bad input: Error and disconnect
  w.set_joint(40);
  c.send_servo_write(w);
  EXPECT_FALSE(c.step(nullptr, 0, s));  // it goes with the step: the server closes at once
  EXPECT_TRUE(eventually([&] { return !c.connected(); }, 2.0));
}

TEST(Server, FaultRecoveryRewritesAShutdownOnlyInASafeMode) {
  EmbeddedRobot robot(kKey, true);
  LockstepClient c(opts(robot.port(), true));
  ASSERT_TRUE(c.connect()) << c.error();
  bool advertised = false;
  const wire::ServerInfo info = c.server_info();
  for (const auto& cap : info.capabilities()) advertised |= cap == "fault_recovery";
  EXPECT_TRUE(advertised);
  wire::StateFrame s;
  std::string why;
  std::uint32_t seq = c.send_mode(wire::MODE_STAND);
  for (int k = 0; k < 20; ++k) ASSERT_TRUE(c.step(nullptr, 0, s));
  EXPECT_TRUE(c.reply(seq, &why)) << why;
  // an overload on r_knee: the simulated servo shuts down (torque limit 0) and stays so after
  // the cause is gone, until the operator rewrites it
  wire::SimControl fault;
  fault.mutable_fault()->set_joint(kRKnee);
  fault.mutable_fault()->set_kind(wire::SimFault::ERROR_BITS);
  fault.mutable_fault()->set_bits(0x20);  // overload
  c.send_sim_control(fault);
  for (int k = 0; k < 3; ++k) ASSERT_TRUE(c.step(nullptr, 0, s));
  EXPECT_EQ(s.servos(kRKnee).torque_limit(), 0u);
  fault.mutable_fault()->set_kind(wire::SimFault::NONE);
  c.send_sim_control(fault);
  for (int k = 0; k < 3; ++k) ASSERT_TRUE(c.step(nullptr, 0, s));
  EXPECT_EQ(s.servos(kRKnee).error(), 0u);
  EXPECT_EQ(s.servos(kRKnee).torque_limit(), 0u);
  // standing is not a safe mode for a recovery
  seq = c.send_fault_recovery(kRKnee);
  ASSERT_TRUE(c.step(nullptr, 0, s));
  EXPECT_FALSE(c.reply(seq, &why));
  EXPECT_NE(why.find("fault recovery refused: the robot is in stand mode"), std::string::npos)
      << why;
  EXPECT_EQ(s.servos(kRKnee).torque_limit(), 0u);
  // stopped: accepted, the torque limit is back
  c.send_mode(wire::MODE_STOP);
  seq = c.send_fault_recovery(kRKnee);
  for (int k = 0; k < 3; ++k) ASSERT_TRUE(c.step(nullptr, 0, s));
  EXPECT_TRUE(c.reply(seq, &why)) << why;
  EXPECT_EQ(s.servos(kRKnee).torque_limit(), 1023u);
  EXPECT_EQ(s.mode(), wire::MODE_STOP);
  // a joint out of range is bad input: Error and disconnect
  c.send_fault_recovery(40);
  EXPECT_FALSE(c.step(nullptr, 0, s));  // it goes with the step: the server closes at once
  EXPECT_TRUE(eventually([&] { return !c.connected(); }, 2.0));
}

TEST(Server, AHardwareLikeSimRefusesSimControlsAndGroundTruthAsTheRealRobotDoes) {
  EmbeddedServing serving;
  serving.as_hardware = true;
  EmbeddedRobot robot(kKey, true, 1, 0, "", nlohmann::json::object(), nullptr, serving);
  ClientOptions o = opts(robot.port(), true);
  o.ground_truth = true;
  LockstepClient c(o);
  ASSERT_TRUE(c.connect()) << c.error();
  EXPECT_EQ(c.server_info().backend(), "sim-as-hardware");
  for (const auto& cap : c.server_info().capabilities()) {
    EXPECT_NE(cap, "sim_controls");
    EXPECT_NE(cap, "ground_truth");
  }
  wire::StateFrame s;
  ASSERT_TRUE(c.step(nullptr, 0, s));
  EXPECT_FALSE(s.has_truth());  // asked for, but a real robot has none
  // every simulator control is refused, the reset (the operator's action) first of all
  wire::SimControl reset;
  reset.mutable_reset()->set_seed(3);
  wire::SimControl push;
  push.mutable_force()->set_body("torso");
  push.mutable_force()->mutable_force()->set_x(25);
  push.mutable_force()->set_duration_s(0.2);
  for (const wire::SimControl& sc : {reset, push}) {
    const std::uint32_t seq = c.send_sim_control(sc);
    ASSERT_TRUE(c.step(nullptr, 0, s));
    std::string why;
    EXPECT_FALSE(c.reply(seq, &why));
    EXPECT_NE(why.find("sim controls on a real robot"), std::string::npos) << why;
  }
  // the operator's hands are not on the wire: only the resident's own process reaches them
  EXPECT_TRUE(robot.operator_stand_up());
}
