// The real-robot backend on two emulated buses with the 18 servos, the IMU and the touch
// sensors from fake device files: cycles, positions following goals, the counters, and every
// safety action. Assertions count events; they never depend on tight wall-clock timing.
#include <gtest/gtest.h>

#include <chrono>
#include <cmath>
#include <set>
#include <thread>

#include "core/ax12.h"
#include "core/config.h"
#include "core/gait.h"
#include "core/resident_loop.h"
#include "hw/dynamixel_backend.h"
#include "hw/scan.h"
#include "support.h"

using namespace bipedlab;
using namespace bipedlab::hw;
using bipedlab::hw::test::Rig;
using bipedlab::hw::test::write_file;

namespace {
RobotDescription robot() { return RobotDescription::load(RobotDescription::default_path()); }

BusEmulator& emu_of(Rig& rig, const RobotDescription& r, int joint) {
  return r.joint(joint).bus == 1 ? *rig.bus1 : *rig.bus2;
}
int id_of(const RobotDescription& r, int joint) { return r.joint(joint).id; }
// a SYNC_WRITE has no reply: give the emulator's thread a moment before reading its registers
void settle() { std::this_thread::sleep_for(std::chrono::milliseconds(100)); }

// an emulated register once the emulator has taken what was sent: polled until it reads `want`
// or 3 s have passed (a loaded machine can stall the pty for 100 ms and more); the last value
int reg8_when(const BusEmulator& emu, int id, int address, int want) {
  const auto end = std::chrono::steady_clock::now() + std::chrono::seconds(3);
  int v = emu.reg8(id, address);
  while (v != want && std::chrono::steady_clock::now() < end) {
    std::this_thread::sleep_for(std::chrono::milliseconds(5));
    v = emu.reg8(id, address);
  }
  return v;
}

// n cycles of read → write(cmd); returns the last state
RawState cycles(DynamixelBackend& be, const ServoCommand& cmd, int n) {
  RawState st;
  for (int i = 0; i < n; ++i) {
    EXPECT_EQ(be.read(st), Result::kOk) << be.last_error();
    be.write(cmd);
  }
  return st;
}

// a loaded 2-core VM can stall a thread for more than the 100 ms reply margin now and then:
// such a stall is a timeout the servo did not cause; the no-fault tests allow this many
constexpr std::uint64_t kStallTimeouts = 2;

std::uint64_t total(const DynamixelBackend& be, std::uint64_t BusStats::*field) {
  std::uint64_t n = 0;
  for (const auto& r : be.bus_reports()) n += r.stats.*field;
  return n;
}

struct Started {
  RobotDescription robot_ = robot();
  std::unique_ptr<Rig> rig;
  std::unique_ptr<DynamixelBackend> be;
  explicit Started(const std::string& servo_extra = "", double margin_ms = 100.0,
                   double fault_hold_s = -1.0) {
    rig = std::make_unique<Rig>(margin_ms, servo_extra);
    HardwareConfig cfg = rig->load();
    if (fault_hold_s >= 0) cfg.servo.fault_hold_s = fault_hold_s;
    be = std::make_unique<DynamixelBackend>(robot_, cfg);
    EXPECT_EQ(be->configure(), Result::kOk) << be->last_error();
    EXPECT_EQ(be->activate(), Result::kOk) << be->last_error();
  }
};
}  // namespace

