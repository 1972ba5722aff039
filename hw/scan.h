// scan: what answers on each configured bus — PING of IDs 0-253 (an ID that does not answer is
// pinged once more with twice the deadline), then model number, firmware, voltage and
// temperature of every servo found (like DynamixelSDK's dxl_monitor), checked against the robot
// description's bus assignment. A reply that comes after its deadline (the host or the
// transport stalled) is not lost: the bus keeps late replies, and the scan counts their IDs as
// found (flagged `late`) after waiting 250 ms for the last ones.
#pragma once

#include <nlohmann/json.hpp>
#include <string>
#include <vector>

#include "core/robot.h"
#include "hw/hw_config.h"

namespace bipedlab::hw {

struct ScanEntry {
  int bus = 0;
  std::string device;
  int id = 0;
  int model = -1;  // model number (AX-12: 12), -1 if the READ failed
  int firmware = -1;
  double voltage = 0;  // V
  int temperature = -1;
  int error = 0;         // the error byte of its status
  std::string joint;     // the robot description's joint with this ID ("" if none)
  int expected_bus = 0;  // its bus in the robot description (0 if none)
  bool wrong_bus = false;
  bool late = false;  // its reply came only after the deadline (a slow adapter or a busy host)
};

struct ScanResult {
  std::vector<ScanEntry> found;
  std::vector<std::string> bus_errors;  // buses that could not be opened
  std::vector<int> missing_ids;         // robot description IDs found on no scanned bus
  double seconds = 0;
};

// scan every configured bus in parallel (only the one with this device if `only_device` is not
// empty; a device not in the config is scanned at 1 Mbps); ids: the IDs to ping (default 0-253)
ScanResult scan(const HardwareConfig& cfg, const RobotDescription& robot,
                const std::string& only_device, int max_id = 253);
nlohmann::json to_json(const ScanResult& r);

}  // namespace bipedlab::hw
