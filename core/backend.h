// backend: the one interface of the robot — simulated (sim/) or real (hardware drivers) — to
// the resident. A small lifecycle (configure → activate → read/write each 10 ms → deactivate)
// with explicit results, in the style of ros2_control's hardware components.
#pragma once

#include <Eigen/Core>
#include <array>
#include <cstdint>
#include <string>

#include "core/robot.h"
#include "core/sim_controls.h"

namespace bipedlab {

// the result of every backend call
enum class Result {
  kOk,          // done
  kError,       // failed: last_error() says why; the caller stops using the robot
  kDeactivate,  // the backend asks to be deactivated (e.g. a fault it cannot ride through)
};
const char* result_name(Result r);

constexpr double kControlPeriod = 0.01;  // one control step every 10 ms (100 Hz)

// what one servo reports, in its own register units (docs/hardware.md, "AX-12+ control table")
struct ServoState {
  std::uint16_t present_position = 512;  // 0..1023
  std::uint16_t present_speed = 0;       // bits 0-9 magnitude, bit 10 direction (1 = CW)
  std::uint16_t present_load = 0;        // same encoding, ~0.1 % of max torque per unit
  std::uint8_t voltage = 120;            // 10 × volts
  std::uint8_t temperature = 25;         // °C
  std::uint8_t error = 0;                // error byte bits (ax12::ErrorBit)
  bool torque_enabled = false;
  bool responding = true;             // false: the servo did not answer this cycle
  std::uint16_t goal_position = 512;  // the goal the servo holds (echo)
  std::uint16_t torque_limit = 1023;  // 0 after a shutdown until rewritten
};

// the raw state of the robot at one control step
struct RawState {
  double time = 0.0;  // s since activation, on the backend's clock
  std::uint64_t cycle = 0;
  std::array<ServoState, kNumJoints> servos{};      // by thesis index
  Eigen::Vector3d gyro = Eigen::Vector3d::Zero();   // rad/s, IMU (head) frame
  Eigen::Vector3d accel = Eigen::Vector3d::Zero();  // m/s², specific force, IMU frame
  std::array<bool, 2> touch{};                      // [left, right] foot touch sensors
};

// what the resident writes each control step, in register units
struct ServoCommand {
  std::array<std::uint16_t, kNumJoints> goal_position{};
  // 0 = no speed limit, as on the servo; conversions never produce 0 (ax12.h)
  std::array<std::uint16_t, kNumJoints> moving_speed{};
  std::array<std::uint16_t, kNumJoints> torque_limit{};
  std::array<bool, kNumJoints> torque_enable{};

  // all torques off, goals at the centre
  static ServoCommand relaxed();
  // hold the joint angles q (rad) with full torque and no speed cap
  static ServoCommand hold(const RobotDescription& robot, const JointVector& q);
};

// present positions of a raw state as joint angles (rad)
JointVector joint_angles(const RobotDescription& robot, const RawState& s);
// present speeds of a raw state as joint velocities (rad/s)
JointVector joint_velocities(const RobotDescription& robot, const RawState& s);

// a real robot's bus health, summed over its buses (a simulator has none)
struct BusCounters {
  std::uint64_t timeouts = 0;         // no status packet within the deadline
  std::uint64_t checksum_errors = 0;  // corrupt status packets (checksum, length, ID)
  std::uint64_t device_errors = 0;    // status packets with a nonzero error byte
  double cycle_ms_max = 0.0;          // the longest bus cycle so far
  std::string fault;                  // the backend's fault state ("" when none)
};

class RobotBackend {
 public:
  virtual ~RobotBackend() = default;
  // prepare the robot (open ports, load the model); torque stays off
  virtual Result configure() = 0;
  // start the control cycle; the first read() follows
  virtual Result activate() = 0;
  // stop driving the servos (torque off) and the cycle
  virtual Result deactivate() = 0;
  // wait for the next control tick (10 ms) and report the raw state at it
  virtual Result read(RawState& state) = 0;
  // servo commands that hold until the next write()
  virtual Result write(const ServoCommand& cmd) = 0;
  // why the last call returned kError / kDeactivate
  virtual std::string last_error() const = 0;
  virtual std::string name() const = 0;
  // the simulator's extras, or nullptr on a real robot
  virtual SimControls* sim_controls() { return nullptr; }
  // thread-safe: the bus counters of a real robot (zeros for a simulator)
  virtual BusCounters bus_counters() const { return {}; }
  // the operator's fault recovery, called on the loop thread between read() and write() (the
  // resident loop allows it only in a safe mode: recover_faults() in core/resident_loop.h):
  // leave the backend's fault state and rewrite the torque limit that a servo's shutdown
  // zeroed on `joint` (thesis index; -1: every servo), lifting the error action latched on it.
  // Takes effect at the next read(). True when requested; false with the reason in *why when
  // the backend cannot (the cause is still there, or it has no such recovery)
  virtual bool recover(int joint, std::string* why) {
    (void)joint;
    if (why) *why = name() + " backend: fault recovery is not supported by this backend";
    return false;
  }
};

}  // namespace bipedlab