TEST(DynamixelBackend, CyclesFollowGoalsWithoutErrors) {
  Started s;
  DynamixelBackend& be = *s.be;
  // configure lowered every servo's return delay to the configured 2 (4 µs)
  for (int j = 0; j < kNumJoints; ++j)
    EXPECT_EQ(emu_of(*s.rig, s.robot_, j).reg8(id_of(s.robot_, j), ax12::kReturnDelay), 2);
  // activation commanded the measured positions with a zero torque limit (no jump)
  settle();
  EXPECT_EQ(s.rig->bus1->reg16(1, ax12::kTorqueLimit), 0);
  EXPECT_EQ(s.rig->bus1->reg16(1, ax12::kGoalPosition), 512);
  JointVector q = JointVector::Zero();
  q[kLKnee] = 0.5;
  q[kRKnee] = 0.5;
  q[kLHipPitch] = -0.25;
  q[kRShoulderRoll] = 0.3;
  const ServoCommand cmd = ServoCommand::hold(s.robot_, q);
  const auto t0 = std::chrono::steady_clock::now();
  RawState st = cycles(be, cmd, 120);
  const double wall = std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
  // ~100 Hz: 120 cycles take ≥ 1.19 s (they are paced) and, even on a busy machine, < 4 s
  EXPECT_GE(wall, 1.15);
  EXPECT_LT(wall, 4.0);
  EXPECT_EQ(st.cycle, 119u);
  const JointVector meas = joint_angles(s.robot_, st);
  for (int j = 0; j < kNumJoints; ++j) {
    EXPECT_TRUE(st.servos[static_cast<std::size_t>(j)].responding) << j;
    EXPECT_NEAR(meas[j], q[j], 0.02) << kJointNames[static_cast<std::size_t>(j)];
    EXPECT_EQ(st.servos[static_cast<std::size_t>(j)].goal_position,
              s.robot_.joint(j).position_from_angle(q[j]));
  }
  // the torque limit faded in to the commanded 1023
  EXPECT_EQ(s.rig->bus2->reg16(14, ax12::kTorqueLimit), 1023);
  EXPECT_EQ(s.rig->bus2->reg8(14, ax12::kTorqueEnable), 1);
  // no error of any kind without faults
  EXPECT_LE(total(be, &BusStats::timeouts), kStallTimeouts);
  EXPECT_EQ(total(be, &BusStats::checksum_errors), 0u);
  EXPECT_EQ(total(be, &BusStats::device_errors), 0u);
  EXPECT_EQ(total(be, &BusStats::tx_failures), 0u);
  EXPECT_FALSE(be.faulted());
  for (const auto& r : be.bus_reports()) {
    EXPECT_EQ(r.stats.cycles, 120u);
    EXPECT_GT(r.stats.cycle_ms_mean, 0.0);
    EXPECT_LT(r.stats.cycle_ms_mean, 10.0) << "bus " << r.bus;
  }
  // one SYNC_WRITE of goals a cycle; the moving speed only once (it never changed)
  EXPECT_GE(s.rig->bus1->stats().sync_writes, 120u);
  // IMU: raw counts × the IIO scales; touch from the value files
  EXPECT_NEAR(st.gyro.x(), 20 * 0.000872664, 1e-9);
  EXPECT_NEAR(st.gyro.y(), -40 * 0.000872664, 1e-9);
  EXPECT_NEAR(st.accel.z(), 300 * 0.032685, 1e-9);
  EXPECT_TRUE(st.touch[0]);
  EXPECT_FALSE(st.touch[1]);
  EXPECT_EQ(be.deactivate(), Result::kOk);
  settle();
  EXPECT_EQ(s.rig->bus2->reg8(14, ax12::kTorqueEnable), 0);
}

TEST(DynamixelBackend, ResidentLoopStandsTheRobot) {
  Started s;
  const Gait gait = Gait::load(Gait::default_path(), s.robot_);
  ResidentLoop loop(*s.be, s.robot_, gait, SupervisorConfig{}, false);
  // the backend is already active: the loop's activate() restarts from the measured positions
  ASSERT_EQ(loop.start(), Result::kOk);
  loop.post([](LoopContext& c) { c.supervisor.request_mode(Mode::kStand, c.time); });
  std::this_thread::sleep_for(std::chrono::milliseconds(2500));
  EXPECT_TRUE(loop.failure().empty()) << loop.failure();
  EXPECT_GE(loop.cycles(), 150u);
  loop.stop();
  // p0 reached on the emulated servos
  for (int j = 0; j < kNumJoints; ++j) {
    const int want = s.robot_.joint(j).position_from_angle(gait.postures[0][j]);
    EXPECT_NEAR(emu_of(*s.rig, s.robot_, j).reg16(id_of(s.robot_, j), ax12::kPresentPosition), want,
                4)
        << kJointNames[static_cast<std::size_t>(j)];
  }
  EXPECT_LE(total(*s.be, &BusStats::timeouts), kStallTimeouts);
  EXPECT_EQ(total(*s.be, &BusStats::checksum_errors), 0u);
  EXPECT_EQ(total(*s.be, &BusStats::device_errors), 0u);
  // stop() relaxed the robot
  settle();
  EXPECT_EQ(s.rig->bus1->reg8(13, ax12::kTorqueEnable), 0);
}

