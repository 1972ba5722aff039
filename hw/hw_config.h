// hw_config: the hardware file (resources/robot/hardware.json) — serial device and baud per
// bus, the servo settings of the real-robot backend, the IMU's IIO device directory and the
// touch sensors' GPIO lines. Which servo is on which bus comes from the robot description only.
#pragma once

#include <array>
#include <cstdint>
#include <string>
#include <vector>

#include "core/robot.h"
#include "hw/bus.h"

namespace bipedlab::hw {

// what to do when a servo reports overheating, overload or an input voltage error
enum class ErrorAction {
  kTorqueOffServo,  // torque off that servo (latched until the operator recovers it)
  kRelaxAll,        // torque off every servo (latched)
  kReport,          // only report it (the state carries the error bits)
};
// what the fault state does after its HOLD phase (a servo silent for `timeout_limit` cycles)
enum class FaultAction { kRelax, kHold };

struct BusConfig {
  int bus = 1;  // the robot description's bus number
  PortOptions port;
};

struct ServoSettings {
  int return_delay = 2;        // register 5 written at start (2 µs units; AX-12+ default 250)
  int timeout_limit = 3;       // consecutive failed exchanges of a servo → fault
  double torque_fade_s = 1.0;  // torque limit ramp 0 → commanded on activation
  double fault_hold_s = 1.0;   // fault: hold the last measured posture this long, then act
  FaultAction fault_action = FaultAction::kRelax;
  ErrorAction error_action = ErrorAction::kTorqueOffServo;
  std::uint8_t error_mask = 0x25;    // the bits that trigger error_action: overload, overheating,
                                     // input voltage (ax12::ErrorBit)
  bool deactivate_on_fault = false;  // true: read() returns kDeactivate in the fault state
                                     // (the resident stops); false: keep serving, fault flagged
};

struct ImuConfig {
  // "iio" (ADIS16360 through the adis16400 IIO driver), "spidev" (raw SPI, the fallback without
  // the driver) or "none"
  std::string type = "none";
  std::string device_dir;  // iio: e.g. /sys/bus/iio/devices/iio:device0 (or a fake directory)
  std::string device;      // spidev: e.g. /dev/spidev0.0
  std::uint32_t speed_hz = 1000000;  // spidev: SCLK (burst read: at most 1 MHz, datasheet)
  bool burst = true;  // spidev: one burst read (GLOB_CMD); false: one register a word
  int stall_us = 50;  // spidev: chip select high between 16-bit words (register reads)
  std::array<int, 3> axis_map{{0, 1, 2}};            // head-frame axis k = device axis axis_map[k]
  std::array<double, 3> axis_sign{{1.0, 1.0, 1.0}};  // ... times axis_sign[k]
  // used only where the directory has no scale file: the datasheet's
  // (docs/hardware.md, "ADIS16360")
  double gyro_scale = 0.05 * 3.14159265358979323846 / 180.0;  // rad/s per LSB (0.05 °/s)
  double accel_scale = 3.333e-3 * 9.80665;                    // m/s² per LSB (3.333 mg)
};

struct TouchConfig {
  std::string type = "none";  // "gpiod" (libgpiod: chip + line), "file" (a value file), "none"
  std::string chip;           // gpiod: "gpiochip0" or a /dev path
  int line = 0;               // gpiod: line offset
  std::string path;           // file: e.g. /sys/class/gpio/gpio17/value (or a fake file)
  bool active_low = false;    // the line reads 0 when the foot touches
};

struct HardwareConfig {
  std::string source;
  std::vector<BusConfig> buses;
  ServoSettings servo;
  ImuConfig imu;
  std::array<TouchConfig, 2> touch;  // [left, right]

  // load and validate; throws ConfigError "file: field: what" (unknown keys are errors);
  // relative paths are taken from the file's directory
  static HardwareConfig load(const std::string& path);
  static std::string default_path();  // resources/robot/hardware.json

  // every bus of the robot description is configured, no device or bus twice, no (bus, ID)
  // twice; throws ConfigError naming the file, bus and ID
  void check(const RobotDescription& robot) const;
  // the serial devices exist and are readable and writable; throws ConfigError naming the
  // device (startup: exit status 2)
  void check_devices() const;
  const BusConfig* find_bus(int bus) const;
};

}  // namespace bipedlab::hw
