#include "hw/hw_config.h"

#include <unistd.h>

#include <set>

#include "core/ax12.h"
#include "core/config.h"

namespace bipedlab::hw {

namespace {
std::string dir_of(const std::string& path) {
  const auto slash = path.find_last_of('/');
  return slash == std::string::npos ? std::string(".") : path.substr(0, slash);
}
std::string resolve(const std::string& base, const std::string& p) {
  if (p.empty() || p[0] == '/') return p;
  return base + "/" + p;
}
std::uint8_t parse_error_bit(const ConfigNode& n) {
  const std::string v = n.as_string();
  if (v == "input_voltage") return ax12::kErrInputVoltage;
  if (v == "angle_limit") return ax12::kErrAngleLimit;
  if (v == "overheating") return ax12::kErrOverheating;
  if (v == "range") return ax12::kErrRange;
  if (v == "checksum") return ax12::kErrChecksum;
  if (v == "overload") return ax12::kErrOverload;
  if (v == "instruction") return ax12::kErrInstruction;
  n.fail(
      "expected one of input_voltage, angle_limit, overheating, range, checksum, overload, "
      "instruction, got '" +
      v + "'");
}
TouchConfig parse_touch(const ConfigNode& n, const std::string& base) {
  n.expect_object();
  TouchConfig t;
  t.type = n.choice("type", {"gpiod", "file", "none"});
  if (t.type == "gpiod") {
    n.expect_keys({"type", "chip", "line", "active_low"});
    t.chip = n.string("chip");
    t.line = static_cast<int>(n.integer("line", 0, 1023));
  } else if (t.type == "file") {
    n.expect_keys({"type", "path", "active_low"});
    t.path = resolve(base, n.string("path"));
  } else {
    n.expect_keys({"type"});
  }
  t.active_low = n.boolean_or("active_low", false);
  return t;
}
}  // namespace

std::string HardwareConfig::default_path() { return resource_path("robot/hardware.json"); }

HardwareConfig HardwareConfig::load(const std::string& path) {
  ConfigNode root = ConfigNode::load_file(path);
  root.expect_object();
  root.expect_keys({"format", "version", "buses", "servo", "imu", "touch"});
  if (root.string("format") != "bipedlab-hardware")
    root.at("format").fail("expected 'bipedlab-hardware'");
  root.integer("version", 1, 1);
  const std::string base = dir_of(path);
  HardwareConfig c;
  c.source = path;
  ConfigNode buses = root.at("buses");
  buses.expect_array();
  if (buses.size() == 0) buses.fail("expected at least one bus");
  for (std::size_t i = 0; i < buses.size(); ++i) {
    ConfigNode b = buses.at(i);
    b.expect_object();
    b.expect_keys({"bus", "device", "baud", "rs485", "latency_timer_ms", "latency_margin_ms"});
    BusConfig bc;
    bc.bus = static_cast<int>(b.integer("bus", 1, 16));
    bc.port.device = resolve(base, b.string("device"));
    if (bc.port.device.empty()) b.at("device").fail("expected a device path");
    const long long baud = b.integer_or("baud", 9600, 1000000, 1000000);
    // the AX-12+'s baud register: 2 Mbps / (value + 1); the usual ones
    static const std::set<long long> kBauds = {1000000, 500000, 400000, 250000,
                                               200000,  117647, 57142,  9600};
    if (!kBauds.count(baud))
      b.at("baud").fail(
          "expected an AX-12+ baud rate (1000000, 500000, 400000, 250000, 200000, "
          "117647, 57142, 9600), got " +
          std::to_string(baud));
    bc.port.baud = static_cast<unsigned>(baud);
    bc.port.rs485 = b.boolean_or("rs485", false);
    bc.port.latency_timer_ms = static_cast<int>(b.integer_or("latency_timer_ms", 0, 255, 1));
    bc.port.latency_margin_ms = b.number_or("latency_margin_ms", 0.1, 100.0, 3.0);
    c.buses.push_back(bc);
  }
  if (root.has("servo")) {
    ConfigNode s = root.at("servo");
    s.expect_object();
    s.expect_keys({"return_delay", "timeout_limit", "torque_fade_s", "fault_hold_s", "fault_action",
                   "error_action", "error_bits", "deactivate_on_fault"});
    auto& v = c.servo;
    v.return_delay = static_cast<int>(s.integer_or("return_delay", 0, 254, v.return_delay));
    v.timeout_limit = static_cast<int>(s.integer_or("timeout_limit", 1, 100, v.timeout_limit));
    v.torque_fade_s = s.number_or("torque_fade_s", 0.0, 10.0, v.torque_fade_s);
    v.fault_hold_s = s.number_or("fault_hold_s", 0.0, 60.0, v.fault_hold_s);
    if (s.has("fault_action"))
      v.fault_action = s.choice("fault_action", {"relax", "hold"}) == "relax" ? FaultAction::kRelax
                                                                              : FaultAction::kHold;
    if (s.has("error_action")) {
      const std::string a = s.choice("error_action", {"torque_off_servo", "relax_all", "report"});
      v.error_action = a == "torque_off_servo" ? ErrorAction::kTorqueOffServo
                       : a == "relax_all"      ? ErrorAction::kRelaxAll
                                               : ErrorAction::kReport;
    }
    if (s.has("error_bits")) {
      ConfigNode eb = s.at("error_bits");
      eb.expect_array();
      v.error_mask = 0;
      for (std::size_t i = 0; i < eb.size(); ++i)
        v.error_mask = static_cast<std::uint8_t>(v.error_mask | parse_error_bit(eb.at(i)));
    }
    v.deactivate_on_fault = s.boolean_or("deactivate_on_fault", false);
  }
  if (root.has("imu")) {
    ConfigNode m = root.at("imu");
    m.expect_object();
    c.imu.type = m.choice("type", {"iio", "spidev", "none"});
    if (c.imu.type == "iio" || c.imu.type == "spidev") {
      if (c.imu.type == "iio") {
        m.expect_keys({"type", "device_dir", "axis_map", "axis_sign", "gyro_scale_rad_s",
                       "accel_scale_m_s2"});
        c.imu.device_dir = resolve(base, m.string("device_dir"));
      } else {
        m.expect_keys({"type", "device", "speed_hz", "read", "stall_us", "axis_map", "axis_sign",
                       "gyro_scale_rad_s", "accel_scale_m_s2"});
        c.imu.device = resolve(base, m.string("device"));
        if (c.imu.device.empty()) m.at("device").fail("expected a device path");
        if (m.has("read")) c.imu.burst = m.choice("read", {"burst", "registers"}) == "burst";
        // the ADIS16360's SCLK limits: 2 MHz for register reads, 1 MHz in a burst read
        const long long max_hz = c.imu.burst ? 1000000 : 2000000;
        c.imu.speed_hz =
            static_cast<std::uint32_t>(m.integer_or("speed_hz", 10000, max_hz, c.imu.speed_hz));
        c.imu.stall_us = static_cast<int>(m.integer_or("stall_us", 0, 1000, c.imu.stall_us));
      }
      if (m.has("axis_map")) {
        auto v = m.at("axis_map").as_numbers(3, 0, 2);
        std::set<int> seen;
        for (std::size_t k = 0; k < 3; ++k) {
          c.imu.axis_map[k] = static_cast<int>(v[k]);
          seen.insert(c.imu.axis_map[k]);
        }
        if (seen.size() != 3) m.at("axis_map").fail("expected a permutation of 0, 1, 2");
      }
      if (m.has("axis_sign")) {
        auto v = m.at("axis_sign").as_numbers(3, -1, 1);
        for (std::size_t k = 0; k < 3; ++k) {
          if (v[k] != 1.0 && v[k] != -1.0) m.at("axis_sign").fail("expected only 1 or -1");
          c.imu.axis_sign[k] = v[k];
        }
      }
      c.imu.gyro_scale = m.number_or("gyro_scale_rad_s", 1e-9, 1.0, c.imu.gyro_scale);
      c.imu.accel_scale = m.number_or("accel_scale_m_s2", 1e-9, 10.0, c.imu.accel_scale);
    } else {
      m.expect_keys({"type"});
    }
  }
  if (root.has("touch")) {
    ConfigNode t = root.at("touch");
    t.expect_object();
    t.expect_keys({"left", "right"});
    if (t.has("left")) c.touch[0] = parse_touch(t.at("left"), base);
    if (t.has("right")) c.touch[1] = parse_touch(t.at("right"), base);
  }
  // one device per bus and one bus per device
  std::set<int> nums;
  std::set<std::string> devices;
  for (std::size_t i = 0; i < c.buses.size(); ++i) {
    if (!nums.insert(c.buses[i].bus).second)
      buses.at(i).at("bus").fail("bus " + std::to_string(c.buses[i].bus) + " is listed twice");
    if (!devices.insert(c.buses[i].port.device).second)
      buses.at(i).at("device").fail("device " + c.buses[i].port.device + " is listed twice");
  }
  return c;
}

const BusConfig* HardwareConfig::find_bus(int bus) const {
  for (const auto& b : buses)
    if (b.bus == bus) return &b;
  return nullptr;
}

void HardwareConfig::check(const RobotDescription& robot) const {
  std::set<std::pair<int, int>> seen;
  for (const Joint& j : robot.joints()) {
    if (!find_bus(j.bus))
      throw ConfigError(source + ": buses: no bus " + std::to_string(j.bus) + " for servo ID " +
                        std::to_string(j.id) + " (" + j.name + ") of " + robot.source());
    if (!seen.insert({j.bus, j.id}).second)
      throw ConfigError(robot.source() + ": servo ID " + std::to_string(j.id) +
                        " is listed twice on bus " + std::to_string(j.bus));
  }
}

void HardwareConfig::check_devices() const {
  for (const auto& b : buses) {
    const std::string& d = b.port.device;
    if (::access(d.c_str(), F_OK) != 0)
      throw ConfigError(source + ": bus " + std::to_string(b.bus) + ": " + d +
                        ": no such serial device");
    if (::access(d.c_str(), R_OK | W_OK) != 0)
      throw ConfigError(source + ": bus " + std::to_string(b.bus) + ": " + d +
                        ": permission denied (group 'dialout'?)");
  }
}

}  // namespace bipedlab::hw