// The hold phase is judged on the backend's own clock (RawState::time), never on how long the
// cycles took: with a silent servo every cycle waits out its deadline (50 ms here), and a loaded
// machine can stretch one more, so "n cycles" says nothing about how much of fault_hold_s passed.
TEST(DynamixelBackend, SilentServoFaultsHoldsThenRelaxes) {
  constexpr double kHold = 1.0;  // fault_hold_s: ~20 cycles of 50 ms deadlines
  Started s("", 50.0, kHold);
  DynamixelBackend& be = *s.be;
  ServoCommand cmd = ServoCommand::hold(s.robot_, JointVector::Zero());
  cycles(be, cmd, 40);
  EXPECT_FALSE(be.faulted()) << be.fault();
  s.rig->bus1->set_silent(7, true);  // r_hip_yaw
  // timeout_limit (3) failed exchanges of ID 7 in a row: the fault, in the third cycle
  RawState st;
  int n = 0;
  for (; n < 10 && !be.faulted(); ++n) st = cycles(be, cmd, 1);
  ASSERT_TRUE(be.faulted());
  EXPECT_EQ(n, 3);
  const double t_fault = st.time;  // the fault's time: that cycle's
  EXPECT_NE(be.fault().find("servo ID 7 (r_hip_yaw)"), std::string::npos) << be.fault();
  EXPECT_NE(be.fault().find("3 consecutive"), std::string::npos) << be.fault();
  EXPECT_GE(total(be, &BusStats::timeouts), 3u);
  // stale commands are never driven: a new goal is ignored, the measured posture held with the
  // torque on for fault_hold_s (backend time), then the safe action: torque off everywhere
  JointVector q = JointVector::Zero();
  q[kLKnee] = 1.0;
  ServoCommand moved = ServoCommand::hold(s.robot_, q);
  int hold_cycles = 0, hold_checked = 0;
  for (int i = 0; i < 400 && st.time - t_fault < kHold; ++i) {
    st = cycles(be, moved, 1);
    if (st.time - t_fault >= kHold) break;  // this cycle already relaxed: checked below
    ++hold_cycles;
    EXPECT_FALSE(st.servos[kRHipYaw].responding);
    for (int j = 0; j < kNumJoints; ++j)
      EXPECT_TRUE(st.servos[static_cast<std::size_t>(j)].torque_enabled) << j << " at " << st.time;
    // ID 14 answered after this cycle's writes: the emulator has them
    if (st.servos[kLKnee].responding) {
      ++hold_checked;
      EXPECT_NEAR(s.rig->bus2->reg16(14, ax12::kGoalPosition), 512, 2);
      EXPECT_EQ(s.rig->bus2->reg8(14, ax12::kTorqueEnable), 1) << "HOLD phase at " << st.time;
    }
  }
  ASSERT_GE(st.time - t_fault, kHold) << "the hold phase did not end";
  EXPECT_GE(hold_cycles, 1);
  EXPECT_GE(hold_checked, 1);
  EXPECT_TRUE(be.faulted());
  for (int j = 0; j < kNumJoints; ++j)
    EXPECT_FALSE(st.servos[static_cast<std::size_t>(j)].torque_enabled) << j;
  EXPECT_EQ(reg8_when(*s.rig->bus2, 14, ax12::kTorqueEnable, 0), 0);
  EXPECT_EQ(reg8_when(*s.rig->bus1, 1, ax12::kTorqueEnable, 0), 0);
  EXPECT_NEAR(s.rig->bus2->reg16(14, ax12::kGoalPosition), 512, 2);  // never the stale goal
  // the operator clears the fault once the servo answers again: torque back, no jump
  s.rig->bus1->set_silent(7, false);
  be.clear_fault();
  const ServoCommand here = ServoCommand::hold(s.robot_, joint_angles(s.robot_, st));
  int answered = 0;
  for (int i = 0; i < 40; ++i) {
    st = cycles(be, here, 1);
    answered += st.servos[kRHipYaw].responding ? 1 : 0;
  }
  EXPECT_FALSE(be.faulted()) << be.fault();
  // ID 7 answers again (a stalled machine may cost the odd exchange, never most of them)
  EXPECT_GE(answered, 35);
  for (int j = 0; j < kNumJoints; ++j)
    EXPECT_TRUE(st.servos[static_cast<std::size_t>(j)].torque_enabled) << j;
  EXPECT_EQ(reg8_when(*s.rig->bus2, 14, ax12::kTorqueEnable, 1), 1);
  EXPECT_EQ(reg8_when(*s.rig->bus1, 7, ax12::kTorqueEnable, 1), 1);
}

TEST(DynamixelBackend, BadChecksumsAreCountedAndPersistentOnesFault) {
  Started s("", 50.0);
  DynamixelBackend& be = *s.be;
  const ServoCommand cmd = ServoCommand::hold(s.robot_, JointVector::Zero());
  cycles(be, cmd, 10);
  s.rig->bus2->set_bad_checksum(12, 2);  // two corrupt replies: counted, no fault
  cycles(be, cmd, 10);
  EXPECT_EQ(total(be, &BusStats::checksum_errors), 2u);
  // the same counts reach the StateFrame through the backend interface
  EXPECT_EQ(be.bus_counters().checksum_errors, 2u);
  EXPECT_EQ(be.bus_counters().timeouts, total(be, &BusStats::timeouts));
  // and the resident's terminal summary: bus 2's line counts them, the backend's has no fault
  const auto health = be.health_summary();
  ASSERT_EQ(health.size(), 3u);
  EXPECT_EQ(health[1].rfind("bus 2 (" + s.rig->bus2->path() + "): 20 cycles", 0), 0u) << health[1];
  EXPECT_NE(health[1].find(" 2 checksum errors, 0 device errors"), std::string::npos) << health[1];
  EXPECT_NE(health[0].find(" 0 checksum errors"), std::string::npos) << health[0];
  EXPECT_EQ(health[2].rfind("servos: no fault; 0 IMU errors", 0), 0u) << health[2];
  EXPECT_FALSE(be.faulted());
  s.rig->bus2->set_bad_checksum(12, -1);
  cycles(be, cmd, 5);
  EXPECT_TRUE(be.faulted());
  EXPECT_NE(be.fault().find("servo ID 12 (l_hip_pitch)"), std::string::npos) << be.fault();
  EXPECT_NE(be.fault().find("rx corrupt"), std::string::npos) << be.fault();
  EXPECT_EQ(be.health_summary().back().rfind("servos: FAULT: servo ID 12 (l_hip_pitch)", 0), 0u)
      << be.health_summary().back();
}

TEST(DynamixelBackend, OverheatingTurnsThatServoOffUntilTheOperatorRecovers) {
  Started s;
  DynamixelBackend& be = *s.be;
  const ServoCommand cmd = ServoCommand::hold(s.robot_, JointVector::Zero());
  cycles(be, cmd, 40);
  s.rig->bus1->set_temperature(13, 85);  // r_knee over its 70 °C limit
  RawState st = cycles(be, cmd, 3);
  EXPECT_GE(total(be, &BusStats::device_errors), 1u);
  EXPECT_TRUE(st.servos[kRKnee].error & ax12::kErrOverheating);
  EXPECT_EQ(be.torque_off_servos(), std::vector<int>{kRKnee});
  EXPECT_FALSE(st.servos[kRKnee].torque_enabled);
  EXPECT_EQ(st.servos[kRKnee].torque_limit, 0);
  EXPECT_EQ(s.rig->bus1->reg8(13, ax12::kTorqueEnable), 0);
  EXPECT_EQ(s.rig->bus1->reg8(11, ax12::kTorqueEnable), 1);  // the others keep driving
  // cooled down: the torque limit stays 0 until the operator asks
  s.rig->bus1->set_temperature(13, 40);
  cycles(be, cmd, 20);
  EXPECT_EQ(s.rig->bus1->reg16(13, ax12::kTorqueLimit), 0);
  EXPECT_EQ(s.rig->bus1->reg8(13, ax12::kTorqueEnable), 0);
  be.recover_torque(kRKnee);
  st = cycles(be, cmd, 3);
  EXPECT_EQ(s.rig->bus1->reg16(13, ax12::kTorqueLimit), 1023);
  EXPECT_EQ(s.rig->bus1->reg8(13, ax12::kTorqueEnable), 1);
  EXPECT_TRUE(be.torque_off_servos().empty());
  EXPECT_FALSE(be.faulted());
}

TEST(DynamixelBackend, OverloadWithRelaxAllTurnsEveryServoOff) {
  Started s(R"(, "error_action": "relax_all")");
  DynamixelBackend& be = *s.be;
  const ServoCommand cmd = ServoCommand::hold(s.robot_, JointVector::Zero());
  cycles(be, cmd, 40);
  s.rig->bus2->set_error_bits(16, ax12::kErrOverload);
  cycles(be, cmd, 3);
  EXPECT_TRUE(be.relax_all_latched());
  for (int j = 0; j < kNumJoints; ++j)
    EXPECT_EQ(emu_of(*s.rig, s.robot_, j).reg8(id_of(s.robot_, j), ax12::kTorqueEnable), 0) << j;
  s.rig->bus2->set_error_bits(16, 0);
  be.recover_torque(-1);
  cycles(be, cmd, 3);
  EXPECT_EQ(s.rig->bus1->reg8(1, ax12::kTorqueEnable), 1);
  EXPECT_EQ(s.rig->bus2->reg16(16, ax12::kTorqueLimit), 1023);
}

TEST(DynamixelBackend, ClosingAPtyMidRunFaultsWithoutACrash) {
  Started s;
  DynamixelBackend& be = *s.be;
  const Gait gait = Gait::load(Gait::default_path(), s.robot_);
  ResidentLoop loop(be, s.robot_, gait, SupervisorConfig{}, false);
  ASSERT_EQ(loop.start(), Result::kOk);
  std::this_thread::sleep_for(std::chrono::milliseconds(500));
  s.rig->bus2->close_pty();
  std::this_thread::sleep_for(std::chrono::milliseconds(700));
  // the resident keeps serving state with the fault flagged
  EXPECT_TRUE(loop.failure().empty()) << loop.failure();
  EXPECT_TRUE(be.faulted());
  EXPECT_NE(be.fault().find("bus 2"), std::string::npos) << be.fault();
  const auto c0 = loop.cycles();
  std::this_thread::sleep_for(std::chrono::milliseconds(200));
  EXPECT_GT(loop.cycles(), c0);
  EXPECT_GE(total(be, &BusStats::port_errors) + total(be, &BusStats::tx_failures), 1u);
  loop.stop();
  settle();
  // bus 1 still works: the safe action relaxed it
  EXPECT_EQ(s.rig->bus1->reg8(1, ax12::kTorqueEnable), 0);
}

TEST(DynamixelBackend, DeactivateOnFaultStopsTheLoop) {
  Started s(R"(, "deactivate_on_fault": true)", 50.0);
  const Gait gait = Gait::load(Gait::default_path(), s.robot_);
  ResidentLoop loop(*s.be, s.robot_, gait, SupervisorConfig{}, false);
  ASSERT_EQ(loop.start(), Result::kOk);
  std::this_thread::sleep_for(std::chrono::milliseconds(300));
  s.rig->bus1->set_silent(5, true);
  for (int i = 0; i < 100 && loop.failure().empty(); ++i)
    std::this_thread::sleep_for(std::chrono::milliseconds(10));
  EXPECT_NE(loop.failure().find("DEACTIVATE"), std::string::npos) << loop.failure();
  EXPECT_NE(loop.failure().find("servo ID 5 (r_elbow)"), std::string::npos) << loop.failure();
  loop.stop();
}

TEST(DynamixelBackend, ServoOnTheWrongBusIsNamed) {
  RobotDescription r = robot();
  Rig rig;
  rig.bus1->stop();
  // bus 1 without ID 3, which answers on bus 2 instead
  EmulatorOptions o;
  o.ids = {1, 5, 7, 9, 11, 13, 15, 17};
  rig.bus1 = std::make_unique<BusEmulator>(o);
  o.ids = {2, 3, 4, 6, 8, 10, 12, 14, 16, 18};
  auto other = std::make_unique<BusEmulator>(o);
  std::string err;
  ASSERT_TRUE(rig.bus1->start(&err));
  ASSERT_TRUE(other->start(&err));
  HardwareConfig cfg = rig.load();
  cfg.buses[0].port.device = rig.bus1->path();
  cfg.buses[1].port.device = other->path();
  DynamixelBackend be(r, cfg);
  EXPECT_EQ(be.configure(), Result::kError);
  EXPECT_NE(be.last_error().find("servo ID 3 (r_shoulder_roll) answers on bus 2"),
            std::string::npos)
      << be.last_error();
  // and the scan reports it
  cfg.buses[0].port.latency_margin_ms = cfg.buses[1].port.latency_margin_ms = 20.0;
  ScanResult sr = scan(cfg, r, "", 40);  // IDs 0-40: the CLI test scans 0-253
  EXPECT_EQ(sr.found.size(), 18u);
  int wrong = 0;
  for (const auto& e : sr.found) wrong += e.wrong_bus ? 1 : 0;
  EXPECT_EQ(wrong, 1);
  other->stop();
}

TEST(DynamixelBackend, ScanFindsExactlyTheEmulatedIds) {
  RobotDescription r = robot();
  Rig rig(20.0);
  ScanResult sr = scan(rig.load(), r, "", 40);
  ASSERT_EQ(sr.found.size(), 18u);
  std::set<int> ids;
  for (const auto& e : sr.found) {
    ids.insert(e.id);
    EXPECT_EQ(e.model, 12);
    EXPECT_EQ(e.firmware, 24);
    EXPECT_DOUBLE_EQ(e.voltage, 12.0);
    EXPECT_FALSE(e.wrong_bus);
  }
  EXPECT_EQ(ids.size(), 18u);
  EXPECT_EQ(*ids.begin(), 1);
  EXPECT_EQ(*ids.rbegin(), 18);
  EXPECT_TRUE(sr.missing_ids.empty());
  // one bus only
  sr = scan(rig.load(), r, rig.bus2->path(), 40);
  EXPECT_EQ(sr.found.size(), 9u);
}

TEST(DynamixelBackend, ServoNotAnsweringAtStartIsNamed) {
  RobotDescription r = robot();
  Rig rig(20.0);
  rig.bus2->set_silent(18, true);
  DynamixelBackend be(r, rig.load());
  EXPECT_EQ(be.configure(), Result::kError);
  EXPECT_NE(be.last_error().find("servo ID 18 (l_ankle_roll) on bus 2 ("), std::string::npos)
      << be.last_error();
  EXPECT_NE(be.last_error().find("does not answer"), std::string::npos) << be.last_error();
}

TEST(HardwareConfig, ErrorsNameFileAndField) {
  RobotDescription r = robot();
  Rig rig;
  auto expect_error = [&](const std::string& text, const std::string& want) {
    write_file(rig.dir + "/bad.json", text);
    try {
      HardwareConfig c = HardwareConfig::load(rig.dir + "/bad.json");
      DynamixelBackend be(r, c);
      ADD_FAILURE() << "no error for " << text;
    } catch (const ConfigError& e) {
      const std::string m = e.what();
      EXPECT_NE(m.find(want), std::string::npos) << m;
      EXPECT_EQ(m.find('\n'), std::string::npos) << m;
    }
  };
  const std::string head = R"({"format": "bipedlab-hardware", "version": 1, "buses": [)";
  const std::string b1 = R"({"bus": 1, "device": ")" + rig.bus1->path() + R"("})";
  const std::string b2 = R"({"bus": 2, "device": ")" + rig.bus2->path() + R"("})";
  expect_error(head + b1 + "," + b2 + R"(], "imu": {"type": "none"}, "colour": 1})",
               "bad.json: colour: unknown field");
  expect_error(head + b1 + R"(, {"bus": 2, "device": ")" + rig.bus1->path() + R"("}]})",
               "is listed twice");
  expect_error(head + b1 + "]}", "no bus 2 for servo ID 2 (l_shoulder_pitch)");
  expect_error(head + b1 + R"(, {"bus": 2, "device": "/dev/ttyNOPE9"}]})",
               "bus 2: /dev/ttyNOPE9: no such serial device");
  expect_error(head + b1 + "," + b2 + R"(], "servo": {"error_action": "explode"}})",
               "servo.error_action");
  expect_error(head + b1 + "," + b2 + R"(], "imu": {"type": "iio", "device_dir": "/nonexistent"}})",
               "imu: /nonexistent: no such IIO device directory");
  expect_error(
      head + b1 + "," + b2 + R"(], "touch": {"left": {"type": "file", "path": "nofile"}}})",
      "touch.left:");
  expect_error(head + R"({"bus": 1, "device": "x", "baud": 12345}]})", "buses[0].baud");
  // the shipped file parses
  EXPECT_NO_THROW(HardwareConfig::load(HardwareConfig::default_path()));
}
